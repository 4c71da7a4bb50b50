# Back = smaller x, right = larger y, in the green zone.
objs = {o.id: o for o in get_objects()}
zone = [o for o in objs.values() if o.objectType == 'zone' and o.color == 'green'][0]
block = [o for o in objs.values() if o.objectType == 'block' and o.color == 'yellow'][0]
zp = get_object_pose(zone).position
zsize, bsize = get_object_size(zone), get_object_size(block)
x = zp.x - zsize[0] / 2 + bsize[0] / 2
y = zp.y + zsize[1] / 2 - bsize[1] / 2
put_first_on_second(get_object_pose(block), Pose(Point3D(x, y, 0.05), Rotation.identity()))
