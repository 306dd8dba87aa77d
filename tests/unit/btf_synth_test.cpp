// Virtual acquisition against closed forms: a Lambertian plane, a single slope, a mirror water
// film; dry against wet asphalt; energy; determinism; material errors.

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <numbers>

#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>

#include "roadlux/btf/mesostructure.hpp"
#include "roadlux/btf/synth.hpp"

using namespace roadlux::btf;
constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;

namespace {

// Runs synth into memory: values[texel][light][view][rgb].
std::vector<float> run(const Mesostructure& m, SynthOptions o, SynthStats* stats = nullptr) {
  std::vector<float> all;
  const auto ran = synthesize(m, o, [&](const float* v, size_t n) -> roadlux::Result<void> {
    all.insert(all.end(), v, v + n * o.lights.size() * o.views.size() * 3);
    return {};
  });
  EXPECT_TRUE(ran) << ran.message();
  if (ran && stats) *stats = *ran;
  return all;
}

float at(const std::vector<float>& v, const SynthOptions& o, size_t texel, size_t li, size_t vi, int c) {
  return v[((texel * o.lights.size() + li) * o.views.size() + vi) * 3 + c];
}

Mesostructure material(const std::string& name, nlohmann::json params = nlohmann::json::object(), int n = 128) {
  auto m = make_material(name, params, n, 7, "test");
  EXPECT_TRUE(m) << m.message();
  return m ? *m : Mesostructure{};
}

std::vector<Direction> phi0(std::initializer_list<double> thetas) {
  std::vector<Direction> d;
  for (double t : thetas) d.push_back({t, 0.0});
  return d;
}

}  // namespace

TEST(BtfSynthTest, LambertianPlaneGivesRhoCosThetaOverPi) {
  const Mesostructure m = material("lambert", {{"albedo", {0.2, 0.5, 0.8}}});
  SynthOptions o;
  o.size = 8;
  o.lights = o.views = ubo2003_directions();
  o.spp = 2;
  o.bounces = 2;  // bounce rays leave a plane at once: still exact
  const auto v = run(m, o);
  // A flat plane sees no Monte Carlo noise (every sample hits the same plane, unshadowed):
  // the result is exact up to float arithmetic, 1e-6 relative.
  const float rho[3] = {0.2f, 0.5f, 0.8f};
  for (size_t t = 0; t < 64; t += 13)
    for (size_t li = 0; li < o.lights.size(); ++li)
      for (size_t vi = 0; vi < o.views.size(); vi += 7)
        for (int c = 0; c < 3; ++c) {
          const double expected = rho[c] * std::cos(o.lights[li].theta_deg * kDeg) / kPi;
          ASSERT_NEAR(at(v, o, t, li, vi, c), expected, 1e-6 * expected + 1e-9) << li << " " << vi;
        }
}

TEST(BtfSynthTest, SawtoothSlopeMatchesItsClosedFormTileAverage) {
  // z = s x on each period, falling back over the last cell: a ramp facet and a steep facet,
  // both lit and both visible for light and view in the x-z plane from +x (phi 0).
  const int n = 256;
  const double s = 0.05, rho = 0.4;
  Mesostructure m = material("lambert", {{"albedo", rho}});
  m.n = n;
  m.height.resize(n * n);
  m.albedo.assign(n * n, glm::vec3(static_cast<float>(rho)));
  m.kind.assign(n * n, SurfaceKind::kLambert);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) m.height[j * n + i] = static_cast<float>(s * i / n);
  m.smooth_normals = false;
  SynthOptions o;
  o.size = 32;
  o.lights = phi0({0, 20, 40, 60});
  o.views = phi0({0, 30, 50});
  o.spp = 8;
  const auto v = run(m, o);
  const glm::dvec3 nr = glm::normalize(glm::dvec3(-s, 0, 1));
  const glm::dvec3 nc = glm::normalize(glm::dvec3(s * (n - 1), 0, 1));
  for (size_t li = 0; li < o.lights.size(); ++li)
    for (size_t vi = 0; vi < o.views.size(); ++vi) {
      const double tv = std::tan(o.views[vi].theta_deg * kDeg);
      const glm::dvec3 wi = o.lights[li].vector();
      // Projected shares of the reference plane: ramp (n-1)/n (1 - s tan), steep 1/n + s (n-1)/n tan.
      const double wr = (n - 1.0) / n * (1 - s * tv), wc = 1.0 / n + s * (n - 1.0) / n * tv;
      const double expected = rho / kPi * (wr * std::max(0.0, glm::dot(nr, wi)) + wc * std::max(0.0, glm::dot(nc, wi)));
      double mean = 0;
      for (size_t t = 0; t < 32 * 32; ++t) mean += at(v, o, t, li, vi, 0);
      mean /= 32 * 32;
      // 8192 jittered samples of a two-valued function with share wc ~ 0.03: the standard error
      // of the mean is below 0.3 % of the difference between the facets; 2 % is > 4 sigma.
      EXPECT_NEAR(mean, expected, 0.02 * expected) << "light " << o.lights[li].theta_deg << " view " << o.views[vi].theta_deg;
    }
}

