// cap_options compatibility (CAP-OPTIONS-NOTES.md, SPEC §6.2): skill and task code written the
// way cap_options memories are written (LLM style: `from utils.core_types import *`, docstrings,
// numpy, scipy's Rotation, PIL) runs unchanged, and what it does is checked in the simulator's
// final scene. Inside the Python code, `assert` checks the values the API returns; the C++ side
// checks r.error, r.messages and the physical outcome.
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "sim/math.h"
#include "tests/runtime/fixture.h"

namespace skl::testing {
namespace {

// ---- scenes -----------------------------------------------------------------------------------

// A box of any size resting on the table (centre at h/2 - 0.001), turned by R_WB.
format::SceneObject box(const std::string& id, const std::string& color, double x, double y,
                        std::array<double, 3> size, sim::Quat R_WB = {}) {
  format::SceneObject o;
  o.id = id;
  o.type = "block";
  o.color = color;
  o.size = size;
  // Half the box's height in W once turned, so that its lowest point touches the table.
  double half_z = 0;
  for (int k = 0; k < 3; ++k) {
    sim::Vec3 axis{k == 0 ? 1.0 : 0.0, k == 1 ? 1.0 : 0.0, k == 2 ? 1.0 : 0.0};
    half_z += std::abs(sim::rotate(R_WB, axis).z) * size[k] / 2;
  }
  o.position = {x, y, half_z + sim::k_table_top_z};
  o.quaternion = sim::normalized(R_WB).array();
  return o;
}

sim::Quat about_z(double degrees) { return sim::quat_from_axis_angle({0, 0, 1}, sim::rad(degrees)); }
sim::Quat about_x(double degrees) { return sim::quat_from_axis_angle({1, 0, 0}, sim::rad(degrees)); }
sim::Quat about_y(double degrees) { return sim::quat_from_axis_angle({0, 1, 0}, sim::rad(degrees)); }

const format::SceneObject& find(const format::Scene& s, const std::string& id) {
  for (const auto& o : s.objects)
    if (o.id == id) return o;
  ADD_FAILURE() << "no object '" << id << "' in the scene";
  static const format::SceneObject none;
  return none;
}

double yaw_deg(const format::SceneObject& o) { return sim::deg(sim::yaw_of(sim::Quat(o.quaternion))); }

// |a - b| modulo `period_deg` (an object's symmetry), in [0, period/2].
double angle_diff_deg(double a, double b, double period_deg) {
  double d = std::fmod(a - b, period_deg);
  if (d > period_deg / 2) d -= period_deg;
  if (d < -period_deg / 2) d += period_deg;
  return std::abs(d);
}

// The object's centre in the frame of `ref` (yaw only), m: x along ref's x axis.
sim::Vec3 in_frame_of(const format::SceneObject& ref, const format::SceneObject& o) {
  sim::Quat yaw = sim::quat_from_yaw(sim::yaw_of(sim::Quat(ref.quaternion)));
  return sim::rotate(sim::conjugate(yaw), sim::Vec3(o.position) - sim::Vec3(ref.position));
}

RunOptions with_skills(std::vector<runtime::Source> skills, double wall_sec = 60) {
  RunOptions o;
  o.skills = std::move(skills);
  o.wall_sec = wall_sec;
  return o;
}

// ---- types ------------------------------------------------------------------------------------

TEST(CompatTypes, Point3DConstructionMutationTranslateAndNpVec) {
  auto r = run_code(R"py(from utils.core_types import *
import copy

p = Point3D(0.1, 0.2, 0.3)
q = Point3D(x=0.4, y=0.5, z=0.6)
assert (p.x, p.y, p.z) == (0.1, 0.2, 0.3)
assert (q.x, q.y, q.z) == (0.4, 0.5, 0.6)
p.x = 0.5
p.z -= 0.3
assert p.x == 0.5 and abs(p.z) < 1e-12, p
moved = p.translate(q)
assert isinstance(moved, Point3D)
assert np.allclose(moved.np_vec, [0.9, 0.7, 0.6]), moved
assert p.x == 0.5, "translate returns a new point and leaves the old one alone"
assert np.allclose(p.translate([0.0, 0.1, 0.2]).np_vec, [0.5, 0.3, 0.2])
assert np.allclose(p.translate((0.0, -0.2, 0.0)).np_vec, [0.5, 0.0, 0.0])
assert np.allclose(p.translate(np.array([0.1, 0.0, 0.0])).np_vec, [0.6, 0.2, 0.0])
v = q.np_vec
assert isinstance(v, np.ndarray) and v.shape == (3,)
assert np.allclose(v * 2, [0.8, 1.0, 1.2])
a = Point3D.from_xyz([1, 2, 3])
b = Point3D.from_xyz((0.25, -0.5, 0.0))
c = Point3D.from_xyz(np.array([0.3, 0.4, 0.5]))
assert (a.x, a.y, a.z) == (1, 2, 3)
assert (b.x, b.y, b.z) == (0.25, -0.5, 0.0)
assert np.allclose(c.np_vec, [0.3, 0.4, 0.5])
assert Point3D.from_xyz(q.np_vec + np.array([0.1, 0.1, 0.1])).translate(Point3D(0, 0, -0.7)).z < 1e-9
d = copy.deepcopy(q)
d.y = 0.0
assert q.y == 0.5 and d.y == 0.0
say(f"{moved.x:.2f},{moved.y:.2f},{moved.z:.2f}")
)py");
  ASSERT_FALSE(r.error) << describe(r);
  EXPECT_EQ(r.messages, std::vector<std::string>{"0.90,0.70,0.60"});
}

TEST(CompatTypes, PoseDefaultsToTheIdentityRotationAndIsMutable) {
  auto r = run_code(R"py(from utils.core_types import *

pose = Pose(Point3D(0.5, 0.1, 0.2))
assert np.allclose(pose.rotation.as_quat(), [0, 0, 0, 1])
assert np.allclose(pose.rotation.as_matrix(), np.eye(3))
assert pose.position.x == 0.5
explicit = Pose(position=Point3D(0.4, 0.0, 0.1), rotation=Rotation.from_euler("z", 90, degrees=True))
assert np.allclose(explicit.rotation.as_euler("xyz", degrees=True), [0, 0, 90])
positional = Pose(Point3D(0.4, 0.0, 0.1), Rotation.from_euler("z", -45, degrees=True))
assert np.allclose(positional.rotation.apply([1, 0, 0]), [np.cos(np.pi / 4), -np.sin(np.pi / 4), 0])
pose.position.z = 0.3
pose.position = pose.position.translate(Point3D(0, 0.1, 0))
pose.rotation = Rotation.from_euler("z", 30, degrees=True)
assert np.allclose(pose.position.np_vec, [0.5, 0.2, 0.3])
assert np.isclose(pose.rotation.as_euler("xyz", degrees=True)[2], 30)
say("ok")
)py");
  ASSERT_FALSE(r.error) << describe(r);
  EXPECT_EQ(r.messages, std::vector<std::string>{"ok"});
}

TEST(CompatTypes, RotationIsScipysAndComposesRightToLeft) {
  auto r = run_code(R"py(from utils.core_types import *
import scipy.spatial.transform

assert Rotation is scipy.spatial.transform.Rotation
z90 = Rotation.from_euler("z", 90, degrees=True)
x90 = Rotation.from_euler("x", 90, degrees=True)
assert np.allclose(z90.apply([1, 0, 0]), [0, 1, 0])
assert np.allclose(z90.apply(np.array([[1, 0, 0], [0, 1, 0]])), [[0, 1, 0], [-1, 0, 0]])
assert np.allclose(Rotation.identity().as_matrix(), np.eye(3))
assert np.allclose(Rotation.identity().apply([0.1, 0.2, 0.3]), [0.1, 0.2, 0.3])
m = z90.as_matrix()
assert m.shape == (3, 3)
assert np.allclose(m, [[0, -1, 0], [1, 0, 0], [0, 0, 1]])
assert np.allclose(Rotation.from_matrix(m).as_quat(), z90.as_quat())
# a * b applies b first: x90 takes y to z, which z90 leaves alone.
assert np.allclose((z90 * x90).apply([0, 1, 0]), [0, 0, 1])
assert np.allclose((x90 * z90).apply([0, 1, 0]), [-1, 0, 0])
assert np.allclose((z90 * x90).apply([0, 1, 0]), z90.apply(x90.apply([0, 1, 0])))
assert np.isclose((z90 * z90).as_euler("xyz", degrees=True)[2], 180) or np.isclose(
    (z90 * z90).as_euler("xyz", degrees=True)[2], -180)
assert np.allclose(Rotation.from_euler("z", np.pi / 2).as_quat(), z90.as_quat())
assert np.allclose(z90.inv().apply([0, 1, 0]), [1, 0, 0])
say("ok")
)py");
  ASSERT_FALSE(r.error) << describe(r);
  EXPECT_EQ(r.messages, std::vector<std::string>{"ok"});
}

TEST(CompatTypes, TaskObjectAttributesFollowTheScene) {
  format::Scene s;
  s.objects = {box("red_block", "red", 0.40, -0.20, {0.04, 0.04, 0.04}),
               box("plain_block", "", 0.55, 0.10, {0.06, 0.04, 0.02}),
               scene_block("goal_zone", "green", 0.60, -0.25, 0.12, 0, "zone")};
  auto r = run_code(R"py(from utils.core_types import *
from utils.core_primitives import *

for obj in get_objects():
    assert isinstance(obj, TaskObject)
    assert isinstance(obj.size, tuple) and len(obj.size) == 3
    assert get_object_color(obj) == obj.color
    assert tuple(get_object_size(obj)) == obj.size
    say(f"{obj.id}|{obj.objectType}|{obj.color}|{obj.category}|{obj.size}")
zone = [o for o in get_objects() if o.objectType == "zone"][0]
assert zone.category == "fixed"
assert [o.id for o in get_objects() if o.category == "rigid"] == ["red_block", "plain_block"]
assert get_object_color(get_objects()[1]) is None
)py",
                    s);
  ASSERT_FALSE(r.error) << describe(r);
  EXPECT_EQ(r.messages, (std::vector<std::string>{"red_block|block|red|rigid|(0.04, 0.04, 0.04)",
                                                  "plain_block|block|None|rigid|(0.06, 0.04, 0.02)",
                                                  "goal_zone|zone|green|fixed|(0.12, 0.12, 0.001)"}));
}

TEST(CompatTypes, WorkspaceAsAClassAndAsAnInstanceWithBothIndexings) {
  auto r = run_code(R"py(from utils.core_types import *

ws = Workspace()
for w in (Workspace, ws):
    assert w.bounds.shape == (3, 2)
    assert w.bounds[0, 0] == 0.25 and w.bounds[0][1] == 0.75
    assert w.bounds[1, 0] == -0.5 and w.bounds[1][1] == 0.5
    assert w.bounds[2][0] == 0 and w.bounds[2, 1] == 0.3
    assert np.allclose(w.middle.np_vec, [0.5, 0, 0])
    assert np.allclose(w.back_left.np_vec, [0.25, -0.5, 0])
    assert np.allclose(w.back_right.np_vec, [0.25, 0.5, 0])
    assert np.allclose(w.front_left.np_vec, [0.75, -0.5, 0])
    assert np.allclose(w.front_right.np_vec, [0.75, 0.5, 0])
x_min, x_max = Workspace.bounds[0]
y_min, y_max = Workspace.bounds[1]
centre = Point3D((x_min + x_max) / 2, (y_min + y_max) / 2, 0)
assert np.allclose(centre.np_vec, Workspace.middle.np_vec)
ys = np.linspace(Workspace.bounds[1][0] + 0.1, Workspace.bounds[1][1] - 0.1, 5)
assert np.allclose(ys, [-0.4, -0.2, 0, 0.2, 0.4])
say("ok")
)py");
  ASSERT_FALSE(r.error) << describe(r);
  EXPECT_EQ(r.messages, std::vector<std::string>{"ok"});
}

// cap_options' AABBBoundingBox has `size` (extent per axis) and `overlaps(other)`: LLM code uses
// them to find free space.
TEST(CompatTypes, BoundingBoxHasSizeAndOverlapsAsCapOptions) {
  auto r = run_code(R"py(from utils.core_types import *
from utils.core_primitives import *

a = AABBBoundingBox(Point3D(0.0, 0.0, 0.0), Point3D(0.1, 0.2, 0.3))
b = AABBBoundingBox(minPoint=Point3D(0.05, 0.1, 0.0), maxPoint=Point3D(0.2, 0.3, 0.1))
c = AABBBoundingBox(Point3D(0.15, 0.0, 0.0), Point3D(0.2, 0.1, 0.1))
assert np.allclose(a.size, (0.1, 0.2, 0.3)), a.size
assert a.overlaps(b) and b.overlaps(a)
assert not a.overlaps(c)
red, blue = get_objects()
assert np.allclose(get_bbox(red).size, (0.04, 0.04, 0.04), atol=1e-6)
assert not get_bbox(red).overlaps(get_bbox(blue))
say("ok")
)py");
  ASSERT_FALSE(r.error) << describe(r);
  EXPECT_EQ(r.messages, std::vector<std::string>{"ok"});
}

// cap_options' TaskObject is a dataclass (objectType, color, id, category="rigid",
// size=(0.04, 0.04, 0.04)) with a `description` property; code may construct one positionally.
TEST(CompatTypes, TaskObjectFieldOrderDefaultsAndDescriptionAsCapOptions) {
  auto r = run_code(R"py(from utils.core_types import *

t = TaskObject("block", "red", 5, "rigid", (0.06, 0.04, 0.04))
assert t.category == "rigid" and tuple(t.size) == (0.06, 0.04, 0.04), (t.category, t.size)
z = TaskObject("zone", "green", 6, "fixed")
assert z.category == "fixed" and tuple(z.size) == (0.04, 0.04, 0.04)
d = TaskObject(objectType="cylinder", color="blue", id=7)
assert d.category == "rigid" and tuple(d.size) == (0.04, 0.04, 0.04)
assert t.description == "red block with object_id 5", t.description
say("ok")
)py");
  ASSERT_FALSE(r.error) << describe(r);
  EXPECT_EQ(r.messages, std::vector<std::string>{"ok"});
}

// ---- the live object list -------------------------------------------------------------------

TEST(CompatPrimitives, GetObjectsIsOneLiveListForTheWholeRollout) {
  format::Scene s = two_blocks();
  s.objects.push_back(scene_block("goal_zone", "", 0.60, -0.25, 0.12, 0, "zone"));
  auto take = skill("take_next_block", R"py(from utils.core_types import *
from utils.core_primitives import *


def take_next_block():
    """Takes the next block off the scene's object list (so that it is not handled twice) and
    returns it, or None when no block is left."""
    objects = get_objects()
    for i, obj in enumerate(objects):
        if obj.objectType == "block":
            return objects.pop(i)
    return None
)py");
  auto r = run_code(R"py(objects = get_objects()
assert objects is get_objects()
assert len(objects) == 3
first = take_next_block()
assert first.id == "red_block"
assert len(get_objects()) == 2 and first not in get_objects()
put_first_on_second(get_object_pose(first), Pose(Point3D(0.5, 0.0, 0.1)))
second = take_next_block()
assert second.id == "blue_block" and objects is get_objects()
del get_objects()[0]
assert take_next_block() is None and get_objects() == []
say(len(get_objects()))
say(f"{get_object_pose(first).position.x:.3f}")
)py",
                    s, with_skills({take}));
  ASSERT_FALSE(r.error) << describe(r);
  EXPECT_EQ(r.messages, (std::vector<std::string>{"0", "0.500"}));
  // The final scene still has every object, the popped one where it was put.
  ASSERT_EQ(r.final_scene.objects.size(), 3u);
  EXPECT_NEAR(find(r.final_scene, "red_block").position[0], 0.50, 0.002);
  EXPECT_NEAR(find(r.final_scene, "red_block").position[1], 0.00, 0.002);
  EXPECT_NEAR(find(r.final_scene, "blue_block").position[0], 0.60, 1e-4);
  EXPECT_EQ(find(r.final_scene, "goal_zone").type, "zone");
}

