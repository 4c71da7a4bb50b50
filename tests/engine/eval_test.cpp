// Evaluation suites (engine/eval/suite.h) and results (engine/eval/eval.h): strict case files with
// clear errors, the shipped suite, the Wilson interval, a result that reads back as written.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "engine/eval/eval.h"
#include "engine/eval/suite.h"
#include "tests/support/temp_dir.h"

namespace skl::engine {
namespace {

const char* k_good = R"J({"format_version": 1, "id": "zone-red", "kind": "put in zone",
  "instruction": "put the red block in the zone", "scene": "1 red block, 1 zone", "seeds": [1, 2],
  "checks": ["in_zone('red_block_1', 'zone_1')"]})J";

std::string write_suite(const std::string& dir, const std::map<std::string, std::string>& files) {
  std::filesystem::create_directories(dir);
  for (const auto& [name, text] : files) std::ofstream(dir + "/" + name) << text;
  return dir;
}

std::string error_of(const Result<Suite>& r) { return r ? std::string("(loaded)") : r.error().message; }

std::string with(const std::string& key, const std::string& value) {
  auto j = format::Json::parse(k_good);
  j[key] = format::Json::parse(value);
  return j.dump();
}

TEST(EvalSuite, ReadsAFolderOfCases) {
  testing::TempDir t;
  auto s = load_suite(write_suite(t.path() + "/mine", {{"zone-red.json", k_good}, {"README.md", "not a case"}}));
  ASSERT_TRUE(s) << s.error().message;
  EXPECT_EQ(s->name, "mine");
  ASSERT_EQ(s->cases.size(), 1u);
  EXPECT_EQ(s->cases[0].seeds, (std::vector<std::uint64_t>{1, 2}));
  EXPECT_EQ(s->cases[0].spec, "1 red block, 1 zone");
  EXPECT_EQ(s->hash.size(), 64u);
  auto scene = case_scene(s->cases[0], 2);
  ASSERT_TRUE(scene);
  EXPECT_EQ(scene->objects.size(), 2u);
  // The hash follows the bytes of the cases.
  auto again = load_suite(write_suite(t.path() + "/other", {{"zone-red.json", with("seeds", "[1, 3]")}}));
  ASSERT_TRUE(again) << again.error().message;
  EXPECT_NE(again->hash, s->hash);
}

TEST(EvalSuite, BadCaseFilesAreClearErrors) {
  testing::TempDir t;
  int n = 0;
  auto bad = [&](const std::string& name, const std::string& text) {
    return error_of(load_suite(write_suite(t.path() + "/s" + std::to_string(++n), {{name, text}})));
  };
  EXPECT_NE(bad("zone-red.json", "{not json").find("s1/zone-red.json"), std::string::npos);
  EXPECT_EQ(bad("zone-red.json", with("colour", "1")), "s2/zone-red.json: $.colour: unknown field");
  EXPECT_NE(bad("other.json", k_good).find("$.id: is 'zone-red' but the file is other.json"), std::string::npos);
  EXPECT_NE(bad("zone-red.json", with("seeds", "[]")).find("$.seeds: must hold 1 to 100 seeds"), std::string::npos);
  EXPECT_NE(bad("zone-red.json", with("seeds", "[1, 1]")).find("$.seeds[1]: repeats seed 1"), std::string::npos);
  EXPECT_NE(bad("zone-red.json", with("seeds", "[-1]")).find("$.seeds[0]: expected a non-negative integer"), std::string::npos);
  EXPECT_NE(bad("zone-red.json", with("checks", "[]")).find("$.checks: must hold at least one check"), std::string::npos);
  // A check naming an object the scene does not have, or a function that does not exist.
  EXPECT_NE(bad("zone-red.json", with("checks", "[\"in_zone('blue_block_1', 'zone_1')\"]")).find("$.checks[0]:"), std::string::npos);
  EXPECT_NE(bad("zone-red.json", with("checks", "[\"inzone('red_block_1', 'zone_1')\"]")).find("in_zone"), std::string::npos);
  EXPECT_NE(bad("zone-red.json", with("scene", "\"3 red blokcs\"")).find("$.scene:"), std::string::npos);
  EXPECT_NE(bad("zone-red.json", with("scene", "7")).find("expected a compact spec (a string) or a scene record"), std::string::npos);
  EXPECT_NE(bad("zone-red.json", with("tolerances", "{\"xy_mm\": 0}")).find("$.tolerances.xy_mm: must be within (0, 1000]"),
            std::string::npos);
  EXPECT_NE(bad("zone-red.json", with("format_version", "2")).find("newer"), std::string::npos);
  EXPECT_NE(bad("note.txt", "x").find("holds no case files"), std::string::npos);
  EXPECT_NE(error_of(load_suite(t.path() + "/nowhere")).find("no suite folder or built-in suite named"), std::string::npos);
  // A linked case file is not read (a shared suite is untrusted).
  write_suite(t.path() + "/linked", {});
  std::filesystem::create_symlink("/etc/hostname", t.path() + "/linked/zone-red.json");
  EXPECT_NE(error_of(load_suite(t.path() + "/linked")).find("it is a symbolic link"), std::string::npos);
}

