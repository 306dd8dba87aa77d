// Lamps on a vehicle and the assessment figures, against closed forms.

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>

#include "photometry_test_util.hpp"
#include "roadlux/headlamps/assessment.hpp"
#include "roadlux/headlamps/generate.hpp"
#include "roadlux/headlamps/photometry_io.hpp"

using namespace roadlux::headlamps;
using roadlux::testing::ies_text;
using roadlux::testing::IesSpec;
using roadlux::testing::range;

namespace {

std::shared_ptr<const Photometry> isotropic(double cd) {
  IesSpec s;
  s.type = 1, s.v = range(0, 180, 5), s.h = {0}, s.cd = [cd](double, double) { return cd; };
  return std::make_shared<const Photometry>(*parse_ies(ies_text(s), "iso.ies"));
}

LampSet one_lamp(std::shared_ptr<const Photometry> p, glm::dvec3 pos, double pitch_deg = 0) {
  LampSet set;
  MountedLamp l;
  l.photometry = std::move(p);
  l.position_m = pos;
  l.pitch_deg = pitch_deg;
  set.lamps.push_back(l);
  return set;
}

TestTable r112() {
  auto t = load_test_table(std::string(ROADLUX_HEADLAMPS_DATA) + "/unece_r112_class_b_passing_beam.json");
  EXPECT_TRUE(t) << t.message();
  return t ? *t : TestTable{};
}

}  // namespace

TEST(LampSetTest, InverseSquareAndCosineLawsOnTheRoad) {
  const double h = 0.65, I = 1000;
  const LampSet set = one_lamp(isotropic(I), {0, 0, h});
  for (double x : {1.0, 5.0, 20.0, 80.0}) {
    const double d2 = x * x + h * h;
    EXPECT_NEAR(set.illuminance_lx(BeamRole::kLow, {x, 0, 0}, {0, 0, 1}), I * (h / std::sqrt(d2)) / d2, 1e-12 * I);
    // Facing the lamp: E = I / d^2.
    const glm::dvec3 p{x, 0, h};
    EXPECT_NEAR(set.illuminance_lx(BeamRole::kLow, p, {-1, 0, 0}), I / (x * x), 1e-12 * I);
  }
  const IsoluxGrid g = isolux_grid(set, BeamRole::kLow, 0, 10, -2, 2, 11, 5);
  EXPECT_NEAR(g.at(10, 2), I * h / std::pow(100 + h * h, 1.5), 1e-12);
  EXPECT_EQ(set.illuminance_lx(BeamRole::kHigh, {5, 0, 0}, {0, 0, 1}), 0.0);  // no high-beam lamp
}

TEST(LampSetTest, AimAndLevellingTurnTheBeam) {
  // A narrow beam along its axis; pitched 2 deg down, it hits the screen 2 deg lower.
  IesSpec s;
  s.type = 3, s.h = range(-10, 10, 0.25), s.v = range(-10, 10, 0.25);
  s.cd = [](double hh, double vv) { return 10000 * std::exp(-(hh * hh + vv * vv) / 0.5); };
  auto p = std::make_shared<const Photometry>(*parse_ies(ies_text(s), "spot.ies"));
  LampSet set = one_lamp(p, {0, 0, 1}, 2.0);
  auto at = [&](double hh, double vv) {
    return set.intensity_towards(set.lamps[0], set.lamps[0].position_m + 25.0 * direction_from_angles(PhotometricType::kA, hh, vv));
  };
  EXPECT_NEAR(at(0, -2), 10000, 1);
  EXPECT_LT(at(0, 0), 10);
  set.levelling_pitch_deg = -2.0;  // levelling lifts it back
  EXPECT_NEAR(at(0, 0), 10000, 1);
  set.lamps[0].yaw_deg = 3.0;  // yaw to the left: the spot moves to negative H
  EXPECT_NEAR(at(-3, 0), 10000, 1);
}

