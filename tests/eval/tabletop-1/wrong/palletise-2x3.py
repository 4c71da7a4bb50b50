# Wrong: an off-by-one, only five of the six blocks are placed.
objs = {o.id: o for o in get_objects()}
zp = get_object_pose(objs['zone_1']).position
greens = [o for o in objs.values() if o.objectType == 'block' and o.color == 'green']
slots = [(dx, dy) for dx in (-0.025, 0.025) for dy in (-0.05, 0.0, 0.05)]
for k in range(len(greens) - 1):
    dx, dy = slots[k]
    put_first_on_second(get_object_pose(greens[k]), Pose(Point3D(zp.x + dx, zp.y + dy, 0.05), Rotation.identity()))
