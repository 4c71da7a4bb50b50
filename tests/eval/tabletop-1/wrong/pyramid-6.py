# Wrong: an off-by-one in the middle layer leaves one green block out; red is put on top anyway.
objs = {o.id: o for o in get_objects()}
zp = get_object_pose(objs['zone_1']).position
s = 0.045
for k in range(3):
    put_first_on_second(get_object_pose(objs['blue_block_%d' % (k + 1)]), Pose(Point3D(zp.x, zp.y + (k - 1) * s, 0.02), Rotation.identity()))
for k in range(1, 2):
    put_first_on_second(get_object_pose(objs['green_block_%d' % (k + 1)]), Pose(Point3D(zp.x, zp.y + (k - 0.5) * s, 0.06), Rotation.identity()))
put_first_on_second(get_object_pose(objs['red_block_1']), Pose(Point3D(zp.x, zp.y, 0.10), Rotation.identity()))