TEST(EvalSuite, TheShippedSuiteLoads) {
  auto names = builtin_suites();
  ASSERT_NE(std::find(names.begin(), names.end(), "tabletop-1"), names.end());
  auto s = load_suite("tabletop-1");
  ASSERT_TRUE(s) << s.error().message;
  EXPECT_EQ(s->origin, "built-in");
  EXPECT_GE(s->cases.size(), 23u);
  int long_horizon = 0;
  for (const auto& c : s->cases) long_horizon += c.primitives >= 15 && c.primitives <= 25;
  EXPECT_GE(long_horizon, 3);
}

TEST(EvalResult, WilsonInterval) {
  auto [lo0, hi0] = wilson_interval(0, 0);
  EXPECT_EQ(lo0, 0);
  EXPECT_EQ(hi0, 1);
  auto [lo, hi] = wilson_interval(8, 10);  // the textbook figures: 0.490 to 0.943
  EXPECT_NEAR(lo, 0.4902, 1e-3);
  EXPECT_NEAR(hi, 0.9433, 1e-3);
  auto [l1, h1] = wilson_interval(1, 1);
  EXPECT_NEAR(l1, 0.2065, 1e-3);
  EXPECT_DOUBLE_EQ(h1, 1.0);
}

TEST(EvalResult, ReadsBackAsWritten) {
  EvalRun r;
  r.suite = "s", r.suite_hash = std::string(64, 'a'), r.mode = "llm", r.model = "m1", r.provider = "replay";
  r.library = true, r.library_rev = "main", r.library_commit = std::string(40, 'b');
  r.seeds = 2, r.stopped = "the service went away", r.actor_family_sha = std::string(64, 'c'), r.skl_version = "9.9";
  r.price_input = 2.5, r.price_output = 10, r.started = "2026-12-18T00:00:00Z", r.interrupted = true;
  EvalAttempt a;
  a.case_id = "c1", a.seed = 3, a.outcome = "check-failed", a.reason = "in_zone does not hold", a.code = "say('x')\n";
  a.checks.push_back({"in_zone('a', 'z')", false, "a is 3 cm outside z"});
  a.prompt_tokens = 10, a.completion_tokens = 5, a.llm_calls = 1, a.llm_ms = 12.5, a.rollout_ms = 800.25;
  a.prompt_sha = std::string(64, 'd'), a.error = "ValueError: x\n  at task.py line 2";
  format::SceneObject obj;
  obj.id = "a", obj.type = "block", obj.size = {0.04, 0.04, 0.04}, obj.position = {0.5, 0, 0.019};
  a.final_scene.objects = {obj};
  EvalAttempt b = a;
  b.seed = 4, b.outcome = "pass", b.reason = "";
  r.attempts = {a, b};
  EvalCaseSummary c;
  c.id = "c1", c.kind = "k", c.attempts = 2, c.passed = 1, c.rate = 0.5;
  r.cases = {c};
  r.total = c;
  auto back = eval_from_json(to_json(r), "r.json");
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(back->model, "m1");
  EXPECT_EQ(back->library_commit, r.library_commit);
  ASSERT_EQ(back->attempts.size(), 2u);
  EXPECT_EQ(back->attempts[0].checks[0].text, "a is 3 cm outside z");
  EXPECT_EQ(back->total.passed, 1);
  EXPECT_EQ(back->total.attempts, 2);
  EXPECT_EQ(to_json(*back).at("cases")[0].at("results"), to_json(r).at("cases")[0].at("results"));
  // Every field but the summaries (recomputed from the attempts) reads back as written.
  format::Json want = to_json(r), got = to_json(*back);
  for (auto* j : {&want, &got}) {
    j->erase("summary");
    for (auto& c : j->at("cases")) c.erase("ci95"), c.erase("outcomes");
  }
  EXPECT_EQ(got.at("cases")[0].at("prompt_tokens"), 20);  // per case: the sum of its attempts
  EXPECT_EQ(got, want);
  EXPECT_NEAR(back->cost(), (20 * 2.5 + 10 * 10) / 1e6, 1e-12);
  EXPECT_EQ(back->cases[0].outcomes, (std::map<std::string, int>{{"check-failed", 1}, {"pass", 1}}));
  EXPECT_FALSE(eval_from_json(format::Json{{"kind", "other"}}, "x.json"));
  EXPECT_NE(eval_from_json(format::Json{{"kind", "skl-eval"}}, "x.json").error().message.find("x.json: not a result"), std::string::npos);
}

}  // namespace
}  // namespace skl::engine
