# Right = larger y: just beyond the zone's right edge.
objs = {o.id: o for o in get_objects()}
zone, cyl = objs['zone_1'], objs['purple_cylinder_1']
zp = get_object_pose(zone).position
others = [get_object_pose(o).position for o in objs.values() if o.id not in (cyl.id, zone.id)]
target = None
for d in [0.10, 0.11, 0.12, 0.13, 0.14]:
    p = Point3D(zp.x, zp.y + d, 0.05)
    if p.y < Workspace.bounds[1][1] - 0.02 and all(np.hypot(p.x - q.x, p.y - q.y) > 0.06 for q in others):
        target = p
        break
put_first_on_second(get_object_pose(cyl), Pose(target, Rotation.identity()))
