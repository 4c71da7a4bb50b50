# Wrong: back taken as the largest x, so the block goes to the front right corner.
objs = {o.id: o for o in get_objects()}
block = objs['blue_block_1']
x = Workspace.bounds[0][1] - 0.02
y = Workspace.bounds[1][1] - 0.02
put_first_on_second(get_object_pose(block), Pose(Point3D(x, y, 0.05), Rotation.identity()))
