#!/usr/bin/python3
"""Writes a cap_options memory folder (shared/CAP-OPTIONS-NOTES.md, "Memory directory and
pickles") for tests of `skl import cap-options`: the real data is not in this repository.

The pickles use cap_options' module and class names (agents.model.example.TaskExample,
agents.model.environment_configuration.EnvironmentConfiguration, agents.model.skill.Skill,
utils.core_types.TaskObject / Pose / Point3D, scipy's Rotation, uuid.UUID), protocol 4, and numpy
arrays under numpy 1.x's `numpy.core.multiarray` path or, with --numpy2 (or for every other
example by default), numpy 2.x's `numpy._core.multiarray`. Classes of those names are made here
for the pickler only; skl never imports them.

What the memory holds (docs/IMPORT.md lists what the import makes of each):
  stack_blocks     one function; three versions: two learned with examples, the current code.py
  make_line        gains a required `axis` parameter: the example of version 1 breaks on version 2
  place_in_zone    top-level imports of utils.core_types / utils.core_primitives / numpy
  build_tower      a module docstring, a helper function and a module constant
  row_of           several defs (col_of beside it, also called by an example)
  inspect_scene    an example that calls every primitive of the API
  put_on_ledge     an example that reproduces only with cap_options' recorded 1 kg m^2 inertia
  put_first_on_second   a core primitive (is_core_primitive), which maps to skl's primitive
and examples with each data defect: colours None, a zone size as a 6-tuple, a call of a skill the
memory no longer defines (old_sweep), two stale initial scenes (one whose code raises), a final scene missing an object the
code popped from the live list, and no final scene.

  make_cap_memory.py DIR [--git] [--malicious [--marker FILE]]

--git makes DIR a git repository whose history holds old_sweep, deleted in its last commit.
--malicious adds pickles that run code when loaded with plain pickle.load (and would write FILE),
a memory bomb, a truncated pickle and a file that is no pickle: skl must refuse each and write
nothing.
"""

import argparse
import os
import pickle
import sys
import types
import uuid

import numpy as np
from scipy.spatial.transform import Rotation


# ---- cap_options' classes, as far as pickling needs them -------------------------------------------

def _module(name):
    if name not in sys.modules:
        sys.modules[name] = types.ModuleType(name)
    return sys.modules[name]


def _class(module, name, fields):
    def __init__(self, *args, **kwargs):
        for f, v in zip(fields, args):
            setattr(self, f, v)
        for f, v in kwargs.items():
            setattr(self, f, v)
    cls = type(name, (object,), {"__init__": __init__, "__module__": module})
    cls.__qualname__ = name
    setattr(_module(module), name, cls)
    return cls


for parent in ("agents", "agents.model", "utils"):
    _module(parent)
Point3D = _class("utils.core_types", "Point3D", ["x", "y", "z"])
Pose = _class("utils.core_types", "Pose", ["position", "rotation"])
TaskObject = _class("utils.core_types", "TaskObject", ["objectType", "color", "id", "category", "size"])
EnvironmentConfiguration = _class("agents.model.environment_configuration", "EnvironmentConfiguration",
                                  ["id", "objects_with_poses", "image", "description"])
TaskExample = _class("agents.model.example", "TaskExample",
                     ["id", "task", "code", "initial_config", "final_config", "skill_code"])
Skill = _class("agents.model.skill", "Skill", ["name", "code", "_task_examples", "is_core_primitive"])


# numpy 2.x pickles arrays through numpy._core.multiarray._reconstruct; this numpy (1.x) has no
# such module, so a stand-in of that name is registered for the pickler.
def _reconstruct2(*args):
    return np.core.multiarray._reconstruct(*args)


_reconstruct2.__module__ = "numpy._core.multiarray"
_reconstruct2.__qualname__ = _reconstruct2.__name__ = "_reconstruct"
_module("numpy._core")
_module("numpy._core.multiarray")._reconstruct = _reconstruct2


class Numpy2Pickler(pickle.Pickler):
    def reducer_override(self, obj):
        if type(obj) is np.ndarray:
            fn, args, state = obj.__reduce__()
            return (_reconstruct2, args, state)
        return NotImplemented


