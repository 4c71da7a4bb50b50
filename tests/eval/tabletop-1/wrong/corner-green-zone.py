# Wrong: uses the first zone in the list, which is the blue one.
objs = get_objects()
zone = [o for o in objs if o.objectType == 'zone'][0]
block = [o for o in objs if o.objectType == 'block' and o.color == 'yellow'][0]
zp = get_object_pose(zone).position
put_first_on_second(get_object_pose(block), Pose(Point3D(zp.x - 0.04, zp.y + 0.04, 0.05), Rotation.identity()))
