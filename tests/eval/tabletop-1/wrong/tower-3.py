# Wrong: stacks in the order the blocks are listed, red at the bottom.
objs = [o for o in get_objects() if o.objectType == 'block']
for lower, upper in zip(objs, objs[1:]):
    put_first_on_second(get_object_pose(upper), get_object_pose(lower))
