// The CPU side of the BTF surface (btf_surface.hpp): the shader's direction candidates against
// btf::DirectionInterpolator, the sky quadrature's known answers, the wet weight, and the checks
// on the files a scene names.

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <cstring>
#include <filesystem>
#include <unistd.h>

#include <glm/geometric.hpp>

#include "roadlux/btf/sampling.hpp"
#include "roadlux/visual_server/btf_surface.hpp"

using namespace roadlux::visual_server;
namespace btf = roadlux::btf;
constexpr double kPi = std::numbers::pi;

namespace {
glm::dvec3 random_direction(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  const double z = u(rng), phi = 2 * kPi * u(rng), r = std::sqrt(1 - z * z);
  return {r * std::cos(phi), r * std::sin(phi), z};
}
}  // namespace

// The candidates' weights equal DirectionInterpolator's wherever the cell holds the query's true
// 4 nearest: with 8 candidates a cell, at every one of 20000 random directions.
TEST(BtfSurfaceTest, CandidateWeightsAreTheInterpolatorsAlmostEverywhere) {
  for (const auto& samples : {btf::ubo2003_directions(), btf::ubo2014_directions()}) {
    const auto cand = direction_candidates(samples);
    const btf::DirectionInterpolator exact(samples);
    std::mt19937_64 rng(4);
    int same = 0, n = 20000;
    double worst = 0;
    for (int k = 0; k < n; ++k) {
      const glm::dvec3 d = random_direction(rng);
      const auto cell = direction_cell(d);
      const auto a = candidate_weights(samples, &cand[(static_cast<size_t>(cell[1]) * kDirectionLookupSide + cell[0]) * kDirectionCandidates], d);
      const auto b = exact.weights(d);
      // As dense vectors over the samples.
      std::vector<double> wa(samples.size(), 0.0), wb(samples.size(), 0.0);
      for (int i = 0; i < a.count; ++i) wa[a.index[i]] += a.weight[i];
      for (int i = 0; i < b.count; ++i) wb[b.index[i]] += b.weight[i];
      double diff = 0;
      for (size_t i = 0; i < samples.size(); ++i) diff += std::abs(wa[i] - wb[i]);
      worst = std::max(worst, diff);
      same += diff < 1e-5;
    }
    std::printf("%zu samples: %.2f %% of random directions weighted as the CPU interpolator, worst L1 difference %.3f\n",
                samples.size(), 100.0 * same / n, worst);
    // With 4 candidates a cell, 92 % (81 samples) and 88 % (151) agreed, worst L1 0.11 and 0.36.
    EXPECT_GE(same, n - n / 10000);
    EXPECT_LT(worst, 1e-3);
    // On every sample: that sample alone.
    for (size_t i = 0; i < samples.size(); ++i) {
      const glm::dvec3 d = samples[i].vector();
      const auto cell = direction_cell(d);
      const auto w = candidate_weights(samples, &cand[(static_cast<size_t>(cell[1]) * kDirectionLookupSide + cell[0]) * kDirectionCandidates], d);
      ASSERT_EQ(w.count, 1);
      EXPECT_EQ(w.index[0], i);
    }
  }
}

// The product quadrature: sum_l cos(theta_l) w_l = 1 for every sampling (a Lambertian under the
// sky model, per lux: rho E_sky / pi times pi / rho).
TEST(BtfSurfaceTest, SkyQuadratureIsExactForALambertianSurface) {
  for (const auto& samples : {btf::ubo2003_directions(), btf::ubo2014_directions(), btf::regular_directions(7, 12, 80.0)}) {
    const auto w = sky_quadrature_weights(samples);
    double lambert = 0;
    for (size_t l = 0; l < samples.size(); ++l) lambert += samples[l].vector().z * w[l];
    EXPECT_NEAR(lambert, 1.0, 1e-5) << samples.size() << " samples";
  }
  // The sky model itself gives 1 lx on a horizontal plane per lux.
  double E = 0;
  constexpr int kN = 20000;
  for (int i = 0; i < kN; ++i) {
    const double th = (i + 0.5) / kN * kPi / 2;
    E += sky_luminance_per_lux(std::cos(th)) * std::cos(th) * std::sin(th) * 2 * kPi * (kPi / 2 / kN);
  }
  EXPECT_NEAR(E, 1.0, 1e-6);
}

TEST(BtfSurfaceTest, WetWeightIsContinuousAndMonotoneInTheFilm) {
  EXPECT_EQ(wet_weight({false, 0.003, 10}, 1.0), 0.0);
  EXPECT_EQ(wet_weight({true, 0.0, 0}, 1.0), kDampWetWeight);
  EXPECT_EQ(wet_weight({true, 0.001, 0}, 1.0), 1.0);
  EXPECT_EQ(wet_weight({true, 0.005, 0}, 1.0), 1.0);
  EXPECT_NEAR(wet_weight({true, 0.0005, 0}, 1.0), kDampWetWeight + 0.5 * (1 - kDampWetWeight), 1e-12);
  EXPECT_NEAR(wet_weight({true, 0.001, 0}, 2.0), kDampWetWeight + 0.5 * (1 - kDampWetWeight), 1e-12);
  double last = -1;
  for (int i = 0; i <= 3000; ++i) {
    const double w = wet_weight({true, i * 1e-6, 0}, 1.0);
    EXPECT_GE(w, last);
    if (last >= 0) {
      EXPECT_LT(w - last, 1e-3) << "no jump at film " << i * 1e-3 << " mm";
    }
    last = w;
  }
  EXPECT_EQ(wet_weight({true, std::nan(""), 0}, 1.0), kDampWetWeight);
  EXPECT_EQ(wet_weight({true, -1.0, 0}, 1.0), kDampWetWeight);
}

