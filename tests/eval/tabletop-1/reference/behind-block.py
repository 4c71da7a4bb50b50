# Behind = smaller x (towards the robot).
objs = {o.id: o for o in get_objects()}
cyl, block = objs['blue_cylinder_1'], objs['yellow_block_1']
bp = get_object_pose(block).position
others = [get_object_pose(o).position for o in objs.values() if o.id not in (cyl.id, block.id) and o.objectType != 'zone']
target = None
for d in [0.06, 0.07, 0.08, 0.09, 0.10]:
    p = Point3D(bp.x - d, bp.y, 0.05)
    if p.x > Workspace.bounds[0][0] + 0.02 and all(np.hypot(p.x - q.x, p.y - q.y) > 0.06 for q in others):
        target = p
        break
put_first_on_second(get_object_pose(cyl), Pose(target, Rotation.identity()))