TEST(BtfSynthTest, MirrorWaterFilmPeakIsFresnelOverTheSourceSolidAngle) {
  // A black floor under 1 % of a tile of water: only the water's mirror reflection remains.
  Mesostructure m = material("lambert", {{"albedo", 0.0}});
  m.water_level = 0.01;
  m.source_half_angle_deg = 1.0;
  SynthOptions o;
  o.size = 4;
  o.lights = o.views = ubo2003_directions();
  o.spp = 1;
  const auto v = run(m, o);
  const double omega = 2 * kPi * (1 - std::cos(1.0 * kDeg));
  int peaks = 0;
  for (size_t li = 0; li < o.lights.size(); ++li)
    for (size_t vi = 0; vi < o.views.size(); ++vi) {
      const auto& l = o.lights[li];
      const auto& w = o.views[vi];
      const bool mirror = l.theta_deg == w.theta_deg &&
                          (l.theta_deg == 0 || std::abs(std::remainder(l.phi_deg + 180 - w.phi_deg, 360.0)) < 1e-9);
      const double expected = mirror ? fresnel_dielectric(std::cos(l.theta_deg * kDeg), 1.333) / omega : 0.0;
      peaks += mirror;
      for (size_t t = 0; t < 16; ++t) ASSERT_NEAR(at(v, o, t, li, vi, 1), expected, 1e-5 * expected) << li << " " << vi;
    }
  EXPECT_EQ(peaks, 81);  // every light has its mirror view in UBO2003
  // Fresnel itself: 2 % at normal incidence for water, 1 at grazing, total reflection inside.
  EXPECT_NEAR(fresnel_dielectric(1.0, 1.333), std::pow(0.333 / 2.333, 2), 1e-12);
  EXPECT_NEAR(fresnel_dielectric(0.0, 1.333), 1.0, 1e-12);
  EXPECT_EQ(fresnel_dielectric(0.3, 1.0 / 1.333), 1.0);
}

TEST(BtfSynthTest, DryAsphaltBackScattersAndWetAsphaltHasASpecularPeak) {
  SynthOptions o;
  o.size = 24;
  o.lights = {{60, 0}};
  o.views = {{60, 0}, {60, 180}, {0, 0}};  // retro, mirror, overhead
  o.spp = 4;
  auto mean = [&](const std::vector<float>& v, size_t vi) {
    double s = 0;
    for (size_t t = 0; t < static_cast<size_t>(o.size * o.size); ++t) s += at(v, o, t, 0, vi, 1);
    return s / (o.size * o.size);
  };
  const auto dry = run(material("asphalt-dry"), o);
  const auto wet = run(material("asphalt-wet"), o);
  // Dry (the seed paper's figure 4, left): more light back towards the source than forward,
  // since the viewer then sees the lit sides of the stones and none of their shadows.
  EXPECT_GT(mean(dry, 0), 1.2 * mean(dry, 1));
  // Wet (figure 4, right): a sharp peak in the mirror direction, far above everything else.
  EXPECT_GT(mean(wet, 1), 20 * mean(wet, 0));
  EXPECT_GT(mean(wet, 1), 20 * mean(wet, 2));
  // And wet surfaces are darker away from the peak.
  EXPECT_LT(mean(wet, 2), mean(dry, 2));
}

// Road marking retroreflection in EN 1436's terms: the coefficient of retroreflected luminance
// R_L = L / E_perp (E_perp on a plane perpendicular to the light at the marking, which is the
// BTF's B), at the standard's 30 m geometry: illumination 1.24 deg and observation 2.29 deg above
// the road, light and eye on the same side. A new white marking lies at about 200-400 mcd m^-2
// lx^-1 (class R4 >= 200, R5 >= 300), an unbeaded paint at a few tens. The band is wide for the
// beads' random placement: seeds 1, 2, 3, 7 give 321, 267, 254, 275 mcd at 64 texels (8 spp:
// the Monte Carlo noise is under 1 % of that). With the first default (bead_retro 0.3) the paint
// gave 5 500 mcd, and this test fails. The lobe is narrow: at a 10 m geometry (lamp 0.65 m and
// eye 1.2 m above the road: 3.1 deg between them) it has fallen to a quarter, as glass beads'
// R_L falls with the observation angle.
TEST(BtfSynthTest, MarkingPaintRetroreflectsAsANewMarkingUnderEn1436) {
  constexpr double kDegAbove30m[2] = {1.24, 2.29}, kDegAbove10m[2] = {3.72, 6.84};
  for (uint64_t seed : {1u, 2u}) {
    auto m = make_material("marking-paint", nlohmann::json::object(), 64, seed, "test");
    ASSERT_TRUE(m) << m.message();
    SynthOptions o;
    o.size = 64;
    o.spp = 8;
    o.seed = seed;
    // Towards the light and towards the eye: both back along -t.
    o.lights = {{90 - kDegAbove30m[0], 180}, {90 - kDegAbove10m[0], 180}};
    o.views = {{90 - kDegAbove30m[1], 180}, {90 - kDegAbove10m[1], 180}};
    const auto v = run(*m, o);
    auto mean = [&](size_t li, size_t vi) {
      double s = 0;
      for (size_t t = 0; t < 64 * 64; ++t) s += at(v, o, t, li, vi, 1);
      return s / (64 * 64);
    };
    const double rl_30 = mean(0, 0), rl_10 = mean(1, 1);
    EXPECT_GT(rl_30, 0.2) << "seed " << seed << ": R_L " << rl_30 * 1e3 << " mcd";
    EXPECT_LT(rl_30, 0.4) << "seed " << seed << ": R_L " << rl_30 * 1e3 << " mcd";
    EXPECT_LT(rl_10, 0.35 * rl_30) << "seed " << seed;
  }
}