TEST(BtfSurfaceTest, LoadingNamesTheKeyAndTheFile) {
  roadlux::scenarios::BtfSurface s;
  s.dry = "/nonexistent/dry.btfc";
  auto r = load_btf_surface(s, "asphalt");
  ASSERT_FALSE(r);
  EXPECT_NE(r.message().find("materials.asphalt.btf.dry"), std::string::npos) << r.message();
  EXPECT_NE(r.message().find("/nonexistent/dry.btfc"), std::string::npos) << r.message();
  s.dry = "roadlux:materials/no-such-material.btfc";
  r = load_btf_surface(s, "marking");
  ASSERT_FALSE(r);
  EXPECT_NE(r.message().find("materials.marking.btf.dry"), std::string::npos) << r.message();
}

// The mip pyramid: every level down to 1 x 1, each measured against the box-filtered BTF; the
// shipped asphalt's levels stay well inside its own signal (measured 0.08-0.13).
TEST(BtfSurfaceTest, MipPyramidReachesTheBrdfAndIsMeasuredAgainstTheBoxFilter) {
  roadlux::scenarios::BtfSurface s;
  s.dry = "roadlux:materials/asphalt-dry.btfc";
  auto d = load_btf_surface(s, "asphalt");
  ASSERT_TRUE(d) << d.message();
  const BtfPyramid p = build_btf_pyramid(*d->dry, 243);
  const int W = d->dry->file.width;
  ASSERT_EQ(p.levels.size(), static_cast<size_t>(std::log2(W)) + 1);
  for (size_t l = 0; l < p.levels.size(); ++l) {
    EXPECT_EQ(p.levels[l].width, std::max(1, W >> l));
    EXPECT_EQ(p.levels[l].index.size(), static_cast<size_t>(p.levels[l].width) * p.levels[l].height * 4);
    EXPECT_TRUE(std::isfinite(p.levels[l].rel_error));
    EXPECT_LT(p.levels[l].rel_error, 0.5) << "level " << l;
    std::printf("asphalt-dry level %zu (%dx%d): relative error against the box filter %.3f\n", l, p.levels[l].width, p.levels[l].height,
                p.levels[l].rel_error);
  }
  EXPECT_EQ(p.levels[0].rel_error, 0.0);
  EXPECT_EQ(p.levels.back().width, 1);
  // Every level's ids are clusters that exist, and its k is finite and not negative.
  for (const auto& lv : p.levels)
    for (size_t x = 0; x < lv.index.size(); x += 4) {
      ASSERT_LT(lv.index[x], d->dry->tables.kh);
      ASSERT_LT(lv.index[x + 1], d->dry->tables.ku);
      ASSERT_LT(lv.index[x + 2], d->dry->tables.kv);
      float k;
      std::memcpy(&k, &lv.index[x + 3], sizeof k);
      ASSERT_TRUE(std::isfinite(k) && k >= 0);
    }
}

// A BTF larger than the renderer takes is refused by its size, before any table or pyramid is
// built for it (a 1025 x 1024 cmf file, consistent in every section).
TEST(BtfSurfaceTest, ABtfBeyondTheTexelBoundIsRefusedBeforeItsPyramid) {
  btf::Compressed c;
  c.method = btf::Method::kCmf;
  c.width = 1025, c.height = 1024;
  c.lights = c.views = btf::ubo2003_directions();
  c.params_json = R"({"scale_log_range": [0, 1]})";
  const size_t N = static_cast<size_t>(c.width) * c.height, R = 4;
  auto section = [&](const char* name, const char* type, std::vector<int> shape, size_t bytes) {
    c.sections.push_back({name, type, std::move(shape), std::vector<uint8_t>(bytes, 1)});
  };
  section("index", "u8", {c.height, c.width, 3}, N * 3);
  section("scale", "u16", {c.height, c.width}, N * 2);
  section("h_maps", "u8", {1, static_cast<int>(R), static_cast<int>(R), 3}, R * R * 3);
  section("h_scales", "f32", {1}, 4);
  section("u_tables", "u8", {1, 81, 3}, 81 * 3);
  section("u_scales", "f32", {1}, 4);
  section("v_tables", "u8", {1, 81, 3}, 81 * 3);
  section("v_scales", "f32", {1}, 4);
  for (auto& s : c.sections)
    if (s.name == "index") std::fill(s.bytes.begin(), s.bytes.end(), uint8_t{0});
  const std::string path = (std::filesystem::temp_directory_path() / ("roadlux-big-" + std::to_string(::getpid()) + ".btfc")).string();
  ASSERT_TRUE(btf::write_btfc(path, c));
  ASSERT_TRUE(btf::read_btfc(path)) << "the file itself is well formed";
  roadlux::scenarios::BtfSurface s;
  s.dry = path;
  s.tile_along_m = s.tile_across_m = 0.1;
  auto r = load_btf_surface(s, "asphalt");
  ASSERT_FALSE(r);
  EXPECT_NE(r.message().find("1025x1024 texels"), std::string::npos) << r.message();
  EXPECT_NE(r.message().find("materials.asphalt.btf.dry"), std::string::npos) << r.message();
  std::filesystem::remove(path);
}
