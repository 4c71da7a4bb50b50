// A rollout for 3D playback in a browser (skl serve, web/): the trajectory resampled as the GIF is
// (sim/pictures.h), as the shapes the pictures draw (sim/render.h) and their poses per frame. The
// page only places the shapes it is given; what the arm's links are and where the objects go is
// computed here, once.
#pragma once

#include "repo_format/json_io.h"
#include "repo_format/records.h"
#include "sim/pictures.h"
#include "sim/world.h"

namespace skl::sim {

// {"format": "skl-playback", "version": 1, "fps", "duration",
//  "shapes": [{"kind": "box"|"zone"|"cylinder"|"link", "size": [x, y, z] | "radius", "height",
//              "color": "#rrggbb", "id": the object's (links: "")}],
//  "frames": [{"t", "poses": [[x, y, z, qx, qy, qz, qw] per box, zone and cylinder],
//              "links": [[ax, ay, az, bx, by, bz] per link], "held": object id or "", "suction"}]}
// Positions in metres in W (z up), quaternions x, y, z, w. Empty frames without a trajectory.
format::Json playback_json(const format::Scene& scene, const Trajectory& trajectory, double fps = 12.5, int max_frames = 400);

}  // namespace skl::sim
