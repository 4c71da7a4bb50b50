# Put the green cylinder in the blue zone.
objs = {o.id: o for o in get_objects()}
cylinder = [o for o in objs.values() if o.objectType == 'cylinder' and o.color == 'green'][0]
zone = [o for o in objs.values() if o.objectType == 'zone' and o.color == 'blue'][0]
zp = get_object_pose(zone).position
put_first_on_second(get_object_pose(cylinder), Pose(Point3D(zp.x, zp.y, 0.05), Rotation.identity()))
