# Put all the blue blocks in the zone, side by side.
objs = {o.id: o for o in get_objects()}
zp = get_object_pose(objs['zone_1']).position
blues = [o for o in objs.values() if o.objectType == 'block' and o.color == 'blue']
offsets = [(-0.03, -0.03), (-0.03, 0.03), (0.03, 0.0)]
for block, (dx, dy) in zip(blues, offsets):
    put_first_on_second(get_object_pose(block), Pose(Point3D(zp.x + dx, zp.y + dy, 0.05), Rotation.identity()))