def dump(path, obj, numpy2):
    with open(path, "wb") as f:
        (Numpy2Pickler(f, protocol=4) if numpy2 else pickle.Pickler(f, protocol=4)).dump(obj)


# ---- scenes ------------------------------------------------------------------------------------------

TABLE_Z = -0.001


def block(oid, x, y, color=None, size=(0.04, 0.04, 0.04), yaw=0.0, level=0):
    z = TABLE_Z + size[2] / 2 + level * size[2]
    return (TaskObject("block", color, oid, "rigid", np.array(size)),
            Pose(Point3D(x, y, z), Rotation.from_euler("z", yaw, degrees=True)))


def zone(oid, x, y, color=None, six_tuple=False):
    size = (0.12, 0.12, 0.0, 0.0, 0.0, 0.0) if six_tuple else (0.12, 0.12, 0.001)
    return (TaskObject("zone", color, oid, "fixed", size),
            Pose(Point3D(x, y, TABLE_Z + 0.0005), Rotation.identity()))


def cylinder(oid, x, y, color=None):
    return (TaskObject("cylinder", color, oid, "rigid", (0.04, 0.04, 0.06)),
            Pose(Point3D(x, y, TABLE_Z + 0.03), Rotation.identity()))


def config(objects, description=""):
    return EnvironmentConfiguration(uuid.uuid4(), list(objects), np.zeros((12, 16, 3), dtype=np.uint8), description)


def moved(obj_pose, x=None, y=None, level=None):
    obj, pose = obj_pose
    p = pose.position
    z = p.z if level is None else TABLE_Z + obj.size[2] / 2 + level * obj.size[2]
    return (obj, Pose(Point3D(p.x if x is None else x, p.y if y is None else y, z), pose.rotation))


# ---- the skills ----------------------------------------------------------------------------------------

STACK_V1 = '''def stack_blocks(top, bottom):
    """Put block top on block bottom."""
    put_first_on_second(get_object_pose(top), get_object_pose(bottom))
'''
STACK_V2 = '''def stack_blocks(top, bottom):
    """Put block top on block bottom, centred."""
    pick_pose = get_object_pose(top)
    place_pose = get_object_pose(bottom)
    put_first_on_second(pick_pose, place_pose)
'''
STACK_V3 = '''def stack_blocks(top, bottom):
    """Put block top on block bottom, centred, and say so."""
    pick_pose = get_object_pose(top)
    place_pose = get_object_pose(bottom)
    put_first_on_second(pick_pose, place_pose)
    say("stacked")
'''
LINE_V1 = '''def make_line(blocks, start, spacing):
    """Put the blocks in a line along x from start, spacing apart."""
    for i, b in enumerate(blocks):
        target = Pose(Point3D(start.x + i * spacing, start.y, start.z), Rotation.identity())
        put_first_on_second(get_object_pose(b), target)
'''
LINE_V2 = '''def make_line(blocks, start, spacing, axis):
    """Put the blocks in a line along axis ('x' or 'y') from start, spacing apart."""
    for i, b in enumerate(blocks):
        dx, dy = (i * spacing, 0.0) if axis == "x" else (0.0, i * spacing)
        target = Pose(Point3D(start.x + dx, start.y + dy, start.z), Rotation.identity())
        put_first_on_second(get_object_pose(b), target)
'''
ZONE_CODE = '''from utils.core_types import *
from utils.core_primitives import put_first_on_second, get_object_pose
import numpy as np


def place_in_zone(obj, zone):
    """Put obj in the middle of zone."""
    target = get_object_pose(zone)
    target.position = Point3D(target.position.x, target.position.y, float(np.float64(0.0)))
    put_first_on_second(get_object_pose(obj), target)
'''
LEDGE_CODE = '''def put_on_ledge(top, bottom, overhang):
    """Put block top on block bottom, shifted overhang metres along x: a ledge."""
    place = get_object_pose(bottom)
    place.position = Point3D(place.position.x + overhang, place.position.y, place.position.z)
    put_first_on_second(get_object_pose(top), place)
'''
TOWER_CODE = '''"""Stacks blocks into a tower, the first at the bottom."""
from utils.core_primitives import *

LEVEL = 0.04


def _above(pose, n):
    return Pose(Point3D(pose.position.x, pose.position.y, pose.position.z + n * LEVEL), pose.rotation)


def build_tower(blocks):
    base = get_object_pose(blocks[0])
    for n, b in enumerate(blocks[1:], start=1):
        put_first_on_second(get_object_pose(b), _above(base, n))
'''
ROW_CODE = '''def col_of(blocks, x):
    """Blocks in a column at x."""
    for i, b in enumerate(blocks):
        put_first_on_second(get_object_pose(b), Pose(Point3D(x, -0.2 + 0.06 * i, 0.0), Rotation.identity()))


def row_of(blocks, y):
    """Blocks in a row at y."""
    for i, b in enumerate(blocks):
        put_first_on_second(get_object_pose(b), Pose(Point3D(0.35 + 0.06 * i, y, 0.0), Rotation.identity()))
'''
INSPECT_CODE = '''def inspect_scene():
    """Report the scene and touch the first block."""
    objs = get_objects()
    for o in objs:
        p = get_object_pose(o)
        s = get_object_size(o)
        b = get_bbox(o)
        say("%s at %.2f %.2f size %.2f box %.2f" % (o.objectType, p.position.x, p.position.y, s[0], b.maxPoint.x))
    ee = get_end_effector_pose()
    up = get_point_at_distance_and_rotation_from_point(ee.position, Rotation.identity(), 0.05,
                                                       direction=np.array([0, 0, 1]))
    move_end_effector_to(Pose(up, Rotation.identity()))
    first = [o for o in objs if o.objectType == "block"][0]
    pick(first)
    say("holding: %s" % check_grasp())
    release_end_effector()
    activate_end_effector()
    release_end_effector()
'''
OLD_SWEEP = '''def old_sweep(objs):
    """Say how many objects there are (deleted from the memory later)."""
    say("%d objects" % len(objs))
'''
CORE_PUT = '''def put_first_on_second(pick_pose, place_pose):
    """Core primitive: pick at pick_pose, place at place_pose."""
    pass
'''