// ---- queries ----------------------------------------------------------------------------------

TEST(CompatPrimitives, ObjectPoseIsTheCentreWithAYawOnlyRotationEvenWhenTilted) {
  format::Scene s;
  s.objects = {box("yawed", "red", 0.40, -0.20, {0.06, 0.04, 0.04}, about_z(30)),
               // Lying on its side (a stable rest): roll 90° about its own x axis, then yaw 25°.
               box("on_side", "blue", 0.45, 0.20, {0.06, 0.04, 0.02}, about_z(25) * about_x(90)),
               // Tipped 10° about its y axis, one edge on the table (taken as at rest where it is).
               box("tipped", "", 0.60, -0.05, {0.04, 0.04, 0.04}, about_z(40) * about_y(10))};
  auto r = run_code(R"py(from utils.core_types import *
from utils.core_primitives import *

yawed, on_side, tipped = get_objects()

pose = get_object_pose(yawed)
assert isinstance(pose, Pose) and isinstance(pose.position, Point3D)
assert np.allclose(pose.position.np_vec, [0.40, -0.20, 0.019], atol=2e-4), pose
assert np.allclose(pose.rotation.as_euler("xyz", degrees=True), [0, 0, 30], atol=0.1), pose

pose = get_object_pose(on_side)
assert np.allclose(pose.position.np_vec, [0.45, 0.20, 0.019], atol=5e-4), pose
roll, pitch, yaw = pose.rotation.as_euler("xyz", degrees=True)
assert abs(roll) < 1e-6 and abs(pitch) < 1e-6, (roll, pitch)
assert abs(yaw - 25) < 0.2, yaw
assert abs(pose.rotation.as_quat()[0]) < 1e-9 and abs(pose.rotation.as_quat()[1]) < 1e-9
assert get_object_size(on_side) == (0.06, 0.04, 0.02)

# Tipped 10 degrees on one edge it is not at rest: it falls flat on the table before the
# rollout starts (issue 14), about its own y axis, so it keeps its yaw and lands close by.
pose = get_object_pose(tipped)
roll, pitch, yaw = pose.rotation.as_euler("xyz", degrees=True)
assert abs(roll) < 1e-6 and abs(pitch) < 1e-6 and abs(yaw - 40) < 1, (roll, pitch, yaw)
assert np.allclose(pose.position.np_vec[:2], [0.60, -0.05], atol=0.01), pose
assert abs(pose.position.z - 0.019) < 5e-4, pose

# The world box of the block on its side follows its full rotation (its z extent is its y size).
full = Rotation.from_euler("z", 25, degrees=True) * Rotation.from_euler("x", 90, degrees=True)
half = np.abs(full.as_matrix()) @ (np.array(get_object_size(on_side)) / 2)
bbox = get_bbox(on_side)
assert np.allclose(bbox.maxPoint.np_vec - bbox.minPoint.np_vec, 2 * half, atol=5e-4), bbox
assert abs(bbox.minPoint.z - (-0.001)) < 5e-4 and abs(bbox.maxPoint.z - 0.039) < 5e-4, bbox
assert get_object_color(yawed) == "red" and get_object_color(tipped) is None
say("ok")
)py",
                    s);
  ASSERT_FALSE(r.error) << describe(r);
  EXPECT_EQ(r.messages, std::vector<std::string>{"ok"});
  // Queries move nothing: the block on its side is still on its side.
  const auto& side = find(r.final_scene, "on_side");
  sim::Vec3 y_axis = sim::rotate(sim::Quat(side.quaternion), {0, 1, 0});
  EXPECT_NEAR(y_axis.z, 1.0, 1e-3);
}

