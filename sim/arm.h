// The robot: a 6-DOF arm with the UR5's kinematic structure and a suction cup at the tool tip.
// Kinematics only (the arm is position-controlled: it is never pushed back by the objects it
// touches, but it pushes them); its links are capsules for pictures and for the contact model.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "repo_format/result.h"
#include "sim/math.h"
#include "sim/render.h"

namespace skl::sim {

using Joints = std::array<double, 6>;  // rad: shoulder pan, shoulder lift, elbow, wrist 1, 2, 3

struct ArmParams {
  // Denavit-Hartenberg parameters (m, rad), the UR5's scaled by `scale` (see sim/NOTATION.md).
  std::array<double, 6> d{}, a{}, alpha{};
  double tool_length = 0;  // flange to the suction cup's tip, m
  Joints lower{}, upper{};  // joint limits, rad
  double max_joint_speed = 0;  // rad/s, for timing joint-space moves
  double max_tool_speed = 0;   // m/s, for timing straight-line moves
  double link_radius = 0;      // m, capsules of the links
};
const ArmParams& arm_params();

// A pose the arm starts in: the cup pointing down above the workspace middle, clear of the table.
Joints home_joints();

// X_WG: pose of the suction cup's tip G in W. Identity rotation = the cup pointing straight down
// (cap_options' convention): the cup approaches along -z_G.
Pose forward_kinematics(const Joints& q);

// Joint configuration reaching X_WG, the solution nearest `seed` (joint-space distance). An
// unreachable pose or one outside the joint limits is ErrorKind::failed with a message naming the
// target, e.g. "target (0.90, 0.60, 0.05) is out of reach (1.02 m from the shoulder, reach 0.98 m)".
Result<Joints> inverse_kinematics(const Pose& X_WG, const Joints& seed);

// The links as capsules in W (base column, upper arm, forearm, wrist, cup), for pictures and
// for the contact model (sim/contact.h), where they push what they meet.
std::vector<RenderCapsule> arm_capsules(const Joints& q);
// The same links as the contact model sees them (sim/world.cpp, bench/sim's recordings): the
// cup touches objects on purpose with its tip, so its capsule stops one radius and a millimetre
// short of it.
std::vector<RenderCapsule> arm_contact_capsules(const Joints& q);

}  // namespace skl::sim
