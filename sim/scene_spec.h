// Compact scene specs: "4 blue blocks, 1 red block, 2 small green cubes, 1 zone, 1 beam" becomes a
// scene with those objects placed at random, without overlap, on the table (SPEC §5). Plain data
// in, plain data out; the same spec and seed give the same scene, bit for bit.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "repo_format/records.h"
#include "repo_format/result.h"

namespace skl::sim {

// The scene a spec describes, its objects placed from `seed` (the scene has no name).
//
// Grammar: items separated by commas and/or "and"; an item is
//   [COUNT] [SIZE] [COLOUR] NOUN
// COUNT: digits, one … twelve, "a" or "an" (omitted = 1); SIZE: tiny, small, medium, big, large;
// COLOUR: a name of color_names() ("grey" = gray; omitted = none); NOUN, singular or plural:
// block, cube, cylinder, zone, beam. Size and colour may come in either order.
//
// Objects (sizes are full extents in m, then scaled: tiny ×0.5, small ×0.75, big/large ×1.25):
//   block, cube  0.04 cube, type "block", mass 0.1 kg (the same box: "cube" only names it)
//   beam         0.13 × 0.06 × 0.06, type "block", mass 0.15 kg, long side along its x
//   cylinder     diameter 0.04, height 0.04 (size (d, d, h)), mass 0.1 kg
//   zone         0.12 square (tiny 0.06, small 0.08, big 0.16), 0.001 thick, category "fixed",
//                no mass; centre z = -0.0005, so it lies on the table top (z = -0.001)
// Mass does not scale with size. Solid objects rest on the table: centre z = h/2 - 0.001.
//
// Ids: "<colour>_<noun>_<n>", or "<noun>_<n>" without a colour, n counting from 1 per
// (colour, noun) in spec order: "blue_block_1", "small green cubes" → "green_cube_1", "zone_1".
//
// Placement: inside the workspace x ∈ [0.25, 0.75], y ∈ [-0.5, 0.5] with a 3 cm margin to its
// border; zones first (not overlapping each other), then the other objects, the largest first,
// neither overlapping a zone nor each other, footprints at least 1 cm apart. Yaw: blocks and cubes
// [0°, 90°), beams [0°, 180°), cylinders and zones 0. Positions are rounded to 0.1 mm and yaws to
// 0.1°.
//
// Errors: ErrorKind::invalid for a spec that does not read (an unknown word, with a suggestion
// when one is close; no object type; a count of 0; more than 60 objects), naming the item;
// ErrorKind::failed when the objects do not fit in the workspace.
Result<format::Scene> scene_from_spec(std::string_view spec, std::uint64_t seed);

// Whether a text that scene_from_spec refuses was meant as a spec (so its error is the answer)
// rather than as words describing a scene: every item (split at commas and "and", as specs are)
// starts with a count in digits and has at most four words ("4 blu blocks", "2 small red blokcs").
// "a red block in the middle and a blue one to its left" is not.
bool looks_like_spec(std::string_view text);

// The vocabulary of specs, for --help texts and man pages (several lines, final newline).
std::string spec_help();

}  // namespace skl::sim
