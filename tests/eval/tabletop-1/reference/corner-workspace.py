# The back right corner of the workspace: smallest x, largest y, the block just inside.
objs = {o.id: o for o in get_objects()}
block = objs['blue_block_1']
half = get_object_size(block)[0] / 2
x = Workspace.bounds[0][0] + half
y = Workspace.bounds[1][1] - half
put_first_on_second(get_object_pose(block), Pose(Point3D(x, y, 0.05), Rotation.identity()))
