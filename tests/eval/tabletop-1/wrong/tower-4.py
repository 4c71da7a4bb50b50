# Wrong: the tower is one short (the loop stops at three blocks).
objs = {o.id: o for o in get_objects()}
zp = get_object_pose(objs['zone_1']).position
yellows = [o for o in objs.values() if o.objectType == 'block' and o.color == 'yellow']
for k in range(3):
    put_first_on_second(get_object_pose(yellows[k]), Pose(Point3D(zp.x, zp.y, 0.02 + 0.04 * k), Rotation.identity()))
