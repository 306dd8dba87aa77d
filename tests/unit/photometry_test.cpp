// The photometric model: flux, symmetries, angle conventions, interpolation.

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include <glm/geometric.hpp>

#include "photometry_test_util.hpp"
#include "roadlux/headlamps/photometry_io.hpp"

using namespace roadlux::headlamps;
using roadlux::testing::ies_text;
using roadlux::testing::IesSpec;
using roadlux::testing::range;
constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;

namespace {
Photometry parse_or_die(const std::string& text) {
  auto p = parse_ies(text, "test.ies");
  EXPECT_TRUE(p) << p.message();
  return p ? *p : Photometry{};
}

glm::dvec3 random_direction(std::mt19937& rng) {
  std::normal_distribution<double> n;
  return glm::normalize(glm::dvec3(n(rng), n(rng), n(rng)));
}
}  // namespace

TEST(PhotometryTest, IsotropicSourceIntegratesToFourPiI) {
  // 1000 cd everywhere, for each type over its full sphere: 4 pi 1000 lm.
  IesSpec c;
  c.type = 1, c.v = range(0, 180, 5), c.h = range(0, 360, 15), c.cd = [](double, double) { return 1000.0; };
  IesSpec b = c;
  b.type = 2, b.v = range(-90, 90, 5), b.h = range(-180, 180, 10);
  IesSpec a = c;
  a.type = 3, a.v = range(-180, 180, 10), a.h = range(-90, 90, 5);
  for (const auto* spec : {&c, &b, &a}) {
    const Photometry p = parse_or_die(ies_text(*spec));
    EXPECT_NEAR(luminous_flux_lm(p), 4 * kPi * 1000.0, 1e-6 * 4 * kPi * 1000.0) << "type " << spec->type;
  }
  // Rotational symmetry (one plane), downward half only: 2 pi 1000 lm.
  IesSpec half = c;
  half.h = {0}, half.v = range(0, 90, 2.5);
  EXPECT_NEAR(luminous_flux_lm(parse_or_die(ies_text(half))), 2 * kPi * 1000.0, 1e-3);
}

TEST(PhotometryTest, FluxAgreesWithTheFilesLumensForALambertianSource) {
  // I = I0 cos(gamma) below the lamp: flux pi I0. With I0 = 1000/pi the file's 1000 lm.
  IesSpec s;
  s.type = 1, s.v = range(0, 90, 1), s.h = {0}, s.lumens = 1000;
  s.cd = [](double, double g) { return 1000.0 / kPi * std::cos(g * kDeg); };
  const Photometry p = parse_or_die(ies_text(s));
  ASSERT_TRUE(p.file_lumens());
  // Bilinear interpolation of cos on 1 deg steps: error of order h^2/8 = 4e-5.
  EXPECT_NEAR(luminous_flux_lm(p) / *p.file_lumens(), 1.0, 1e-4);
}

TEST(PhotometryTest, EverySymmetryExpandsToTheSameDistributionAsTheFullFile) {
  std::mt19937 rng(3);
  struct Case {
    const char* name;
    int type;
    std::vector<double> h_reduced, h_full, v_reduced, v_full;
    std::function<double(double, double)> f;  // symmetric by construction
  };
  const std::vector<Case> cases = {
      {"C rotational", 1, {0}, range(0, 360, 15), range(0, 180, 5), range(0, 180, 5),
       [](double, double g) { return 500 + 400 * std::cos(g * kDeg); }},
      {"C quadrant", 1, range(0, 90, 15), range(0, 360, 15), range(0, 90, 5), range(0, 90, 5),
       [](double c, double g) { return 300 + 200 * std::cos(2 * c * kDeg) * std::sin(g * kDeg) + g; }},
      {"C bilateral 0-180", 1, range(0, 180, 15), range(0, 360, 15), range(0, 180, 5), range(0, 180, 5),
       [](double c, double g) { return 300 + 200 * std::cos(c * kDeg) * std::sin(g * kDeg); }},
      {"C bilateral 90-270", 1, range(90, 270, 15), range(0, 360, 15), range(0, 180, 5), range(0, 180, 5),
       [](double c, double g) { return 300 + 200 * std::sin(c * kDeg) * std::sin(g * kDeg); }},
      {"A lateral", 3, range(0, 90, 5), range(-90, 90, 5), range(-90, 90, 2), range(-90, 90, 2),
       [](double h, double v) { return 1000 * std::exp(-h * h / 200) * (1 + 0.5 * std::sin(v * kDeg)); }},
      {"B lateral and vertical", 2, range(0, 90, 5), range(-90, 90, 5), range(0, 90, 2), range(-90, 90, 2),
       [](double h, double v) { return 1000 * std::exp(-h * h / 300 - v * v / 100); }},
  };
  for (const auto& cs : cases) {
    IesSpec full, reduced;
    full.type = reduced.type = cs.type;
    full.h = cs.h_full, full.v = cs.v_full, full.cd = cs.f;
    reduced.h = cs.h_reduced, reduced.v = cs.v_reduced, reduced.cd = cs.f;
    const Photometry pf = parse_or_die(ies_text(full)), pr = parse_or_die(ies_text(reduced));
    EXPECT_NE(pr.symmetry == HorizontalSymmetry::kNone && !pr.vertical_mirror, true) << cs.name;
    for (int k = 0; k < 2000; ++k) {
      const glm::dvec3 d = random_direction(rng);
      EXPECT_NEAR(pr.intensity(d), pf.intensity(d), 1e-9 * (1 + pf.intensity(d))) << cs.name;
    }
    EXPECT_NEAR(luminous_flux_lm(pr), luminous_flux_lm(pf), 1e-9 * luminous_flux_lm(pf)) << cs.name;
  }
}

