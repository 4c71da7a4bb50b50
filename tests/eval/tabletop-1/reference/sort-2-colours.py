# Each block into the zone of its colour, two side by side per zone.
objs = {o.id: o for o in get_objects()}
zones = {o.color: o for o in objs.values() if o.objectType == 'zone'}
used = {}
for block in [o for o in objs.values() if o.objectType == 'block']:
    zp = get_object_pose(zones[block.color]).position
    k = used.get(block.color, 0)
    used[block.color] = k + 1
    dy = -0.03 if k == 0 else 0.03
    put_first_on_second(get_object_pose(block), Pose(Point3D(zp.x, zp.y + dy, 0.05), Rotation.identity()))
