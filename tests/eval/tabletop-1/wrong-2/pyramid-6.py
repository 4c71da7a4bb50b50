# Greens straight on two blue blocks, red across them: not a pyramid.
objs = {o.id: o for o in get_objects()}
zp = get_object_pose(objs['zone_1']).position
s = 0.045
plan = [('blue_block_1', -s, 0.02), ('blue_block_2', 0.0, 0.02), ('blue_block_3', s, 0.02),
        ('green_block_1', -s, 0.06), ('green_block_2', 0.0, 0.06), ('red_block_1', -s / 2, 0.10)]
for block_id, dy, z in plan:
    put_first_on_second(get_object_pose(objs[block_id]), Pose(Point3D(zp.x, zp.y + dy, z), Rotation.identity()))
