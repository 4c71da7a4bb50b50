# Wrong: selects the red blocks instead of the cylinders.
objs = {o.id: o for o in get_objects()}
zone = [o for o in objs.values() if o.objectType == 'zone' and o.color == 'yellow'][0]
zp = get_object_pose(zone).position
things = [o for o in objs.values() if o.objectType == 'block' and o.color == 'red']
for thing, dy in zip(things, [-0.025, 0.025]):
    put_first_on_second(get_object_pose(thing), Pose(Point3D(zp.x, zp.y + dy, 0.05), Rotation.identity()))