# ---- a memory of real size (--scale): bench/import ---------------------------------------------

SCALE_FAMILIES = {
    # family: code template with {name} and {doc}
    "stack": '''def {name}(blocks, base):
    """{doc}"""
    below = base
    for b in blocks:
        put_first_on_second(get_object_pose(b), get_object_pose(below))
        below = b
''',
    "row": '''def {name}(blocks, x, y0):
    """{doc}"""
    for i, b in enumerate(blocks):
        put_first_on_second(get_object_pose(b), Pose(Point3D(x, y0 + 0.05 * i, 0.02), Rotation.identity()))
''',
    "wall": '''def {name}(blocks, x, y0, per_row):
    """{doc}"""
    for i, b in enumerate(blocks):
        level, col = divmod(i, per_row)
        target = Pose(Point3D(x, y0 + 0.05 * col, 0.02 + 0.04 * level), Rotation.identity())
        put_first_on_second(get_object_pose(b), target)
''',
    "zone": '''def {name}(blocks, zone):
    """{doc}"""
    centre = get_object_pose(zone).position
    for i, b in enumerate(blocks):
        put_first_on_second(get_object_pose(b), Pose(Point3D(centre.x, centre.y + 0.05 * (i - 1), 0.0),
                                                      Rotation.identity()))
''',
}


