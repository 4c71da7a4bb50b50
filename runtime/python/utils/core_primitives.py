"""The primitives of the cap_options API (SPEC §6.2), bound to skl's simulator.

Every call goes to the C++ world of this rollout (`_skl_sim`). Failures of the robot (an
unreachable pose, a bad argument) raise RobotError with the simulator's message."""

import numpy as np
from scipy.spatial.transform import Rotation

import _skl_sim
from utils.core_types import AABBBoundingBox, Point3D, Pose, TaskObject

__all__ = [
    "get_objects", "get_object_pose", "get_object_size", "get_object_color", "get_bbox",
    "get_end_effector_pose", "put_first_on_second", "move_end_effector_to", "pick",
    "activate_end_effector", "release_end_effector", "check_grasp", "say",
    "get_point_at_distance_and_rotation_from_point", "RobotError",
]

RobotError = _skl_sim.RobotError

_objects = None  # the live list, the same object for the whole rollout
_index = {}      # object id -> index in the simulator
_messages = []   # what say() said, in order


def _reset():
    """Called once per rollout, before any code runs."""
    global _objects, _index
    _objects = []
    _index = {}
    for i, info in enumerate(_skl_sim.objects()):
        obj = TaskObject(info["type"], info["color"], info["id"], category=info["category"], size=info["size"])
        _objects.append(obj)
        _index[info["id"]] = i
    del _messages[:]


def _index_of(obj):
    key = obj.id if isinstance(obj, TaskObject) else obj
    try:
        return _index[key]
    except (KeyError, TypeError):
        raise RobotError(f"no object {key!r} in the scene; objects: {', '.join(map(repr, _index))}") from None


def _pose(t):
    return Pose(Point3D(t[0], t[1], t[2]), Rotation.from_quat(t[3:7]))


def _tuple(pose, what):
    if not isinstance(pose, Pose):
        raise TypeError(f"{what} must be a Pose, got {type(pose).__name__}")
    p = pose.position
    q = pose.rotation.as_quat()
    return (float(p.x), float(p.y), float(p.z), float(q[0]), float(q[1]), float(q[2]), float(q[3]))


def get_objects():
    """The objects of the scene: the same live list for the whole rollout."""
    return _objects


def get_object_pose(obj):
    """The object's centre and its yaw (roll and pitch dropped), as cap_options."""
    return _pose(_skl_sim.object_pose(_index_of(obj)))


def get_object_size(obj):
    """(x, y, z) extent in the object frame, metres."""
    return _skl_sim.object_size(_index_of(obj))


def get_object_color(obj):
    return _skl_sim.object_color(_index_of(obj))


def get_bbox(obj):
    """The object's axis-aligned box in the world frame."""
    b = _skl_sim.object_bbox(_index_of(obj))
    return AABBBoundingBox(Point3D(b[0], b[1], b[2]), Point3D(b[3], b[4], b[5]))


def get_end_effector_pose():
    """The full pose of the suction cup's tip (identity rotation = pointing straight down)."""
    return _pose(_skl_sim.end_effector_pose())


def put_first_on_second(pick_pose, place_pose):
    """Pick what lies at pick_pose and place it at place_pose: descend from 0.32 m above until the
    cup touches, grasp, lift, move above the place pose, lower until the held object touches
    anything, release, settle. The place z is only a start height (occupied place: on top).
    Returns whether something was grasped and placed."""
    return _skl_sim.put_first_on_second(_tuple(pick_pose, "pick_pose"), _tuple(place_pose, "place_pose"))


def move_end_effector_to(pose, speed=0.001, straight_line=False):
    """Move the cup to pose (inverse kinematics; joint-space motion unless straight_line).
    `speed` is cap_options' and accepted for its code; skl's arm moves at its own speed."""
    _skl_sim.move_end_effector_to(_tuple(pose, "pose"), bool(straight_line))


def pick(obj):
    """Descend on the top centre of obj and grasp; stays at contact height."""
    return _skl_sim.pick(_index_of(obj))


def activate_end_effector():
    return _skl_sim.activate_end_effector()


def release_end_effector():
    _skl_sim.release_end_effector()


def check_grasp():
    return _skl_sim.check_grasp()


def say(msg):
    """Tell the user something: prints and returns 'robot says: msg' (as cap_options)."""
    text = str(msg)
    _messages.append(text)
    line = "robot says: " + text
    print(line)
    return line


def get_point_at_distance_and_rotation_from_point(point, rotation, distance, direction=np.array([1, 0, 0])):
    """The point `distance` from `point` along `rotation` applied to `direction`."""
    return Point3D.from_xyz(point.np_vec + distance * rotation.apply(np.asarray(direction, dtype=float)))
