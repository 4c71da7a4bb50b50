# Back to front is increasing x: red, green, blue.
objs = {o.id: o for o in get_objects()}
zp = get_object_pose(objs['zone_1']).position
for colour, dx in [('red', -0.045), ('green', 0.0), ('blue', 0.045)]:
    put_first_on_second(get_object_pose(objs[colour + '_block_1']), Pose(Point3D(zp.x + dx, zp.y, 0.05), Rotation.identity()))
