"""The types of the cap_options API (SPEC §6.2), so existing skill memories run unchanged.

Point3D and Pose are mutable; Rotation is scipy's. TaskObject describes an object of the
rollout's scene; its pose lives in the simulator (get_object_pose)."""

import numpy as np
from scipy.spatial.transform import Rotation

__all__ = ["Point3D", "Pose", "Rotation", "TaskObject", "AABBBoundingBox", "Workspace", "np"]


class Point3D:
    """A point in the world frame, metres: x back -> front, y left -> right, z up."""

    __slots__ = ("x", "y", "z")

    def __init__(self, x=0.0, y=0.0, z=0.0):
        self.x = float(x)
        self.y = float(y)
        self.z = float(z)

    @classmethod
    def from_xyz(cls, xyz):
        x, y, z = (float(v) for v in xyz)
        return cls(x, y, z)

    @property
    def np_vec(self):
        return np.array([self.x, self.y, self.z])

    def translate(self, other):
        """A new point: this one moved by `other` (a Point3D or a sequence of three numbers)."""
        if isinstance(other, Point3D):
            return Point3D(self.x + other.x, self.y + other.y, self.z + other.z)
        dx, dy, dz = (float(v) for v in other)
        return Point3D(self.x + dx, self.y + dy, self.z + dz)

    def __iter__(self):
        return iter((self.x, self.y, self.z))

    def __getitem__(self, i):
        return (self.x, self.y, self.z)[i]

    def __len__(self):
        return 3

    def __eq__(self, other):
        if not isinstance(other, Point3D):
            return NotImplemented
        return (self.x, self.y, self.z) == (other.x, other.y, other.z)

    def __hash__(self):
        return hash((self.x, self.y, self.z))

    def __repr__(self):
        return f"Point3D(x={self.x:.4f}, y={self.y:.4f}, z={self.z:.4f})"


class Pose:
    """A position and a rotation (scipy Rotation); mutable, as in cap_options."""

    __slots__ = ("position", "rotation")

    def __init__(self, position=None, rotation=None):
        if position is None:
            position = Point3D()
        elif not isinstance(position, Point3D):
            position = Point3D.from_xyz(position)
        self.position = position
        self.rotation = Rotation.identity() if rotation is None else rotation

    def __repr__(self):
        q = self.rotation.as_quat()
        return f"Pose(position={self.position!r}, quat=[{q[0]:.4f}, {q[1]:.4f}, {q[2]:.4f}, {q[3]:.4f}])"


class TaskObject:
    """An object of the scene: objectType block|cylinder|zone, color (None when unrecorded), id,
    size (x, y, z) in the object frame, category rigid|fixed."""

    def __init__(self, objectType, color, id, size, category="rigid"):
        self.objectType = objectType
        self.color = color
        self.id = id
        self.size = tuple(float(s) for s in size)
        self.category = category

    def __eq__(self, other):
        return isinstance(other, TaskObject) and other.id == self.id

    def __hash__(self):
        return hash(self.id)

    def __repr__(self):
        return f"TaskObject(id={self.id!r}, objectType={self.objectType!r}, color={self.color!r}, size={self.size})"


class AABBBoundingBox:
    """An axis-aligned box in the world frame."""

    def __init__(self, minPoint, maxPoint):
        self.minPoint = minPoint if isinstance(minPoint, Point3D) else Point3D.from_xyz(minPoint)
        self.maxPoint = maxPoint if isinstance(maxPoint, Point3D) else Point3D.from_xyz(maxPoint)

    def __repr__(self):
        return f"AABBBoundingBox(minPoint={self.minPoint!r}, maxPoint={self.maxPoint!r})"


class Workspace:
    """The table area the robot works in (class attributes; usable as class and instance)."""

    bounds = np.array([[0.25, 0.75], [-0.5, 0.5], [0.0, 0.3]])
    middle = Point3D(0.5, 0.0, 0.0)
    back_left = Point3D(0.25, -0.5, 0.0)
    back_right = Point3D(0.25, 0.5, 0.0)
    front_left = Point3D(0.75, -0.5, 0.0)
    front_right = Point3D(0.75, 0.5, 0.0)
