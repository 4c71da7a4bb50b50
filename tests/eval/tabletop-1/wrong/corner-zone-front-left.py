# Wrong: takes front as smaller x, so the block goes to the back left corner.
objs = {o.id: o for o in get_objects()}
zp = get_object_pose(objs['zone_1']).position
x = zp.x - 0.06 + 0.02
y = zp.y - 0.06 + 0.02
put_first_on_second(get_object_pose(objs['red_block_1']), Pose(Point3D(x, y, 0.05), Rotation.identity()))