TEST(CompatPrimitives, BoundingBoxOfABlockYawed45DegreesIsLargerThanTheBlock) {
  format::Scene s;
  s.objects = {box("square", "red", 0.45, 0.10, {0.04, 0.04, 0.04}),
               box("turned", "blue", 0.55, -0.15, {0.04, 0.04, 0.04}, about_z(45))};
  auto r = run_code(R"py(from utils.core_types import *
from utils.core_primitives import *

square, turned = get_objects()
b = get_bbox(square)
assert isinstance(b, AABBBoundingBox)
assert isinstance(b.minPoint, Point3D) and isinstance(b.maxPoint, Point3D)
assert np.allclose(b.minPoint.np_vec, [0.43, 0.08, -0.001], atol=2e-4), b
assert np.allclose(b.maxPoint.np_vec, [0.47, 0.12, 0.039], atol=2e-4), b
t = get_bbox(turned)
h = 0.02 * np.sqrt(2)
assert np.allclose(t.minPoint.np_vec, [0.55 - h, -0.15 - h, -0.001], atol=2e-4), t
assert np.allclose(t.maxPoint.np_vec, [0.55 + h, -0.15 + h, 0.039], atol=2e-4), t
width = t.maxPoint.x - t.minPoint.x
assert width > get_object_size(turned)[0] + 0.016
say(f"{width:.4f}")
)py",
                    s);
  ASSERT_FALSE(r.error) << describe(r);
  EXPECT_EQ(r.messages, std::vector<std::string>{"0.0566"});
}

