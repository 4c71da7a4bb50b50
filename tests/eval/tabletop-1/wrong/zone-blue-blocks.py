# Wrong: moves every block into the zone, the red ones too.
objs = {o.id: o for o in get_objects()}
zp = get_object_pose(objs['zone_1']).position
blocks = [o for o in objs.values() if o.objectType == 'block']
offsets = [(dx, dy) for dx in (-0.025, 0.025) for dy in (-0.05, 0.0, 0.05)]
for block, (dx, dy) in zip(blocks, offsets):
    put_first_on_second(get_object_pose(block), Pose(Point3D(zp.x + dx, zp.y + dy, 0.05), Rotation.identity()))