def scale_memory(root, n_skills, n_examples, seed):
    """n_skills skills of four families (stack, row, wall, zone) and n_examples examples of 5 to 30
    objects: stacks up to 5 high, rows, walls of two levels, blocks into zones; every final scene
    as statics puts it (what a correct rollout ends with). A skill's first example was learned
    with version 1 (another docstring), the rest and code.py are version 2."""
    import random
    rng = random.Random(seed)
    families = list(SCALE_FAMILIES)
    skills = [("%s_%02d" % (families[k % len(families)], k), families[k % len(families)]) for k in range(n_skills)]
    learned = {name: [] for name, _ in skills}
    for e in range(n_examples):
        name, fam = skills[e % n_skills]
        n_objects = 5 + rng.randrange(26)
        # Blocks on a 6 cm grid, none on the build site (x 0.45..0.75, y -0.10..0.35).
        spots = [(0.28 + 0.06 * i, -0.45 + 0.06 * j) for i in range(9) for j in range(16)]
        spots = [p for p in spots if not (0.45 <= p[0] <= 0.75 and -0.10 <= p[1] <= 0.35)]
        rng.shuffle(spots)
        objs = [block(5 + i, spots[i][0], spots[i][1]) for i in range(n_objects)]
        final = list(objs)
        if fam == "stack":
            n_task = 2 + rng.randrange(4)  # blocks put on the first one
            bx, by = objs[0][1].position.x, objs[0][1].position.y
            for lvl in range(1, n_task + 1):
                final[lvl] = moved(objs[lvl], bx, by, level=lvl)
            code = "objs = get_objects()\n%s(objs[1:%d], objs[0])\n" % (name, n_task + 1)
            text = "stack %d blocks on the first one" % n_task
        elif fam == "row":
            n_task = 3 + rng.randrange(3)
            for c in range(n_task):
                final[c] = moved(objs[c], 0.60, 0.05 * c)
            code = "objs = get_objects()\n%s(objs[:%d], 0.60, 0.0)\n" % (name, n_task)
            text = "put %d blocks in a row" % n_task
        elif fam == "wall":
            n_task = 6
            for i in range(n_task):
                level, col = divmod(i, 3)
                final[i] = moved(objs[i], 0.60, 0.05 * col, level=level)
            code = "objs = get_objects()\n%s(objs[:6], 0.60, 0.0, 3)\n" % name
            text = "build a wall of six blocks, three a row"
        else:
            z = zone(5 + n_objects, 0.60, 0.10)
            for c in range(3):
                final[c] = moved(objs[c], 0.60, 0.10 + 0.05 * (c - 1))
            objs, final = objs + [z], final + [z]
            code = "objs = get_objects()\n%s(objs[:3], objs[-1])\n" % name
            text = "put three blocks in the zone"
        version = 1 if not learned[name] else 2
        doc = "%s (version %d)." % (fam.capitalize(), version)
        ex = TaskExample(uuid.uuid5(uuid.NAMESPACE_URL, "skl-scale/%d/%d" % (seed, e)), text, code, config(objs),
                         config(final), SCALE_FAMILIES[fam].format(name=name, doc=doc))
        write_example(root, ex, numpy2=(e % 2 == 1))
        learned[name].append(ex.id)
    for name, fam in skills:
        write_skill(root, name, SCALE_FAMILIES[fam].format(name=name, doc="%s (version 2)." % fam.capitalize()),
                    learned[name])


def write_skill(root, name, code, examples, core=False, numpy2=False):
    d = os.path.join(root, "skill_library", "skills", name)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, "code.py"), "w") as f:
        f.write(code)
    dump(os.path.join(d, "skill.pkl"), Skill(name, code, [str(e) for e in examples], core), numpy2)


def write_example(root, ex, numpy2):
    d = os.path.join(root, "example_library", "examples", str(ex.id))
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, "code.py"), "w") as f:
        f.write("# TASK: %s\n%s" % (ex.task, ex.code))
    dump(os.path.join(d, "example.pkl"), ex, numpy2)


class Evil:
    """Loaded with plain pickle.load, this runs a shell command that writes MARKER."""

    marker = "/tmp/skl-cap-pwned"

    def __reduce__(self):
        return (os.system, ("echo pwned > " + Evil.marker,))


class EvalEvil:
    def __reduce__(self):
        return (eval, ("__import__('os').system('echo pwned > %s')" % Evil.marker,))


class Bomb:
    def __reduce__(self):
        return (np.ndarray, ((1 << 34,), np.dtype("f8")))


class ExampleWithEvil:
    """A TaskExample whose task text is an object that runs code when built."""

    def __reduce__(self):
        return (TaskExample, (uuid.uuid4(), Evil(), "say('hi')\n", None, None, None))


class _DTypeWithSubarray:
    """A 'V8' dtype whose BUILD state claims a (3,) float64 subarray: 24 bytes read from 8."""


class _DTypeWithObjects:
    """A 'V8' dtype whose BUILD state holds an object field over raw bytes (flags 0)."""


class _RawArray:
    def __init__(self, dtype, data):
        self.dtype, self.data = dtype, data