// ---- the end effector -------------------------------------------------------------------------

TEST(CompatPrimitives, EndEffectorIdentityRotationPointsDownAndReachesTheTarget) {
  auto r = run_code(R"py(from utils.core_types import *
from utils.core_primitives import *

move_end_effector_to(Pose(Point3D(0.5, 0.1, 0.2)))
ee = get_end_effector_pose()
assert isinstance(ee, Pose)
assert np.allclose(ee.position.np_vec, [0.5, 0.1, 0.2], atol=1e-4), ee
assert np.allclose(ee.rotation.as_matrix(), np.eye(3), atol=1e-4), ee.rotation.as_matrix()
move_end_effector_to(Pose(Point3D(0.45, -0.1, 0.15), Rotation.from_euler("z", 45, degrees=True)))
ee = get_end_effector_pose()
assert np.allclose(ee.position.np_vec, [0.45, -0.1, 0.15], atol=1e-4), ee
assert np.allclose(ee.rotation.as_matrix(), Rotation.from_euler("z", 45, degrees=True).as_matrix(), atol=1e-4)
say("ok")
)py");
  ASSERT_FALSE(r.error) << describe(r);
  EXPECT_EQ(r.messages, std::vector<std::string>{"ok"});
  // Identity is the cup pointing straight down: it moved in the air and touched nothing.
  EXPECT_NEAR(find(r.final_scene, "red_block").position[0], 0.40, 1e-4);
}

// cap_options' signature is move_end_effector_to(pose, speed=0.001).
TEST(CompatPrimitives, MoveEndEffectorAcceptsTheSpeedArgumentOfCapOptions) {
  auto r = run_code(R"py(move_end_effector_to(Pose(Point3D(0.5, 0.1, 0.2)), speed=0.0001)
move_end_effector_to(Pose(Point3D(0.5, -0.1, 0.2)), 0.001)
assert np.allclose(get_end_effector_pose().position.np_vec, [0.5, -0.1, 0.2], atol=1e-4)
say("ok")
)py");
  ASSERT_FALSE(r.error) << describe(r);
  EXPECT_EQ(r.messages, std::vector<std::string>{"ok"});
}

