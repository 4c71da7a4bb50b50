#include "repo_format/records.h"

#include <cstdio>
#include <fstream>
#include <random>

namespace skl::format {
namespace {

// Python 3.11 keywords (keyword.kwlist) plus the soft keywords that cannot name a def.
constexpr std::string_view k_python_keywords[] = {
    "False", "None",   "True",    "and",      "as",       "assert", "async", "await",
    "break", "class",  "continue", "def",     "del",      "elif",   "else",  "except",
    "finally", "for",  "from",    "global",   "if",       "import", "in",    "is",
    "lambda", "nonlocal", "not",  "or",       "pass",     "raise",  "return", "try",
    "while", "with",   "yield"};

bool ident_start(char c) { return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_'; }
bool ident_char(char c) { return ident_start(c) || (c >= '0' && c <= '9'); }

std::string random_hex(size_t n_bytes) {
  // Ids are not part of any simulation, so the kernel's randomness is right here.
  std::random_device rd;
  std::string out;
  static const char* hex = "0123456789abcdef";
  for (size_t i = 0; i < n_bytes; ++i) {
    unsigned v = rd() & 0xff;
    out.push_back(hex[v >> 4]);
    out.push_back(hex[v & 15]);
  }
  return out;
}

bool is_prefixed_hex(std::string_view s, std::string_view prefix) {
  if (s.size() != prefix.size() + 16 || s.substr(0, prefix.size()) != prefix) return false;
  for (char c : s.substr(prefix.size()))
    if (!((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'))) return false;
  return true;
}

template <typename T, typename F>
Result<T> guarded(std::string_view source, F&& f) {
  try {
    return f();
  } catch (const PathError& e) {
    return Error::invalid(std::string(source) + ": " + e.path + ": " + e.message);
  } catch (const Json::exception& e) {
    return Error::invalid(std::string(source) + ": " + e.what());
  }
}

std::array<double, 3> vec3_at(const Json& j, const std::string& path, bool positive) {
  if (!j.is_array()) fail_at(path, "expected an array of 3 numbers, got " + type_name(j));
  if (j.size() != 3) fail_at(path, "expected 3 numbers, got " + std::to_string(j.size()));
  std::array<double, 3> v{};
  for (size_t i = 0; i < 3; ++i) {
    std::string p = path + "[" + std::to_string(i) + "]";
    if (!j[i].is_number()) fail_at(p, "expected a number, got " + type_name(j[i]));
    v[i] = j[i].get<double>();
    if (positive && !(v[i] > 0)) fail_at(p, "must be greater than 0");
  }
  return v;
}

Json scene_object_to_json(const SceneObject& o) {
  Json j = {{"id", o.id},
            {"type", o.type},
            {"color", o.color.empty() ? Json(nullptr) : Json(o.color)},
            {"size", o.size},
            {"position", o.position},
            {"quaternion", o.quaternion},
            {"category", o.category}};
  if (o.mass) j["mass"] = *o.mass;
  if (o.friction) j["friction"] = *o.friction;
  if (o.inertia) j["inertia"] = *o.inertia;
  return j;
}

SceneObject scene_object_from_json(const Json& j, const std::string& path) {
  Fields f(j, path);
  f.only({"id", "type", "color", "size", "position", "quaternion", "category", "mass", "friction", "inertia"});
  SceneObject o;
  o.id = f.str("id");
  if (o.id.empty()) fail_at(f.sub("id"), "must not be empty");
  o.type = f.str("type");
  if (o.type != "block" && o.type != "cylinder" && o.type != "zone")
    fail_at(f.sub("type"), "expected block, cylinder or zone, got '" + o.type + "'");
  o.color = f.opt_str("color");
  o.size = vec3_at(f.raw("size"), f.sub("size"), true);
  o.position = vec3_at(f.raw("position"), f.sub("position"), false);
  if (f.has("quaternion")) {
    const Json& q = f.array("quaternion");
    if (q.size() != 4) fail_at(f.sub("quaternion"), "expected 4 numbers (x y z w), got " + std::to_string(q.size()));
    double norm2 = 0;
    for (size_t i = 0; i < 4; ++i) {
      std::string p = f.sub("quaternion") + "[" + std::to_string(i) + "]";
      if (!q[i].is_number()) fail_at(p, "expected a number, got " + type_name(q[i]));
      o.quaternion[i] = q[i].get<double>();
      norm2 += o.quaternion[i] * o.quaternion[i];
    }
    if (norm2 < 0.98 || norm2 > 1.02) fail_at(f.sub("quaternion"), "is not a unit quaternion");
  }
  o.category = f.opt_str("category", "rigid");
  if (o.category != "rigid" && o.category != "fixed")
    fail_at(f.sub("category"), "expected rigid or fixed, got '" + o.category + "'");
  if (f.has("mass")) {
    o.mass = f.num("mass");
    if (!(*o.mass > 0)) fail_at(f.sub("mass"), "must be greater than 0");
  }
  if (f.has("friction")) {
    o.friction = f.num("friction");
    if (!(*o.friction >= 0)) fail_at(f.sub("friction"), "must not be negative");
  }
  if (f.has("inertia")) {
    if (o.type == "zone") fail_at(f.sub("inertia"), "a zone is not simulated: it has no inertia");
    const auto moments = vec3_at(f.raw("inertia"), f.sub("inertia"), true);
    for (size_t i = 0; i < 3; ++i)
      if (!(moments[i] <= 1e6)) fail_at(f.sub("inertia") + "[" + std::to_string(i) + "]", "must be at most 1e6 kg m^2");
    // A rigid body's principal moments obey the triangle inequality (each at most the sum of the
    // other two); a record that breaks it describes no body.
    for (size_t i = 0; i < 3; ++i)
      if (moments[i] > (moments[(i + 1) % 3] + moments[(i + 2) % 3]) * (1 + 1e-9))
        fail_at(f.sub("inertia"), "is no rigid body's: each moment must be at most the sum of the other two");
    o.inertia = moments;
  }
  return o;
}

}  // namespace

// ---- names and ids -------------------------------------------------------------------------

Status check_skill_name(std::string_view name) {
  std::string q = "'" + std::string(name) + "'";
  if (name.empty())
    return Error::invalid("a skill name must not be empty", "a skill name is a Python identifier, such as move_block_next_to");
  if (name.size() > 100)
    return Error::invalid("skill name " + q + " is longer than 100 characters", "choose a shorter name");
  if (!ident_start(name[0]))
    return Error::invalid("invalid skill name " + q + ": it must start with a letter or '_'",
                          "a skill name is a Python identifier, such as move_block_next_to");
  for (char c : name)
    if (!ident_char(c))
      return Error::invalid("invalid skill name " + q + ": character '" + std::string(1, c) + "' is not allowed",
                            "a skill name is a Python identifier: letters, digits and '_'");
  for (auto kw : k_python_keywords)
    if (name == kw)
      return Error::invalid("invalid skill name " + q + ": it is a Python keyword",
                            "a keyword cannot name a function; add a word, such as " + std::string(name) + "_block");
  return ok();
}

Status check_scene_name(std::string_view name) {
  std::string q = "'" + std::string(name) + "'";
  if (name.empty()) return Error::invalid("a scene name must not be empty");
  if (name.size() > 100) return Error::invalid("scene name " + q + " is longer than 100 characters");
  if (name[0] == '.' || name[0] == '-') return Error::invalid("invalid scene name " + q + ": it must not start with '.' or '-'");
  for (char c : name)
    if (!(ident_char(c) || c == '-' || c == '.'))
      return Error::invalid("invalid scene name " + q + ": character '" + std::string(1, c) + "' is not allowed");
  return ok();
}

std::string new_skill_id() { return "sk-" + random_hex(8); }
std::string new_task_id() { return "tk-" + random_hex(8); }
bool is_skill_id(std::string_view s) { return is_prefixed_hex(s, "sk-"); }
bool is_task_id(std::string_view s) { return is_prefixed_hex(s, "tk-"); }

std::string skill_source_path(std::string_view name) { return "skills/" + std::string(name) + ".py"; }
std::string skill_meta_path(std::string_view name) { return "skills/" + std::string(name) + ".json"; }
std::string task_path(std::string_view id) { return "tasks/" + std::string(id) + ".json"; }
std::string scene_path(std::string_view name) { return "scenes/" + std::string(name) + ".json"; }

// ---- skills ---------------------------------------------------------------------------------

std::string_view to_string(SkillStatus s) {
  switch (s) {
    case SkillStatus::proposed: return "proposed";
    case SkillStatus::implemented: return "implemented";
    case SkillStatus::accepted: return "accepted";
  }
  return "proposed";
}

Json to_json(const SkillMeta& m) {
  return {{"format_version", k_skill_format}, {"id", m.id},           {"name", m.name},
          {"status", to_string(m.status)},     {"created", m.created}, {"description", m.description}};
}

Result<SkillMeta> skill_meta_from_json(const Json& j, std::string_view source) {
  return guarded<SkillMeta>(source, [&] {
    Fields f(j, "$");
    f.only({"format_version", "id", "name", "status", "created", "description"});
    check_format_version(f, k_skill_format, "skill record");
    SkillMeta m;
    m.id = f.str("id");
    if (!is_skill_id(m.id)) fail_at("$.id", "expected 'sk-' and 16 hex digits, got '" + m.id + "'");
    m.name = f.str("name");
    if (auto st = check_skill_name(m.name); !st) fail_at("$.name", st.error().message);
    std::string status = f.str("status");
    if (status == "proposed") m.status = SkillStatus::proposed;
    else if (status == "implemented") m.status = SkillStatus::implemented;
    else if (status == "accepted") m.status = SkillStatus::accepted;
    else fail_at("$.status", "expected proposed, implemented or accepted, got '" + status + "'");
    m.created = f.str("created");
    m.description = f.opt_str("description");
    return m;
  });
}

// ---- scenes ---------------------------------------------------------------------------------

Json to_json(const Scene& s) {
  Json objects = Json::array();
  for (const auto& o : s.objects) objects.push_back(scene_object_to_json(o));
  Json j = {{"format_version", k_scene_format}, {"objects", objects}};
  if (!s.name.empty()) j["name"] = s.name;
  return j;
}

Scene scene_from_json_at(const Json& j, const std::string& path) {
  Fields f(j, path);
  f.only({"format_version", "name", "objects"});
  check_format_version(f, k_scene_format, "scene");
  Scene s;
  s.name = f.opt_str("name");
  if (!s.name.empty())
    if (auto st = check_scene_name(s.name); !st) fail_at(f.sub("name"), st.error().message);
  const Json& objects = f.array("objects");
  for (size_t i = 0; i < objects.size(); ++i) {
    std::string p = f.sub("objects") + "[" + std::to_string(i) + "]";
    s.objects.push_back(scene_object_from_json(objects[i], p));
    for (size_t k = 0; k + 1 < s.objects.size(); ++k)
      if (s.objects[k].id == s.objects.back().id) fail_at(p + ".id", "duplicate object id '" + s.objects.back().id + "'");
  }
  return s;
}

Result<Scene> scene_from_json(const Json& j, std::string_view source) {
  return guarded<Scene>(source, [&] { return scene_from_json_at(j, "$"); });
}

// ---- tasks ----------------------------------------------------------------------------------

static Json to_json_fields(const Task& t);

Json to_json(const Task& t) {
  Json j = to_json_fields(t);
  if (!t.known_bad.empty()) j["known_bad"] = t.known_bad;
  return j;
}

static Json to_json_fields(const Task& t) {
  return {{"format_version", k_task_format},
          {"id", t.id},
          {"skill", t.skill_id},
          {"instruction", t.instruction},
          {"scene", to_json(t.scene)},
          {"code", t.code},
          {"final_scene", t.final_scene ? to_json(*t.final_scene) : Json(nullptr)},
          {"checks", t.checks},
          {"seeds", t.seeds},
          {"provenance", t.provenance},
          {"created", t.created}};
}

Result<Task> task_from_json(const Json& j, std::string_view source) {
  return guarded<Task>(source, [&] {
    Fields f(j, "$");
    f.only({"format_version", "id", "skill", "instruction", "scene", "code", "final_scene", "checks", "seeds",
            "provenance", "created", "known_bad"});
    check_format_version(f, k_task_format, "task record");
    Task t;
    t.id = f.str("id");
    if (!is_task_id(t.id)) fail_at("$.id", "expected 'tk-' and 16 hex digits, got '" + t.id + "'");
    t.skill_id = f.str("skill");
    if (!is_skill_id(t.skill_id)) fail_at("$.skill", "expected a skill id ('sk-' and 16 hex digits), got '" + t.skill_id + "'");
    t.instruction = f.str("instruction");
    if (t.instruction.empty()) fail_at("$.instruction", "must not be empty");
    t.scene = scene_from_json_at(f.raw("scene"), "$.scene");
    t.code = f.str("code");
    if (f.has("final_scene") && !f.raw("final_scene").is_null())
      t.final_scene = scene_from_json_at(f.raw("final_scene"), "$.final_scene");
    if (f.has("checks")) {
      const Json& checks = f.array("checks");
      for (size_t i = 0; i < checks.size(); ++i) {
        if (!checks[i].is_string())
          fail_at("$.checks[" + std::to_string(i) + "]", "expected a string, got " + type_name(checks[i]));
        t.checks.push_back(checks[i].get<std::string>());
      }
    }
    if (f.has("seeds")) {
      Fields seeds = f.object("seeds");
      for (const auto& [k, v] : f.raw("seeds").items()) {
        (void)v;
        t.seeds[k] = seeds.integer(k.c_str());
      }
    }
    if (f.has("provenance")) {
      Fields prov = f.object("provenance");
      for (const auto& [k, v] : f.raw("provenance").items()) {
        (void)v;
        t.provenance[k] = prov.str(k.c_str());
      }
    }
    t.created = f.opt_str("created");
    t.known_bad = f.opt_str("known_bad");
    if (f.has("known_bad") && t.known_bad.empty()) fail_at("$.known_bad", "must not be empty when present");
    if (t.known_bad.find('\n') != std::string::npos) fail_at("$.known_bad", "must be one line");
    return t;
  });
}

// ---- skl.json -------------------------------------------------------------------------------

Json to_json(const RepoConfig& c) {
  return {{"format_version", k_config_format},
          {"primitive_api", c.primitive_api},
          {"simulator", {{"engine", c.simulator}}},
          {"tolerances", {{"xy_mm", c.tolerance_xy_mm}, {"z_mm", c.tolerance_z_mm}, {"yaw_deg", c.tolerance_yaw_deg}}}};
}

Result<RepoConfig> config_from_json(const Json& j, std::string_view source) {
  return guarded<RepoConfig>(source, [&] {
    Fields f(j, "$");
    f.only({"format_version", "primitive_api", "simulator", "tolerances"});
    check_format_version(f, k_config_format, "repository configuration");
    RepoConfig c;
    c.primitive_api = f.str("primitive_api");
    if (f.has("simulator")) {
      Fields sim = f.object("simulator");
      sim.only({"engine"});
      c.simulator = sim.opt_str("engine", "simbody");
    }
    if (f.has("tolerances")) {
      Fields t = f.object("tolerances");
      t.only({"xy_mm", "z_mm", "yaw_deg"});
      c.tolerance_xy_mm = t.opt_num("xy_mm", c.tolerance_xy_mm);
      c.tolerance_z_mm = t.opt_num("z_mm", c.tolerance_z_mm);
      c.tolerance_yaw_deg = t.opt_num("yaw_deg", c.tolerance_yaw_deg);
      for (auto [key, v] : {std::pair{"xy_mm", c.tolerance_xy_mm}, std::pair{"z_mm", c.tolerance_z_mm},
                            std::pair{"yaw_deg", c.tolerance_yaw_deg}})
        if (!(v > 0)) fail_at(t.sub(key), "must be greater than 0");
    }
    return c;
  });
}

Status validate_record(std::string_view path, std::string_view text) {
  SKL_TRY(Json j, parse_json(text, path));
  auto starts = [&](std::string_view p) { return path.substr(0, p.size()) == p; };
  auto ends = [&](std::string_view s) { return path.size() >= s.size() && path.substr(path.size() - s.size()) == s; };
  if (path == k_config_path) {
    SKL_TRY_STATUS(config_from_json(j, path));
  } else if (starts("skills/") && ends(".json")) {
    SKL_TRY(SkillMeta m, skill_meta_from_json(j, path));
    if (skill_meta_path(m.name) != path)
      return Error::invalid(std::string(path) + ": $.name: '" + m.name + "' does not match the file name");
  } else if (starts("tasks/") && ends(".json")) {
    SKL_TRY(Task t, task_from_json(j, path));
    if (task_path(t.id) != path)
      return Error::invalid(std::string(path) + ": $.id: '" + t.id + "' does not match the file name");
  } else if (starts("scenes/") && ends(".json")) {
    SKL_TRY(Scene s, scene_from_json(j, path));
    if (!s.name.empty() && scene_path(s.name) != path)
      return Error::invalid(std::string(path) + ": $.name: '" + s.name + "' does not match the file name");
  }
  return ok();
}

}  // namespace skl::format
