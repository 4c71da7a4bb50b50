# Left = smaller y. Take the nearest free spot beside the red block.
objs = {o.id: o for o in get_objects()}
green, red = objs['green_block_1'], objs['red_block_1']
rp = get_object_pose(red).position
others = [get_object_pose(o).position for o in objs.values() if o.id not in ('green_block_1', 'red_block_1') and o.objectType != 'zone']
target = None
for d in [0.06, 0.07, 0.08, 0.09, 0.10]:
    p = Point3D(rp.x, rp.y - d, 0.05)
    if p.y > Workspace.bounds[1][0] + 0.02 and all(np.hypot(p.x - q.x, p.y - q.y) > 0.06 for q in others):
        target = p
        break
put_first_on_second(get_object_pose(green), Pose(target, Rotation.identity()))
