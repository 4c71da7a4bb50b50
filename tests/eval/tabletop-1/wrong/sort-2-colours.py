# Wrong: assumes the zones are listed red then blue (they are not), so the colours end swapped.
objs = get_objects()
zones = [o for o in objs if o.objectType == 'zone']
for colour, zone in zip(['red', 'blue'], zones):
    zp = get_object_pose(zone).position
    blocks = [o for o in objs if o.objectType == 'block' and o.color == colour]
    for block, dy in zip(blocks, [-0.03, 0.03]):
        put_first_on_second(get_object_pose(block), Pose(Point3D(zp.x, zp.y + dy, 0.05), Rotation.identity()))
