#include "engine/oracle.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

namespace skl::engine {
namespace {

constexpr double k_pi = 3.14159265358979323846;

// ---- scenes built inline (SI units; a resting object's centre is at z = size.z / 2) -----------

format::SceneObject box(const std::string& id, const std::string& color, std::array<double, 3> size, double x, double y,
                        double yaw_deg = 0) {
  format::SceneObject o;
  o.id = id;
  o.type = "block";
  o.color = color;
  o.size = size;
  o.position = {x, y, size[2] / 2};
  double h = yaw_deg * k_pi / 180 / 2;
  o.quaternion = {0, 0, std::sin(h), std::cos(h)};
  return o;
}
format::SceneObject block(const std::string& id, const std::string& color, double x, double y, double yaw_deg = 0) {
  return box(id, color, {0.04, 0.04, 0.04}, x, y, yaw_deg);
}
format::SceneObject cylinder(const std::string& id, const std::string& color, double x, double y, double yaw_deg = 0) {
  format::SceneObject o = block(id, color, x, y, yaw_deg);
  o.type = "cylinder";
  return o;
}
format::SceneObject zone(const std::string& id, double x, double y, double side = 0.12) {
  format::SceneObject o;
  o.id = id;
  o.type = "zone";
  o.category = "fixed";
  o.size = {side, side, 0.001};
  o.position = {x, y, 0.0005};
  return o;
}
// Rotated by `deg` about the world x axis (tipped sideways), on top of its yaw-free pose.
format::SceneObject tipped(format::SceneObject o, double deg) {
  double h = deg * k_pi / 180 / 2;
  o.quaternion = {std::sin(h), 0, 0, std::cos(h)};
  return o;
}
format::SceneObject at_z(format::SceneObject o, double z) {
  o.position[2] = z;
  return o;
}
format::SceneObject moved(format::SceneObject o, double dx, double dy, double dz = 0) {
  o.position[0] += dx;
  o.position[1] += dy;
  o.position[2] += dz;
  return o;
}

format::Scene scene(std::vector<format::SceneObject> objects) { return {"", std::move(objects)}; }

// Blue on the table at the front left, red at the back right, green on top of red, a zone around
// the blue block and a green cylinder.
format::Scene table() {
  return scene({block("blue_block_1", "blue", 0.6, -0.2), block("red_block_1", "red", 0.4, 0.2),
                at_z(block("green_block_1", "green", 0.4, 0.2), 0.06), zone("zone_1", 0.6, -0.2),
                cylinder("green_cylinder_1", "green", 0.5, 0.0)});
}

::testing::AssertionResult invalid_with(const Status& st, const std::string& part) {
  if (st) return ::testing::AssertionFailure() << "expected an error containing \"" << part << "\", got success";
  if (st.error().kind != ErrorKind::invalid)
    return ::testing::AssertionFailure() << "wrong error kind: " << st.error().message;
  if (st.error().message.find(part) == std::string::npos)
    return ::testing::AssertionFailure() << "message \"" << st.error().message << "\" lacks \"" << part << "\"";
  return ::testing::AssertionSuccess();
}

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

// Evaluates and asserts the outcome; returns the text for further checks.
std::string expect_check(const std::string& expr, const format::Scene& s, bool expected, const Tolerances& tol = {}) {
  EXPECT_TRUE(validate_check(expr, s)) << expr << ": " << validate_check(expr, s).error().message;
  CheckResult r = evaluate_check(expr, s, tol);
  EXPECT_EQ(r.ok, expected) << expr << ": " << r.text;
  EXPECT_EQ(r.expr, expr);
  return r.text;
}

// ---- validation: syntax, functions, arguments, objects --------------------------------------

TEST(OracleValidate, AcceptsTheWholeGrammar) {
  format::Scene s = table();
  for (const char* expr : {
           "on('green_block_1', 'red_block_1')",
           "on(\"green block\", \"red\") and not on('blue_block_1', 'red_block_1')",
           "near('blue_block_1', (0.6, -0.2), tol=0.02) or near('blue_block_1', (0.6, -0.2, 0.02))",
           "stacked(['red_block_1', 'green_block_1'])",
           "stacked(('red_block_1', obj(color='green', type='block'),),)",
           "left_of('blue', 'red', margin=0.1) and right_of('red', 'blue') and in_front_of('blue', 'red')",
           "behind('red', 'blue') and upright('the green cylinder', tol_deg=5) and in_zone('blue', 'zone_1')",
           "distance('blue', 'red') > 0.1 and -x('blue') * 2 + 1.5 / 3 <= +y('red') - z('red')",
           "yaw(obj(id='blue_block_1')) == 0 and 'a' != 'b' and True != False",
       })
    EXPECT_TRUE(validate_check(expr, s)) << expr << ": " << validate_check(expr, s).error().message;
}

// abs(): the distance along one axis, whichever side (blue is at y -0.2, red at 0.2).
TEST(OracleEvaluate, AbsOfANumber) {
  format::Scene s = table();
  expect_check("abs(y('blue') - y('red')) > 0.39 and abs(y('red') - y('blue')) < 0.41", s, true);
  expect_check("abs(y('blue') - y('red')) < 0.1", s, false);
  EXPECT_TRUE(invalid_with(validate_check("abs('blue')", s), "abs()'s 'v' must be a number"));
}

TEST(OracleValidate, SyntaxErrorNamesTheColumn) {
  format::Scene s = table();
  EXPECT_TRUE(invalid_with(validate_check("on('blue', 'red'", s),
                           "column 17: expected ',' or ')' but found the end of the check"));
  EXPECT_TRUE(invalid_with(validate_check("on('blue' 'red')", s), "column 11: expected ',' or ')' but found a string"));
  EXPECT_TRUE(invalid_with(validate_check("on('blue', 'red'))", s), "column 18: unexpected ')' after the end"));
  EXPECT_TRUE(invalid_with(validate_check("x('blue') = 0.5", s), "column 11: '=' is an assignment; compare with '=='"));
  EXPECT_TRUE(invalid_with(validate_check("True && False", s), "column 6: '&&' is not Python; use 'and'"));
  EXPECT_TRUE(invalid_with(validate_check("on('blue, 'red')", s), "unterminated string"));
  EXPECT_TRUE(invalid_with(validate_check("0 < x('blue') < 1", s), "column 15: chained comparisons"));
  EXPECT_TRUE(invalid_with(validate_check("on('blue', @)", s), "column 12: unexpected character '@'"));
  EXPECT_TRUE(invalid_with(validate_check("on(a='blue', 'red')", s), "column 14: a positional argument cannot follow"));
  EXPECT_TRUE(invalid_with(validate_check("on", s), "column 1: on is a function; call it, as on(...)"));
  // Limits keep the recursive parser off the end of the stack.
  EXPECT_TRUE(invalid_with(validate_check(std::string(200, '(') + "True" + std::string(200, ')'), s),
                           "nests deeper than 100 levels"));
  EXPECT_TRUE(validate_check(std::string(60, '-') + "1 < 0", s));
  EXPECT_TRUE(invalid_with(validate_check("True" + std::string(20000, ' '), s), "a check is at most 10000 characters"));
  // The message names the check, so it stands on its own in `skl test` output.
  EXPECT_TRUE(invalid_with(validate_check("on(", s), "check \"on(\", column 4: "));
}

TEST(OracleValidate, UnknownFunctionSuggestsTheNearestName) {
  format::Scene s = table();
  EXPECT_TRUE(
      invalid_with(validate_check("onn('blue', 'red')", s), "column 1: unknown function 'onn' (did you mean 'on'?)"));
  EXPECT_TRUE(invalid_with(validate_check("True and lef_of('blue', 'red')", s),
                           "column 10: unknown function 'lef_of' (did you mean 'left_of'?)"));
  Status far = validate_check("teleport('blue')", s);
  EXPECT_TRUE(invalid_with(far, "unknown function 'teleport'"));
  EXPECT_FALSE(contains(far.error().message, "did you mean"));
  EXPECT_TRUE(contains(far.error().hint, "stacked"));
  EXPECT_TRUE(invalid_with(validate_check("near('blue', 'red', tolerance=0.1)", s),
                           "column 21: near() has no argument 'tolerance'"));
  EXPECT_TRUE(invalid_with(validate_check("upright('blue', tol=3)", s), "(did you mean 'tol_deg'?)"));
  EXPECT_TRUE(invalid_with(validate_check("on(blue_block_1, 'red')", s),
                           "column 4: unknown name 'blue_block_1'; object ids are strings, as 'blue_block_1'"));
  EXPECT_TRUE(invalid_with(validate_check("true", s), "unknown name 'true' (did you mean 'True'?)"));
}

TEST(OracleValidate, WrongArityAndTypes) {
  format::Scene s = table();
  EXPECT_TRUE(invalid_with(validate_check("on('blue')", s), "column 1: on() is missing its argument 'b': on(a, b)"));
  EXPECT_TRUE(
      invalid_with(validate_check("on('blue', 'red', 'green block')", s), "column 19: on() takes 2 arguments, got 3"));
  EXPECT_TRUE(invalid_with(validate_check("x('blue', 'red')", s), "x() takes 1 argument, got 2"));
  EXPECT_TRUE(invalid_with(validate_check("near('blue', 'red', tol=0.1, tol=0.2)", s), "near() got 'tol' twice"));
  EXPECT_TRUE(
      invalid_with(validate_check("x('blue')", s), "column 1: a check must be true or false, this is a number"));
  EXPECT_TRUE(
      invalid_with(validate_check("x('blue') and True", s), "column 1: 'and' needs true/false values, got a number"));
  EXPECT_TRUE(invalid_with(validate_check("not 'blue'", s), "'not' needs true/false values, got a string"));
  EXPECT_TRUE(invalid_with(validate_check("x('blue') < 'red'", s), "cannot compare a number with a string"));
  EXPECT_TRUE(invalid_with(validate_check("'a' < 'b'", s), "'<' compares numbers, got a string"));
  EXPECT_TRUE(invalid_with(validate_check("on(0.5, 'red')", s), "column 4: expected an object"));
  EXPECT_TRUE(invalid_with(validate_check("near('blue', (0.5, 0.1, 0, 1))", s), "a point is (x, y) or (x, y, z)"));
  EXPECT_TRUE(invalid_with(validate_check("near('blue', (0.5, 'red'))", s), "a point's coordinates are numbers"));
  EXPECT_TRUE(invalid_with(validate_check("near('blue', 'red', tol='far')", s), "near()'s 'tol' must be a number"));
  EXPECT_TRUE(invalid_with(validate_check("stacked(['red'])", s), "stacked() needs at least two objects"));
  EXPECT_TRUE(invalid_with(validate_check("stacked('red')", s), "expected a list of objects"));
  EXPECT_TRUE(invalid_with(validate_check("in_zone('blue', 'red')", s),
                           "the second argument of in_zone() must be a zone, red_block_1 is a block"));
  EXPECT_TRUE(invalid_with(validate_check("(0.5, 0.1) == (0.5, 0.1)", s), "a tuple or list is only an argument"));
  EXPECT_TRUE(invalid_with(validate_check("obj(id='blue_block_1') == 1", s), "obj(...) is an object, not a value"));
  EXPECT_TRUE(invalid_with(validate_check("x(obj())", s), "obj() needs at least one of"));
  EXPECT_TRUE(invalid_with(validate_check("x(obj(colour='red')) > 0", s),
                           "obj() has no argument 'colour' (did you mean 'color'?)"));
}

TEST(OracleValidate, UnknownObjectSuggestsTheNearestId) {
  format::Scene s = table();
  Status st = validate_check("on('blu_block_1', 'red_block_1')", s);
  EXPECT_TRUE(invalid_with(st, "column 4: no object 'blu_block_1' in the scene (did you mean 'blue_block_1'?)"));
  EXPECT_TRUE(contains(st.error().hint, "green_cylinder_1"));
  EXPECT_TRUE(invalid_with(validate_check("x(obj(id='red_block_2')) > 0", s),
                           "no object 'red_block_2' in the scene (did you mean"));
  EXPECT_TRUE(
      invalid_with(validate_check("on('purple block', 'red')", s), "column 4: no object matches 'purple block'"));
  EXPECT_TRUE(
      invalid_with(validate_check("x(obj(color='red', type='cylinder')) > 0", s), "no object matches obj(color='red'"));
  EXPECT_TRUE(invalid_with(validate_check("x(obj(id='red_block_1', color='blue')) > 0", s),
                           "does not match: red_block_1 is a red block"));
  // Every branch is checked, not only the ones evaluation reaches.
  EXPECT_TRUE(invalid_with(validate_check("True or on('blue', 'nothing_here')", s), "no object 'nothing_here'"));
}

TEST(OracleValidate, AmbiguousDescriptionNamesTheCandidates) {
  format::Scene s = table();
  Status st = validate_check("on('green', 'red')", s);
  EXPECT_TRUE(invalid_with(st, "column 4: 'green' is ambiguous: it matches green_block_1, green_cylinder_1"));
  EXPECT_TRUE(contains(st.error().hint, "'green_block_1'"));
  s.objects.push_back(block("blue_block_2", "blue", 0.3, 0.3));
  EXPECT_TRUE(
      invalid_with(validate_check("x(obj(type='block', color='blue')) > 0", s), "matches blue_block_1, blue_block_2"));
  EXPECT_TRUE(invalid_with(validate_check("left_of('the blue block', 'red')", s), "'the blue block' is ambiguous"));
}

// ---- evaluation: every predicate true and false ----------------------------------------------

TEST(OracleCheck, OnNeedsContactAndFootprint) {
  format::Scene s = table();
  expect_check("on('green_block_1', 'red_block_1')", s, true);
  std::string text = expect_check("on('blue_block_1', 'red_block_1')", s, false);
  EXPECT_EQ(text,
            "on('blue_block_1', 'red_block_1') is false: blue_block_1 rests on the table (bottom z 0.0 mm), "
            "red_block_1's top is at 40.0 mm; blue_block_1's centre is 420.5 mm outside red_block_1's footprint");
  // Descriptions resolve to the same objects; the reason names ids.
  expect_check("on('green block', \"the red block\")", s, true);

  // Hovering 8 mm above: fails at the default 5 mm contact gap, passes at 10 mm.
  s.objects[2].position[2] = 0.068;
  text = expect_check("on('green_block_1', 'red_block_1')", s, false);
  EXPECT_TRUE(contains(text, "green_block_1's bottom is at 48.0 mm, red_block_1's top at 40.0 mm (8.0 mm apart"))
      << text;
  Tolerances loose;
  loose.z_mm = 10;
  expect_check("on('green_block_1', 'red_block_1')", s, true, loose);
}

TEST(OracleCheck, OnUsesTheSupportsOrientedFootprint) {
  // A 100 x 20 mm beam turned 90°: its footprint runs along y, so a block 30 mm in front (x) of its
  // centre is off it, while one 30 mm to its side (y) is on it.
  format::SceneObject beam = box("beam_1", "gray", {0.1, 0.02, 0.04}, 0.5, 0.0, 90);
  format::Scene off = scene({beam, at_z(block("top", "red", 0.53, 0.0), 0.06)});
  std::string text = expect_check("on('top', 'beam_1')", off, false);
  EXPECT_TRUE(contains(text, "top's centre is 20.0 mm outside beam_1's footprint")) << text;
  expect_check("on('top', 'beam_1')", scene({beam, at_z(block("top", "red", 0.5, 0.03), 0.06)}), true);

  // A cylinder's footprint is round: 18 mm off in x and y is inside its 40 mm square but 5.5 mm
  // beyond its rim.
  format::Scene round = scene({cylinder("c", "red", 0.5, 0.0), at_z(block("top", "blue", 0.518, 0.018), 0.06)});
  text = expect_check("on('top', 'c')", round, false);
  EXPECT_TRUE(contains(text, "top's centre is 5.5 mm outside c's footprint")) << text;
  expect_check("on('top', 'c')",
               scene({cylinder("c", "red", 0.5, 0.0), at_z(block("top", "blue", 0.512, 0.012), 0.06)}), true);
}

TEST(OracleCheck, Near) {
  format::Scene s = table();
  expect_check("near('blue_block_1', (0.605, -0.2))", s, true);
  std::string text = expect_check("near('blue_block_1', (0.62, -0.2))", s, false);
  EXPECT_EQ(text,
            "near('blue_block_1', (0.62, -0.2)) is false: blue_block_1 is 20.0 mm from (0.62, -0.2) (in x-y), more "
            "than 10.0 mm");
  expect_check("near('blue_block_1', (0.62, -0.2), tol=0.03)", s, true);
  expect_check("near('blue_block_1', (0.62, -0.2), 0.03)", s, true);  // tol given positionally
  // A 2-D point ignores height; a 3-D one does not.
  expect_check("near('green_block_1', (0.4, 0.2))", s, true);
  expect_check("near('green_block_1', (0.4, 0.2, 0.02))", s, false);
  expect_check("near('green_block_1', (0.4, 0.2, 0.06))", s, true);
  // An object as the point: 3-D distance between centres.
  expect_check("near('green_block_1', 'red_block_1', tol=0.041)", s, true);
  text = expect_check("near('green_block_1', 'red_block_1')", s, false);
  EXPECT_TRUE(contains(text, "green_block_1 is 40.0 mm from red_block_1, more than 10.0 mm")) << text;
}

TEST(OracleCheck, InZone) {
  format::Scene s = table();
  expect_check("in_zone('blue_block_1', 'zone_1')", s, true);
  expect_check("in_zone('blue', 'zone')", s, true);
  std::string text = expect_check("in_zone('red_block_1', 'zone_1')", s, false);
  EXPECT_TRUE(contains(text, "red_block_1's centre is")) << text;
  // Just past the edge of a 120 mm zone rotated 45°: its corner points along x.
  format::Scene rotated = scene({zone("z", 0.5, 0.0), block("b", "red", 0.5 + 0.0845, 0.0)});
  double h = 45 * k_pi / 180 / 2;
  rotated.objects[0].quaternion = {0, 0, std::sin(h), std::cos(h)};
  expect_check("in_zone('b', 'z')", rotated, true);  // the corner reaches 84.9 mm
  rotated.objects[1].position[1] = 0.01;             // off the diagonal the edge comes closer
  expect_check("in_zone('b', 'z')", rotated, false);
}

TEST(OracleCheck, Stacked) {
  format::Scene s = table();
  s.objects.push_back(at_z(block("yellow_block_1", "yellow", 0.405, 0.2), 0.1));
  expect_check("stacked(['red_block_1', 'green_block_1', 'yellow_block_1'])", s, true);
  std::string text = expect_check("stacked(['red_block_1', 'yellow_block_1'])", s, false);
  EXPECT_TRUE(contains(text, "yellow_block_1 is not on red_block_1: yellow_block_1's bottom is at 80.0 mm")) << text;
  text = expect_check("stacked(['green_block_1', 'red_block_1'])", s, false);  // upside down
  EXPECT_TRUE(contains(text, "red_block_1 is not on green_block_1")) << text;
}

// grid(): rows × cols cells, one object each, either way round; a row that wanders or a cell
// with two objects is no grid.
TEST(OracleCheck, Grid) {
  auto six = [](double wobble, bool swap) {
    std::vector<format::SceneObject> objs;
    int k = 0;
    for (double dx : {-0.025, 0.025})
      for (double dy : {-0.05, 0.0, 0.05}) {
        double x = 0.5 + (swap ? dy : dx), y = (swap ? dx : dy);
        ++k;
        objs.push_back(block("g" + std::to_string(k), "green", x + (k == 2 ? wobble : 0), y));
      }
    return scene(objs);
  };
  const std::string all = "['g1', 'g2', 'g3', 'g4', 'g5', 'g6']";
  std::string text = expect_check("grid(" + all + ", 2, 3)", six(0, false), true);
  EXPECT_TRUE(contains(text, "2 rows of 3 at x 0.475, 0.525, each within 20.0 mm")) << text;
  expect_check("grid(" + all + ", 2, 3)", six(0, true), true);   // the rows run back to front
  expect_check("grid(" + all + ", 3, 2)", six(0, false), true);  // 3 × 2 is 2 × 3 turned
  expect_check("grid(" + all + ", 2, 3)", six(0.015, false), true);
  text = expect_check("grid(" + all + ", 2, 3)", six(0.03, false), false);  // g2 out of its row
  EXPECT_TRUE(contains(text, "not 2 rows of 3 within 20.0 mm; grouped by x: 3 lines of 2, 1, 3")) << text;
  text = expect_check("grid(" + all + ", 2, 3, tol=0.005)", six(0.015, false), false);
  // Six on a circle: inside the zone, but in no rows.
  std::vector<format::SceneObject> ring;
  for (int k = 0; k < 6; ++k)
    ring.push_back(block("g" + std::to_string(k + 1), "green", 0.5 + 0.06 * std::cos(k * k_pi / 3), 0.06 * std::sin(k * k_pi / 3)));
  expect_check("grid(" + all + ", 2, 3)", scene(ring), false);
  // Two objects in one cell (a stack) leave another cell empty.
  format::Scene four = scene({block("a", "red", 0.45, -0.03), block("b", "red", 0.45, 0.03), block("c", "red", 0.55, 0.03),
                              at_z(block("d", "red", 0.55, 0.03), 0.06)});
  expect_check("grid(['a', 'b', 'c', 'd'], 2, 2)", four, false);
  four.objects[3] = block("d", "red", 0.55, -0.03);
  expect_check("grid(['a', 'b', 'c', 'd'], 2, 2)", four, true);
  // Errors: the wrong count, non-whole sizes, a name twice, no list.
  CheckResult r = evaluate_check("grid(['a', 'b', 'c'], 2, 2)", four);
  EXPECT_FALSE(r.ok);
  EXPECT_TRUE(contains(r.text, "grid() of 2 × 2 needs 4 objects, got 3")) << r.text;
  r = evaluate_check("grid(['a', 'b', 'c', 'd'], 1.5, 2)", four);
  EXPECT_TRUE(contains(r.text, "whole numbers")) << r.text;
  EXPECT_TRUE(invalid_with(validate_check("grid(['a', 'a', 'c', 'd'], 2, 2)", four), "a is named twice in grid()"));
  EXPECT_TRUE(invalid_with(validate_check("grid('a', 1, 1)", four), "expected a list of objects, as grid("));
  EXPECT_TRUE(invalid_with(validate_check("grid(['a', 'b'], 1)", four), "grid() is missing its argument 'cols'"));
}

TEST(OracleCheck, Directions) {
  format::Scene s = table();  // blue at (0.6, -0.2) front left, red at (0.4, 0.2) back right
  expect_check("left_of('blue_block_1', 'red_block_1')", s, true);
  std::string text = expect_check("left_of('red_block_1', 'blue_block_1')", s, false);
  EXPECT_EQ(text,
            "left_of('red_block_1', 'blue_block_1') is false: red_block_1 is 400.0 mm right of blue_block_1 "
            "(y +200.0 mm vs -200.0 mm)");
  expect_check("right_of('red', 'blue')", s, true);
  expect_check("right_of('blue', 'red')", s, false);
  expect_check("in_front_of('blue', 'red')", s, true);
  text = expect_check("in_front_of('red', 'blue')", s, false);
  EXPECT_TRUE(contains(text, "red_block_1 is 200.0 mm behind blue_block_1 (x +400.0 mm vs +600.0 mm)")) << text;
  expect_check("behind('red', 'blue')", s, true);
  expect_check("behind('blue', 'red')", s, false);
  // The margin: 400 mm apart in y is left by more than 0.3 m but not by more than 0.5 m.
  expect_check("left_of('blue', 'red', margin=0.3)", s, true);
  text = expect_check("left_of('blue', 'red', margin=0.5)", s, false);
  EXPECT_TRUE(contains(
      text,
      "blue_block_1 is 400.0 mm left of red_block_1 (y -200.0 mm vs +200.0 mm), needs more than 500.0 mm left of"))
      << text;
  // Level with each other is neither left nor right.
  expect_check("left_of('red_block_1', 'green_block_1')", s, false);
  expect_check("right_of('red_block_1', 'green_block_1')", s, false);
}

TEST(OracleCheck, Upright) {
  format::Scene s = table();
  s.objects.push_back(tipped(block("leaning", "red", 0.3, 0.3), 45));
  s.objects.push_back(tipped(block("slight", "red", 0.3, -0.3), 8));
  s.objects.push_back(tipped(block("upside_down", "red", 0.7, 0.3), 180));
  expect_check("upright('blue_block_1')", s, true);
  expect_check("upright('slight')", s, true);
  expect_check("upright('upside_down')", s, true);  // a box upside down is still level
  expect_check("upright('the green cylinder')", s, true);
  expect_check("upright('slight', tol_deg=5)", s, false);
  std::string text = expect_check("upright('leaning')", s, false);
  EXPECT_EQ(text, "upright('leaning') is false: leaning's z axis is 45.0° from vertical, more than 10.0°");
}

TEST(OracleCheck, NumbersDistanceAndCoordinates) {
  format::Scene s = table();
  s.objects[0] = block("blue_block_1", "blue", 0.6, -0.2, 30);
  expect_check("distance('blue_block_1', 'red_block_1') > 0.44 and distance('blue', 'red') < 0.45", s, true);  // √0.2
  std::string text = expect_check("distance('blue', 'red') < 0.4", s, false);
  EXPECT_EQ(text, "distance('blue', 'red') < 0.4 is false: 0.447214 < 0.4 does not hold");
  expect_check("x('blue') == 0.6 and y('blue') == -0.2 and z('green_block_1') > 0.05", s, true);
  expect_check("x('blue') > 0.7", s, false);
  expect_check("y('blue') >= 0", s, false);
  expect_check("z('blue') > 0.05", s, false);
  expect_check("yaw('blue') > 29.9 and yaw('blue') < 30.1", s, true);
  expect_check("yaw('red') != 0", s, false);
  expect_check("-x('blue') * 2 + 1 == -0.2 or x('blue') - 0.6 == 0", s, true);
  expect_check("x(obj(color='blue')) / 2 == 0.3", s, true);
}

TEST(OracleCheck, LogicExplainsTheDecidingPart) {
  format::Scene s = table();
  std::string text = expect_check("on('green_block_1', 'red_block_1') and left_of('red', 'blue')", s, false);
  EXPECT_TRUE(contains(text, "left_of('red', 'blue') is false: red_block_1 is 400.0 mm right of")) << text;
  EXPECT_FALSE(contains(text, "on(")) << text;
  text = expect_check("on('blue', 'red') or left_of('red', 'blue')", s, false);
  EXPECT_TRUE(contains(text, "on('blue', 'red') is false") && contains(text, "; left_of('red', 'blue') is false"))
      << text;
  expect_check("on('blue', 'red') or left_of('blue', 'red')", s, true);
  text = expect_check("not on('green_block_1', 'red_block_1')", s, false);
  EXPECT_TRUE(contains(text, "on('green_block_1', 'red_block_1') is true: ")) << text;
  expect_check("not on('blue', 'red')", s, true);
  expect_check("True and not False", s, true);
  expect_check("False", s, false);
  expect_check("'red' == 'red'", s, true);
}

TEST(OracleCheck, EvaluationProblemsAreFalseNotExceptions) {
  format::Scene s = table();
  CheckResult r = evaluate_check("x('blue') / (y('red') - 0.2) > 1", s);
  EXPECT_FALSE(r.ok);
  EXPECT_TRUE(contains(r.text, "column 13: division by zero")) << r.text;
  r = evaluate_check("on('blue_block_9', 'red')", s);  // e.g. the object vanished from the final scene
  EXPECT_FALSE(r.ok);
  EXPECT_TRUE(contains(r.text, "no object 'blue_block_9' in the scene (did you mean 'blue_block_1'?)")) << r.text;
  r = evaluate_check("on((", s);
  EXPECT_FALSE(r.ok);
  EXPECT_TRUE(contains(r.text, "column 5")) << r.text;
  r = evaluate_check("", s);
  EXPECT_FALSE(r.ok);
  EXPECT_TRUE(contains(r.text, "column 1: the check ends where a value was expected")) << r.text;
}

// ---- final-scene match ------------------------------------------------------------------------

const ObjectDiagnostic& diagnostic(const Verdict& v, const std::string& id) {
  for (const auto& d : v.objects)
    if (d.id == id) return d;
  throw std::runtime_error("no diagnostic for " + id);
}

TEST(OracleMatch, IdenticalScenePasses) {
  Verdict v = match_final_scene(table(), table(), {});
  EXPECT_TRUE(v.pass) << v.reason;
  EXPECT_EQ(v.objects.size(), 4u);  // the zone is not compared
  EXPECT_EQ(v.reason, "all 4 objects are where they were expected");
  for (const auto& d : v.objects) EXPECT_TRUE(d.ok && d.matched == d.id && d.xy_error_mm == 0) << d.text;
}

TEST(OracleMatch, ThreeCentimetresOffFailsNamingTheObject) {
  format::Scene actual = table();
  actual.objects[0] = moved(actual.objects[0], 0.030, 0.0084);
  actual.objects[0].quaternion = {0, 0, std::sin(k_pi / 180), std::cos(k_pi / 180)};  // 2° yaw
  Verdict v = match_final_scene(table(), actual, {});
  EXPECT_FALSE(v.pass);
  EXPECT_EQ(v.reason, "blue_block_1: 31.2 mm from its expected place (x +30.0 mm, y +8.4 mm), yaw 2.0°");
  const auto& d = diagnostic(v, "blue_block_1");
  EXPECT_FALSE(d.ok);
  EXPECT_NEAR(d.xy_error_mm, 31.15, 0.01);
  EXPECT_NEAR(d.yaw_error_deg, 2.0, 1e-9);
  EXPECT_TRUE(diagnostic(v, "red_block_1").ok);
}

TEST(OracleMatch, XyToleranceBoundary) {
  format::Scene actual = table();
  actual.objects[1] = moved(actual.objects[1], 0.0, 0.009);
  EXPECT_TRUE(match_final_scene(table(), actual, {}).pass);
  actual.objects[1] = moved(table().objects[1], 0.0, 0.011);
  Verdict v = match_final_scene(table(), actual, {});
  EXPECT_FALSE(v.pass);
  EXPECT_TRUE(contains(v.reason, "red_block_1: 11.0 mm from its expected place (x +0.0 mm, y +11.0 mm)")) << v.reason;
  Tolerances loose;
  loose.xy_mm = 12;
  EXPECT_TRUE(match_final_scene(table(), actual, loose).pass);
}

TEST(OracleMatch, YawModuloFootprintSymmetry) {
  auto one = [](format::SceneObject o) { return scene({std::move(o)}); };
  // A square footprint repeats every 90°.
  EXPECT_TRUE(match_final_scene(one(block("b", "red", 0.5, 0)), one(block("b", "red", 0.5, 0, 90)), {}).pass);
  EXPECT_TRUE(match_final_scene(one(block("b", "red", 0.5, 0, 10)), one(block("b", "red", 0.5, 0, -77)), {}).pass);
  Verdict v = match_final_scene(one(block("b", "red", 0.5, 0)), one(block("b", "red", 0.5, 0, 45)), {});
  EXPECT_FALSE(v.pass);
  EXPECT_TRUE(contains(v.reason, "yaw 45.0° (more than 5.0°)")) << v.reason;
  // A rectangle repeats every 180°, not 90°.
  format::SceneObject beam = box("beam", "gray", {0.13, 0.06, 0.06}, 0.5, 0);
  v = match_final_scene(one(beam), one(box("beam", "gray", {0.13, 0.06, 0.06}, 0.5, 0, 90)), {});
  EXPECT_FALSE(v.pass);
  EXPECT_NEAR(v.objects[0].yaw_error_deg, 90, 1e-9);
  EXPECT_TRUE(match_final_scene(one(beam), one(box("beam", "gray", {0.13, 0.06, 0.06}, 0.5, 0, 180)), {}).pass);
  EXPECT_TRUE(match_final_scene(one(beam), one(box("beam", "gray", {0.13, 0.06, 0.06}, 0.5, 0, -176)), {}).pass);
  // A cylinder may turn freely.
  for (double yaw : {17.0, 90.0, 133.0})
    EXPECT_TRUE(match_final_scene(one(cylinder("c", "red", 0.5, 0)), one(cylinder("c", "red", 0.5, 0, yaw)), {}).pass);
}

TEST(OracleMatch, ChangedSupportLayerFails) {
  format::Scene actual = table();
  actual.objects[0] = at_z(actual.objects[0], 0.06);  // on top of something instead of on the table
  Verdict v = match_final_scene(table(), actual, {});
  EXPECT_FALSE(v.pass);
  EXPECT_NEAR(diagnostic(v, "blue_block_1").z_error_mm, 40, 1e-9);
  EXPECT_TRUE(contains(v.reason, "blue_block_1: 0.0 mm from its expected place")) << v.reason;
  EXPECT_TRUE(contains(v.reason, "z +40.0 mm (on another layer)")) << v.reason;
  actual.objects[0] = at_z(table().objects[0], 0.024);  // 4 mm: settling, not a layer
  EXPECT_TRUE(match_final_scene(table(), actual, {}).pass);
}

TEST(OracleMatch, TippedOverFails) {
  format::SceneObject beam = box("beam", "gray", {0.13, 0.06, 0.03}, 0.5, 0);
  format::SceneObject on_side = at_z(tipped(beam, 90), 0.03);
  Verdict v = match_final_scene(scene({beam}), scene({on_side}), {});
  EXPECT_FALSE(v.pass);
  EXPECT_TRUE(contains(v.reason, "tipped over (its z axis is 90.0° from vertical, expected upright)")) << v.reason;
  v = match_final_scene(scene({beam}), scene({tipped(beam, 30)}), {});
  EXPECT_FALSE(v.pass);
  EXPECT_TRUE(contains(v.reason, "tipped over (its z axis is 30.0°")) << v.reason;
  EXPECT_FALSE(
      match_final_scene(scene({cylinder("c", "red", 0.5, 0)}), scene({tipped(cylinder("c", "red", 0.5, 0), 90)}), {})
          .pass);
  // A cube on another face looks the same, and so does a box upside down.
  EXPECT_TRUE(
      match_final_scene(scene({block("b", "red", 0.5, 0)}), scene({tipped(block("b", "red", 0.5, 0), 90)}), {}).pass);
  EXPECT_TRUE(match_final_scene(scene({beam}), scene({tipped(beam, 180)}), {}).pass);
}

TEST(OracleMatch, IdlessObjectsAreAssignedOptimallyNotGreedily) {
  // Two red blocks recorded as red_block_1 (y 0) and red_block_2 (y +9 mm); the rollout's blocks
  // have other ids, at y +3 mm and y -6 mm. Greedy (nearest first) pairs red_block_1 with the
  // +3 mm block and leaves red_block_2 15 mm from the other; the optimal assignment crosses over
  // and puts both within 6 mm.
  format::Scene expected = scene({block("red_block_1", "red", 0.5, 0.0), block("red_block_2", "red", 0.5, 0.009)});
  format::Scene actual = scene({block("red_block_8", "red", 0.5, 0.003), block("red_block_9", "red", 0.5, -0.006)});
  Verdict v = match_final_scene(expected, actual, {});
  EXPECT_TRUE(v.pass) << v.reason;
  EXPECT_EQ(diagnostic(v, "red_block_1").matched, "red_block_9");
  EXPECT_EQ(diagnostic(v, "red_block_2").matched, "red_block_8");
  EXPECT_NEAR(diagnostic(v, "red_block_1").xy_error_mm, 6, 1e-9);
  EXPECT_NEAR(diagnostic(v, "red_block_2").xy_error_mm, 6, 1e-9);
  EXPECT_TRUE(contains(diagnostic(v, "red_block_1").text, "red_block_1 (as red_block_9): 6.0 mm"));
}

TEST(OracleMatch, AssignmentIsOptimalOnRandomScenes) {
  std::mt19937 gen(20260301);  // seeded: CONVENTIONS, determinism
  std::uniform_real_distribution<double> x(0.25, 0.75), y(-0.5, 0.5);
  for (int round = 0; round < 20; ++round) {
    size_t n = 2 + static_cast<size_t>(round % 5);  // 2..6 objects, 6! = 720 permutations
    format::Scene expected, actual;
    for (size_t i = 0; i < n; ++i) {
      expected.objects.push_back(block("e" + std::to_string(i), "red", x(gen), y(gen)));
      actual.objects.push_back(block("a" + std::to_string(i), "red", x(gen), y(gen)));
    }
    std::vector<size_t> perm(n);
    std::iota(perm.begin(), perm.end(), 0);
    double best = 1e9;
    do {
      double total = 0;
      for (size_t i = 0; i < n; ++i)
        total += std::hypot(expected.objects[i].position[0] - actual.objects[perm[i]].position[0],
                            expected.objects[i].position[1] - actual.objects[perm[i]].position[1]);
      best = std::min(best, total);
    } while (std::next_permutation(perm.begin(), perm.end()));
    Verdict v = match_final_scene(expected, actual, {});
    double total = 0;
    std::set<std::string> used;
    for (const auto& d : v.objects) {
      total += d.xy_error_mm / 1000;
      used.insert(d.matched);
    }
    EXPECT_EQ(used.size(), n);
    EXPECT_NEAR(total, best, 1e-9) << "round " << round;
  }
}

TEST(OracleMatch, FallbackNeedsTheSameKind) {
  format::Scene expected = scene({block("red_block_2", "red", 0.5, 0.0)});
  // Same place, but blue, or a cylinder, or 2 mm larger: none of them is the red block.
  format::SceneObject wrong_size = box("block_7", "red", {0.042, 0.04, 0.04}, 0.5, 0.0);
  for (const auto& other :
       {block("blue_block_7", "blue", 0.5, 0), cylinder("red_cylinder_7", "red", 0.5, 0), wrong_size}) {
    Verdict v = match_final_scene(expected, scene({other}), {});
    EXPECT_FALSE(v.pass);
    EXPECT_EQ(v.reason, "no object matches red_block_2 (block, red, 40 mm)");
    EXPECT_EQ(v.objects[0].matched, "");
  }
  // Within 1 mm is the same size.
  EXPECT_TRUE(match_final_scene(expected, scene({box("block_7", "red", {0.0405, 0.04, 0.04}, 0.5, 0.0)}), {}).pass);
  // An actual object claimed by id is not a leftover for another.
  format::Scene two = scene({block("red_block_1", "red", 0.5, 0.0), block("red_block_2", "red", 0.5, 0.1)});
  Verdict v = match_final_scene(two, scene({block("red_block_1", "red", 0.5, 0.1)}), {});
  EXPECT_FALSE(v.pass);
  EXPECT_TRUE(contains(v.reason, "no object matches red_block_2")) << v.reason;
  EXPECT_TRUE(contains(v.reason, "(and 1 more object)")) << v.reason;
}

TEST(OracleMatch, ZonesAreIgnored) {
  format::Scene actual = table();
  actual.objects[3] = moved(actual.objects[3], 0.1, 0.1);
  EXPECT_TRUE(match_final_scene(table(), actual, {}).pass);
  actual.objects.erase(actual.objects.begin() + 3);
  Verdict v = match_final_scene(table(), actual, {});
  EXPECT_TRUE(v.pass) << v.reason;
  for (const auto& d : v.objects) EXPECT_NE(d.id, "zone_1");
}

TEST(OracleMatch, ReasonIsTheWorstObject) {
  format::Scene actual = table();
  actual.objects[0] = moved(actual.objects[0], 0.012, 0);  // 1.2 × tolerance
  actual.objects[1] = moved(actual.objects[1], 0.05, 0);   // 5 × tolerance
  Verdict v = match_final_scene(table(), actual, {});
  EXPECT_FALSE(v.pass);
  EXPECT_TRUE(contains(v.reason, "red_block_1: 50.0 mm") && contains(v.reason, "(and 1 more object)")) << v.reason;
}

// ---- collateral and the verdict ---------------------------------------------------------------

TEST(OracleCollateral, UngraspedObjectsThatMoved) {
  format::Scene initial = table();
  format::Scene final_scene = table();
  final_scene.objects[0] = moved(final_scene.objects[0], 0.02, 0);   // pushed 2 cm, never grasped
  final_scene.objects[1] = moved(final_scene.objects[1], 0.10, 0);   // carried, grasped
  final_scene.objects[4] = moved(final_scene.objects[4], 0.005, 0);  // nudged 5 mm
  final_scene.objects[3] = moved(final_scene.objects[3], 0.05, 0);   // a zone: not an object that moves
  std::vector<std::string> c = collateral(initial, final_scene, {"red_block_1"}, 10);
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(c[0], "pushed blue_block_1 20 mm but it was never grasped");
  final_scene.objects.erase(final_scene.objects.begin() + 2);
  c = collateral(initial, final_scene, {"red_block_1"}, 10);
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c[1], "green_block_1 is missing from the final scene but was never grasped");
  EXPECT_TRUE(collateral(initial, table(), {}, 10).empty());
  // Lying on its side 21 cm away: knocked over, with how far and how much it tilted.
  final_scene = table();
  final_scene.objects[0] = moved(final_scene.objects[0], 0.21, 0);
  final_scene.objects[0].quaternion = {std::sin(0.5 * 1.396), 0, 0, std::cos(0.5 * 1.396)};  // 80 degrees about x
  c = collateral(initial, final_scene, {}, 10);
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(c[0], "knocked over blue_block_1: moved 210 mm, tilted 80° but it was never grasped");
}

TEST(OracleJudge, ChecksDecideWhenPresent) {
  format::Scene initial = table();
  format::Scene final_scene = table();
  final_scene.objects[0] = moved(final_scene.objects[0], 0.02, 0);
  format::Scene expected = table();  // would fail the match: blue moved 2 cm
  Verdict v =
      judge({"left_of('blue', 'red')", "on('green_block_1', 'red_block_1')"}, &expected, initial, final_scene, {}, {});
  EXPECT_TRUE(v.pass) << v.reason;
  EXPECT_EQ(v.reason, "all 2 checks hold");
  EXPECT_TRUE(v.objects.empty());
  ASSERT_EQ(v.checks.size(), 2u);
  EXPECT_TRUE(v.checks[0].ok && v.checks[1].ok);
  ASSERT_EQ(v.collateral.size(), 1u);  // reported, but not a failure
  EXPECT_EQ(v.collateral[0], "pushed blue_block_1 20 mm but it was never grasped");

  v = judge({"left_of('blue', 'red')", "on('blue', 'red')", "right_of('blue', 'red')"}, nullptr, initial, final_scene,
            {"blue_block_1"}, {});
  EXPECT_FALSE(v.pass);
  EXPECT_TRUE(contains(v.reason, "on('blue', 'red') is false: blue_block_1 rests on the table")) << v.reason;
  EXPECT_EQ(v.checks.size(), 3u);  // all are evaluated, the first failure is the reason
  EXPECT_TRUE(v.collateral.empty());
}

TEST(OracleJudge, FinalSceneMatchWithoutChecks) {
  format::Scene final_scene = table();
  final_scene.objects[0] = moved(final_scene.objects[0], 0.02, 0);
  format::Scene expected = table();
  Verdict v = judge({}, &expected, table(), final_scene, {"blue_block_1"}, {});
  EXPECT_FALSE(v.pass);
  EXPECT_TRUE(contains(v.reason, "blue_block_1: 20.0 mm from its expected place")) << v.reason;
  EXPECT_EQ(v.objects.size(), 4u);
  EXPECT_TRUE(v.checks.empty());
  Tolerances loose;
  loose.xy_mm = 25;
  EXPECT_TRUE(judge({}, &expected, table(), final_scene, {"blue_block_1"}, loose).pass);
  v = judge({}, nullptr, table(), table(), {}, {});
  EXPECT_FALSE(v.pass);
  EXPECT_EQ(v.reason, "the task has neither checks nor a recorded final scene to compare with");
}

TEST(Oracle, VersionIsSet) { EXPECT_STREQ(k_oracle_version, "oracle-2"); }

}  // namespace
}  // namespace skl::engine
