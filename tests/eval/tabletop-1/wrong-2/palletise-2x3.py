# Wrong: all six green blocks in the zone, but on a ring around its centre, not in two rows of three.
import math

objs = {o.id: o for o in get_objects()}
zp = get_object_pose(objs['zone_1']).position
greens = [o for o in objs.values() if o.objectType == 'block' and o.color == 'green']
for k, block in enumerate(greens):
    a = k * math.pi / 3
    put_first_on_second(get_object_pose(block), Pose(Point3D(zp.x + 0.06 * math.cos(a), zp.y + 0.06 * math.sin(a), 0.05), Rotation.identity()))