TEST(AssessmentTest, GeneratedLowBeamPassesAndMisaimFails) {
  LampSet set = one_lamp(std::make_shared<const Photometry>(generate_low_beam()), {3.7, 0.65, 0.65});
  const TestTable table = r112();
  auto res = screen_test(set, BeamRole::kLow, table);
  ASSERT_EQ(res.size(), 1u);
  EXPECT_TRUE(res[0].pass);
  for (const auto& pt : res[0].points) EXPECT_TRUE(pt.pass) << pt.name << " " << pt.cd;
  // Mounted straight ahead, a screen point (H, V) is the lamp's own Type A direction (H, V).
  const Photometry& ph = *set.lamps[0].photometry;
  for (const auto& pt : res[0].points)
    EXPECT_NEAR(pt.cd, ph.intensity_at_angles(pt.h_deg, pt.v_deg), 1e-9 * pt.cd) << pt.name;
  // And the sampled file follows the analytic beam: 1 % (the grid resolves the 0.1 deg wide
  // cut-off edge with 0.05 deg steps; bilinear interpolation of the logistic stays within it).
  for (const auto& pt : res[0].points) {
    if (pt.name.find("Zone") != std::string::npos) continue;
    const double exact = low_beam_cd({}, pt.h_deg, pt.v_deg);
    EXPECT_NEAR(pt.cd, exact, 0.01 * exact) << pt.name;
  }
  // Aimed 1.5 deg up, the cut-off rises over B50L and into zone III: both must fail.
  set.lamps[0].pitch_deg = -1.5;
  auto up = screen_test(set, BeamRole::kLow, table);
  EXPECT_FALSE(up[0].pass);
  EXPECT_FALSE(up[0].points[0].pass) << "B50L " << up[0].points[0].cd;
}

TEST(AssessmentTest, RangesAreOrderedAndGlareFallsWithDistance) {
  LampSet set = one_lamp(std::make_shared<const Photometry>(generate_low_beam()), {3.7, 0.65, 0.65});
  set.lamps.push_back(set.lamps[0]);
  set.lamps[1].position_m.y = -0.65;
  const auto r = edge_ranges(set, BeamRole::kLow, {5, 3, 1});
  ASSERT_EQ(r.size(), 3u);
  EXPECT_GT(r[0].right_edge_m, 20.0);
  EXPECT_LE(r[0].right_edge_m, r[1].right_edge_m);
  EXPECT_LE(r[1].right_edge_m, r[2].right_edge_m);
  // The right edge is lit farther than the left: the cut-off rises on the near side.
  EXPECT_GT(r[0].right_edge_m, r[0].left_edge_m);
  const auto g = oncoming_glare(set, BeamRole::kLow);
  ASSERT_EQ(g.size(), 8u);
  for (size_t i = 1; i < g.size(); ++i) EXPECT_LT(g[i].lx, g[i - 1].lx);
}

TEST(AssessmentTest, LampSetErrorsNameTheKey) {
  const auto dir = std::filesystem::temp_directory_path() / ("roadlux-lampset-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  auto err = [&](const std::string& json) {
    std::ofstream(dir / "set.json") << json;
    const auto set = load_lamp_set((dir / "set.json").string());
    EXPECT_FALSE(set);
    return set.message();
  };
  EXPECT_NE(err(R"({"lamps": [{"file": "x.ies"}]})").find("lamps[0].position_m: is required"), std::string::npos);
  EXPECT_NE(err(R"({"lamps": [{"file": "x.ies", "position_m": [1,2,3], "beam": "dipped"}]})").find("lamps[0].beam"),
            std::string::npos);
  EXPECT_NE(err(R"({"lamps": [{"file": "nope.ies", "position_m": [1,2,3]}]})").find("lamps[0].file: "), std::string::npos);
  EXPECT_NE(err(R"({"lamp": []})").find("lamp: unknown key"), std::string::npos);
  std::string many = R"({"lamps": [)";
  for (int i = 0; i < 65; ++i) many += std::string(i ? "," : "") + R"({"file": "x.ies", "position_m": [1,2,3]})";
  EXPECT_NE(err(many + "]}").find("lamps: 65 lamps; a set holds at most 64"), std::string::npos);
  std::filesystem::remove_all(dir);
}

// Crafted lamp sets (reliability issue): a number JSON cannot hold (1e999, nlohmann's
// out_of_range, which aborted `lamp assess`), wrong types and a FIFO give errors that name the
// file, never an abort.
TEST(LampSetTest, CraftedSetsAreErrorsNotAborts) {
  const std::filesystem::path dir = std::filesystem::path(::testing::TempDir()) / "roadlux-crafted-sets";
  std::filesystem::create_directories(dir);
  const auto error_of = [&](const std::string& text) {
    const auto p = dir / "set.json";
    std::ofstream(p) << text;
    auto s = load_lamp_set(p.string());
    EXPECT_FALSE(s) << text;
    return s ? std::string() : s.message();
  };
  std::string e = error_of(R"({"name": 1e999, "lamps": []})");
  EXPECT_NE(e.find("set.json"), std::string::npos) << e;
  e = error_of(R"({"name": "x", "lamps": [{"photometry": "low-beam.ies", "position_m": [1e999, 0, 0]}]})");
  EXPECT_NE(e.find("set.json"), std::string::npos) << e;
  e = error_of(R"({"name": "x", "lamps": "many"})");
  EXPECT_NE(e.find("set.json"), std::string::npos) << e;
  e = error_of("[");
  EXPECT_NE(e.find("not valid JSON"), std::string::npos) << e;
}