TEST(CompatPrimitives, PickGraspsReleaseLetsGoAndActivatingOverTheTableGraspsNothing) {
  auto r = run_code(R"py(from utils.core_types import *
from utils.core_primitives import *

red, blue = get_objects()
assert not check_grasp()
assert pick(red)
assert check_grasp() is True
ee = get_end_effector_pose()
# pick stays at contact height: the cup is on the block's top face.
assert np.allclose(ee.position.np_vec, [0.40, -0.20, 0.039], atol=2e-3), ee
release_end_effector()
assert check_grasp() is False

move_end_effector_to(Pose(Point3D(0.5, 0.3, 0.05)))
assert not activate_end_effector()
assert not check_grasp()
release_end_effector()

top = get_object_pose(blue).position.translate(Point3D(0, 0, get_object_size(blue)[2] / 2))
move_end_effector_to(Pose(top.translate(Point3D(0, 0, 0.05))))
move_end_effector_to(Pose(top))
assert activate_end_effector()
assert check_grasp()
move_end_effector_to(Pose(Point3D(0.5, 0.0, 0.07)))
assert get_object_pose(blue).position.z > 0.045, get_object_pose(blue)
release_end_effector()
assert not check_grasp()
say("ok")
)py");
  ASSERT_FALSE(r.error) << describe(r);
  EXPECT_EQ(r.messages, std::vector<std::string>{"ok"});
  // The red block was let go where it was picked; the blue one fell from where it was carried.
  const auto& red = find(r.final_scene, "red_block");
  EXPECT_NEAR(red.position[0], 0.40, 0.002);
  EXPECT_NEAR(red.position[1], -0.20, 0.002);
  EXPECT_NEAR(red.position[2], 0.019, 0.0015);
  const auto& blue = find(r.final_scene, "blue_block");
  EXPECT_NEAR(blue.position[0], 0.50, 0.01);
  EXPECT_NEAR(blue.position[1], 0.00, 0.01);
  EXPECT_NEAR(blue.position[2], 0.019, 0.0015);
}

// ---- put_first_on_second ----------------------------------------------------------------------

TEST(CompatPrimitives, PutFirstOnSecondCentresTheObjectUnderThePlaceWithThePlaceYaw) {
  format::Scene s;
  s.objects = {box("beam", "red", 0.40, -0.20, {0.06, 0.04, 0.04}, about_z(20)),
               box("cube", "blue", 0.62, 0.25, {0.04, 0.04, 0.04})};
  auto r = run_code(R"py(from utils.core_types import *
from utils.core_primitives import *

beam, cube = get_objects()
assert put_first_on_second(get_object_pose(beam),
                           Pose(Point3D(0.55, 0.15, 0.1), Rotation.from_euler("z", 60, degrees=True)))
# The place z is only a start height: high above the table, the cube still ends on the table.
put_first_on_second(get_object_pose(cube), Pose(Point3D(0.35, 0.25, 0.2)))
)py",
                    s);
  ASSERT_FALSE(r.error) << describe(r);
  const auto& beam = find(r.final_scene, "beam");
  EXPECT_NEAR(beam.position[0], 0.55, 0.002);
  EXPECT_NEAR(beam.position[1], 0.15, 0.002);
  EXPECT_NEAR(beam.position[2], 0.019, 0.0015);
  EXPECT_LT(angle_diff_deg(yaw_deg(beam), 60, 180), 1.0) << yaw_deg(beam);
  const auto& cube = find(r.final_scene, "cube");
  EXPECT_NEAR(cube.position[0], 0.35, 0.002);
  EXPECT_NEAR(cube.position[1], 0.25, 0.002);
  EXPECT_NEAR(cube.position[2], 0.019, 0.0015);
  EXPECT_LT(angle_diff_deg(yaw_deg(cube), 0, 90), 1.0) << yaw_deg(cube);
}

TEST(CompatPrimitives, PutFirstOnSecondOnAnOccupiedPlacePutsTheObjectOnTop) {
  auto r = run_code(R"py(red, blue = get_objects()
# A place pose at table height on the blue block: the red block ends on top of it.
place = get_object_pose(blue)
place.position.z = 0.0
put_first_on_second(get_object_pose(red), place)
say(f"{get_object_pose(red).position.z:.3f}")
)py");
  ASSERT_FALSE(r.error) << describe(r);
  const auto& red = find(r.final_scene, "red_block");
  EXPECT_NEAR(red.position[0], 0.60, 0.002);
  EXPECT_NEAR(red.position[1], 0.20, 0.002);
  EXPECT_NEAR(red.position[2], 0.059, 0.0015);
  EXPECT_NEAR(find(r.final_scene, "blue_block").position[2], 0.019, 0.001);
  ASSERT_EQ(r.messages.size(), 1u);
  EXPECT_NEAR(std::stod(r.messages[0]), 0.059, 0.0015);
}

// ---- say and geometry helpers -----------------------------------------------------------------

TEST(CompatPrimitives, SayPrintsRobotSaysAndRecordsTheMessage) {
  auto r = run_code(R"py(from utils.core_primitives import say
say("hello")
n = len(get_objects())
say(f"I see {n} blocks")
)py");
  ASSERT_FALSE(r.error) << describe(r);
  EXPECT_EQ(r.messages, (std::vector<std::string>{"hello", "I see 2 blocks"}));
  EXPECT_EQ(r.output, "robot says: hello\nrobot says: I see 2 blocks\n");
}

// cap_options' say() returns the line it printed (`msg = f"robot says: {msg}"; print(msg);
// return msg`), not its argument.
TEST(CompatPrimitives, SayReturnsThePrintedLineAsCapOptions) {
  auto r = run_code(R"py(line = say("hello")
assert line == "robot says: hello", repr(line)
)py");
  ASSERT_FALSE(r.error) << describe(r);
  EXPECT_EQ(r.messages, std::vector<std::string>{"hello"});
}

