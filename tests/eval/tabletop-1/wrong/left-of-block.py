# Wrong: left taken as larger y, so the green block ends to the right of the red one.
objs = {o.id: o for o in get_objects()}
rp = get_object_pose(objs['red_block_1']).position
others = [get_object_pose(o).position for o in objs.values() if o.id not in ('green_block_1', 'red_block_1')]
target = Point3D(rp.x, rp.y + 0.06, 0.05)
for d in [0.06, 0.07, 0.08, 0.09, 0.10]:
    p = Point3D(rp.x, rp.y + d, 0.05)
    if all(np.hypot(p.x - q.x, p.y - q.y) > 0.06 for q in others):
        target = p
        break
put_first_on_second(get_object_pose(objs['green_block_1']), Pose(target, Rotation.identity()))
