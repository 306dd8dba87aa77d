// Sessions: the file's errors name the key; the numbers of a stop agree with the headlamps
// module's own flat-road answers where the scene's road is straight, and fog shortens them.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "roadlux/headlamps/assessment.hpp"
#include "roadlux/scenarios/session.hpp"

namespace fs = std::filesystem;
using namespace roadlux;
using namespace roadlux::scenarios;

namespace {

fs::path write_session(const std::string& name, const std::string& body) {
  const fs::path p = fs::path(::testing::TempDir()) / name;
  std::ofstream(p) << body;
  return p;
}

std::string session_json(const std::string& variants = R"([{"name": "dry"}])", const std::string& extra = "") {
  return std::string(R"({"name": "t", "scene": ")") + ROADLUX_SCENES_DIR + R"(/country-road.json",
    "lamp_sets": {"A": ")" + ROADLUX_LAMPS_DIR + R"(/lampset-a.json", "B": ")" + ROADLUX_LAMPS_DIR + R"(/lampset-b.json"},
    "variants": )" + variants + R"(, "stops": [{"s_m": 100, "oncoming_m": 50}])" + extra + "}";
}

}  // namespace

TEST(SessionTest, LoadsAndResolvesAFile) {
  auto s = load_session(write_session("ok.json", session_json(R"([{"name": "dry"}, {"name": "fog", "fog_visibility_m": 80}])")).string());
  ASSERT_TRUE(s) << s.message();
  ASSERT_EQ(s->lamp_sets.size(), 2u);
  EXPECT_EQ(s->lamp_sets[0].first, "A");
  ASSERT_EQ(s->variants.size(), 2u);
  EXPECT_FALSE(s->variants[0].fog_visibility_m);
  EXPECT_EQ(*s->variants[1].fog_visibility_m, 80.0);
  EXPECT_EQ(s->scene.name, "country-road");
}

TEST(SessionTest, ErrorsNameTheKey) {
  const std::pair<std::string, std::string> cases[] = {
      {session_json(R"([{"name": "dry", "fog_visibility_m": -3}])"), "variants[0].fog_visibility_m"},
      {session_json(R"([{"name": "dry", "road_surface": "icy"}])"), "variants[0].road_surface"},
      {session_json(R"([{"name": "dry"}, {"name": "dry"}])"), "variants[1].name"},
      {session_json(R"([{"name": "dry", "fgo": 3}])"), "variants[0].fgo"},
      {session_json(R"([])"), "variants"},
      {session_json(R"([{"name": "dry"}])", R"(, "frame": {"width": 1e9})"), "frame.width"},
      {session_json(R"([{"name": "dry"}])", R"(, "beam": "fog")"), "beam"},
  };
  for (const auto& [body, key] : cases) {
    const fs::path p = write_session("bad.json", body);
    auto s = load_session(p.string());
    ASSERT_FALSE(s) << key;
    EXPECT_NE(s.message().find(p.string() + ": " + key), std::string::npos) << s.message();
  }
  auto stop = load_session(write_session("bad.json", std::string(R"({"name": "t", "scene": ")") + ROADLUX_SCENES_DIR +
                                                         R"(/country-road.json", "lamp_sets": {"A": "a.json"}, "variants": [{"name": "d"}], "stops": [{"s_m": 1e7}]})")
                               .string());
  ASSERT_FALSE(stop);
  EXPECT_NE(stop.message().find("stops[0].s_m"), std::string::npos) << stop.message();
}

TEST(SessionTest, OnAStraightRoadTheStopsNumbersAreTheFlatRoadAssessments) {
  auto s = load_session(write_session("ok.json", session_json()).string());
  ASSERT_TRUE(s) << s.message();
  auto a = headlamps::load_lamp_set(s->lamp_sets[0].second);
  ASSERT_TRUE(a) << a.message();
  // country-road is straight for its first 400 m: a stop at 100 m with 110 m of reach sees a
  // straight two-lane road, the layout of headlamps' edge_ranges and oncoming_glare.
  const StopMetrics m = measure_stop(*s, *a, s->variants[0], s->stops[0]);
  const auto flat = headlamps::edge_ranges(*a, headlamps::BeamRole::kLow, {5.0, 1.0});
  EXPECT_NEAR(m.reach5_right_m, flat[0].right_edge_m, 0.11);
  EXPECT_NEAR(m.reach5_left_m, flat[0].left_edge_m, 0.11);
  EXPECT_NEAR(m.reach1_right_m, flat[1].right_edge_m, 0.11);
  EXPECT_NEAR(m.reach1_left_m, flat[1].left_edge_m, 0.11);
  EXPECT_GT(m.reach5_right_m, 20.0);
  // The eye 50 m ahead in the oncoming lane: the flat answer is on a plane facing -x; the
  // session's plane faces the lamps (under 5 deg away at 50 m: cos > 0.996).
  double flat_eye = 0;
  for (const auto& g : headlamps::oncoming_glare(*a, headlamps::BeamRole::kLow))
    if (g.distance_m == 50.0) flat_eye = g.lx;
  ASSERT_GT(flat_eye, 0.0);
  ASSERT_TRUE(m.oncoming_eye_lx);
  EXPECT_NEAR(*m.oncoming_eye_lx / flat_eye, 1.0, 0.01);
  EXPECT_GT(*m.oncoming_veil_cd_m2, 0.0);
}

TEST(SessionTest, FogShortensTheReachAndDimsTheEye) {
  auto s = load_session(write_session("ok.json", session_json(R"([{"name": "clear"}, {"name": "fog", "fog_visibility_m": 100}])")).string());
  ASSERT_TRUE(s) << s.message();
  auto a = headlamps::load_lamp_set(s->lamp_sets[0].second);
  ASSERT_TRUE(a);
  const StopMetrics clear = measure_stop(*s, *a, s->variants[0], s->stops[0]);
  const StopMetrics fog = measure_stop(*s, *a, s->variants[1], s->stops[0]);
  EXPECT_LT(fog.reach1_right_m, clear.reach1_right_m - 5.0);
  // The lamps are about 3.7 m ahead of the rear axle, so the light has come about 46.3 m to
  // the eye 50 m ahead: T = exp(-3.0 * 46.3 / 100) = 0.25.
  double lamp_x = 0;
  for (const auto& l : a->lamps)
    if (l.role == headlamps::BeamRole::kLow) lamp_x = l.position_m.x;
  EXPECT_NEAR(*fog.oncoming_eye_lx / *clear.oncoming_eye_lx, std::exp(-2.995732 * (50.0 - lamp_x) / 100.0), 0.01);
}
