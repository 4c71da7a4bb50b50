// skl import cap-options: see cap_options.h and docs/IMPORT.md.
#include "engine/import/cap_options.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <optional>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <fcntl.h>
#include <git2.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "engine/files.h"
#include "engine/git.h"
#include "engine/merge.h"
#include "engine/oracle.h"
#include "engine/repo_impl.h"
#include "engine/skills.h"
#include "repo_format/message.h"
#include "repo_format/records.h"
#include "runtime/runtime.h"

namespace skl::engine {

namespace fs = std::filesystem;
using format::Json;

namespace {

// What a rollout's namespace provides (runtime/python/utils): never a missing skill.
const std::set<std::string> k_namespace = {
    "get_objects", "get_object_pose", "get_object_size", "get_object_color", "get_bbox", "get_end_effector_pose",
    "put_first_on_second", "move_end_effector_to", "pick", "activate_end_effector", "release_end_effector",
    "check_grasp", "say", "get_point_at_distance_and_rotation_from_point", "RobotError", "Point3D", "Pose",
    "Rotation", "TaskObject", "AABBBoundingBox", "Workspace"};

constexpr size_t k_max_file = 64u << 20;
constexpr double k_moved_m = 0.01;  // an object counts as moved beyond this x-y distance
// cap_options' pybullet objects: 0.1 kg, 1 kg m^2 about every axis (so its blocks barely tip),
// friction 1.0 (issue 15's measurement of its simulator; docs/IMPORT.md, "Physics").
constexpr double k_cap_mass = 0.1, k_cap_friction = 1.0;
constexpr std::array<double, 3> k_cap_inertia{1, 1, 1};

// A file of the memory (untrusted: engine/files.h), at most 64 MB.
Result<std::string> read_file(const fs::path& p) { return read_untrusted_file(p.string(), k_max_file, "64 MB"); }

struct CapSkill {
  std::string name, code;  // code.py
  std::vector<std::string> examples;
  bool core = false;
  std::string recovered;  // deleted from the memory, recovered from git: where ("" for a memory skill)
};

// The skills `names` that the memory no longer defines, from the git history of the repository
// MEMORY_DIR lies in: for each, the newest commit (first parent and merges alike, newest first)
// whose tree holds skill_library/skills/<name>/code.py, and the newer commit that no longer did.
// Nothing when the folder is not in a git work tree. Reads at most 100,000 commits.
struct RecoveredSkill {
  std::string code, found_in, deleted_in;
};
std::map<std::string, RecoveredSkill> recover_deleted(const fs::path& mem, std::set<std::string> names) {
  std::map<std::string, RecoveredSkill> out;
  if (names.empty()) return out;
  git::ensure_initialised();
  git_repository* raw = nullptr;
  std::error_code ec;
  const fs::path abs = fs::weakly_canonical(fs::absolute(mem, ec), ec);
  if (git_repository_open_ext(&raw, abs.c_str(), 0, nullptr) != 0) return out;
  git::Repository repo(raw);
  const char* wd = git_repository_workdir(raw);
  if (!wd) return out;
  fs::path rel = abs.lexically_relative(fs::weakly_canonical(fs::path(wd), ec));
  if (rel.empty() || *rel.begin() == "..") return out;
  std::string prefix = rel == "." ? "" : rel.generic_string() + "/";
  git_revwalk* w = nullptr;
  if (git_revwalk_new(&w, raw) != 0) return out;
  git::Revwalk walk(w);
  git_revwalk_sorting(w, GIT_SORT_TOPOLOGICAL | GIT_SORT_TIME);
  if (git_revwalk_push_head(w) != 0) return out;
  std::map<std::string, std::string> absent_in;  // the newest commit seen without the file
  git_oid oid;
  try {
    for (int n = 0; !names.empty() && n < 100000 && git_revwalk_next(&oid, w) == 0; ++n) {
      git::Commit c = git::lookup_commit(raw, oid);
      git::Tree t = git::commit_tree(c.get());
      for (auto it = names.begin(); it != names.end();) {
        const std::string path = prefix + "skill_library/skills/" + *it + "/code.py";
        if (auto text = git::read_blob_at(raw, t.get(), path)) {
          out[*it] = {*text, git::hex(oid), absent_in.count(*it) ? absent_in[*it] : ""};
          it = names.erase(it);
        } else {
          absent_in[*it] = git::hex(oid);
          ++it;
        }
      }
    }
  } catch (std::exception&) {
    // A damaged history: what was found so far is kept.
  }
  return out;
}

struct CapExample {
  std::string uuid, task, code;
  std::optional<std::string> skill_code;
  Json initial, final;  // arrays of objects, final may be null
};

std::string str_at(const Json& j, const char* key) {
  auto it = j.find(key);
  return it != j.end() && it->is_string() ? it->get<std::string>() : std::string();
}

// One object of a config as the reader returned it; throws std::runtime_error with a message.
format::SceneObject scene_object(const Json& o, std::vector<std::string>& notes) {
  auto fail = [](const std::string& m) { throw std::runtime_error(m); };
  if (!o.is_object()) fail("an object is not a record");
  auto nums = [&](const char* key) {
    std::vector<double> v;
    auto it = o.find(key);
    if (it == o.end() || !it->is_array()) fail(std::string("an object has no ") + key);
    for (const Json& x : *it) {
      if (!x.is_number() || !std::isfinite(x.get<double>())) fail(std::string("an object's ") + key + " is not numbers");
      v.push_back(x.get<double>());
    }
    return v;
  };
  format::SceneObject so;
  so.id = str_at(o, "id");
  if (so.id.empty()) fail("an object has no id");
  so.type = str_at(o, "type");
  if (so.type != "block" && so.type != "cylinder" && so.type != "zone")
    fail("object " + so.id + " has type '" + so.type + "' (block, cylinder or zone)");
  so.category = str_at(o, "category");
  if (so.category != "rigid" && so.category != "fixed") fail("object " + so.id + " has category '" + so.category + "'");
  so.color = str_at(o, "color");
  std::vector<double> size = nums("size"), pos = nums("position"), q = nums("quaternion");
  if (size.size() == 6 && so.type == "zone") {
    char buf[200];
    std::snprintf(buf, sizeof buf, "zone %s: size stored as a 6-tuple (%g, %g, %g, %g, %g, %g); imported as (%g, %g, %g)",
                  so.id.c_str(), size[0], size[1], size[2], size[3], size[4], size[5], size[0], size[1],
                  size[2] > 0 ? size[2] : 0.001);
    notes.push_back(buf);
    size = {size[0], size[1], size[2] > 0 ? size[2] : 0.001};
  }
  if (size.size() != 3) fail("object " + so.id + " has " + std::to_string(size.size()) + " size values");
  for (double s : size)
    if (!(s > 0)) fail("object " + so.id + " has a size that is not positive");
  if (pos.size() != 3 || q.size() != 4) fail("object " + so.id + " has no pose");
  double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (std::abs(n - 1) > 1e-3) fail("object " + so.id + "'s rotation is not a unit quaternion");
  so.size = {size[0], size[1], size[2]};
  so.position = {pos[0], pos[1], pos[2]};
  so.quaternion = {q[0] / n, q[1] / n, q[2] / n, q[3] / n};
  // The dynamics cap_options' pybullet scenes were recorded with (its records carry none): the
  // same for every block and cylinder. `skl test --physics physical` leaves the inertia out.
  if (so.type != "zone") so.mass = k_cap_mass, so.friction = k_cap_friction, so.inertia = k_cap_inertia;
  return so;
}

format::Scene scene_of(const Json& objects, std::vector<std::string>& notes) {
  format::Scene s;
  if (!objects.is_array()) throw std::runtime_error("the configuration has no object list");
  std::set<std::string> ids;
  for (const Json& o : objects) {
    s.objects.push_back(scene_object(o, notes));
    if (!ids.insert(s.objects.back().id).second) throw std::runtime_error("object id " + s.objects.back().id + " appears twice");
  }
  return s;
}

const format::SceneObject* by_id(const format::Scene& s, const std::string& id) {
  for (const auto& o : s.objects)
    if (o.id == id) return &o;
  return nullptr;
}

// 8-4-4-4-12 lowercase hex, as uuid.UUID prints it.
bool is_uuid(const std::string& s) {
  if (s.size() != 36) return false;
  for (size_t i = 0; i < s.size(); ++i) {
    bool dash = i == 8 || i == 13 || i == 18 || i == 23;
    if (dash ? s[i] != '-' : !std::isxdigit(static_cast<unsigned char>(s[i])) || std::isupper(static_cast<unsigned char>(s[i])))
      return false;
  }
  return true;
}

std::string join(const std::vector<std::string>& v, const std::string& sep = ", ") {
  std::string out;
  for (const auto& s : v) out += (out.empty() ? "" : sep) + s;
  return out;
}

}  // namespace

Json to_json(const CapImportReport& r) {
  Json skills = Json::array(), defects = Json::array();
  for (const auto& s : r.skills)
    skills.push_back({{"name", s.name}, {"id", s.id}, {"versions", s.versions}, {"tasks", s.tasks},
                      {"conversions", s.conversions}});
  for (const auto& d : r.defects) defects.push_back({{"kind", d.kind}, {"where", d.where}, {"detail", d.detail}});
  return {{"repository", r.repo_dir}, {"branch", r.branch}, {"commits", r.commits}, {"skills", skills},
          {"primitives", r.primitives}, {"recovered", r.recovered}, {"examples", r.examples}, {"tasks", r.tasks}, {"known_bad", r.known_bad},
          {"defects", defects}, {"repaired", r.repaired}};
}

namespace {

// --repair-stale (CapImportOptions::repair_stale): the ids of the objects put where the recording
// ends (those that moved by more than 1 mm), and whether the repaired scene then reproduces the
// final one (a second rollout, judged as skl test judges). An error when a rollout could not run
// (environment) or the code did not run to its end (then what it would have touched is unknown).
struct Repair {
  std::vector<std::string> moved;
  bool reproduces = false;
};
Result<Repair> repair_stale(format::Task& t, const std::vector<std::string>& moved_fixed,
                            const std::map<std::string, std::string>& sources, runtime::Runtime& rt) {
  const format::Scene& final_scene = *t.final_scene;
  auto at_final = [&](format::SceneObject& o) {
    const format::SceneObject* f = by_id(final_scene, o.id);
    if (!f) return false;
    bool moved = std::hypot(f->position[0] - o.position[0], f->position[1] - o.position[1]) > 1e-3 ||
                 std::abs(f->position[2] - o.position[2]) > 1e-3;
    o.position = f->position, o.quaternion = f->quaternion;
    return moved;
  };
  format::Scene scene = t.scene;
  std::vector<std::string> moved;
  for (auto& o : scene.objects)
    if (std::find(moved_fixed.begin(), moved_fixed.end(), o.id) != moved_fixed.end() && at_final(o)) moved.push_back(o.id);
  // What the code touches, from this scene: what it grasped, and what moved while it ran.
  runtime::RolloutRequest rq;
  rq.scene = scene;
  rq.task = {"", format::task_path(t.id), t.code};
  for (const auto& [name, src] : sources) rq.skills.push_back({name, format::skill_source_path(name), src});
  SKL_TRY(runtime::RolloutResult res, rt.run(rq));
  if (res.error) return Error::failed("its code did not run to its end (" + res.error->kind + ": " + res.error->message + ")");
  std::set<std::string> touched(res.grasped.begin(), res.grasped.end());
  for (const auto& o : scene.objects)
    if (const format::SceneObject* f = by_id(res.final_scene, o.id);
        !f || std::hypot(f->position[0] - o.position[0], f->position[1] - o.position[1]) > k_moved_m)
      touched.insert(o.id);
  for (auto& o : scene.objects)
    if (o.category == "rigid" && !touched.count(o.id) && at_final(o)) moved.push_back(o.id);
  rq.scene = scene;
  SKL_TRY(runtime::RolloutResult again, rt.run(rq));
  Repair out;
  out.moved = std::move(moved);
  out.reproduces = !again.error && match_final_scene(final_scene, again.final_scene, Tolerances{}).pass;
  t.scene = std::move(scene);
  return out;
}

}  // namespace

Result<CapImportReport> import_cap_options(const CapImportOptions& opts, runtime::Runtime& rt, const OpContext& ctx) {
  auto progress = [&](const std::string& m) {
    if (opts.progress) opts.progress(m);
  };
  const fs::path mem = opts.memory_dir;
  const fs::path skills_dir = mem / "skill_library" / "skills", examples_dir = mem / "example_library" / "examples";
  std::error_code ec;
  if (!fs::is_directory(mem, ec))
    return Error::invalid("'" + opts.memory_dir + "' is not a directory", "give the cap_options memory folder");
  if (!fs::is_directory(skills_dir, ec) && !fs::is_directory(examples_dir, ec))
    return Error::invalid("'" + opts.memory_dir + "' is not a cap_options memory: it has neither "
                          "skill_library/skills/ nor example_library/examples/",
                          "give the folder that holds skill_library/ and example_library/");
  for (const fs::path& d : {mem / "skill_library", skills_dir, mem / "example_library", examples_dir})
    if (fs::is_symlink(d, ec))
      return Error::invalid("'" + d.string() + "' is a symbolic link: refused (a memory is read only where it is)");
  {
    fs::path target = fs::weakly_canonical(fs::absolute(opts.repo_dir, ec), ec);
    fs::path source = fs::weakly_canonical(fs::absolute(mem, ec), ec);
    auto rel = target.lexically_relative(source);
    if (opts.branch.empty() && !rel.empty() && *rel.begin() != "..")
      return Error::invalid("'" + opts.repo_dir + "' is inside the memory folder", "give a directory outside it");
    if (opts.branch.empty() && fs::exists(target, ec) && !(fs::is_directory(target, ec) && fs::is_empty(target, ec)))
      return Error::invalid("'" + opts.repo_dir + "' exists and is not an empty directory",
                            "give a new directory for the imported repository");
  }
  if (!opts.branch.empty()) SKL_TRY_STATUS(check_branch_name(opts.branch));
  CapImportReport rep;
  auto defect = [&](std::string kind, std::string where, std::string detail) {
    rep.defects.push_back({std::move(kind), std::move(where), std::move(detail)});
  };

  // ---- read the memory (pickles in the sandbox) ------------------------------------------------
  auto sorted_dirs = [&](const fs::path& d) {
    std::vector<fs::path> out;
    if (fs::is_directory(d, ec))
      for (const auto& e : fs::directory_iterator(d, ec))
        if (e.is_directory(ec) && !e.is_symlink(ec)) out.push_back(e.path());
    std::sort(out.begin(), out.end());
    return out;
  };
  // DIR/<kind>.pkl read in the sandbox: the reader's data, or nullopt after filing the defect;
  // an Error only when the runtime or its sandbox failed (the import stops).
  auto read_pickle = [&](const fs::path& dir, const std::string& kind, const std::string& where) -> Result<std::optional<Json>> {
    auto pkl = read_file(dir / (kind + ".pkl"));
    if (!pkl) {
      defect("unreadable", where, pkl.error().message);
      return std::optional<Json>();
    }
    auto j = rt.unpickle(kind, *pkl);
    if (!j) {
      if (j.error().kind != ErrorKind::invalid) return j.error();
      defect("unreadable", where, kind + ".pkl: " + j.error().message);
      return std::optional<Json>();
    }
    return std::optional<Json>(std::move(*j));
  };
  std::map<std::string, CapSkill> skills;
  for (const fs::path& d : sorted_dirs(skills_dir)) {
    const std::string dir_name = d.filename().string(), where = "skill " + dir_name;
    auto code = read_file(d / "code.py");
    if (!code) {
      defect("unreadable", where, code.error().message);
      continue;
    }
    SKL_TRY(std::optional<Json> j, read_pickle(d, "skill", where));
    if (!j) continue;
    CapSkill s;
    s.name = str_at(*j, "name");
    s.code = *code;
    s.core = j->value("is_core_primitive", false);
    if (j->contains("task_examples") && (*j)["task_examples"].is_array())
      for (const Json& e : (*j)["task_examples"])
        if (e.is_string()) s.examples.push_back(e.get<std::string>());
    if (s.name != dir_name) {
      defect("unreadable", where, "skill.pkl names the skill '" + s.name + "': the folder's name is used");
      s.name = dir_name;
    }
    if (auto st = format::check_skill_name(s.name); !st) {
      defect("unreadable", where, st.error().message);
      continue;
    }
    skills[s.name] = std::move(s);
  }
  std::map<std::string, CapExample> examples;
  std::vector<fs::path> example_dirs = sorted_dirs(examples_dir);
  int done = 0;
  for (const fs::path& d : example_dirs) {
    if (++done % 10 == 0 || done == static_cast<int>(example_dirs.size()))
      progress("reading examples " + std::to_string(done) + "/" + std::to_string(example_dirs.size()));
    const std::string where = "example " + d.filename().string();
    SKL_TRY(std::optional<Json> j, read_pickle(d, "example", where));
    if (!j) continue;
    CapExample e;
    e.uuid = str_at(*j, "id");
    e.task = str_at(*j, "task");
    e.code = str_at(*j, "code");
    if (j->contains("skill_code") && (*j)["skill_code"].is_string()) e.skill_code = (*j)["skill_code"].get<std::string>();
    e.initial = j->value("initial", Json());
    e.final = j->value("final", Json());
    if (e.uuid.empty()) e.uuid = d.filename().string();
    if (!is_uuid(e.uuid)) {
      defect("unreadable", where, "its id is not a uuid");
      continue;
    }
    if (examples.count(e.uuid)) {
      defect("duplicate", where, "the same example id as another folder (" + e.uuid + "): only the first is imported");
      continue;
    }
    if (e.task.empty()) {
      // code.py's first line: "# TASK: <text>".
      if (auto c = read_file(d / "code.py"); c && c->rfind("# TASK:", 0) == 0)
        e.task = c->substr(7, c->find('\n') == std::string::npos ? std::string::npos : c->find('\n') - 7);
      while (!e.task.empty() && (e.task.front() == ' ')) e.task.erase(0, 1);
    }
    for (const std::string* text : {&e.task, &e.code})
      if (auto p = format::utf8_problem(*text, "the text"); !p.empty()) e.task.clear();
    if (e.task.empty() || e.code.empty()) {
      defect("unreadable", where, e.task.empty() ? "it has no task text" : "it has no code");
      continue;
    }
    examples[e.uuid] = std::move(e);
  }
  rep.examples = static_cast<int>(examples.size());
  std::optional<Error> env_error;  // the runtime failed under a parse helper: the import stops

  // ---- skills the examples call that the memory no longer defines: from git, if it has history --
  std::map<std::string, std::vector<std::string>> free_calls_cache;
  auto free_calls = [&](const std::string& code) -> const std::vector<std::string>& {
    auto it = free_calls_cache.find(code);
    if (it != free_calls_cache.end()) return it->second;
    std::vector<std::string> out;
    auto j = rt.parse("free_calls", code);
    if (!j && j.error().kind == ErrorKind::environment && !env_error) env_error = j.error();
    if (j && j->contains("calls"))
      for (const Json& x : (*j)["calls"])
        if (x.is_string()) out.push_back(x.get<std::string>());
    return free_calls_cache.emplace(code, std::move(out)).first->second;
  };
  {
    std::set<std::string> wanted;
    for (const auto& [id, e] : examples) {
      std::vector<const std::string*> codes{&e.code};
      if (e.skill_code) codes.push_back(&*e.skill_code);
      for (const std::string* c : codes)
        for (const auto& name : free_calls(*c))
          if (!skills.count(name) && !k_namespace.count(name) && format::check_skill_name(name)) wanted.insert(name);
    }
    // A name whose folder is in the memory (but unreadable) is not deleted: it is not recovered.
    for (auto it = wanted.begin(); it != wanted.end();)
      it = fs::exists(skills_dir / *it, ec) ? wanted.erase(it) : std::next(it);
    for (auto& [name, found] : recover_deleted(mem, wanted)) {
      if (found.deleted_in.empty()) continue;  // still at the history's tip: not deleted
      CapSkill s;
      s.name = name;
      s.code = found.code;
      s.recovered = "git commit " + found.found_in.substr(0, 10) +
                    (found.deleted_in.empty() ? "" : ", deleted in " + found.deleted_in.substr(0, 10));
      rep.recovered.push_back(name + ": from " + s.recovered);
      skills[name] = std::move(s);
    }
  }

  // ---- skills: core primitives, conversion, dependency order ------------------------------------
  struct Converted {
    std::string source, error;
    std::vector<std::string> conversions, defs, calls;
  };
  std::map<std::pair<std::string, std::string>, Converted> convert_cache;
  auto convert = [&](const std::string& name, const std::string& code) -> const Converted& {
    auto key = std::make_pair(name, code);
    auto it = convert_cache.find(key);
    if (it != convert_cache.end()) return it->second;
    Converted c;
    auto j = rt.parse("cap_convert", code, name);
    if (!j && j.error().kind == ErrorKind::environment && !env_error) env_error = j.error();
    if (!j) c.error = j.error().message;
    else if (j->contains("error")) c.error = (*j)["error"].is_string() ? (*j)["error"].get<std::string>() : (*j)["error"].dump();
    else {
      c.source = str_at(*j, "source");
      for (const char* k : {"conversions", "defs", "calls"})
        for (const Json& x : j->value(k, Json::array()))
          if (x.is_string()) (k[0] == 'c' && k[1] == 'o' ? c.conversions : k[0] == 'd' ? c.defs : c.calls).push_back(x.get<std::string>());
    }
    return convert_cache.emplace(key, std::move(c)).first->second;
  };
  std::vector<std::string> names;
  std::map<std::string, std::string> helper_home;  // helper def -> the skill whose file defines it
  for (auto it = skills.begin(); it != skills.end();) {
    if (it->second.core) {
      rep.primitives.push_back(it->first);
      if (!k_namespace.count(it->first))
        defect("unreadable", "skill " + it->first, "a core primitive skl does not have: its callers will fail");
      it = skills.erase(it);
      continue;
    }
    const Converted& c = convert(it->first, it->second.code);
    if (!c.error.empty()) {
      defect("unconvertible", "skill " + it->first, "code.py: " + c.error);
      it = skills.erase(it);
      continue;
    }
    for (const auto& h : c.defs) helper_home.emplace(h, it->first);
    names.push_back(it->first);
    ++it;
  }
  // Callees first (a skill's tasks run with what it calls already there); cycles by name.
  std::vector<std::string> order;
  {
    std::set<std::string> placed, visiting;
    std::function<void(const std::string&)> visit = [&](const std::string& n) {
      if (placed.count(n) || visiting.count(n)) return;
      visiting.insert(n);
      // What it calls, and what its examples and the versions they ran with call: those must exist
      // before its first example is committed.
      std::set<std::string> callees(convert(n, skills[n].code).calls.begin(), convert(n, skills[n].code).calls.end());
      for (const auto& e : skills[n].examples)
        if (auto it = examples.find(e); it != examples.end()) {
          for (const auto& c : free_calls(it->second.code)) callees.insert(c);
          if (it->second.skill_code)
            for (const auto& c : free_calls(*it->second.skill_code)) callees.insert(c);
        }
      for (const auto& callee : callees)
        if (skills.count(callee) && callee != n) visit(callee);
      visiting.erase(n);
      placed.insert(n);
      order.push_back(n);
    };
    for (const auto& n : names) visit(n);
  }

  // ---- examples to skills --------------------------------------------------------------------
  std::map<std::string, std::string> owner;  // example uuid -> skill name
  for (const auto& n : order) {
    std::set<std::string> seen;
    for (const auto& e : skills[n].examples) {
      if (!seen.insert(e).second) {
        defect("duplicate", "skill " + n, "lists example " + e + " twice: imported once");
        continue;
      }
      if (!examples.count(e)) {
        defect("unreadable", "skill " + n, "learned example " + e + ", which the memory does not hold (or could not be read)");
        continue;
      }
      if (auto it = owner.find(e); it != owner.end()) {
        defect("duplicate", "example " + e, "learned by both " + it->second + " and " + n + ": imported as a task of " + it->second);
        continue;
      }
      owner.emplace(e, n);
    }
  }
  for (const auto& [id, e] : examples) {
    if (owner.count(id)) continue;
    for (const auto& c : free_calls(e.code))
      if (skills.count(c)) {
        owner[id] = c;
        break;
      }
    if (!owner.count(id))
      defect("no-skill", "example " + id, "no skill learned it and its code calls none: not imported");
  }

  if (env_error) return *env_error;

  // ---- the repository and its history ---------------------------------------------------------
  progress("creating " + opts.repo_dir);
  // The directory is the import's: removed again when the import fails after creating it.
  const fs::path target = fs::absolute(opts.repo_dir, ec);
  const bool existed = fs::exists(target, ec);
  auto remove_target = [&] {
    std::error_code e2;
    if (existed) {
      for (const auto& entry : fs::directory_iterator(target, e2)) fs::remove_all(entry.path(), e2);
    } else {
      fs::remove_all(target, e2);
    }
  };
  auto created = opts.branch.empty() ? Repo::init(opts.repo_dir, ctx) : Repo::open(opts.repo_dir, ctx);
  if (!created) {
    if (opts.branch.empty()) remove_target();
    return created.error();
  }
  Repo repo = std::move(*created);
  rep.repo_dir = repo.workdir();
  RepoImpl& r = repo.impl();
  std::map<std::string, CapSkillReport> skill_reports;
  if (!opts.branch.empty()) rep.branch = opts.branch;
  Status written = r.write_op("import", "import cap-options " + opts.memory_dir, [&](Writer& head_writer) -> Status {
    // On a new branch: created at the current commit, the commits go there; HEAD stays.
    std::optional<Writer> branch_writer;
    if (!opts.branch.empty()) {
      const std::string ref = "refs/heads/" + opts.branch;
      if (r.ref_target(ref))
        return Error::invalid("a branch named '" + opts.branch + "' already exists", "give another name with --branch");
      if (!head_writer.tip()) return Error::invalid("the current branch has no commit to start the import from");
      git::Tree tip = head_writer.tip_tree();
      TreeSkills there = r.read_skills(tip.get());
      std::vector<std::string> clash;
      for (const auto& n : order)
        if (there.by_name(n)) clash.push_back(n);
      if (!clash.empty())
        return Error::invalid("the repository already has skill" + std::string(clash.size() > 1 ? "s " : " ") + join(clash) +
                                  ", which the memory defines too",
                              "import into a new repository (skl import cap-options MEMORY_DIR DIR), or rename them "
                              "first with 'skl mv'");
      SKL_TRY_STATUS(head_writer.set_ref(ref, head_writer.tip(), std::nullopt, "branch: import cap-options"));
      branch_writer.emplace(r, ref, head_writer.tip());
    }
    Writer& w = branch_writer ? *branch_writer : head_writer;
    std::map<std::string, format::SkillMeta> metas;
    std::set<std::string> meta_written;
    auto meta_of = [&](const std::string& name) -> format::SkillMeta& {
      format::SkillMeta& m = metas[name];
      if (m.id.empty()) m.id = format::new_skill_id(), m.name = name, m.created = now_rfc3339();
      return m;
    };
    std::map<std::string, std::string> committed;  // name -> source at the tip
    std::string last_commit;
    auto commit = [&](const std::string& name, const std::string* source, const format::Task* task,
                      const std::string& subject, const std::string& body) -> Status {
      std::vector<FileEdit> edits;
      format::SkillMeta& meta = meta_of(name);
      bool meta_changed = meta_written.insert(name).second;
      if (source && committed[name] != *source) {
        auto doc = check_skill_source(name, *source, false);
        std::string description = doc ? *doc : "";
        if (description != meta.description) meta.description = description, meta_changed = true;
        if (meta.status == format::SkillStatus::proposed) meta.status = format::SkillStatus::implemented, meta_changed = true;
        edits.push_back({format::skill_source_path(name), *source});
        committed[name] = *source;
        ++skill_reports[name].versions;
      }
      if (task) {
        if (meta.status != format::SkillStatus::accepted) meta.status = format::SkillStatus::accepted, meta_changed = true;
        edits.push_back({format::task_path(task->id), format::canonical(format::to_json(*task))});
      }
      if (meta_changed) edits.push_back({format::skill_meta_path(name), format::canonical(format::to_json(meta))});
      if (edits.empty()) return ok();
      format::CommitMessage msg;
      msg.subject = subject;
      msg.body = body;
      msg.add(format::k_trailer_event, "import");
      msg.add(format::k_trailer_skill, name);
      msg.add(format::k_trailer_skill_id, meta.id);
      if (task) msg.add(format::k_trailer_task, task->id);
      SKL_TRY(git_oid id, w.commit(edits, msg));
      last_commit = git::hex(id);
      ++rep.commits;
      return ok();
    };
    for (const auto& name : order) {
      const CapSkill& s = skills[name];
      CapSkillReport& sr = skill_reports[name];
      sr.name = name;
      const Converted& current = convert(name, s.code);
      sr.conversions = current.conversions;
      std::string version = current.source;  // what an example without skill_code ran with
      std::vector<std::string> mine;
      for (const auto& e : s.examples)
        if (owner.count(e) && owner[e] == name && std::find(mine.begin(), mine.end(), e) == mine.end()) mine.push_back(e);
      for (const auto& [id, o] : owner)
        if (o == name && std::find(s.examples.begin(), s.examples.end(), id) == s.examples.end()) mine.push_back(id);
      // Before its first example: the first version one of its examples ran with (else code.py).
      for (const auto& eid : mine)
        if (const auto& sc = examples[eid].skill_code; sc && convert(name, *sc).error.empty()) {
          version = convert(name, *sc).source;
          break;
        }
      for (const auto& eid : mine) {
        const CapExample& e = examples[eid];
        const std::string where = "example " + eid;
        std::string version_note;
        if (e.skill_code) {
          const Converted& c = convert(name, *e.skill_code);
          if (!c.error.empty()) {
            defect("unconvertible", where, "its skill_code of " + name + ": " + c.error + "; imported with the version before");
          } else {
            version = c.source;
          }
        }
        format::Task t;
        t.id = format::new_task_id();
        t.instruction = e.task;
        t.code = e.code;
        t.created = now_rfc3339();
        t.provenance = {{"source", "cap_options"}, {"cap_options_example", eid}};
        std::vector<std::string> bad, notes;
        try {
          t.scene = scene_of(e.initial, notes);
          if (!e.final.is_null()) t.final_scene = scene_of(e.final, notes);
        } catch (std::exception& ex) {
          defect("unreadable", where, ex.what());
          continue;
        }
        std::sort(notes.begin(), notes.end());
        notes.erase(std::unique(notes.begin(), notes.end()), notes.end());  // the same zone in both scenes
        for (const auto& n : notes) defect("zone-size", where, n);
        std::vector<std::string> nowhere;
        std::set<std::string> calls;
        for (const auto& c : free_calls(e.code)) calls.insert(c);
        for (const auto& c : free_calls(version)) calls.insert(c);
        for (const auto& c : calls)
          if (!skills.count(c) && !k_namespace.count(c) && c != name)
            nowhere.push_back(c + (helper_home.count(c) ? " (a helper inside " + helper_home[c] + "'s file)" : ""));
        if (!t.final_scene) {
          bad.push_back("no final scene");
          defect("no-final", where, "it has no final scene");
        } else {
          std::vector<std::string> missing, moved_fixed;
          for (const auto& o : t.scene.objects) {
            const format::SceneObject* f = by_id(*t.final_scene, o.id);
            if (!f) {
              missing.push_back(o.id);
              continue;
            }
            bool moved = std::hypot(f->position[0] - o.position[0], f->position[1] - o.position[1]) > k_moved_m;
            if (o.category == "fixed" && moved) moved_fixed.push_back(o.id);
          }
          if (!missing.empty()) {
            bad.push_back("truncated final scene");
            defect("truncated-final", where, "the final scene lacks object" + std::string(missing.size() > 1 ? "s " : " ") +
                                                 join(missing) + " (popped from the live list by the code?)");
          }
          // Code cannot move a fixed object: one that moved means the initial scene was captured
          // before a re-randomised retry. (Which rigid objects the code touched only a rollout tells.)
          if (!moved_fixed.empty()) {
            std::string what = "fixed object" + std::string(moved_fixed.size() > 1 ? "s " : " ") + join(moved_fixed) +
                               " moved between the initial and the final scene";
            std::string fixed;  // why it stays known-bad, or what the repair did
            bool reproduces = false;
            if (opts.repair_stale && !nowhere.empty()) {
              what += "; not repaired: its code calls a skill defined nowhere, so a rollout cannot tell what it touches";
            } else if (opts.repair_stale) {
              std::map<std::string, std::string> sources = committed;
              sources[name] = version;
              for (auto it = sources.begin(); it != sources.end();) it = it->second.empty() ? sources.erase(it) : std::next(it);
              progress("repairing the stale initial scene of example " + eid);
              auto repaired = repair_stale(t, moved_fixed, sources, rt);
              if (!repaired && repaired.error().kind == ErrorKind::environment) return repaired.error();
              if (repaired) {
                fixed = (repaired->moved.size() == 1 ? "object " : "objects ") + join(repaired->moved) +
                        (repaired->moved.size() == 1 ? " starts" : " start") + " where the recording ends";
                reproduces = repaired->reproduces;
                t.provenance["repaired"] = "stale initial scene (--repair-stale): " + fixed;
                rep.repaired.push_back(where + ": " + fixed + (reproduces ? "" : "; it still does not reproduce"));
                what += "; repaired: " + fixed + (reproduces ? "" : ", and it still does not reproduce");
              } else {
                what += "; not repaired: " + repaired.error().message;
              }
            }
            // Repaired and reproducing: no longer known-bad for it. Repaired but not reproducing:
            // what the code touched started elsewhere, which the data does not say.
            if (!reproduces)
              bad.push_back(fixed.empty() ? "stale initial scene" : "stale initial scene (repaired, still does not reproduce)");
            defect("stale-initial", where, what);
          }
        }
        if (!nowhere.empty()) {
          bad.push_back("calls " + join(nowhere) + ", defined nowhere in the memory");
          defect("missing-skill", where, "calls " + join(nowhere) + ", defined nowhere in the memory");
        }
        t.known_bad = join(bad, "; ");
        if (!t.known_bad.empty()) ++rep.known_bad;
        // The record must be one skl reads back (a scene skl cannot use is a defect, not a commit).
        t.skill_id = meta_of(name).id;
        if (auto st = format::validate_record(format::task_path(t.id), format::canonical(format::to_json(t))); !st) {
          defect("unreadable", where, st.error().message);
          continue;
        }
        std::string body = "cap_options example " + eid + (e.skill_code ? "" : " (recorded without skill_code)");
        if (!t.known_bad.empty()) body += "\nKNOWN-BAD: " + t.known_bad;
        SKL_TRY_STATUS(commit(name, &version, &t, "import " + name + ": " + first_line(e.task), body));
        rep.task_list.push_back({t.id, eid, name, last_commit, t.known_bad});
        ++sr.tasks;
        ++rep.tasks;
      }
      // End with the skill's code.py (a recovered skill: its last version in the folder's history).
      const std::string what = s.recovered.empty() ? "the skill's current code.py"
                                                   : "recovered from the memory's " + s.recovered;
      SKL_TRY_STATUS(commit(name, &current.source, nullptr, "import " + name + (s.recovered.empty() ? ": code.py" : ": recovered"),
                            current.conversions.empty() ? what : what + ", converted:\n" + join(current.conversions, "\n")));
      sr.id = meta_of(name).id;
    }
    // Skills recovered from git were deleted from the memory: so are they here, last, so that an
    // example calling one passes before this commit and bisect names it.
    for (const auto& name : order) {
      if (skills[name].recovered.empty() || !meta_written.count(name)) continue;
      format::CommitMessage msg;
      msg.subject = "import " + name + ": deleted from the memory";
      msg.body = "the memory no longer defines " + name + " (" + skills[name].recovered + ")";
      msg.add(format::k_trailer_event, "import");
      msg.add(format::k_trailer_skill, name);
      msg.add(format::k_trailer_skill_id, meta_of(name).id);
      SKL_TRY(git_oid id, w.commit({{format::skill_source_path(name), std::nullopt}, {format::skill_meta_path(name), std::nullopt}}, msg));
      (void)id;
      ++rep.commits;
    }
    return ok();
  });
  if (!written) {
    if (opts.branch.empty()) remove_target();
    return written.error();
  }
  if (env_error) {  // the runtime failed under a helper during the commits: nothing to trust
    if (opts.branch.empty()) remove_target();
    return *env_error;
  }
  for (const auto& name : order) rep.skills.push_back(skill_reports[name]);
  return rep;
}

}  // namespace skl::engine
