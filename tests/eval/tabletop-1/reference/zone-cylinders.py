# Put both cylinders in the yellow zone.
objs = {o.id: o for o in get_objects()}
zone = [o for o in objs.values() if o.objectType == 'zone' and o.color == 'yellow'][0]
zp = get_object_pose(zone).position
cylinders = [o for o in objs.values() if o.objectType == 'cylinder']
for cylinder, dy in zip(cylinders, [-0.025, 0.025]):
    put_first_on_second(get_object_pose(cylinder), Pose(Point3D(zp.x, zp.y + dy, 0.05), Rotation.identity()))
