# Wrong: takes left as larger y, so the row runs right to left.
objs = {o.id: o for o in get_objects()}
zp = get_object_pose(objs['zone_1']).position
for k, colour in enumerate(['red', 'orange', 'yellow', 'green']):
    dy = (1.5 - k) * 0.045
    put_first_on_second(get_object_pose(objs[colour + '_block_1']), Pose(Point3D(zp.x, zp.y + dy, 0.05), Rotation.identity()))