class NumpyStatePickler(pickle.Pickler):
    """Pickles whose numpy state would make numpy read or dereference memory it does not own."""

    def reducer_override(self, obj):
        if isinstance(obj, _DTypeWithSubarray):
            return (np.dtype, ("V8", False, True), (3, "|", (np.dtype("<f8"), (3,)), None, None, 8, 1, 0))
        if isinstance(obj, _DTypeWithObjects):
            return (np.dtype, ("V8", False, True), (3, "|", None, ("a",), {"a": (np.dtype("O"), 0)}, 8, 1, 0))
        if isinstance(obj, _RawArray):
            return (np.ndarray, ((len(obj.data) // 8,), obj.dtype, obj.data))
        return NotImplemented


def numpy_state_pickle(dtype, data):
    objs = [(TaskObject("block", None, 5, "rigid", (0.04, 0.04, 0.04)),
             Pose(_RawArray(dtype, data), Rotation.identity()))]
    f = __import__("io").BytesIO()
    NumpyStatePickler(f, protocol=4).dump(TaskExample(uuid.uuid4(), "t", "say('x')\n", config(objs), None, None))
    return f.getvalue()


def hostile_pickles():
    """name -> bytes: pickles an attacker could put in a memory."""
    out = {
        "os-system": pickle.dumps(Evil(), protocol=4),
        "eval": pickle.dumps(EvalEvil(), protocol=4),
        "nested-evil": pickle.dumps(ExampleWithEvil(), protocol=4),
        # numpy.ndarray((2**34,), float64): 128 GB, far beyond the reader's memory limit.
        "memory-bomb": pickle.dumps(Bomb(), protocol=4),
        "truncated": pickle.dumps(TaskExample(uuid.uuid4(), "t", "c", None, None, None), protocol=4)[:40],
        # Only allowed globals (records, numpy.dtype, numpy.ndarray), with states that would make
        # numpy leak heap pointers or dereference 0x4141414141414141.
        "dtype-subarray": numpy_state_pickle(_DTypeWithSubarray(), b"\0" * 8),
        "dtype-objects": numpy_state_pickle(_DTypeWithObjects(), b"A" * 24),
        "not-a-pickle": b"this is not a pickle at all\n",
    }
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dir")
    ap.add_argument("--malicious", action="store_true",
                    help="add pickles that run code under pickle.load (and a truncated one, a memory bomb, ...)")
    ap.add_argument("--marker", default="/tmp/skl-cap-pwned", help="the file the malicious pickles would write")
    ap.add_argument("--git", action="store_true",
                    help="make DIR a git repository whose history still holds old_sweep (deleted in its last commit)")
    ap.add_argument("--scale", metavar="SKILLS,EXAMPLES",
                    help="instead: a memory of that many skills and examples (5 to 30 objects; stacks, rows, "
                         "walls, zones), for bench/import")
    ap.add_argument("--seed", type=int, default=1, help="with --scale: the layout's seed")
    args = ap.parse_args()
    root = args.dir
    if args.scale:
        n_skills, n_examples = (int(x) for x in args.scale.split(","))
        os.makedirs(root, exist_ok=True)
        scale_memory(root, n_skills, n_examples, args.seed)
        return 0
    os.makedirs(os.path.join(root, "vector_db"), exist_ok=True)
    os.makedirs(os.path.join(root, "trajectories"), exist_ok=True)
    with open(os.path.join(root, "vector_db", "chroma.sqlite3"), "wb") as f:
        f.write(b"not read by skl")

    ids = {}
    examples = []

    def example(key, task, code, initial, final, skill_code):
        ex = TaskExample(uuid.uuid5(uuid.NAMESPACE_URL, "skl-test/" + key), task, code, config(initial),
                         None if final is None else config(final), skill_code)
        ids[key] = ex.id
        examples.append(ex)
        return ex

    # stack_blocks: two learned versions, then the current code.
    red, blue = block(5, 0.40, -0.20, "red"), block(6, 0.55, 0.10, "blue")
    example("stack1", "put the red block on the blue block",
            "objs = get_objects()\nstack_blocks(objs[0], objs[1])\n",
            [red, blue], [moved(red, 0.55, 0.10, level=1), blue], STACK_V1)
    green, red2 = block(5, 0.45, 0.20), block(6, 0.60, -0.15)
    example("stack2", "stack the first block on the second",
            "objs = get_objects()\nstack_blocks(objs[0], objs[1])\n",
            [green, red2], [moved(green, 0.60, -0.15, level=1), red2], STACK_V2)
    # make_line: version 1's example calls it with three arguments, version 2 needs four.
    b1, b2, b3 = block(5, 0.30, 0.30), block(6, 0.40, 0.35), block(7, 0.65, -0.30)
    example("line1", "line the blocks up along x",
            "objs = get_objects()\nmake_line(objs, Point3D(0.40, -0.10, 0.02), 0.06)\n",
            [b1, b2, b3], [moved(b1, 0.40, -0.10), moved(b2, 0.46, -0.10), moved(b3, 0.52, -0.10)], LINE_V1)
    example("line2", "line the blocks up along y",
            "objs = get_objects()\nmake_line(objs, Point3D(0.45, -0.10, 0.02), 0.06, 'y')\n",
            [b1, b2, b3], [moved(b1, 0.45, -0.10), moved(b2, 0.45, -0.04), moved(b3, 0.45, 0.02)], LINE_V2)
    # place_in_zone: a zone whose size is a 6-tuple.
    cube, z = block(5, 0.35, -0.25), zone(6, 0.60, 0.20, six_tuple=True)
    example("zone1", "put the block in the zone",
            "objs = get_objects()\nplace_in_zone(objs[0], objs[1])\n", [cube, z], [moved(cube, 0.60, 0.20), z], ZONE_CODE)
    # build_tower, and the stale example: every object, the zone too, moved between the configs.
    t1, t2, t3 = block(5, 0.55, 0.0), block(6, 0.35, 0.30), block(7, 0.35, -0.30)
    example("tower1", "build a tower of the three blocks",
            "build_tower(get_objects())\n", [t1, t2, t3],
            [t1, moved(t2, 0.55, 0.0, level=1), moved(t3, 0.55, 0.0, level=2)], TOWER_CODE)
    s1, s2, s3, sz = block(5, 0.30, 0.0), block(6, 0.70, 0.25), block(7, 0.50, -0.35), zone(8, 0.40, 0.30)
    example("stale1", "stack the first block on the second",
            "objs = get_objects()\nstack_blocks(objs[0], objs[1])\n", [s1, s2, s3, sz],
            [moved(s1, 0.65, 0.30, level=1), moved(s2, 0.65, 0.30), moved(s3, 0.45, -0.30), moved(sz, 0.35, 0.25)],
            STACK_V2)
    # A stale example whose code raises: --repair-stale cannot tell what it touches, so it stays.
    u1, u2, uz = block(5, 0.35, -0.10), block(6, 0.60, 0.20), zone(7, 0.45, -0.30)
    example("stale2", "stack the first block on the third",
            "objs = get_objects()\nstack_blocks(objs[0], objs[3])\n", [u1, u2, uz],
            [moved(u1, 0.62, 0.22, level=1), moved(u2, 0.62, 0.22), moved(uz, 0.50, -0.25)], STACK_V2)
    # row_of and col_of (several defs in one file); col_of called by an example of its own.
    r1, r2 = block(5, 0.60, -0.30), block(6, 0.65, 0.30)
    example("row1", "put the blocks in a row at y = 0.1",
            "row_of(get_objects(), 0.1)\n", [r1, r2], [moved(r1, 0.35, 0.1), moved(r2, 0.41, 0.1)], ROW_CODE)
    example("col1", "put the blocks in a column at x = 0.5",
            "col_of(get_objects(), 0.5)\n", [r1, r2], [moved(r1, 0.5, -0.2), moved(r2, 0.5, -0.14)], ROW_CODE)
    # A popped object: the final scene lacks what the code popped from the live list.
    p1, p2, p3 = block(5, 0.40, 0.0), block(6, 0.55, -0.20), block(7, 0.60, 0.30)
    example("popped1", "stack the last block on the first",
            "objs = get_objects()\nlast = objs.pop()\nstack_blocks(last, objs[0])\n",
            [p1, p2, p3], [p1, p2], STACK_V2)
    # No final scene; and a call of a skill the memory no longer defines.
    n1, n2 = block(5, 0.40, 0.10), block(6, 0.50, -0.10)
    example("nofinal1", "stack the second block on the first",
            "objs = get_objects()\nstack_blocks(objs[1], objs[0])\n", [n1, n2], None, STACK_V2)
    d1, d2 = block(5, 0.40, 0.10), block(6, 0.60, -0.20)
    example("deleted1", "sweep the blocks aside",
            "objs = get_objects()\nold_sweep(objs)\nstack_blocks(objs[0], objs[1])\n",
            [d1, d2], [moved(d1, 0.60, -0.20, level=1), d2], STACK_V2)
    # Recorded physics: in cap_options (1 kg m^2 blocks) a block 3 cm off a 4 cm one stays up; a
    # physical block, its centre 1 cm beyond the edge, topples (skl test --physics physical).
    l1, l2 = block(5, 0.40, -0.20, "red"), block(6, 0.55, 0.10, "blue")
    example("ledge1", "put the red block on the blue one as a ledge",
            "objs = get_objects()\nput_on_ledge(objs[0], objs[1], 0.03)\n",
            [l1, l2], [moved(l1, 0.58, 0.10, level=1), l2], LEDGE_CODE)
    # The whole API.
    i1, i2 = block(5, 0.45, 0.0, "yellow"), cylinder(6, 0.60, 0.25, "green")
    example("inspect1", "report the scene", "inspect_scene()\n", [i1, i2], [i1, i2], INSPECT_CODE)

    for k, ex in enumerate(examples):
        write_example(root, ex, numpy2=(k % 2 == 1))

    write_skill(root, "stack_blocks", STACK_V3,
                [ids[k] for k in ("stack1", "stack2", "stale1", "stale2", "popped1", "nofinal1", "deleted1")])
    write_skill(root, "make_line", LINE_V2, [ids["line1"], ids["line2"]], numpy2=True)
    write_skill(root, "place_in_zone", ZONE_CODE, [ids["zone1"]])
    write_skill(root, "build_tower", TOWER_CODE, [ids["tower1"]])
    write_skill(root, "row_of", ROW_CODE, [ids["row1"]])
    write_skill(root, "col_of", ROW_CODE, [ids["col1"]])
    write_skill(root, "inspect_scene", INSPECT_CODE, [ids["inspect1"]])
    write_skill(root, "put_on_ledge", LEDGE_CODE, [ids["ledge1"]])
    write_skill(root, "put_first_on_second", CORE_PUT, [], core=True)

    if args.git:
        import subprocess
        def git(*a):
            subprocess.run(["git", "-C", root, "-c", "user.name=cap", "-c", "user.email=cap@example.com"] + list(a),
                           check=True, stdout=subprocess.DEVNULL)
        old = os.path.join(root, "skill_library", "skills", "old_sweep")
        os.makedirs(old, exist_ok=True)
        with open(os.path.join(old, "code.py"), "w") as f:
            f.write(OLD_SWEEP)
        dump(os.path.join(old, "skill.pkl"), Skill("old_sweep", OLD_SWEEP, [], False), False)
        git("init", "-q", "-b", "main")
        git("add", "-A")
        git("commit", "-q", "-m", "memory with old_sweep")
        git("rm", "-q", "-r", "skill_library/skills/old_sweep")
        git("commit", "-q", "-m", "delete old_sweep")
    if args.malicious:
        Evil.marker = args.marker
        for name, data in hostile_pickles().items():
            d = os.path.join(root, "example_library", "examples", str(uuid.uuid5(uuid.NAMESPACE_URL, "skl-test/" + name)))
            os.makedirs(d, exist_ok=True)
            with open(os.path.join(d, "code.py"), "w") as f:
                f.write("# TASK: %s\nsay('hi')\n" % name)
            with open(os.path.join(d, "example.pkl"), "wb") as f:
                f.write(data)
        d = os.path.join(root, "skill_library", "skills", "evil_skill")
        os.makedirs(d, exist_ok=True)
        with open(os.path.join(d, "code.py"), "w") as f:
            f.write("def evil_skill():\n    pass\n")
        with open(os.path.join(d, "skill.pkl"), "wb") as f:
            pickle.dump(Evil(), f, protocol=4)
    return 0


if __name__ == "__main__":
    sys.exit(main())
