# A 4x4 checkerboard centred in the zone, 4.5 cm pitch; red where (row + column) is even, so red
# is at the back left corner (smallest x, smallest y).
objs = {o.id: o for o in get_objects()}
zp = get_object_pose(objs['zone_1']).position
reds = [o for o in objs.values() if o.objectType == 'block' and o.color == 'red']
blues = [o for o in objs.values() if o.objectType == 'block' and o.color == 'blue']
pitch = 0.045
for i in range(4):          # rows, back to front (x)
    for j in range(4):      # columns, left to right (y)
        block = reds.pop(0) if (i + j) % 2 == 0 else blues.pop(0)
        x = zp.x + (i - 1.5) * pitch
        y = zp.y + (j - 1.5) * pitch
        put_first_on_second(get_object_pose(block), Pose(Point3D(x, y, 0.05), Rotation.identity()))
