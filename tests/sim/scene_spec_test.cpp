#include "sim/scene_spec.h"

#include <gtest/gtest.h>

#include <map>
#include <set>

#include "repo_format/json_io.h"
#include "sim/math.h"
#include "sim/relations.h"

namespace skl::sim {
namespace {

format::Scene make(std::string_view spec, std::uint64_t seed = 0) {
  auto r = scene_from_spec(spec, seed);
  EXPECT_TRUE(r.ok()) << (r.ok() ? "" : r.error().message);
  return r.ok() ? *r : format::Scene{};
}

Error error_of(std::string_view spec) {
  auto r = scene_from_spec(spec, 0);
  EXPECT_FALSE(r.ok()) << "spec '" << spec << "' was accepted";
  return r.ok() ? Error{} : r.error();
}

const format::SceneObject& by_id(const format::Scene& s, const std::string& id) {
  for (const auto& o : s.objects)
    if (o.id == id) return o;
  throw std::runtime_error("no object " + id);
}

TEST(SceneSpec, CountsColoursAndIds) {
  auto s = make("4 blue blocks, 1 red block, 2 small green cubes, 1 zone, 1 beam");
  ASSERT_EQ(s.objects.size(), 9u);
  std::vector<std::string> ids;
  for (const auto& o : s.objects) ids.push_back(o.id);
  EXPECT_EQ(ids, (std::vector<std::string>{"blue_block_1", "blue_block_2", "blue_block_3", "blue_block_4", "red_block_1",
                                           "green_cube_1", "green_cube_2", "zone_1", "beam_1"}));
  EXPECT_EQ(by_id(s, "blue_block_3").color, "blue");
  EXPECT_EQ(by_id(s, "green_cube_1").color, "green");
  EXPECT_EQ(by_id(s, "zone_1").color, "");
  EXPECT_EQ(by_id(s, "beam_1").color, "");
  EXPECT_TRUE(s.name.empty());
}

TEST(SceneSpec, WordsAndAnd) {
  auto s = make("a red block and two blue cylinders");
  ASSERT_EQ(s.objects.size(), 3u);
  EXPECT_EQ(s.objects[0].id, "red_block_1");
  EXPECT_EQ(s.objects[1].id, "blue_cylinder_1");
  EXPECT_EQ(s.objects[2].id, "blue_cylinder_2");
  EXPECT_EQ(s.objects[1].type, "cylinder");
  auto t = make("Twelve Grey cubes");
  ASSERT_EQ(t.objects.size(), 12u);
  EXPECT_EQ(t.objects[11].id, "gray_cube_12");
  EXPECT_EQ(t.objects[0].color, "gray");
  EXPECT_EQ(make("1 green zone").objects.at(0).id, "green_zone_1");
  EXPECT_EQ(make("an orange block, and a block.").objects.size(), 2u);
  EXPECT_EQ(make("red block").objects.size(), 1u) << "a missing count means one";
  auto either = make("2 red small blocks");  // colour and size in either order
  ASSERT_EQ(either.objects.size(), 2u);
  EXPECT_EQ(either.objects[0].id, "red_block_1");
  EXPECT_DOUBLE_EQ(either.objects[0].size[0], 0.03);
}

TEST(SceneSpec, SizesTypesAndMasses) {
  auto s = make("1 block, 1 tiny block, 1 small cube, 1 medium block, 1 big block, 1 large cube, 1 beam, 1 small beam, "
                "1 cylinder, 1 big cylinder, 1 zone, 1 small zone, 1 big zone");
  using A = std::array<double, 3>;
  std::map<std::string, A> want = {
      {"block_1", {0.04, 0.04, 0.04}},       {"block_2", {0.02, 0.02, 0.02}},        {"cube_1", {0.03, 0.03, 0.03}},
      {"block_3", {0.04, 0.04, 0.04}},       {"block_4", {0.05, 0.05, 0.05}},        {"cube_2", {0.05, 0.05, 0.05}},
      {"beam_1", {0.13, 0.06, 0.06}},        {"beam_2", {0.0975, 0.045, 0.045}},    {"cylinder_1", {0.04, 0.04, 0.04}},
      {"cylinder_2", {0.05, 0.05, 0.05}},    {"zone_1", {0.12, 0.12, 0.001}},        {"zone_2", {0.08, 0.08, 0.001}},
      {"zone_3", {0.16, 0.16, 0.001}}};
  ASSERT_EQ(s.objects.size(), want.size());
  for (const auto& [id, size] : want) {
    const auto& o = by_id(s, id);
    for (int k = 0; k < 3; ++k) EXPECT_DOUBLE_EQ(o.size[k], size[k]) << id << " axis " << k;
  }
  EXPECT_EQ(by_id(s, "cube_1").type, "block");
  EXPECT_EQ(by_id(s, "beam_1").type, "block");
  EXPECT_EQ(by_id(s, "zone_1").type, "zone");
  EXPECT_EQ(by_id(s, "zone_1").category, "fixed");
  EXPECT_FALSE(by_id(s, "zone_1").mass.has_value());
  EXPECT_EQ(by_id(s, "block_1").category, "rigid");
  EXPECT_DOUBLE_EQ(*by_id(s, "block_1").mass, 0.1);
  EXPECT_DOUBLE_EQ(*by_id(s, "cylinder_2").mass, 0.1);
  EXPECT_DOUBLE_EQ(*by_id(s, "beam_1").mass, 0.15);
  EXPECT_FALSE(by_id(s, "block_1").friction.has_value());
}

TEST(SceneSpec, RestingHeightsAndYaws) {
  auto s = make("3 big yellow blocks, 2 beams, 2 cylinders, 2 zones", 5);
  for (const auto& o : s.objects) {
    if (o.type == "zone") {
      EXPECT_DOUBLE_EQ(o.position[2], -0.0005) << o.id;
    } else {
      EXPECT_NEAR(o.position[2], o.size[2] / 2 - 0.001, 1e-9) << o.id;
    }
    Quat q(o.quaternion);
    EXPECT_NEAR(q.x, 0, 1e-12);
    EXPECT_NEAR(q.y, 0, 1e-12);
    EXPECT_NEAR(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w, 1, 1e-12);
    double yaw = deg(2 * std::atan2(q.z, q.w));
    if (o.type == "zone" || o.type == "cylinder") {
      EXPECT_EQ(o.quaternion, (std::array<double, 4>{0, 0, 0, 1})) << o.id;
    } else if (o.id.find("beam") != std::string::npos) {
      EXPECT_GE(yaw, 0);
      EXPECT_LT(yaw, 180);
    } else {
      EXPECT_GE(yaw, 0);
      EXPECT_LT(yaw, 90);
    }
  }
}

TEST(SceneSpec, SameSeedSameSceneOtherSeedOther) {
  const char* spec = "4 blue blocks, 1 red block, 2 small green cubes, 1 zone, 1 beam";
  std::string a = format::canonical(format::to_json(make(spec, 42)));
  std::string b = format::canonical(format::to_json(make(spec, 42)));
  EXPECT_EQ(a, b);
  std::string c = format::canonical(format::to_json(make(spec, 43)));
  EXPECT_NE(a, c);
  // Yaws differ too, not only positions.
  auto s1 = make(spec, 1), s2 = make(spec, 2);
  EXPECT_NE(s1.objects[0].quaternion, s2.objects[0].quaternion);
}

TEST(SceneSpec, ThirtyObjectsInsideTheWorkspaceAndApart) {
  for (std::uint64_t seed : {0u, 1u, 7u, 123456789u}) {
    auto s = make("10 red blocks, 6 big blue blocks, 4 beams, 5 cylinders, 3 zones, 2 small zones", seed);
    ASSERT_EQ(s.objects.size(), 30u);
    std::vector<Footprint> fp;
    for (const auto& o : s.objects) fp.push_back(footprint_of(o));
    for (size_t i = 0; i < fp.size(); ++i) {
      for (const auto& p : fp[i].polygon) {
        EXPECT_GE(p[0], 0.28 - 1e-9) << s.objects[i].id;
        EXPECT_LE(p[0], 0.72 + 1e-9) << s.objects[i].id;
        EXPECT_GE(p[1], -0.47 - 1e-9) << s.objects[i].id;
        EXPECT_LE(p[1], 0.47 + 1e-9) << s.objects[i].id;
      }
      for (size_t j = i + 1; j < fp.size(); ++j)
        EXPECT_GE(footprint_gap(fp[i], fp[j]), 0.01 - 1e-9) << s.objects[i].id << " and " << s.objects[j].id << " seed " << seed;
    }
    // Nothing starts on or in anything; objects may start next to each other, 1 cm apart or more.
    for (const auto& r : relations_of(s)) {
      EXPECT_EQ(r.kind, "next_to") << r.a << " " << r.kind << " " << r.b;
      EXPECT_GE(r.distance, 0.01 - 1e-9);
    }
  }
}

TEST(SceneSpec, ReadsBackThroughTheFormat) {
  auto s = make("2 red blocks, 1 green zone, 1 beam, 1 cylinder", 9);
  s.name = "mixed";
  auto back = format::scene_from_json(format::to_json(s), "test");
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(format::canonical(format::to_json(*back)), format::canonical(format::to_json(s)));
}

TEST(SceneSpec, UnknownWordNamesItAndSuggests) {
  Error e = error_of("4 blue blocks, 3 purpl blocks");
  EXPECT_EQ(e.kind, ErrorKind::invalid);
  EXPECT_EQ(e.message, "cannot read the scene spec: unknown word 'purpl' in item 2 ('3 purpl blocks')");
  EXPECT_NE(e.hint.find("did you mean 'purple'?"), std::string::npos) << e.hint;
  EXPECT_NE(e.hint.find("sizes: tiny, small, medium, big, large"), std::string::npos) << e.hint;
  EXPECT_NE(e.hint.find("red"), std::string::npos) << e.hint;

  EXPECT_NE(error_of("2 red blok").hint.find("did you mean 'block'?"), std::string::npos);
  EXPECT_NE(error_of("2 red cylindres").hint.find("did you mean 'cylinders'?"), std::string::npos);
  Error far = error_of("1 red spaceship");
  EXPECT_NE(far.message.find("unknown word 'spaceship' in item 1"), std::string::npos) << far.message;
  EXPECT_EQ(far.hint.find("did you mean"), std::string::npos) << far.hint;
}

TEST(SceneSpec, OtherErrors) {
  Error empty = error_of("  , and ");
  EXPECT_EQ(empty.kind, ErrorKind::invalid);
  EXPECT_EQ(empty.message, "the scene spec is empty");

  Error zero = error_of("1 red block, 0 blue blocks");
  EXPECT_EQ(zero.message, "cannot read the scene spec: a count of 0 in item 2 ('0 blue blocks')");
  EXPECT_NE(error_of("zero blocks").message.find("a count of 0"), std::string::npos);

  Error noun = error_of("3 red");
  EXPECT_EQ(noun.message, "cannot read the scene spec: no object type in item 1 ('3 red')");
  EXPECT_NE(noun.hint.find("block(s)"), std::string::npos);

  Error many = error_of("40 blocks, 21 cubes");
  EXPECT_EQ(many.kind, ErrorKind::invalid);
  EXPECT_EQ(many.message, "the scene spec asks for 61 objects; a scene may have at most 60");
  EXPECT_NE(error_of("99999999999999999999 blocks").message.find("at most 60"), std::string::npos);

  EXPECT_NE(error_of("3 red blocks 2 blue blocks").message.find("unexpected word '2' after 'blocks'"), std::string::npos);
  EXPECT_NE(error_of("red 3 blocks").message.find("the count '3' is not first"), std::string::npos);
  EXPECT_NE(error_of("2 red blue blocks").message.find("two colours"), std::string::npos);
  EXPECT_NE(error_of("2 small big blocks").message.find("two sizes"), std::string::npos);
}

TEST(SceneSpec, TooManyToPlaceFails) {
  auto r = scene_from_spec("60 big beams", 0);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().kind, ErrorKind::failed);
  EXPECT_EQ(r.error().message, "cannot place 60 objects without overlap in the workspace; use fewer or smaller objects");
  // Sixty small blocks do fit.
  EXPECT_EQ(make("60 small blocks", 3).objects.size(), 60u);
}

TEST(SceneSpec, HelpNamesTheVocabulary) {
  std::string h = spec_help();
  for (const char* w : {"block", "cube", "beam", "cylinder", "zone", "tiny", "small", "big", "large", "purple", "grey"})
    EXPECT_NE(h.find(w), std::string::npos) << w;
}

TEST(SceneSpec, LooksLikeSpecTellsATypoFromWords) {
  EXPECT_TRUE(looks_like_spec("4 blu blocks"));
  EXPECT_TRUE(looks_like_spec("2 small red blokcs, 1 zone"));
  EXPECT_TRUE(looks_like_spec("3 red blocks and 1 zon"));
  EXPECT_FALSE(looks_like_spec("a red block in the middle and a blue one 10 cm to its left"));
  EXPECT_FALSE(looks_like_spec("three blocks in a row"));
  EXPECT_FALSE(looks_like_spec("2 red blocks stacked on each other"));  // five words: a description
  EXPECT_FALSE(looks_like_spec("3 red blocks, a tower of two blue ones"));
  EXPECT_FALSE(looks_like_spec("3rd block"));
  EXPECT_FALSE(looks_like_spec(""));
  EXPECT_FALSE(looks_like_spec(" , "));
}

}  // namespace
}  // namespace skl::sim
