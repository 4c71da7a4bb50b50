#include "repo_format/json_io.h"

#include <gtest/gtest.h>

namespace skl::format {
namespace {

TEST(Canonical, SortsKeysIndentsTwoSpacesAndEndsWithNewline) {
  Json j = Json::parse(R"({"zeta": 1, "alpha": {"y": [1, 2], "b": "x"}, "mid": null})");
  EXPECT_EQ(canonical(j),
            "{\n"
            "  \"alpha\": {\n"
            "    \"b\": \"x\",\n"
            "    \"y\": [\n"
            "      1,\n"
            "      2\n"
            "    ]\n"
            "  },\n"
            "  \"mid\": null,\n"
            "  \"zeta\": 1\n"
            "}\n");
}

TEST(Canonical, InsertionOrderDoesNotMatter) {
  Json a, b;
  a["b"] = 1;
  a["a"] = 2;
  b["a"] = 2;
  b["b"] = 1;
  EXPECT_EQ(canonical(a), canonical(b));
  EXPECT_EQ(canonical(a), "{\n  \"a\": 2,\n  \"b\": 1\n}\n");
}

TEST(Canonical, EmptyContainersAndScalars) {
  EXPECT_EQ(canonical(Json::object()), "{}\n");
  EXPECT_EQ(canonical(Json::array()), "[]\n");
  EXPECT_EQ(canonical(Json("a\"b")), "\"a\\\"b\"\n");
  EXPECT_EQ(canonical(Json(true)), "true\n");
}

TEST(Canonical, KeepsUtf8AsItIs) {
  // Not \u escapes: diffs of records with names in other scripts stay readable.
  Json j = {{"color", "grün"}};
  EXPECT_EQ(canonical(j), "{\n  \"color\": \"grün\"\n}\n");
}

TEST(Canonical, StableAcrossParseDumpRoundTrips) {
  Json j = Json::parse(R"({"size": [0.05, 0.1, 1e-3], "pos": [0.1, -0.25, 0.3333333333333333],
                           "n": 12345678901234, "s": "tab\there", "nested": {"k": [true, false, null, {}]}})");
  std::string once = canonical(j);
  auto reparsed = parse_json(once, "x.json");
  ASSERT_TRUE(reparsed) << reparsed.error().message;
  std::string twice = canonical(*reparsed);
  EXPECT_EQ(once, twice);
  EXPECT_EQ(*reparsed, j);  // numbers survive exactly
  auto again = parse_json(twice, "x.json");
  ASSERT_TRUE(again);
  EXPECT_EQ(canonical(*again), once);
}

TEST(Canonical, RejectsInvalidUtf8InsteadOfWritingIt) {
  Json j = std::string("\xff\xfe");
  EXPECT_THROW(canonical(j), Json::exception);
}

TEST(ParseJson, ParsesValidText) {
  auto j = parse_json("{\"a\": [1, 2]}", "t.json");
  ASSERT_TRUE(j) << j.error().message;
  EXPECT_EQ(j->at("a").size(), 2u);
}

TEST(ParseJson, ErrorNamesSourceLineAndColumn) {
  // The 'x' is on line 3, column 8.
  auto j = parse_json("{\n  \"a\": 1,\n  \"b\": x\n}\n", "tasks/tk-1.json");
  ASSERT_FALSE(j);
  EXPECT_EQ(j.error().kind, ErrorKind::invalid);
  const std::string& m = j.error().message;
  EXPECT_EQ(m.rfind("tasks/tk-1.json: invalid JSON at line 3, column 8: ", 0), 0u) << m;
  EXPECT_EQ(m.find("[json.exception"), std::string::npos) << "library prefix leaked: " << m;
}

TEST(ParseJson, ErrorOnFirstLine) {
  auto j = parse_json("[1,,2]", "a.json");
  ASSERT_FALSE(j);
  EXPECT_EQ(j.error().message.rfind("a.json: invalid JSON at line 1, column 4: ", 0), 0u) << j.error().message;
}

TEST(ParseJson, ErrorAtStartOfALine) {
  auto j = parse_json("{\"a\": 1,\n}", "b.json");
  ASSERT_FALSE(j);
  EXPECT_EQ(j.error().message.rfind("b.json: invalid JSON at line 2, column 1: ", 0), 0u) << j.error().message;
}

TEST(ParseJson, TruncatedTextPointsPastTheEnd) {
  auto j = parse_json("{\"a\": [1,\n  2", "c.json");
  ASSERT_FALSE(j);
  EXPECT_EQ(j.error().message.rfind("c.json: invalid JSON at line 2, column 4: ", 0), 0u) << j.error().message;
}

TEST(ParseJson, EmptyText) {
  auto j = parse_json("", "empty.json");
  ASSERT_FALSE(j);
  EXPECT_EQ(j.error().message.rfind("empty.json: invalid JSON at line 1, column 1: ", 0), 0u) << j.error().message;
}

// Found by tests/fuzz/fuzz_scene (corpus/scene/number-out-of-range.json): nlohmann throws
// out_of_range, not parse_error, for a number no double holds, and it escaped as an internal error.
TEST(ParseJson, NumberOutOfRangeIsAnErrorNamingSourceLineAndColumn) {
  auto j = parse_json("{\"objects\": [\n  {\"size\": [1e999, 1, 1]}]}", "scenes/big.json");
  ASSERT_FALSE(j);
  EXPECT_EQ(j.error().kind, ErrorKind::invalid);
  EXPECT_EQ(j.error().message, "scenes/big.json: invalid JSON at line 2, column 13: the number 1e999 is out of range");
  auto neg = parse_json("-1e400", "n.json");
  ASSERT_FALSE(neg);
  EXPECT_EQ(neg.error().message, "n.json: invalid JSON at line 1, column 1: the number -1e400 is out of range");
}

TEST(Fields, AccessorsNameTheJsonPath) {
  Json j = {{"s", 1}, {"n", "x"}, {"i", 1.5}, {"b", "no"}, {"o", 3}, {"a", {}}};
  Fields f(j, "$.thing");
  auto path_of = [](auto&& fn) -> std::string {
    try {
      fn();
    } catch (const PathError& e) {
      return e.path + ": " + e.message;
    }
    return "no error";
  };
  EXPECT_EQ(path_of([&] { f.str("s"); }), "$.thing.s: expected a string, got integer");
  EXPECT_EQ(path_of([&] { f.num("n"); }), "$.thing.n: expected a number, got string");
  EXPECT_EQ(path_of([&] { f.integer("i"); }), "$.thing.i: expected an integer, got number");
  EXPECT_EQ(path_of([&] { f.boolean("b"); }), "$.thing.b: expected true or false, got string");
  EXPECT_EQ(path_of([&] { f.object("o"); }), "$.thing.o: expected an object, got integer");
  EXPECT_EQ(path_of([&] { f.array("o"); }), "$.thing.o: expected an array, got integer");
  EXPECT_EQ(path_of([&] { f.str("missing"); }), "$.thing.missing: missing");
  EXPECT_EQ(path_of([&] { f.only({"s", "n", "i", "b", "o"}); }), "$.thing.a: unknown field");
  EXPECT_EQ(f.opt_str("missing", "dflt"), "dflt");
  EXPECT_EQ(f.opt_num("missing", 2.5), 2.5);
}

TEST(Fields, FormatVersion) {
  auto version_error = [](const Json& j) -> std::string {
    try {
      check_format_version(Fields(j, "$"), 1, "task record");
    } catch (const PathError& e) {
      return e.path + ": " + e.message;
    }
    return "ok";
  };
  EXPECT_EQ(version_error({{"format_version", 1}}), "ok");
  EXPECT_EQ(version_error({{"format_version", 2}}),
            "$.format_version: task record format 2 is newer than this skl supports (1); upgrade skl");
  EXPECT_EQ(version_error({{"format_version", 0}}), "$.format_version: must be at least 1");
  EXPECT_EQ(version_error({{"format_version", "1"}}), "$.format_version: expected an integer, got string");
  EXPECT_EQ(version_error(Json::object()), "$.format_version: missing");
}

}  // namespace
}  // namespace skl::format
