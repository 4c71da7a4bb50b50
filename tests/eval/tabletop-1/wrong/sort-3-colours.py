# Wrong: pairs blocks and zones by sorted id, not by colour.
objs = get_objects()
blocks = [o for o in objs if o.objectType == 'block']
zones = sorted([o for o in objs if o.objectType == 'zone'], key=lambda o: o.id)
for block, zone in zip(blocks, zones):
    zp = get_object_pose(zone).position
    put_first_on_second(get_object_pose(block), Pose(Point3D(zp.x, zp.y, 0.05), Rotation.identity()))
