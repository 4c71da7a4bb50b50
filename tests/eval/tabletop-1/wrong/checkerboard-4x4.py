# Wrong: alternates colours along the flattened index, which with an even row length gives
# stripes (every column one colour) instead of a checkerboard.
objs = {o.id: o for o in get_objects()}
zp = get_object_pose(objs['zone_1']).position
reds = [o for o in objs.values() if o.objectType == 'block' and o.color == 'red']
blues = [o for o in objs.values() if o.objectType == 'block' and o.color == 'blue']
pitch = 0.045
for k in range(16):
    i, j = k // 4, k % 4
    block = reds.pop(0) if k % 2 == 0 else blues.pop(0)
    put_first_on_second(get_object_pose(block), Pose(Point3D(zp.x + (i - 1.5) * pitch, zp.y + (j - 1.5) * pitch, 0.05), Rotation.identity()))
