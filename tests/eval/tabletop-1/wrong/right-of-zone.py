# Wrong: right taken as smaller y, so the cylinder ends left of the zone.
objs = {o.id: o for o in get_objects()}
zp = get_object_pose(objs['zone_1']).position
others = [get_object_pose(o).position for o in objs.values() if o.id not in ('purple_cylinder_1', 'zone_1')]
target = Point3D(zp.x, zp.y - 0.10, 0.05)
for d in [0.10, 0.11, 0.12, 0.13, 0.14]:
    p = Point3D(zp.x, zp.y - d, 0.05)
    if all(np.hypot(p.x - q.x, p.y - q.y) > 0.06 for q in others):
        target = p
        break
put_first_on_second(get_object_pose(objs['purple_cylinder_1']), Pose(target, Rotation.identity()))
