# Front = larger x, left = smaller y; the block's corner meets the zone's corner.
objs = {o.id: o for o in get_objects()}
zp = get_object_pose(objs['zone_1']).position
zsize = get_object_size(objs['zone_1'])
bsize = get_object_size(objs['red_block_1'])
x = zp.x + zsize[0] / 2 - bsize[0] / 2
y = zp.y - zsize[1] / 2 + bsize[1] / 2
put_first_on_second(get_object_pose(objs['red_block_1']), Pose(Point3D(x, y, 0.05), Rotation.identity()))
