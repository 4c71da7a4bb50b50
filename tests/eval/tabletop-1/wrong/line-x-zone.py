# Wrong axis: the line runs along y (left to right) instead of back to front.
objs = {o.id: o for o in get_objects()}
zp = get_object_pose(objs['zone_1']).position
for colour, d in [('red', -0.045), ('green', 0.0), ('blue', 0.045)]:
    put_first_on_second(get_object_pose(objs[colour + '_block_1']), Pose(Point3D(zp.x, zp.y + d, 0.05), Rotation.identity()))