TEST(CompatPrimitives, PointAtDistanceAndRotationFromPointIsTheCapOptionsFormula) {
  auto r = run_code(R"py(from utils.core_types import *
from utils.core_primitives import *

p = Point3D(0.5, 0.1, 0.02)
for R in (Rotation.identity(), Rotation.from_euler("z", 30, degrees=True),
          Rotation.from_euler("z", -120, degrees=True)):
    for d in (0.0, 0.07, -0.03):
        q = get_point_at_distance_and_rotation_from_point(p, R, d)
        assert isinstance(q, Point3D)
        expected = Point3D.from_xyz(p.np_vec + d * R.apply(np.array([1, 0, 0])))
        assert np.allclose(q.np_vec, expected.np_vec, atol=1e-12), (q, expected)
        for direction in (np.array([0, 1, 0]), np.array([1, 1, 0]) / np.sqrt(2), [0, -1, 0]):
            q = get_point_at_distance_and_rotation_from_point(p, R, d, direction=direction)
            expected = Point3D.from_xyz(p.np_vec + d * R.apply(direction))
            assert np.allclose(q.np_vec, expected.np_vec, atol=1e-12), (q, expected)
q = get_point_at_distance_and_rotation_from_point(p, Rotation.from_euler("z", 90, degrees=True), 0.1)
say(f"{q.x:.3f},{q.y:.3f},{q.z:.3f}")
)py");
  ASSERT_FALSE(r.error) << describe(r);
  EXPECT_EQ(r.messages, std::vector<std::string>{"0.500,0.200,0.020"});
}

// ---- the namespace ----------------------------------------------------------------------------

TEST(CompatNamespace, NumpyNamesAndItertoolsWithoutImportArrangeBlocksOnACircle) {
  format::Scene s;
  for (int i = 0; i < 4; ++i)
    s.objects.push_back(box("b" + std::to_string(i), "", 0.35 + 0.1 * i, 0.35, {0.04, 0.04, 0.04}));
  // Flat task code: top-level names used inside a comprehension and a function (one namespace).
  auto r = run_code(R"py(blocks = [o for o in get_objects() if o.objectType == "block"]
centre = Workspace.middle
radius = 0.12
angles = np.linspace(0, 2 * np.pi, len(blocks), endpoint=False)
targets = [Point3D(centre.x + radius * np.cos(a), centre.y + radius * np.sin(a), 0.02) for a in angles]

def place(block, target):
    put_first_on_second(get_object_pose(block), Pose(target, Rotation.identity()))

for block, target in zip(blocks, targets):
    place(block, target)

positions = np.array([get_object_pose(b).position.np_vec for b in blocks])
assert np.allclose(positions[:, :2], [[t.x, t.y] for t in targets], atol=0.003), positions
bearings = [np.arctan2(p[1] - centre.y, p[0] - centre.x) for p in positions]
assert np.allclose(np.sort(np.mod(bearings, 2 * np.pi)), angles, atol=0.03)
gaps = [np.linalg.norm(positions[i] - positions[j]) for i, j in itertools.combinations(range(len(blocks)), 2)]
assert np.min(gaps) > 0.16 and np.max(gaps) < 0.25, gaps
assert np.allclose(np.max(positions[:, 0]) - np.min(positions[:, 0]), 2 * radius, atol=0.005)
assert np.array([1, 2]).sum() == 3 and np.isclose(np.pi, 3.141592653589793)
say(f"{len(gaps)} pairs")
)py",
                    s, with_skills({}, 60));
  ASSERT_FALSE(r.error) << describe(r);
  EXPECT_EQ(r.messages, std::vector<std::string>{"6 pairs"});
  for (int i = 0; i < 4; ++i) {
    const auto& b = find(r.final_scene, "b" + std::to_string(i));
    double dist = std::hypot(b.position[0] - 0.5, b.position[1]);
    EXPECT_NEAR(dist, 0.12, 0.003) << b.id;
    EXPECT_NEAR(b.position[2], 0.019, 0.0015) << b.id;
  }
}

TEST(CompatNamespace, SkillCodeImportsAndDefinesItsOwnHelpers) {
  format::Scene s;
  s.objects = {box("beam", "red", 0.45, -0.10, {0.06, 0.04, 0.04}, about_z(10))};
  auto turn = skill("rotate_block_in_place", R"py(import numpy as np
from scipy.spatial.transform import Rotation
from utils.core_types import Pose
from utils.core_primitives import get_object_pose, put_first_on_second


def rotate_block_in_place(block, angle_deg):
    """Turns a block about the vertical axis by angle_deg degrees, leaving its centre where it is.

    Args:
        block (TaskObject): the block to turn.
        angle_deg (float): the angle, degrees, counter-clockwise seen from above.
    """
    def turned(pose, angle):
        # scipy composes right to left: the block's own rotation first, then the turn.
        return Pose(pose.position, Rotation.from_euler("z", angle, degrees=True) * pose.rotation)

    def yaw_of(pose):
        return np.degrees(pose.rotation.as_euler("xyz")[2])

    start = get_object_pose(block)
    steps = [angle_deg / 2] * 2
    for step in steps:
        put_first_on_second(get_object_pose(block), turned(get_object_pose(block), step))
    return [round(float(v), 1) for v in (yaw_of(start), yaw_of(get_object_pose(block)))]
)py");
  auto r = run_code(R"py(beam = get_objects()[0]
before, after = rotate_block_in_place(beam, 50)
say(f"{before} -> {after}")
)py",
                    s, with_skills({turn}));
  ASSERT_FALSE(r.error) << describe(r);
  EXPECT_EQ(r.skills, std::vector<std::string>{"rotate_block_in_place"});
  const auto& beam = find(r.final_scene, "beam");
  EXPECT_NEAR(beam.position[0], 0.45, 0.002);
  EXPECT_NEAR(beam.position[1], -0.10, 0.002);
  EXPECT_LT(angle_diff_deg(yaw_deg(beam), 60, 180), 1.0) << yaw_deg(beam);
  ASSERT_EQ(r.messages.size(), 1u);
  EXPECT_EQ(r.messages[0].substr(0, 8), "10.0 -> ") << r.messages[0];
}

