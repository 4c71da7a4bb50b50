#include "engine/eval/suite.h"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <map>
#include <set>

#include "engine/eval/builtin_suites.h"
#include "engine/files.h"
#include "repo_format/json_io.h"
#include "repo_format/sha256.h"
#include "sim/scene_spec.h"

namespace skl::engine {
namespace fs = std::filesystem;
using format::Json;

namespace {

constexpr size_t k_max_case_file = 1u << 20;
constexpr size_t k_max_cases = 1000;

bool valid_case_id(const std::string& id) {
  if (id.empty() || id.size() > 64) return false;
  for (char c : id)
    if (!(std::islower(static_cast<unsigned char>(c)) || std::isdigit(static_cast<unsigned char>(c)) || c == '-')) return false;
  return id.front() != '-';
}

// One case file: strict (unknown keys, wrong types, empty texts are errors naming the path).
EvalCase read_case(const Json& j, const std::string& stem) {
  format::Fields f(j, "$");
  f.only({"format_version", "id", "kind", "instruction", "scene", "seeds", "checks", "tolerances", "primitives"});
  format::check_format_version(f, 1, "evaluation case");
  EvalCase c;
  c.id = f.str("id");
  if (!valid_case_id(c.id)) format::fail_at(f.sub("id"), "must be 1-64 characters of a-z, 0-9 and '-', not starting with '-'");
  if (c.id != stem) format::fail_at(f.sub("id"), "is '" + c.id + "' but the file is " + stem + ".json");
  c.kind = f.str("kind");
  if (c.kind.empty()) format::fail_at(f.sub("kind"), "must not be empty");
  c.instruction = f.str("instruction");
  if (c.instruction.find_first_not_of(" \t\n") == std::string::npos) format::fail_at(f.sub("instruction"), "must not be empty");
  const Json& scene = f.raw("scene");
  if (scene.is_string()) {
    c.spec = scene.get<std::string>();
    if (c.spec.empty()) format::fail_at(f.sub("scene"), "must not be empty");
  } else if (scene.is_object()) {
    c.scene = format::scene_from_json_at(scene, f.sub("scene"));
    if (c.scene->objects.empty()) format::fail_at(f.sub("scene") + ".objects", "must not be empty");
  } else {
    format::fail_at(f.sub("scene"), "expected a compact spec (a string) or a scene record (an object), got " + format::type_name(scene));
  }
  const Json& seeds = f.array("seeds");
  if (seeds.empty() || seeds.size() > 100) format::fail_at(f.sub("seeds"), "must hold 1 to 100 seeds");
  std::set<std::uint64_t> seen;
  for (size_t i = 0; i < seeds.size(); ++i) {
    const std::string p = f.sub("seeds") + "[" + std::to_string(i) + "]";
    if (!seeds[i].is_number_unsigned()) format::fail_at(p, "expected a non-negative integer, got " + format::type_name(seeds[i]));
    std::uint64_t s = seeds[i].get<std::uint64_t>();
    if (s > (1ull << 53)) format::fail_at(p, "must be at most 2^53");
    if (!seen.insert(s).second) format::fail_at(p, "repeats seed " + std::to_string(s));
    c.seeds.push_back(s);
  }
  const Json& checks = f.array("checks");
  if (checks.empty()) format::fail_at(f.sub("checks"), "must hold at least one check");
  for (size_t i = 0; i < checks.size(); ++i) {
    const std::string p = f.sub("checks") + "[" + std::to_string(i) + "]";
    if (!checks[i].is_string() || checks[i].get<std::string>().empty()) format::fail_at(p, "expected a check (a non-empty string)");
    c.checks.push_back(checks[i].get<std::string>());
  }
  if (f.has("tolerances")) {
    format::Fields t = f.object("tolerances");
    t.only({"xy_mm", "z_mm", "yaw_deg"});
    auto positive = [&](const char* key, double& out) {
      if (!t.has(key)) return;
      out = t.num(key);
      if (!(out > 0 && out <= 1000)) format::fail_at(t.sub(key), "must be within (0, 1000]");
    };
    positive("xy_mm", c.tol.xy_mm);
    positive("z_mm", c.tol.z_mm);
    positive("yaw_deg", c.tol.yaw_deg);
  }
  if (f.has("primitives")) {
    long long n = f.integer("primitives");
    if (n < 1 || n > 1000) format::fail_at(f.sub("primitives"), "must be within 1-1000");
    c.primitives = static_cast<int>(n);
  }
  return c;
}

Result<EvalCase> parse_case(const std::string& text, const std::string& suite, const std::string& stem) {
  const std::string file = suite + "/" + stem + ".json";
  SKL_TRY(Json j, format::parse_json(text, file));
  EvalCase c;
  try {
    c = read_case(j, stem);
  } catch (const format::PathError& e) {
    return Error::invalid(file + ": " + e.path + ": " + e.message);
  } catch (const Json::exception& e) {
    return Error::invalid(file + ": " + e.what());
  }
  c.file = file;
  // Every check against every seed's scene: an object a spec does not make, a typo in a function
  // name, is an error before anything runs.
  for (std::uint64_t seed : c.seeds) {
    auto scene = case_scene(c, seed);
    if (!scene) return Error::invalid(file + ": $.scene: " + scene.error().message);
    for (size_t i = 0; i < c.checks.size(); ++i)
      if (Status st = validate_check(c.checks[i], *scene); !st)
        return Error::invalid(file + ": $.checks[" + std::to_string(i) + "]: " + st.error().message +
                              (c.spec.empty() ? "" : " (scene of seed " + std::to_string(seed) + ")"));
    if (!c.spec.empty()) continue;
    break;  // a fixed scene is the same for every seed
  }
  return c;
}

Result<Suite> finish(Suite s, const std::map<std::string, std::string>& files) {
  if (files.empty())
    return Error::invalid("suite " + s.origin + " holds no case files (<id>.json)", "docs/EVAL.md describes a suite's cases");
  if (files.size() > k_max_cases) return Error::invalid("suite " + s.origin + " holds more than 1000 cases");
  std::string all;
  for (const auto& [stem, text] : files) {
    all += stem + ".json\n" + std::to_string(text.size()) + "\n" + text;
    SKL_TRY(EvalCase c, parse_case(text, s.name, stem));
    s.cases.push_back(std::move(c));
  }
  s.hash = format::sha256_hex(all);
  return s;
}

}  // namespace

std::vector<std::string> builtin_suites() {
  std::vector<std::string> out;
  for (const auto& f : embedded_suite_files()) {
    std::string n(f.name.substr(0, f.name.find('/')));
    if (out.empty() || out.back() != n) out.push_back(n);
  }
  return out;
}

Result<format::Scene> case_scene(const EvalCase& c, std::uint64_t seed) {
  if (c.scene) return *c.scene;
  return sim::scene_from_spec(c.spec, seed);
}

Result<Suite> load_suite(const std::string& arg) {
  if (arg.empty()) return Error::invalid("a suite is needed: a folder of cases or a built-in suite's name");
  std::error_code ec;
  fs::file_status st = fs::symlink_status(arg, ec);
  Suite s;
  std::map<std::string, std::string> files;
  if (!ec && fs::exists(st)) {
    if (fs::is_symlink(st)) return Error::invalid("suite " + arg + " is a symbolic link: refused", "give the folder itself");
    if (!fs::is_directory(st)) return Error::invalid("suite " + arg + " is not a folder");
    s.origin = arg;
    s.name = fs::path(arg).lexically_normal().filename().string();
    if (s.name.empty() || s.name == ".") s.name = fs::absolute(arg, ec).lexically_normal().parent_path().filename().string();
    for (auto it = fs::directory_iterator(arg, ec); !ec && it != fs::directory_iterator(); it.increment(ec)) {
      const fs::path p = it->path();
      if (p.extension() != ".json") continue;
      if (files.size() >= k_max_cases) return Error::invalid("suite " + arg + " holds more than 1000 cases");
      SKL_TRY(std::string text, read_untrusted_file(p.string(), k_max_case_file, "1 MB"));
      files[p.stem().string()] = std::move(text);
    }
    if (ec) return Error::invalid("cannot read suite " + arg + ": " + ec.message());
    return finish(std::move(s), files);
  }
  for (const auto& f : embedded_suite_files()) {
    std::string_view name = f.name;
    if (name.substr(0, name.find('/')) != arg) continue;
    std::string rest(name.substr(name.find('/') + 1));
    if (rest.size() > 5 && rest.compare(rest.size() - 5, 5, ".json") == 0) files[rest.substr(0, rest.size() - 5)] = std::string(f.text);
  }
  if (files.empty()) {
    std::string known;
    for (const auto& n : builtin_suites()) known += (known.empty() ? "" : ", ") + n;
    return Error::not_found("no suite folder or built-in suite named '" + arg + "'", "built-in suites: " + known);
  }
  s.name = arg;
  s.origin = "built-in";
  return finish(std::move(s), files);
}

}  // namespace skl::engine
