objs = {o.id: o for o in get_objects()}
zones = {o.color: o for o in objs.values() if o.objectType == 'zone'}
for block in [o for o in objs.values() if o.objectType == 'block']:
    zp = get_object_pose(zones[block.color]).position
    put_first_on_second(get_object_pose(block), Pose(Point3D(zp.x, zp.y, 0.05), Rotation.identity()))
