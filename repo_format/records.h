// The records of a skl repository (SPEC §4, repo_format/FORMAT.md): plain data, canonical JSON.
// Every reader validates and names the JSON path of a bad field; every writer is canonical.
#pragma once

#include <array>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "repo_format/json_io.h"
#include "repo_format/result.h"

namespace skl::format {

inline constexpr int k_skill_format = 1;
inline constexpr int k_task_format = 1;
inline constexpr int k_scene_format = 1;
inline constexpr int k_config_format = 1;

// ---- names and ids -------------------------------------------------------------------------

// A skill name is a Python identifier (ASCII), not a keyword, at most 100 characters.
Status check_skill_name(std::string_view name);
// A scene name: letters, digits, '_', '-', '.', not starting with '.' or '-', at most 100.
Status check_scene_name(std::string_view name);
// Stable ids: "sk-" / "tk-" followed by 16 lowercase hex digits from the kernel's random source.
std::string new_skill_id();
std::string new_task_id();
bool is_skill_id(std::string_view s);
bool is_task_id(std::string_view s);

// Paths inside the tree.
std::string skill_source_path(std::string_view name);  // skills/<name>.py
std::string skill_meta_path(std::string_view name);    // skills/<name>.json
std::string task_path(std::string_view id);            // tasks/<id>.json
std::string scene_path(std::string_view name);         // scenes/<name>.json
inline constexpr const char* k_config_path = "skl.json";

// ---- skills/<name>.json ---------------------------------------------------------------------

enum class SkillStatus { proposed, implemented, accepted };
std::string_view to_string(SkillStatus s);

struct SkillMeta {
  std::string id;
  std::string name;
  SkillStatus status = SkillStatus::proposed;
  std::string created;      // RFC 3339 UTC, when it was proposed
  std::string description;  // one line, may be empty
};
Json to_json(const SkillMeta& m);
Result<SkillMeta> skill_meta_from_json(const Json& j, std::string_view source);

// ---- scenes ---------------------------------------------------------------------------------

struct SceneObject {
  std::string id;
  std::string type;                             // block | cylinder | zone
  std::string color;                            // empty = none recorded
  std::array<double, 3> size{};                 // m, in the object frame
  std::array<double, 3> position{};             // m, p_WoOo_W (centre)
  std::array<double, 4> quaternion{0, 0, 0, 1};  // x y z w (scipy order), R_WO
  std::optional<double> mass;                   // kg
  std::optional<double> friction;
  // Principal moments of inertia about the centre, in the object frame (kg m^2); none: those of
  // a uniform solid of its mass and shape. Imported scenes keep their simulator's values here.
  std::optional<std::array<double, 3>> inertia;
  std::string category = "rigid";  // rigid | fixed
};

struct Scene {
  std::string name;  // empty for a scene embedded in a task
  std::vector<SceneObject> objects;
};
Json to_json(const Scene& s);
Scene scene_from_json_at(const Json& j, const std::string& path);  // throws PathError
Result<Scene> scene_from_json(const Json& j, std::string_view source);

// ---- tasks/<id>.json ------------------------------------------------------------------------

struct Task {
  std::string id;
  std::string skill_id;
  std::string instruction;
  Scene scene;
  std::string code;
  std::optional<Scene> final_scene;
  std::vector<std::string> checks;
  std::map<std::string, long long> seeds;
  std::map<std::string, std::string> provenance;
  std::string created;
  // Why the recorded data cannot be trusted (an imported example with a stale initial scene, a
  // truncated or missing final scene, a call of a skill defined nowhere): `skl test` shows the
  // task as KNOWN-BAD and the accept gate does not count it. Empty: none.
  std::string known_bad;
};
Json to_json(const Task& t);
Result<Task> task_from_json(const Json& j, std::string_view source);

// ---- skl.json -------------------------------------------------------------------------------

struct RepoConfig {
  std::string primitive_api = "cap_options-1";
  std::string simulator = "simbody";
  double tolerance_xy_mm = 10;
  double tolerance_z_mm = 5;
  double tolerance_yaw_deg = 5;
};
Json to_json(const RepoConfig& c);
Result<RepoConfig> config_from_json(const Json& j, std::string_view source);

// Parses text and validates it as the record the path says it is (skills/*.json, tasks/*.json,
// scenes/*.json, skl.json). Used by fsck and by pull/merge before they move a branch.
Status validate_record(std::string_view path, std::string_view text);

}  // namespace skl::format
