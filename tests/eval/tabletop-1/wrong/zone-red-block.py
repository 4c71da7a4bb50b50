# Wrong: takes the first block it finds instead of the red one.
objs = get_objects()
block = [o for o in objs if o.objectType == 'block'][0]
zone = [o for o in objs if o.objectType == 'zone'][0]
zp = get_object_pose(zone).position
put_first_on_second(get_object_pose(block), Pose(Point3D(zp.x, zp.y, 0.05), Rotation.identity()))
