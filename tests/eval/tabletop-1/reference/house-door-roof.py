# Walls on the 3x3 ring around the zone centre (4.5 cm pitch), red below and yellow above, the
# front (larger x) middle place left open as the door, then two beams across (long side along y).
objs = {o.id: o for o in get_objects()}
zp = get_object_pose(objs['zone_1']).position
pitch = 0.045
ring = [(a, b) for a in (-1, 0, 1) for b in (-1, 0, 1) if (a, b) != (0, 0) and (a, b) != (1, 0)]
for colour, z in [('red', 0.02), ('yellow', 0.06)]:
    blocks = [o for o in objs.values() if o.objectType == 'block' and o.color == colour]
    for block, (a, b) in zip(blocks, ring):
        put_first_on_second(get_object_pose(block), Pose(Point3D(zp.x + a * pitch, zp.y + b * pitch, z), Rotation.identity()))
beams = [o for o in objs.values() if o.color == 'brown']
across = Rotation.from_euler('z', 90, degrees=True)
for beam, dx in zip(beams, [-0.035, 0.035]):
    put_first_on_second(get_object_pose(beam), Pose(Point3D(zp.x + dx, zp.y, 0.12), across))
