# Put the red block in the zone.
objs = {o.id: o for o in get_objects()}
block = objs['red_block_1']
zone = get_object_pose(objs['zone_1']).position
put_first_on_second(get_object_pose(block), Pose(Point3D(zone.x, zone.y, 0.05), Rotation.identity()))
