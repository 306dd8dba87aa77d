// Scripted drives and the scene's alternative lamp sets: states at the rate, on the road, with
// the events, the fog bank and the oncoming cars where the file puts them; errors name the key.

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "roadlux/protocol/pose.hpp"
#include "roadlux/protocol/validate.hpp"
#include "roadlux/scenarios/drive_spec.hpp"

namespace fs = std::filesystem;
using namespace roadlux;
using namespace roadlux::scenarios;

namespace {

fs::path write(const std::string& name, const std::string& body) {
  const fs::path p = fs::path(::testing::TempDir()) / name;
  std::ofstream(p) << body;
  return p;
}

std::string spec(const std::string& extra) {
  return std::string(R"({"name": "t", "scene": ")") + ROADLUX_SCENES_DIR + R"(/night-country-road.json", "duration_s": 10,
    "rate_hz": 10, "speed_mps": 20)" + extra + "}";
}

}  // namespace

TEST(DriveSpecTest, StatesFollowTheRoadWithEventsFogBankAndOncomingCars) {
  auto d = load_drive_spec(write("d.json", spec(R"(, "lamp_set": "A", "events": [{"t_s": 5, "lamp_set": "B", "beam": "high"}],
    "fog_bank": {"from_s_m": 100, "to_s_m": 150, "visibility_m": 50, "ramp_m": 20},
    "oncoming": [{"start_s_m": 300, "speed_mps": 10}])")).string());
  ASSERT_TRUE(d) << d.message();
  const auto states = make_drive(*d);
  ASSERT_EQ(states.size(), 101u);  // 0 ... 10 s at 10 Hz
  EXPECT_NEAR(states[37].sim_time_s, 3.7, 1e-9);
  // The straight start of the road runs east from the origin: the ego at x = 20 t in the right lane.
  EXPECT_NEAR(states[20].state.ego_pose().position().x(), 40.0, 1e-6);
  EXPECT_NEAR(states[20].state.ego_pose().position().y(), -1.75, 1e-6);
  // Events: set A and low before 5 s, B and high from 5 s.
  EXPECT_EQ(states[49].state.ego_lamp_set(), "A");
  EXPECT_EQ(states[49].state.headlamps(0).beam(), v1::BEAM_LOW);
  EXPECT_EQ(states[50].state.ego_lamp_set(), "B");
  EXPECT_EQ(states[50].state.headlamps(1).beam(), v1::BEAM_HIGH);
  // Fog bank: clear before 80 m, 50 m inside 100..150 m, in between on the ramp.
  EXPECT_FALSE(states[30].state.weather().has_fog_visibility_m());   // s = 60
  EXPECT_EQ(states[60].state.weather().fog_visibility_m(), 50.0);    // s = 120
  const double ramp = states[45].state.weather().fog_visibility_m();  // s = 90: half-way on the log ramp
  EXPECT_NEAR(ramp, std::sqrt(50.0 * 2000.0), 1e-6);
  // The oncoming car: 300 - 10 t along the road, in the left lane, facing west.
  ASSERT_EQ(states[10].state.traffic_size(), 1);
  EXPECT_NEAR(states[10].state.traffic(0).pose().position().x(), 290.0, 1e-6);
  EXPECT_NEAR(states[10].state.traffic(0).pose().position().y(), 1.75, 1e-6);
  const auto ypr = protocol::ypr_from_quat(protocol::to_glm(states[10].state.traffic(0).pose().orientation()));
  EXPECT_NEAR(std::cos(ypr.yaw_rad), -1.0, 1e-9);
  // Every state is one the server takes with this scene's sets.
  protocol::ValidationContext ctx;
  ctx.ego_lamp_sets = {{"A", {0, 1}}, {"B", {0, 1}}};
  for (const auto& ts : states) EXPECT_TRUE(protocol::validate_state(ts.state, ctx).empty());
}

TEST(DriveSpecTest, ErrorsNameTheKey) {
  const std::pair<std::string, std::string> cases[] = {
      {spec(R"(, "lamp_set": "Z")"), "lamp_set"},
      {spec(R"(, "events": [{"t_s": 2, "lamp_set": "Q"}])"), "events[0].lamp_set"},
      {spec(R"(, "events": [{"t_s": 4}, {"t_s": 2}])"), "events[1].t_s"},
      {spec(R"(, "headlamps": "dim")"), "headlamps"},
      {spec(R"(, "fog_bank": {"from_s_m": 100, "to_s_m": 50, "visibility_m": 50})"), "fog_bank.to_s_m"},
      {spec(R"(, "rate_hz": 1000, "duration_s": 86400)"), "duration_s"},
      {spec(R"(, "oncoming": [{"speed_mps": 3}])"), "oncoming[0].start_s_m"},
  };
  for (const auto& [body, key] : cases) {
    const fs::path p = write("bad.json", body);
    auto d = load_drive_spec(p.string());
    ASSERT_FALSE(d) << key;
    EXPECT_NE(d.message().find(p.string() + ": " + key), std::string::npos) << d.message();
  }
}

TEST(DriveSpecTest, SceneEgoSetsAreTagsOfFilesBesideTheSceneOrShipped) {
  const std::string base = R"({"name": "s", "geo_reference": {"lat_deg": 48.0, "lon_deg": 2.0}, "road": {"segments": [{"type": "straight", "length_m": 100}]}, "lamps": )";
  auto ok = parse_scene(base + R"({"ego_sets": {"A": "roadlux:lamps/lampset-a.json", "B": "sets/b.json"}}})", "/x/scene.json");
  ASSERT_TRUE(ok) << ok.message();
  ASSERT_EQ(ok->ego_lamp_sets.size(), 2u);
  EXPECT_EQ(ok->ego_lamp_sets[0].second, "roadlux:lamps/lampset-a.json");
  EXPECT_EQ(ok->ego_lamp_sets[1].second, "/x/sets/b.json");
  for (const char* bad : {R"({"ego_sets": {"A": "../b.json"}}})", R"({"ego_sets": {"A B": "b.json"}}})",
                          R"({"ego_sets": {"A": "roadlux:../../etc/passwd"}}})",
                          R"({"ego_sets": {"a": "1.json", "b": "2.json", "c": "3.json", "d": "4.json", "e": "5.json"}}})"}) {
    auto r = parse_scene(base + bad, "/x/scene.json");
    ASSERT_FALSE(r) << bad;
    EXPECT_NE(r.message().find("lamps.ego_sets"), std::string::npos) << r.message();
  }
}

TEST(DriveSpecTest, AStateNamesAKnownSetAndItsUnits) {
  protocol::ValidationContext ctx;
  ctx.known_lamp_ids = {0, 1};
  ctx.ego_lamp_sets = {{"A", {0, 1}}, {"wide", {0, 1, 2}}};
  v1::FrameState s;
  protocol::set_pose({0, 0, 0}, {}, s.mutable_ego_pose());
  s.set_ego_lamp_set("wide");
  s.add_headlamps()->set_id(2);  // unit 2 exists in "wide" only
  EXPECT_TRUE(protocol::validate_state(s, ctx).empty());
  s.set_ego_lamp_set("");
  auto p = protocol::validate_state(s, ctx);
  ASSERT_EQ(p.size(), 1u);
  EXPECT_EQ(p[0].field, "state.headlamps[0].id");
  s.set_ego_lamp_set("C");
  p = protocol::validate_state(s, ctx);
  ASSERT_FALSE(p.empty());
  EXPECT_EQ(p[0].field, "state.ego_lamp_set");
  EXPECT_NE(p[0].message.find("\"A\", \"wide\""), std::string::npos) << p[0].message;
}
