#include "repo_format/records.h"

#include <gtest/gtest.h>

namespace skl::format {
namespace {

constexpr const char* k_skill_id = "sk-0123456789abcdef";
constexpr const char* k_task_id = "tk-fedcba9876543210";

SceneObject block(const std::string& id, std::array<double, 3> pos) {
  SceneObject o;
  o.id = id;
  o.type = "block";
  o.color = "blue";
  o.size = {0.04, 0.04, 0.04};
  o.position = pos;
  return o;
}

Scene two_blocks() {
  Scene s;
  s.objects.push_back(block("blue_block", {0.5, -0.1, 0.02}));
  SceneObject red = block("red_block", {0.5, 0.1, 0.02});
  red.color = "red";
  red.quaternion = {0, 0, 0.7071067811865476, 0.7071067811865476};  // 90° about z
  red.mass = 0.2;
  red.friction = 0.6;
  s.objects.push_back(red);
  SceneObject zone;
  zone.id = "zone_1";
  zone.type = "zone";
  zone.size = {0.1, 0.1, 0.001};
  zone.position = {0.4, 0.3, 0};
  zone.category = "fixed";
  s.objects.push_back(zone);  // no color recorded
  return s;
}

Task sample_task() {
  Task t;
  t.id = k_task_id;
  t.skill_id = k_skill_id;
  t.instruction = "put the blue block left of the red block";
  t.scene = two_blocks();
  t.code = "move_block_next_to(blue, red)\n";
  t.final_scene = two_blocks();
  t.final_scene->objects[0].position = {0.5, 0.05, 0.02};
  t.checks = {"left_of(blue_block, red_block)"};
  t.seeds = {{"rollout", 42}, {"jitter", -7}};
  t.provenance = {{"model", "gpt-4o"}, {"session", "s-1"}};
  t.created = "2026-01-02T03:04:05Z";
  return t;
}

// The message of a reader's error, or "ok".
template <typename T>
std::string error_of(const Result<T>& r) {
  return r ? std::string("ok") : r.error().message;
}

Json task_json() { return to_json(sample_task()); }

// ---- round trips ------------------------------------------------------------------------------

TEST(SkillMeta, RoundTrip) {
  SkillMeta m{k_skill_id, "move_block_next_to", SkillStatus::implemented, "2026-01-02T03:04:05Z", "Moves a block."};
  Json j = to_json(m);
  EXPECT_EQ(j.at("format_version"), k_skill_format);
  EXPECT_EQ(j.at("status"), "implemented");
  auto back = skill_meta_from_json(Json::parse(canonical(j)), "skills/move_block_next_to.json");
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(back->id, m.id);
  EXPECT_EQ(back->name, m.name);
  EXPECT_EQ(back->status, m.status);
  EXPECT_EQ(back->created, m.created);
  EXPECT_EQ(back->description, m.description);
  EXPECT_EQ(canonical(to_json(*back)), canonical(j));
}

TEST(Scene, RoundTripKeepsEveryField) {
  Scene s = two_blocks();
  s.name = "two_blocks";
  Json j = to_json(s);
  EXPECT_TRUE(j.at("objects")[2].at("color").is_null());
  EXPECT_FALSE(j.at("objects")[0].contains("mass"));
  auto back = scene_from_json(Json::parse(canonical(j)), "scenes/two_blocks.json");
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(back->name, "two_blocks");
  ASSERT_EQ(back->objects.size(), 3u);
  const SceneObject& red = back->objects[1];
  EXPECT_EQ(red.id, "red_block");
  EXPECT_EQ(red.color, "red");
  EXPECT_EQ(red.size, (std::array<double, 3>{0.04, 0.04, 0.04}));
  EXPECT_EQ(red.position, (std::array<double, 3>{0.5, 0.1, 0.02}));
  EXPECT_EQ(red.quaternion[2], 0.7071067811865476);
  EXPECT_EQ(red.mass, 0.2);
  EXPECT_EQ(red.friction, 0.6);
  EXPECT_FALSE(back->objects[0].mass.has_value());
  EXPECT_EQ(back->objects[2].color, "");
  EXPECT_EQ(back->objects[2].category, "fixed");
  EXPECT_EQ(canonical(to_json(*back)), canonical(j));
}

// inertia: optional (a scene without it keeps its bytes), three principal moments, each > 0 and
// at most the sum of the other two (else no rigid body has them).
TEST(Scene, InertiaIsOptionalAndARigidBodys) {
  Scene s = two_blocks();
  EXPECT_FALSE(to_json(s).at("objects")[0].contains("inertia"));
  s.objects[0].inertia = std::array<double, 3>{1, 1, 1};
  Json j = to_json(s);
  EXPECT_EQ(j.at("objects")[0].at("inertia"), Json({1, 1, 1}));
  auto back = scene_from_json(Json::parse(canonical(j)), "s.json");
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(back->objects[0].inertia, (std::array<double, 3>{1, 1, 1}));
  EXPECT_FALSE(back->objects[1].inertia.has_value());
  EXPECT_EQ(canonical(to_json(*back)), canonical(j));
  j.at("objects")[0]["inertia"] = {1, 0, 1};
  EXPECT_EQ(error_of(scene_from_json(j, "s.json")), "s.json: $.objects[0].inertia[1]: must be greater than 0");
  j.at("objects")[0]["inertia"] = {1, 1, 2.5};
  EXPECT_EQ(error_of(scene_from_json(j, "s.json")),
            "s.json: $.objects[0].inertia: is no rigid body's: each moment must be at most the sum of the other two");
  j.at("objects")[0]["inertia"] = {1, 1};
  EXPECT_EQ(error_of(scene_from_json(j, "s.json")), "s.json: $.objects[0].inertia: expected 3 numbers, got 2");
  j.at("objects")[0]["inertia"] = {2e6, 2e6, 2e6};
  EXPECT_EQ(error_of(scene_from_json(j, "s.json")), "s.json: $.objects[0].inertia[0]: must be at most 1e6 kg m^2");
  j.at("objects")[0]["inertia"] = {1, 1, 1};
  j.at("objects")[0]["type"] = "zone";
  EXPECT_EQ(error_of(scene_from_json(j, "s.json")), "s.json: $.objects[0].inertia: a zone is not simulated: it has no inertia");
}

TEST(Scene, DefaultsForOptionalFields) {
  Json j = {{"format_version", 1},
            {"objects", {{{"id", "a"}, {"type", "cylinder"}, {"size", {0.02, 0.02, 0.05}}, {"position", {0.5, 0, 0.025}}}}}};
  auto s = scene_from_json(j, "scenes/x.json");
  ASSERT_TRUE(s) << s.error().message;
  EXPECT_EQ(s->objects[0].quaternion, (std::array<double, 4>{0, 0, 0, 1}));
  EXPECT_EQ(s->objects[0].category, "rigid");
  EXPECT_EQ(s->objects[0].color, "");
}

TEST(Task, RoundTrip) {
  Task t = sample_task();
  auto back = task_from_json(Json::parse(canonical(to_json(t))), task_path(t.id));
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(back->id, t.id);
  EXPECT_EQ(back->skill_id, t.skill_id);
  EXPECT_EQ(back->instruction, t.instruction);
  EXPECT_EQ(back->code, t.code);
  ASSERT_TRUE(back->final_scene.has_value());
  EXPECT_EQ(back->final_scene->objects[0].position, (std::array<double, 3>{0.5, 0.05, 0.02}));
  EXPECT_EQ(back->scene.objects.size(), 3u);
  EXPECT_EQ(back->checks, t.checks);
  EXPECT_EQ(back->seeds, t.seeds);
  EXPECT_EQ(back->provenance, t.provenance);
  EXPECT_EQ(back->created, t.created);
  EXPECT_EQ(canonical(to_json(*back)), canonical(to_json(t)));
}

TEST(Task, WithoutFinalScene) {
  Task t = sample_task();
  t.final_scene.reset();
  Json j = to_json(t);
  EXPECT_TRUE(j.at("final_scene").is_null());
  auto back = task_from_json(j, task_path(t.id));
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_FALSE(back->final_scene.has_value());
}

// known_bad: written only when set (older records keep their bytes), read back, and one
// non-empty line when present.
TEST(Task, KnownBadIsOptionalAndOneLine) {
  Task t = sample_task();
  EXPECT_FALSE(to_json(t).contains("known_bad"));
  t.known_bad = "stale initial scene; no final scene";
  Json j = to_json(t);
  EXPECT_EQ(j.at("known_bad"), "stale initial scene; no final scene");
  auto back = task_from_json(j, task_path(t.id));
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(back->known_bad, t.known_bad);
  j["known_bad"] = "";
  EXPECT_EQ(error_of(task_from_json(j, "t.json")), "t.json: $.known_bad: must not be empty when present");
  j["known_bad"] = "two\nlines";
  EXPECT_EQ(error_of(task_from_json(j, "t.json")), "t.json: $.known_bad: must be one line");
}

TEST(RepoConfig, RoundTrip) {
  RepoConfig c;
  c.primitive_api = "cap_options-2";
  c.simulator = "simbody";
  c.tolerance_xy_mm = 12.5;
  c.tolerance_z_mm = 4;
  c.tolerance_yaw_deg = 7;
  auto back = config_from_json(Json::parse(canonical(to_json(c))), "skl.json");
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(back->primitive_api, "cap_options-2");
  EXPECT_EQ(back->simulator, "simbody");
  EXPECT_EQ(back->tolerance_xy_mm, 12.5);
  EXPECT_EQ(back->tolerance_z_mm, 4);
  EXPECT_EQ(back->tolerance_yaw_deg, 7);
  EXPECT_EQ(canonical(to_json(*back)), canonical(to_json(c)));
}

// ---- readers reject bad records, naming the JSON path -----------------------------------------

TEST(TaskReader, WrongTypeAtInstruction) {
  Json j = task_json();
  j["instruction"] = 5;
  EXPECT_EQ(error_of(task_from_json(j, "tasks/x.json")), "tasks/x.json: $.instruction: expected a string, got integer");
}

TEST(TaskReader, MissingField) {
  Json j = task_json();
  j.erase("code");
  EXPECT_EQ(error_of(task_from_json(j, "t.json")), "t.json: $.code: missing");
}

TEST(TaskReader, NonPositiveSizeDeepInTheScene) {
  Json j = task_json();
  j["scene"]["objects"][1]["size"][2] = 0;
  EXPECT_EQ(error_of(task_from_json(j, "t.json")), "t.json: $.scene.objects[1].size[2]: must be greater than 0");
  j["scene"]["objects"][1]["size"][2] = -0.01;
  EXPECT_EQ(error_of(task_from_json(j, "t.json")), "t.json: $.scene.objects[1].size[2]: must be greater than 0");
}

TEST(TaskReader, WrongShapes) {
  Json j = task_json();
  j["scene"]["objects"][0]["position"] = {0.1, 0.2};
  EXPECT_EQ(error_of(task_from_json(j, "t.json")), "t.json: $.scene.objects[0].position: expected 3 numbers, got 2");
  j = task_json();
  j["final_scene"]["objects"][2]["position"][1] = "0.3";
  EXPECT_EQ(error_of(task_from_json(j, "t.json")),
            "t.json: $.final_scene.objects[2].position[1]: expected a number, got string");
  j = task_json();
  j["checks"] = {"on(a, b)", 3};
  EXPECT_EQ(error_of(task_from_json(j, "t.json")), "t.json: $.checks[1]: expected a string, got integer");
  j = task_json();
  j["seeds"]["rollout"] = 1.5;
  EXPECT_EQ(error_of(task_from_json(j, "t.json")), "t.json: $.seeds.rollout: expected an integer, got number");
  j = task_json();
  j["provenance"]["model"] = false;
  EXPECT_EQ(error_of(task_from_json(j, "t.json")), "t.json: $.provenance.model: expected a string, got boolean");
  j = task_json();
  j["scene"]["objects"][0]["type"] = "sphere";
  EXPECT_EQ(error_of(task_from_json(j, "t.json")),
            "t.json: $.scene.objects[0].type: expected block, cylinder or zone, got 'sphere'");
  j = task_json();
  j["scene"] = {1, 2};
  EXPECT_EQ(error_of(task_from_json(j, "t.json")), "t.json: $.scene: expected an object, got array");
  EXPECT_EQ(error_of(task_from_json(Json::array(), "t.json")), "t.json: $: expected an object, got array");
}

TEST(TaskReader, UnknownFieldAtAnyDepth) {
  Json j = task_json();
  j["instructions"] = "typo";
  EXPECT_EQ(error_of(task_from_json(j, "t.json")), "t.json: $.instructions: unknown field");
  j = task_json();
  j["scene"]["objects"][1]["colour"] = "red";
  EXPECT_EQ(error_of(task_from_json(j, "t.json")), "t.json: $.scene.objects[1].colour: unknown field");
  j = task_json();
  j["final_scene"]["lighting"] = "dim";
  EXPECT_EQ(error_of(task_from_json(j, "t.json")), "t.json: $.final_scene.lighting: unknown field");
}

TEST(TaskReader, BadIds) {
  Json j = task_json();
  j["id"] = "tk-123";
  EXPECT_EQ(error_of(task_from_json(j, "t.json")), "t.json: $.id: expected 'tk-' and 16 hex digits, got 'tk-123'");
  j["id"] = "tk-0123456789ABCDEF";  // upper case is not an id skl writes
  EXPECT_EQ(error_of(task_from_json(j, "t.json")).find("t.json: $.id: "), 0u);
  j = task_json();
  j["skill"] = "tk-0123456789abcdef";
  EXPECT_EQ(error_of(task_from_json(j, "t.json")).find("t.json: $.skill: expected a skill id"), 0u);
}

TEST(TaskReader, NewerFormatVersion) {
  Json j = task_json();
  j["format_version"] = 2;
  EXPECT_EQ(error_of(task_from_json(j, "t.json")),
            "t.json: $.format_version: task record format 2 is newer than this skl supports (1); upgrade skl");
  j = task_json();
  j["scene"]["format_version"] = 9;
  EXPECT_EQ(error_of(task_from_json(j, "t.json")),
            "t.json: $.scene.format_version: scene format 9 is newer than this skl supports (1); upgrade skl");
}

TEST(TaskReader, QuaternionNotUnit) {
  Json j = task_json();
  j["scene"]["objects"][1]["quaternion"] = {0, 0, 0.5, 0.5};
  EXPECT_EQ(error_of(task_from_json(j, "t.json")), "t.json: $.scene.objects[1].quaternion: is not a unit quaternion");
  j["scene"]["objects"][1]["quaternion"] = {0, 0, 0, 0};
  EXPECT_EQ(error_of(task_from_json(j, "t.json")), "t.json: $.scene.objects[1].quaternion: is not a unit quaternion");
  j["scene"]["objects"][1]["quaternion"] = {0, 0, 1};
  EXPECT_EQ(error_of(task_from_json(j, "t.json")),
            "t.json: $.scene.objects[1].quaternion: expected 4 numbers (x y z w), got 3");
  // Rounding in a hand-written record is tolerated.
  j["scene"]["objects"][1]["quaternion"] = {0, 0, 0.7071, 0.7071};
  EXPECT_EQ(error_of(task_from_json(j, "t.json")), "ok");
}

TEST(TaskReader, DuplicateObjectId) {
  Json j = task_json();
  j["scene"]["objects"][2]["id"] = "blue_block";
  EXPECT_EQ(error_of(task_from_json(j, "t.json")), "t.json: $.scene.objects[2].id: duplicate object id 'blue_block'");
}

TEST(TaskReader, OtherValueChecks) {
  Json j = task_json();
  j["instruction"] = "";
  EXPECT_EQ(error_of(task_from_json(j, "t.json")), "t.json: $.instruction: must not be empty");
  j = task_json();
  j["scene"]["objects"][0]["mass"] = 0;
  EXPECT_EQ(error_of(task_from_json(j, "t.json")), "t.json: $.scene.objects[0].mass: must be greater than 0");
  j = task_json();
  j["scene"]["objects"][0]["friction"] = -1;
  EXPECT_EQ(error_of(task_from_json(j, "t.json")), "t.json: $.scene.objects[0].friction: must not be negative");
  j = task_json();
  j["scene"]["objects"][0]["category"] = "soft";
  EXPECT_EQ(error_of(task_from_json(j, "t.json")),
            "t.json: $.scene.objects[0].category: expected rigid or fixed, got 'soft'");
  j = task_json();
  j["scene"]["objects"][0]["id"] = "";
  EXPECT_EQ(error_of(task_from_json(j, "t.json")), "t.json: $.scene.objects[0].id: must not be empty");
}

TEST(SkillMetaReader, RejectsBadRecords) {
  Json good = to_json(SkillMeta{k_skill_id, "pick_up", SkillStatus::proposed, "2026-01-02T03:04:05Z", ""});
  ASSERT_EQ(error_of(skill_meta_from_json(good, "s.json")), "ok");
  Json j = good;
  j["id"] = "sk-nothex000000000";
  EXPECT_EQ(error_of(skill_meta_from_json(j, "s.json")), "s.json: $.id: expected 'sk-' and 16 hex digits, got 'sk-nothex000000000'");
  j = good;
  j["name"] = "pick-up";
  EXPECT_EQ(error_of(skill_meta_from_json(j, "s.json")).find("s.json: $.name: invalid skill name 'pick-up'"), 0u);
  j = good;
  j["status"] = "done";
  EXPECT_EQ(error_of(skill_meta_from_json(j, "s.json")), "s.json: $.status: expected proposed, implemented or accepted, got 'done'");
  j = good;
  j["extra"] = 1;
  EXPECT_EQ(error_of(skill_meta_from_json(j, "s.json")), "s.json: $.extra: unknown field");
  j = good;
  j["format_version"] = 3;
  EXPECT_EQ(error_of(skill_meta_from_json(j, "s.json")),
            "s.json: $.format_version: skill record format 3 is newer than this skl supports (1); upgrade skl");
  j = good;
  j["created"] = 17;
  EXPECT_EQ(error_of(skill_meta_from_json(j, "s.json")), "s.json: $.created: expected a string, got integer");
}

TEST(SceneReader, RejectsBadRecords) {
  Json good = to_json(two_blocks());
  ASSERT_EQ(error_of(scene_from_json(good, "scenes/s.json")), "ok");
  Json j = good;
  j["objects"][1]["size"][2] = 0;
  EXPECT_EQ(error_of(scene_from_json(j, "scenes/s.json")), "scenes/s.json: $.objects[1].size[2]: must be greater than 0");
  j = good;
  j["objects"][1]["id"] = "blue_block";
  EXPECT_EQ(error_of(scene_from_json(j, "scenes/s.json")), "scenes/s.json: $.objects[1].id: duplicate object id 'blue_block'");
  j = good;
  j["objects"] = "none";
  EXPECT_EQ(error_of(scene_from_json(j, "scenes/s.json")), "scenes/s.json: $.objects: expected an array, got string");
  j = good;
  j["objects"][0] = 7;
  EXPECT_EQ(error_of(scene_from_json(j, "scenes/s.json")), "scenes/s.json: $.objects[0]: expected an object, got integer");
  j = good;
  j["name"] = "../../etc/passwd";
  EXPECT_EQ(error_of(scene_from_json(j, "scenes/s.json")).find("scenes/s.json: $.name: invalid scene name"), 0u);
}

TEST(ConfigReader, RejectsBadRecords) {
  Json good = to_json(RepoConfig{});
  ASSERT_EQ(error_of(config_from_json(good, "skl.json")), "ok");
  Json j = good;
  j["format_version"] = 2;
  EXPECT_EQ(error_of(config_from_json(j, "skl.json")),
            "skl.json: $.format_version: repository configuration format 2 is newer than this skl supports (1); upgrade skl");
  j = good;
  j["tolerances"]["z_mm"] = 0;
  EXPECT_EQ(error_of(config_from_json(j, "skl.json")), "skl.json: $.tolerances.z_mm: must be greater than 0");
  j = good;
  j["tolerances"]["xy_mm"] = "10";
  EXPECT_EQ(error_of(config_from_json(j, "skl.json")), "skl.json: $.tolerances.xy_mm: expected a number, got string");
  j = good;
  j["primitive_api"] = nullptr;
  EXPECT_EQ(error_of(config_from_json(j, "skl.json")), "skl.json: $.primitive_api: expected a string, got null");
}

TEST(ConfigReader, RejectsUnknownFields) {
  // A typo in the hand-edited skl.json must not be silently ignored.
  Json j = to_json(RepoConfig{});
  j["tolerance"] = {{"xy_mm", 3}};
  EXPECT_EQ(error_of(config_from_json(j, "skl.json")), "skl.json: $.tolerance: unknown field");
  j = to_json(RepoConfig{});
  j["tolerances"]["xy"] = 3;
  EXPECT_EQ(error_of(config_from_json(j, "skl.json")), "skl.json: $.tolerances.xy: unknown field");
  j = to_json(RepoConfig{});
  j["simulator"]["engin"] = "mujoco";
  EXPECT_EQ(error_of(config_from_json(j, "skl.json")), "skl.json: $.simulator.engin: unknown field");
}

// ---- names and ids ------------------------------------------------------------------------------

TEST(SkillName, AcceptsPythonIdentifiers) {
  for (const char* name : {"move_block", "_private", "A", "x1", "MoveBlock2", "__dunder__", "match", "case", "_",
                           "print", "Pass", "nonlocal_"}) {
    auto st = check_skill_name(name);
    EXPECT_TRUE(st) << name << ": " << st.error().message;
  }
  EXPECT_TRUE(check_skill_name(std::string(100, 'a')));
}

TEST(SkillName, RejectsWhatIsNotAnIdentifier) {
  auto msg = [](std::string_view n) { return error_of(check_skill_name(n)); };
  EXPECT_EQ(msg(""), "a skill name must not be empty");
  EXPECT_EQ(msg("1move"), "invalid skill name '1move': it must start with a letter or '_'");
  EXPECT_EQ(msg("move-block"), "invalid skill name 'move-block': character '-' is not allowed");
  EXPECT_EQ(msg("move block"), "invalid skill name 'move block': character ' ' is not allowed");
  EXPECT_EQ(msg("a.b"), "invalid skill name 'a.b': character '.' is not allowed");
  EXPECT_EQ(msg("caf\xc3\xa9").find("invalid skill name"), 0u);
  EXPECT_EQ(msg(std::string(101, 'a')), "skill name '" + std::string(101, 'a') + "' is longer than 100 characters");
  EXPECT_EQ(check_skill_name("1move").error().kind, ErrorKind::invalid);
  EXPECT_FALSE(check_skill_name("1move").error().hint.empty());
}

TEST(SkillName, RejectsEveryPythonKeyword) {
  for (const char* kw : {"False", "None", "True", "and", "as", "assert", "async", "await", "break", "class",
                         "continue", "def", "del", "elif", "else", "except", "finally", "for", "from", "global", "if",
                         "import", "in", "is", "lambda", "nonlocal", "not", "or", "pass", "raise", "return", "try",
                         "while", "with", "yield"}) {
    EXPECT_EQ(error_of(check_skill_name(kw)), std::string("invalid skill name '") + kw + "': it is a Python keyword");
  }
}

TEST(SceneName, Rules) {
  EXPECT_TRUE(check_scene_name("two-blocks.v2_final"));
  EXPECT_FALSE(check_scene_name(""));
  EXPECT_FALSE(check_scene_name(".hidden"));
  EXPECT_FALSE(check_scene_name("-flag"));
  EXPECT_FALSE(check_scene_name("a/b"));
  EXPECT_FALSE(check_scene_name(std::string(101, 'a')));
}

TEST(Ids, FreshIdsAreWellFormedAndDistinct) {
  std::string a = new_skill_id(), b = new_skill_id(), t = new_task_id();
  EXPECT_TRUE(is_skill_id(a)) << a;
  EXPECT_TRUE(is_task_id(t)) << t;
  EXPECT_NE(a, b);
  EXPECT_FALSE(is_task_id(a));
  EXPECT_FALSE(is_skill_id(t));
  EXPECT_FALSE(is_skill_id("sk-0123456789abcde"));    // 15 digits
  EXPECT_FALSE(is_skill_id("sk-0123456789abcdef0"));  // 17 digits
  EXPECT_FALSE(is_skill_id("sk-0123456789abcdeg"));
}

TEST(Paths, RecordPaths) {
  EXPECT_EQ(skill_source_path("pick"), "skills/pick.py");
  EXPECT_EQ(skill_meta_path("pick"), "skills/pick.json");
  EXPECT_EQ(task_path(k_task_id), std::string("tasks/") + k_task_id + ".json");
  EXPECT_EQ(scene_path("table"), "scenes/table.json");
}

// ---- validate_record ----------------------------------------------------------------------------

TEST(ValidateRecord, DispatchesByPath) {
  std::string meta = canonical(to_json(SkillMeta{k_skill_id, "pick", SkillStatus::proposed, "2026-01-01T00:00:00Z", ""}));
  std::string task = canonical(task_json());
  std::string scene = canonical(to_json(two_blocks()));
  std::string config = canonical(to_json(RepoConfig{}));
  EXPECT_EQ(error_of(validate_record("skills/pick.json", meta)), "ok");
  EXPECT_EQ(error_of(validate_record(task_path(k_task_id), task)), "ok");
  EXPECT_EQ(error_of(validate_record("scenes/table.json", scene)), "ok");
  EXPECT_EQ(error_of(validate_record("skl.json", config)), "ok");
  // The same text read as the record another path says it is fails as that record.
  EXPECT_EQ(error_of(validate_record("skills/pick.json", task)), "skills/pick.json: $.checks: unknown field");
  EXPECT_EQ(error_of(validate_record("scenes/table.json", meta)), "scenes/table.json: $.created: unknown field");
  EXPECT_EQ(error_of(validate_record("skl.json", scene)).find("skl.json: $."), 0u);
  EXPECT_EQ(error_of(validate_record(task_path(k_task_id), config)).find("tasks/"), 0u);
  // JSON files at paths that hold no record kind have no schema to check.
  EXPECT_EQ(error_of(validate_record("notes/extra.json", "{\"anything\": [1]}")), "ok");
}

TEST(ValidateRecord, SyntaxErrorsNameThePath) {
  EXPECT_EQ(error_of(validate_record("skills/pick.json", "{\n  \"id\": \n")).find("skills/pick.json: invalid JSON at line 3"), 0u)
      << error_of(validate_record("skills/pick.json", "{\n  \"id\": \n"));
}

TEST(ValidateRecord, RejectsNameFileMismatch) {
  std::string meta = canonical(to_json(SkillMeta{k_skill_id, "pick", SkillStatus::proposed, "2026-01-01T00:00:00Z", ""}));
  EXPECT_EQ(error_of(validate_record("skills/place.json", meta)),
            "skills/place.json: $.name: 'pick' does not match the file name");
  EXPECT_EQ(error_of(validate_record("tasks/tk-0000000000000000.json", canonical(task_json()))),
            std::string("tasks/tk-0000000000000000.json: $.id: '") + k_task_id + "' does not match the file name");
  Scene s = two_blocks();
  s.name = "two_blocks";
  EXPECT_EQ(error_of(validate_record("scenes/two_blocks.json", canonical(to_json(s)))), "ok");
  EXPECT_EQ(error_of(validate_record("scenes/other.json", canonical(to_json(s)))),
            "scenes/other.json: $.name: 'two_blocks' does not match the file name");
}

}  // namespace
}  // namespace skl::format