// ---- skills as cap_options memories are written -----------------------------------------------

const char* k_move_block_next_to_reference = R"py(from utils.core_types import *
from utils.core_primitives import *
import numpy as np


def move_block_next_to_reference(block, reference, direction, gap):
    """Moves a block next to a reference block, leaving a gap between their facing sides.

    The direction is taken in the reference block's own frame (its yaw), so the block lines up
    with the reference even when the reference is rotated; the block takes the reference's yaw.

    Args:
        block (TaskObject): the block to move.
        reference (TaskObject): the block to place it next to.
        direction (str): one of "front", "back", "left", "right".
        gap (float): the distance left between the two blocks' facing sides, in metres.
    """
    directions = {
        "front": np.array([1, 0, 0]),
        "back": np.array([-1, 0, 0]),
        "left": np.array([0, -1, 0]),
        "right": np.array([0, 1, 0]),
    }
    if direction not in directions:
        raise ValueError(f"unknown direction {direction!r}; use one of {sorted(directions)}")

    reference_pose = get_object_pose(reference)
    block_pose = get_object_pose(block)
    reference_size = get_object_size(reference)
    block_size = get_object_size(block)

    # Along x the blocks' x extents face each other, along y their y extents.
    axis = 0 if direction in ("front", "back") else 1
    distance = reference_size[axis] / 2 + gap + block_size[axis] / 2

    place_point = get_point_at_distance_and_rotation_from_point(
        reference_pose.position, reference_pose.rotation, distance, directions[direction]
    )
    place_pose = Pose(Point3D(place_point.x, place_point.y, block_pose.position.z), reference_pose.rotation)
    put_first_on_second(block_pose, place_pose)
)py";

TEST(CompatSkills, MoveBlockNextToReferenceLeavesTheAskedGapInTheReferenceFrame) {
  format::Scene s;
  s.objects = {box("reference", "green", 0.50, 0.00, {0.06, 0.04, 0.04}, about_z(30)),
               box("red_block", "red", 0.35, -0.30, {0.04, 0.04, 0.04}),
               box("blue_block", "blue", 0.65, -0.30, {0.04, 0.04, 0.04}, about_z(-15))};
  auto r = run_code(R"py(objects = get_objects()
reference = [o for o in objects if o.color == "green"][0]
red = [o for o in objects if o.color == "red"][0]
blue = [o for o in objects if o.color == "blue"][0]
move_block_next_to_reference(red, reference, "front", 0.03)
move_block_next_to_reference(blue, reference, "right", 0.03)
say("done")
)py",
                    s, with_skills({skill("move_block_next_to_reference", k_move_block_next_to_reference)}));
  ASSERT_FALSE(r.error) << describe(r);
  EXPECT_EQ(r.messages, std::vector<std::string>{"done"});
  const auto& ref = find(r.final_scene, "reference");
  EXPECT_NEAR(ref.position[0], 0.50, 1e-3);
  EXPECT_LT(angle_diff_deg(yaw_deg(ref), 30, 180), 0.5);
  // Red in front (+x of the reference): gap between faces = offset - 0.06/2 - 0.04/2.
  const auto& red = find(r.final_scene, "red_block");
  sim::Vec3 d = in_frame_of(ref, red);
  EXPECT_NEAR(d.x - 0.03 - 0.02, 0.03, 0.002) << "red at " << d.x << ", " << d.y;
  EXPECT_NEAR(d.y, 0.0, 0.002);
  EXPECT_NEAR(red.position[2], 0.019, 0.0015);
  EXPECT_LT(angle_diff_deg(yaw_deg(red), yaw_deg(ref), 90), 1.0);
  // Blue to the right (+y of the reference): gap = offset - 0.04/2 - 0.04/2.
  const auto& blue = find(r.final_scene, "blue_block");
  d = in_frame_of(ref, blue);
  EXPECT_NEAR(d.y - 0.02 - 0.02, 0.03, 0.002) << "blue at " << d.x << ", " << d.y;
  EXPECT_NEAR(d.x, 0.0, 0.002);
  EXPECT_LT(angle_diff_deg(yaw_deg(blue), yaw_deg(ref), 90), 1.0);
}

TEST(CompatSkills, UnknownDirectionIsReportedInTheSkillFile) {
  auto r = run_code(R"py(red, blue = get_objects()
move_block_next_to_reference(red, blue, "above", 0.01)
)py",
                    two_blocks(), with_skills({skill("move_block_next_to_reference", k_move_block_next_to_reference)}));
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->type, "ValueError");
  EXPECT_EQ(r.error->file, "skills/move_block_next_to_reference.py");
  EXPECT_NE(r.error->message.find("'above'"), std::string::npos) << r.error->message;
  EXPECT_NEAR(find(r.final_scene, "red_block").position[0], 0.40, 1e-4);
}

