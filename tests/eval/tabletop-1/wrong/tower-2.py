# Wrong: the arguments swapped, blue ends on red.
objs = {o.id: o for o in get_objects()}
put_first_on_second(get_object_pose(objs['blue_block_1']), get_object_pose(objs['red_block_1']))
