# Wrong: puts the four blocks in a row across the zone instead of a 2x2 square.
objs = {o.id: o for o in get_objects()}
zp = get_object_pose(objs['zone_1']).position
reds = [o for o in objs.values() if o.objectType == 'block' and o.color == 'red']
for k, block in enumerate(reds):
    put_first_on_second(get_object_pose(block), Pose(Point3D(zp.x, zp.y + (k - 1.5) * 0.045, 0.05), Rotation.identity()))
