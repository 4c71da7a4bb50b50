# Wrong: the two blocks swapped: red behind the green block, blue in front of it.
objs = {o.id: o for o in get_objects()}
gp = get_object_pose(objs['green_block_1']).position
for block_id, sign in [('red_block_1', -1), ('blue_block_1', 1)]:
    others = [get_object_pose(o).position for o in objs.values() if o.id not in (block_id, 'green_block_1')]
    target = Point3D(gp.x + sign * 0.06, gp.y, 0.05)
    for d in [0.06, 0.07, 0.08, 0.09, 0.10]:
        p = Point3D(gp.x + sign * d, gp.y, 0.05)
        if all(np.hypot(p.x - q.x, p.y - q.y) > 0.06 for q in others):
            target = p
            break
    put_first_on_second(get_object_pose(objs[block_id]), Pose(target, Rotation.identity()))