TEST(BtfSynthTest, NoPassiveMaterialReflectsMoreThanTheLightBringsIn) {
  // Hemispherical reflectance of a white asphalt (binder and stones of albedo 1) with
  // interreflections: the integral of B cos(theta_o) over the view hemisphere must not exceed
  // cos(theta_i). Views on ring midpoints (5 deg) up to 85 deg: the missing band 85..90 deg
  // holds 0.8 % of the cosine-weighted hemisphere.
  SynthOptions o;
  o.size = 8;
  o.lights = {{0, 0}, {45, 30}, {75, 200}};
  for (int k = 0; k < 17; ++k)
    for (int p = 0; p < 24; ++p) o.views.push_back({2.5 + 5.0 * k, 15.0 * p});
  o.spp = 2;
  o.bounces = 3;
  for (const char* name : {"lambert", "asphalt-dry"}) {
    nlohmann::json params = std::string(name) == "lambert"
                                ? nlohmann::json{{"albedo", 1.0}}
                                : nlohmann::json{{"binder_albedo", 1.0}, {"stone_albedo_min", 1.0}, {"stone_albedo_max", 1.0}};
    const auto v = run(material(name, params, 64), o);
    for (size_t li = 0; li < o.lights.size(); ++li) {
      double integral = 0;
      for (size_t vi = 0; vi < o.views.size(); ++vi) {
        const double th = o.views[vi].theta_deg * kDeg;
        const double dOmega = std::sin(th) * (5 * kDeg) * (15 * kDeg);
        double mean = 0;
        for (size_t t = 0; t < 64; ++t) mean += at(v, o, t, li, vi, 1);
        integral += mean / 64 * std::cos(th) * dOmega;
      }
      const double ci = std::cos(o.lights[li].theta_deg * kDeg);
      EXPECT_LE(integral, 1.03 * ci) << name << " light " << li;  // 3 %: quadrature and noise
      if (std::string(name) == "lambert") EXPECT_NEAR(integral, ci * (1 - 0.0076), 0.02 * ci);
      else EXPECT_GT(integral, 0.7 * ci) << "a white surface with 3 bounces keeps most of the light";
    }
  }
}

TEST(BtfSynthTest, SameSeedSameResultAndEveryMaterialBuilds) {
  SynthOptions o;
  o.size = 6;
  o.lights = o.views = regular_directions(3, 4, 60);
  o.spp = 3;
  o.bounces = 1;
  for (const auto& name : material_names()) {
    const Mesostructure m = material(name, nlohmann::json::object(), 64);
    const auto a = run(m, o), b = run(m, o);
    EXPECT_EQ(a, b) << name;
    for (float x : a) ASSERT_TRUE(std::isfinite(x) && x >= 0) << name;
  }
}

TEST(BtfSynthTest, MaterialErrorsNameTheKey) {
  auto error_of = [](const std::string& name, const nlohmann::json& params) {
    auto m = make_material(name, params, 64, 1, "mat.json");
    EXPECT_FALSE(m) << name << " " << params.dump();
    return m.message();
  };
  std::string e = error_of("asphalt-dry", {{"stone_radus_m", 0.01}});
  EXPECT_NE(e.find("mat.json: stone_radus_m: unknown parameter"), std::string::npos) << e;
  e = error_of("asphalt-wet", {{"water_fill", 2.0}});
  EXPECT_NE(e.find("water_fill: expected a number in [0, 1], got 2"), std::string::npos) << e;
  e = error_of("gravel", nlohmann::json::object());
  EXPECT_NE(e.find("unknown material \"gravel\""), std::string::npos) << e;
  EXPECT_NE(error_of("lambert", {{"albedo", "white"}}).find("albedo"), std::string::npos);
}

// A crafted material file (reliability issue): 1e999 (nlohmann's out_of_range) and wrong
// types are errors that name the file, never an abort.
TEST(BtfSynthTest, CraftedMaterialFilesAreErrorsNotAborts) {
  const std::string p = ::testing::TempDir() + "/roadlux-crafted-material.json";
  for (const char* text : {R"({"material": "asphalt-dry", "grain_radius_m": 1e999})", R"({"material": 1e999})",
                           R"({"material": "asphalt-dry", "grain_radius_m": "big"})", "{"}) {
    std::ofstream(p) << text;
    auto m = load_material_file(p, 8, 1);
    ASSERT_FALSE(m) << text;
    EXPECT_NE(m.message().find(p), std::string::npos) << m.message();
  }
}
