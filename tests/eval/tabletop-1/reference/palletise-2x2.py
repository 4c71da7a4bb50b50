# Four red blocks in a 2x2 square in the zone, 1 cm apart.
objs = {o.id: o for o in get_objects()}
zp = get_object_pose(objs['zone_1']).position
reds = [o for o in objs.values() if o.objectType == 'block' and o.color == 'red']
slots = [(-0.025, -0.025), (-0.025, 0.025), (0.025, -0.025), (0.025, 0.025)]
for block, (dx, dy) in zip(reds, slots):
    put_first_on_second(get_object_pose(block), Pose(Point3D(zp.x + dx, zp.y + dy, 0.05), Rotation.identity()))
