# Wrong: behind taken as larger x, so the cylinder ends in front of the block.
objs = {o.id: o for o in get_objects()}
bp = get_object_pose(objs['yellow_block_1']).position
others = [get_object_pose(o).position for o in objs.values() if o.id not in ('blue_cylinder_1', 'yellow_block_1')]
target = Point3D(bp.x + 0.06, bp.y, 0.05)
for d in [0.06, 0.07, 0.08, 0.09, 0.10]:
    p = Point3D(bp.x + d, bp.y, 0.05)
    if all(np.hypot(p.x - q.x, p.y - q.y) > 0.06 for q in others):
        target = p
        break
put_first_on_second(get_object_pose(objs['blue_cylinder_1']), Pose(target, Rotation.identity()))
