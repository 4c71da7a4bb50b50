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
        # Kept as given (an int stays an int), as in cap_options.
        self.x = x
        self.y = y
        self.z = z

    @classmethod
    def from_xyz(cls, xyz):
        x, y, z = xyz
        return cls(x, y, z)

    @property
    def np_vec(self):
        return np.array([self.x, self.y, self.z])

    def translate(self, other):
        """A new point: this one moved by `other` (a Point3D or a sequence of three numbers)."""
        if isinstance(other, Point3D):
            return Point3D(self.x + other.x, self.y + other.y, self.z + other.z)
        dx, dy, dz = other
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
        return f"Point3D(x={self.x}, y={self.y}, z={self.z})"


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
        return f"Pose(position={self.position!r}, rotation={self.rotation.as_quat()!r})"


class TaskObject:
    """An object of the scene: objectType block|cylinder|zone, color (None when unrecorded), id,
    category rigid|fixed, size (x, y, z) in the object frame (cap_options' field order)."""

    def __init__(self, objectType, color, id, category="rigid", size=(0.04, 0.04, 0.04)):
        self.objectType = objectType
        self.color = color
        self.id = id
        self.category = category
        self.size = tuple(size)

    @property
    def description(self):
        return f"{self.color} {self.objectType} with object_id {self.id}"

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

    @property
    def size(self):
        """Extent along x, y and z."""
        return (abs(self.maxPoint.x - self.minPoint.x), abs(self.maxPoint.y - self.minPoint.y),
                abs(self.maxPoint.z - self.minPoint.z))

    def overlaps(self, other):
        """Whether the interiors of the two boxes intersect (touching faces do not count)."""
        return (self.minPoint.x < other.maxPoint.x and other.minPoint.x < self.maxPoint.x
                and self.minPoint.y < other.maxPoint.y and other.minPoint.y < self.maxPoint.y
                and self.minPoint.z < other.maxPoint.z and other.minPoint.z < self.maxPoint.z)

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
