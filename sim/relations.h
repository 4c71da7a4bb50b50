// Relations between the objects of a scene ("red block on blue block", "blue block in zone
// 'zone_1'", "red block next to green cube (12 mm)"), for `skl scene show` and for the account of
// a rollout (the relations it made and broke). Plain data in and out; geometry only, no physics.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "repo_format/records.h"

namespace skl::sim {

// The region an object covers seen from above, and its height range.
struct Footprint {
  std::vector<std::array<double, 2>> polygon;  // (n x 2) x y in W, m; convex, counter-clockwise
  double bottom = 0, top = 0;                  // lowest and highest z of the object in W, m
};

// The footprint of a box (block, zone) or cylinder at its pose; a tilted object's footprint is
// the convex hull of its shadow.
Footprint footprint_of(const format::SceneObject& o);
// Distance between two footprints in the xy plane, m; 0 when they touch or overlap.
double footprint_gap(const Footprint& a, const Footprint& b);
// Whether two footprints overlap by more than `depth` m (along the axis that separates them best).
bool footprints_overlap(const Footprint& a, const Footprint& b, double depth = 0);
// Whether the point (x, y) in W lies inside (or on the border of) the footprint.
bool footprint_contains(const Footprint& f, double x, double y);

// Tolerances of the relations (m).
inline constexpr double k_rest_tolerance = 0.005;  // a's bottom this close to b's top: resting
inline constexpr double k_next_to_gap = 0.02;      // side by side: footprints at most this far apart

struct Relation {
  std::string kind;  // "on", "in", "next_to"
  std::string a, b;  // object ids; for next_to, a comes before b in the scene
  double distance = 0;  // next_to: the gap between the footprints, m; otherwise 0
  friend bool operator==(const Relation&, const Relation&) = default;
};

// The relations that hold in the scene:
//   on       a rests on b: a's bottom within 5 mm of b's top, their footprints overlapping by
//            more than 1 mm, a's centre above b's (b is not a zone)
//   in       a's centre is inside zone b's footprint and a rests on the table or the zone, or on
//            an object that is in b
//   next_to  a and b side by side: bottoms within 5 mm of each other, footprints at most 2 cm
//            apart, neither on the other; distance = the gap
// Zones are only ever the b of "in". Order: all "on", then "in", then "next_to"; within a kind by
// the scene order of a, then of b.
std::vector<Relation> relations_of(const format::Scene& scene);

// How an object is named in sentences: colour and noun ("red block", "green cube", "beam"); the
// id is added when the object has no colour or shares colour and noun with another object of
// the scene ("blue block 'blue_block_2'", "zone 'zone_1'"). The noun is cube or beam when the
// id says so (as scene specs make them), else the object's type.
std::string object_label(const format::SceneObject& o, const format::Scene& scene);

// One relation as a phrase: "red block on blue block", "blue block in zone 'zone_1'",
// "red block next to green cube (12 mm)". Unknown ids are printed as quoted ids.
std::string describe(const Relation& r, const format::Scene& scene);

}  // namespace skl::sim
