# Wrong: matches the zone to the cylinder's colour (green) instead of the blue zone.
objs = {o.id: o for o in get_objects()}
cylinder = [o for o in objs.values() if o.objectType == 'cylinder' and o.color == 'green'][0]
zone = [o for o in objs.values() if o.objectType == 'zone' and o.color == cylinder.color][0]
zp = get_object_pose(zone).position
put_first_on_second(get_object_pose(cylinder), Pose(Point3D(zp.x, zp.y, 0.05), Rotation.identity()))
