// The account of a rollout in words and numbers: which objects moved (from → to), which
// relations it made and broke (SPEC §8 "what a turn shows"). Plain data; `skl exec` prints it and
// the teaching loop will show it.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "repo_format/records.h"
#include "sim/relations.h"

namespace skl::sim {

struct Move {
  std::string id;
  std::array<double, 3> from{}, to{};  // centres in W, m
  double distance = 0;                 // |to - from|, m
  double yaw_change_deg = 0;           // (-180, 180]
  double tilt_deg = 0;                 // angle between the body's z axis before and after, [0, 180]
  bool collateral = false;             // moved without ever being grasped (pushed or knocked over)
};

struct Account {
  std::vector<Move> moved;  // objects whose centre moved more than 1 mm or turned more than 1°
  std::vector<Relation> made, broken;
};

// Compares two scenes with the same objects (the initial and final scene of a rollout). When
// `grasped` is given (the objects the gripper held), the others that moved are collateral.
Account account_of(const format::Scene& before, const format::Scene& after, const std::vector<std::string>* grasped = nullptr);

// How one object moved between two records of it (collateral when `collateral`); nullopt when it
// moved less than 1 mm and turned and tilted less than 1 degree.
std::optional<Move> move_of(const format::SceneObject& before, const format::SceneObject& after, bool collateral);

// Collateral in words: "knocked over green_block_1: moved 210 mm, tilted 80°" (tilted by more
// than 30°) or "pushed blue_block_2 35 mm".
std::string collateral_text(const Move& m);

// Text lines: "moved red block (red_block_1) from (0.400, -0.200, 0.019) to (0.600, 0.200, 0.059), 447 mm",
// collateral as collateral_text says,
// "made: red block on blue block", "broke: red block next to green cube (12 mm)".
std::vector<std::string> account_lines(const Account& a, const format::Scene& before, const format::Scene& after);

}  // namespace skl::sim