// A cap_options memory lays blocks out in the shape of a letter: it rasterises the letter with PIL
// into a small bitmap and puts one block on each inked cell.
TEST(CompatSkills, LetterLayoutRasterisedWithPil) {
  format::Scene s;
  for (int i = 0; i < 5; ++i)
    s.objects.push_back(box("b" + std::to_string(i), "", 0.30 + 0.1 * i, 0.35, {0.04, 0.04, 0.04}));
  auto cells = skill("letter_cells", R"py(from PIL import Image, ImageDraw, ImageFont
import numpy as np


def letter_cells(letter, grid_size):
    """Rasterises a letter into a grid_size x grid_size bitmap and returns the inked cells.

    Args:
        letter (str): a single character.
        grid_size (int): the number of rows and columns of the grid.

    Returns:
        list[tuple[int, int]]: (row, column) of every inked cell, row 0 at the top of the letter.
    """
    font = ImageFont.load_default()
    image = Image.new("L", (32, 32), 0)
    draw = ImageDraw.Draw(image)
    draw.text((4, 4), letter, fill=255, font=font)
    ink = image.getbbox()
    if ink is None:
        return []
    glyph = image.crop(ink).resize((grid_size, grid_size), Image.NEAREST)
    bitmap = np.array(glyph) > 127
    return [(int(r), int(c)) for r, c in np.argwhere(bitmap)]
)py");
  auto layout = skill("build_letter", R"py(from utils.core_types import *
from utils.core_primitives import *


def build_letter(letter, blocks, origin, spacing):
    """Lays blocks out in the shape of a letter, seen from the front of the table.

    Args:
        letter (str): the letter to build.
        blocks (list[TaskObject]): the blocks to use, at least as many as the letter's cells.
        origin (Point3D): where the letter's top left cell goes.
        spacing (float): distance between the centres of neighbouring cells, in metres.

    Returns:
        list[tuple[int, int]]: the cells that were filled.
    """
    cells = letter_cells(letter, 3)
    if len(cells) > len(blocks):
        raise ValueError(f"the letter {letter} needs {len(cells)} blocks, got {len(blocks)}")
    for (row, col), block in zip(cells, blocks):
        # Row 0 is the top of the letter: the back of the table (small x); columns go left to right.
        target = origin.translate(Point3D(row * spacing, col * spacing, 0))
        put_first_on_second(get_object_pose(block), Pose(target, Rotation.identity()))
    return cells
)py");
  auto r = run_code(R"py(cells = build_letter("L", get_objects(), Point3D(0.40, -0.06, 0.02), 0.06)
say(";".join(f"{r},{c}" for r, c in cells))
)py",
                    s, with_skills({cells, layout}, 90));
  ASSERT_FALSE(r.error) << describe(r);
  EXPECT_EQ(r.skills, (std::vector<std::string>{"letter_cells", "build_letter"}));
  ASSERT_EQ(r.messages, std::vector<std::string>{"0,0;1,0;2,0;2,1;2,2"});  // an L in a 3x3 grid
  const int cell[5][2] = {{0, 0}, {1, 0}, {2, 0}, {2, 1}, {2, 2}};
  for (int i = 0; i < 5; ++i) {
    const auto& b = find(r.final_scene, "b" + std::to_string(i));
    EXPECT_NEAR(b.position[0], 0.40 + 0.06 * cell[i][0], 0.002) << b.id;
    EXPECT_NEAR(b.position[1], -0.06 + 0.06 * cell[i][1], 0.002) << b.id;
    EXPECT_NEAR(b.position[2], 0.019, 0.0015) << b.id;
  }
}

TEST(CompatSkills, TransitiveSkillDependenciesAreLoadedAmongUnrelatedSkills) {
  format::Scene s;
  s.objects = {box("base", "red", 0.50, 0.10, {0.04, 0.04, 0.04}),
               box("middle", "green", 0.40, -0.20, {0.04, 0.04, 0.04}),
               box("top", "blue", 0.65, -0.10, {0.04, 0.04, 0.04})};
  auto top_pose = skill("top_pose_of", R"py(from utils.core_types import *
from utils.core_primitives import *


def top_pose_of(obj):
    """The pose of the centre of an object's top face, with the object's yaw."""
    pose = get_object_pose(obj)
    height = get_object_size(obj)[2]
    return Pose(pose.position.translate(Point3D(0, 0, height / 2)), pose.rotation)
)py");
  auto place_on_top = skill("place_on_top", R"py(from utils.core_types import *
from utils.core_primitives import *


def place_on_top(upper, lower):
    """Puts the object `upper` on top of the object `lower`."""
    put_first_on_second(get_object_pose(upper), top_pose_of(lower))
)py");
  auto stack = skill("stack_blocks", R"py(def stack_blocks(blocks):
    """Stacks the blocks into a tower, the first one at the bottom.

    Args:
        blocks (list[TaskObject]): the blocks, bottom first.
    """
    for lower, upper in zip(blocks, blocks[1:]):
        place_on_top(upper, lower)
)py");
  auto decoy = [](const std::string& name) {
    return skill(name, "def " + name + "(blocks):\n    \"\"\"Not called by the task.\"\"\"\n    return None\n\n" +
                           "raise RuntimeError('the unrelated skill " + name + " was loaded')\n");
  };
  auto r = run_code(R"py(blocks = get_objects()
stack_blocks(blocks)
say("not calling sort_blocks_by_color: " + str(len(blocks)))
)py",
                    s,
                    with_skills({decoy("sort_blocks_by_color"), stack, decoy("line_up_blocks"), top_pose,
                                 decoy("describe_scene"), place_on_top}));
  ASSERT_FALSE(r.error) << describe(r);
  EXPECT_EQ(r.skills, (std::vector<std::string>{"top_pose_of", "place_on_top", "stack_blocks"}));
  EXPECT_EQ(r.messages, std::vector<std::string>{"not calling sort_blocks_by_color: 3"});
  const double z[3] = {0.019, 0.059, 0.099};
  const char* ids[3] = {"base", "middle", "top"};
  for (int i = 0; i < 3; ++i) {
    const auto& b = find(r.final_scene, ids[i]);
    EXPECT_NEAR(b.position[0], 0.50, 0.003) << b.id;
    EXPECT_NEAR(b.position[1], 0.10, 0.003) << b.id;
    EXPECT_NEAR(b.position[2], z[i], 0.002) << b.id;
  }
}

}  // namespace
}  // namespace skl::testing
