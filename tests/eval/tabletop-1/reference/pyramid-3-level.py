# Three levels centred in the zone, 4.5 cm pitch, two rows deep (x): 4 blue blocks per row along y,
# then 3 green over the gaps, then 2 red over those gaps. Lower levels first.
objs = {o.id: o for o in get_objects()}
zp = get_object_pose(objs['zone_1']).position
pitch = 0.045
levels = [('blue', 4, 0.02), ('green', 3, 0.06), ('red', 2, 0.10)]
for colour, n, z in levels:
    blocks = [o for o in objs.values() if o.objectType == 'block' and o.color == colour]
    k = 0
    for a in range(2):
        for b in range(n):
            x = zp.x + (a - 0.5) * pitch
            y = zp.y + (b - (n - 1) / 2) * pitch
            put_first_on_second(get_object_pose(blocks[k]), Pose(Point3D(x, y, z), Rotation.identity()))
            k += 1