TEST(PhotometryTest, TypesABAndCAgreeOnLampFrameDirections) {
  // One smooth distribution of lamp-frame directions, sampled on 1 deg grids of each type.
  auto g = [](const glm::dvec3& d) { return 1000.0 * (1.5 + 0.6 * d.x + 0.3 * d.y * d.z + 0.2 * d.z); };
  auto sampled = [&](int type, std::vector<double> h, std::vector<double> v) {
    IesSpec s;
    s.type = type, s.h = std::move(h), s.v = std::move(v);
    const auto t = static_cast<PhotometricType>(type);
    s.cd = [&, t](double hh, double vv) { return g(direction_from_angles(t, hh, vv)); };
    return parse_or_die(ies_text(s));
  };
  const Photometry a = sampled(3, range(-90, 90, 1), range(-180, 180, 1));
  const Photometry b = sampled(2, range(-180, 180, 1), range(-90, 90, 1));
  const Photometry c = sampled(1, range(0, 360, 1), range(0, 180, 1));
  std::mt19937 rng(11);
  for (int k = 0; k < 5000; ++k) {
    const glm::dvec3 d = random_direction(rng);
    const double exact = g(d);
    // Bilinear in angles on a 1 deg grid: 0.1 % of this smooth distribution.
    EXPECT_NEAR(a.intensity(d), exact, 1e-3 * exact);
    EXPECT_NEAR(b.intensity(d), exact, 1e-3 * exact);
    EXPECT_NEAR(c.intensity(d), exact, 1e-3 * exact);
  }
  // The three share the flux of g: integral of 1500 + 600 x + ... = 4 pi 1500 (odd terms vanish).
  for (const auto* p : {&a, &b, &c}) EXPECT_NEAR(luminous_flux_lm(*p), 4 * kPi * 1500.0, 1e-4 * 4 * kPi * 1500.0);
}

TEST(PhotometryTest, AnglesAndDirectionsRoundTripForEachType) {
  std::mt19937 rng(5);
  for (auto t : {PhotometricType::kA, PhotometricType::kB, PhotometricType::kC})
    for (int k = 0; k < 1000; ++k) {
      const glm::dvec3 d = random_direction(rng);
      const auto [h, v] = angles_from_direction(t, d);
      EXPECT_NEAR(glm::length(direction_from_angles(t, h, v) - d), 0.0, 1e-12);
    }
  // Conventions: Type A/B H positive to the right (lamp -y), V positive up; C gamma from nadir.
  EXPECT_NEAR(direction_from_angles(PhotometricType::kA, 10, 0).y, -std::sin(10 * kDeg), 1e-15);
  EXPECT_NEAR(direction_from_angles(PhotometricType::kA, 0, 5).z, std::sin(5 * kDeg), 1e-15);
  EXPECT_NEAR(direction_from_angles(PhotometricType::kC, 0, 0).z, -1.0, 1e-15);
}

TEST(PhotometryTest, InterpolationIsExactOnGridPoints) {
  IesSpec s;
  s.type = 3, s.h = range(-45, 45, 2.5), s.v = range(-20, 20, 0.5);
  s.cd = [](double h, double v) { return std::round(6000 + 37 * h - 2 * v * v + h * v); };
  const Photometry p = parse_or_die(ies_text(s));
  for (size_t i = 0; i < p.nh(); ++i)
    for (size_t j = 0; j < p.nv(); ++j) {
      EXPECT_EQ(p.intensity_at_angles(p.horizontal_deg[i], p.vertical_deg[j]), s.cd(p.horizontal_deg[i], p.vertical_deg[j]));
    }
  // Between nodes the value lies between its neighbours.
  const double mid = p.intensity_at_angles(1.25, 0.25);
  const double lo = std::min({s.cd(0, 0), s.cd(2.5, 0), s.cd(0, 0.5), s.cd(2.5, 0.5)});
  const double hi = std::max({s.cd(0, 0), s.cd(2.5, 0), s.cd(0, 0.5), s.cd(2.5, 0.5)});
  EXPECT_GE(mid, lo);
  EXPECT_LE(mid, hi);
  // Outside the file's coverage there is no light.
  EXPECT_EQ(p.intensity_at_angles(60, 0), 0.0);
}

TEST(PhotometryTest, TextureErrorShrinksWithResolutionAndSummaryFindsTheMaximum) {
  IesSpec s;
  s.type = 3, s.h = range(-90, 90, 1), s.v = range(-90, 90, 1);
  s.cd = [](double h, double v) { return 20000 * std::exp(-(h - 2) * (h - 2) / 18 - (v + 1) * (v + 1) / 4); };
  const Photometry p = parse_or_die(ies_text(s));
  const auto summary = summarize(p);
  EXPECT_NEAR(summary.max_cd, 20000.0, 1e-9);
  EXPECT_EQ(summary.max_horizontal_deg, 2.0);
  EXPECT_EQ(summary.max_vertical_deg, -1.0);
  // Full width at half maximum of exp(-x^2 / 2 sigma^2) is 2.3548 sigma (sigma = 3 and sqrt 2).
  EXPECT_NEAR(summary.spread50_horizontal_deg, 2.3548 * 3.0, 0.15);
  EXPECT_NEAR(summary.spread50_vertical_deg, 2.3548 * std::sqrt(2.0), 0.15);
  double prev = 1e30;
  for (int n : {16, 64, 256}) {
    const auto t = sample_intensity_texture(p, n, n, 20, 10);
    const auto e = texture_error(p, t, 4000);
    EXPECT_LT(e.max_abs_cd, prev) << n;
    prev = e.max_abs_cd;
  }
  EXPECT_LT(prev, 0.02 * 20000);
}
