objs = {o.id: o for o in get_objects()}
zp = get_object_pose(objs['zone_1']).position
put_first_on_second(get_object_pose(objs['yellow_block_1']), Pose(Point3D(zp.x, zp.y, 0.05), Rotation.identity()))
put_first_on_second(get_object_pose(objs['green_block_1']), get_object_pose(objs['yellow_block_1']))
