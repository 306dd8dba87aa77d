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

#include "roadlux/btf/half.hpp"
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

// The dense sets' mip levels are box filters of level 0 in the shader's layout: a raw level's
// texel is the mean of its 2^l x 2^l block at every (light, view, channel), at layer = light,
// row = view * h + y; its sky table is sum_l B w_l of that mean; a pca level's coefficients are
// the block's mean coefficients, 4 a layer, the last block of an odd size reaching the edge.
TEST(BtfSurfaceTest, DenseMipLevelsAreBoxFiltersInTheShadersLayout) {
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<float> u(0.0f, 2.0f);
  BtfSet raw;
  raw.method = BtfSetMethod::kRaw;
  raw.file.width = raw.file.height = 4;
  raw.file.lights = {{0, 0}, {40, 90}};
  raw.file.views = {{0, 0}, {30, 180}, {60, 270}};
  const size_t L = 2, V = 3, per = L * V * 3;
  raw.raw.resize(16 * per);
  for (auto& h : raw.raw) h = btf::float_to_half(u(rng));
  auto at = [&](int x, int y, size_t l, size_t v, int c) { return btf::half_to_float(raw.raw[(static_cast<size_t>(y) * 4 + x) * per + (l * V + v) * 3 + c]); };
  ASSERT_EQ(btf_dense_levels(raw), 3);
  const std::vector<double> lw = sky_quadrature_weights(raw.file.lights);
  for (int level : {0, 1, 2}) {
    const int n = 4 >> level, b = 1 << level;
    const auto lv = btf_raw_level(raw, level);
    const auto sky = btf_raw_sky_level(raw, level);
    ASSERT_EQ(lv.size(), L * V * n * n * 4);
    ASSERT_EQ(sky.size(), V * n * n * 4);
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x)
        for (size_t v = 0; v < V; ++v)
          for (int c = 0; c < 3; ++c) {
            double sky_want = 0;
            for (size_t l = 0; l < L; ++l) {
              double mean = 0;
              for (int yy = y * b; yy < (y + 1) * b; ++yy)
                for (int xx = x * b; xx < (x + 1) * b; ++xx) mean += at(xx, yy, l, v, c) / (b * b);
              const float got = btf::half_to_float(lv[((l * V + v) * n + y) * n * 4 + x * 4 + c]);
              EXPECT_NEAR(got, mean, 1e-3 * mean + 1e-6) << "level " << level;  // half rounding: 2^-11
              sky_want += mean * lw[l];
            }
            EXPECT_NEAR(sky[((v * n + y) * n + x) * 4 + c], sky_want, 1e-5 * sky_want) << "level " << level;
          }
  }
  // pca: 5 components on 3 x 2 texels (an odd width: level 1 is 1 x 1, the mean of all six).
  BtfSet pca;
  pca.method = BtfSetMethod::kPca;
  pca.components = 5;
  pca.file.width = 3, pca.file.height = 2;
  btf::Compressed::Section co;
  co.name = "coefficients", co.type = "f16", co.shape = {6, 5};
  std::vector<uint16_t> halves(30);
  for (auto& h : halves) h = btf::float_to_half(u(rng) - 1.0f);
  co.bytes.resize(60);
  std::memcpy(co.bytes.data(), halves.data(), 60);
  pca.file.sections.push_back(co);
  const auto l1 = btf_pca_coef_level(pca, 1);
  ASSERT_EQ(l1.size(), 2u * 4u);  // 2 layers of 1 texel
  for (size_t c = 0; c < 5; ++c) {
    double mean = 0;
    for (size_t t = 0; t < 6; ++t) mean += btf::half_to_float(halves[t * 5 + c]) / 6;
    EXPECT_NEAR(l1[(c / 4) * 4 + c % 4], mean, 1e-6);
  }
  EXPECT_EQ(l1[7], 0.0f);  // the unused slots of the last layer
}

// The projected coarse levels: the mean ABRDF is the mean of the decoded texels at every pair
// (the 1 x 1 level's box filter), a averages to 1 over the tile at every level (no level gains
// or loses light), the top level's projection is exact, and the projection is used from the
// first level where it and every level above are no worse than the triples.
TEST(BtfSurfaceTest, ProjectedLevelsKeepTheLightAndStartWhereTheyAreBetter) {
  roadlux::scenarios::BtfSurface s;
  s.dry = "roadlux:materials/asphalt-dry.btfc";
  auto d = load_btf_surface(s, "asphalt");
  ASSERT_TRUE(d) << d.message();
  const BtfSet& set = *d->dry;
  const BtfPyramid p = build_btf_pyramid(set, 243);
  auto dec = btf::Decoder::create(set.file);
  ASSERT_TRUE(dec) << dec.message();
  const size_t V = set.file.views.size(), N = set.tables.texels;
  for (const auto& [l, v] : {std::pair<size_t, size_t>{0, 0}, {40, 7}, {80, 80}, {17, 63}}) {
    double mean[3] = {0, 0, 0};
    for (size_t x = 0; x < N; ++x) {
      float rgb[3];
      (*dec)->sample(x, l, v, rgb);
      for (int c = 0; c < 3; ++c) mean[c] += rgb[c] / static_cast<double>(N);
    }
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(p.brdf[(l * V + v) * 4 + c], mean[c], 1e-5 * mean[c] + 1e-9) << l << "," << v;
  }
  for (const auto& lv : p.levels) {
    double a = 0;
    for (size_t x = 0; x < lv.albedo.size(); x += 4) a += lv.albedo[x + 1] / static_cast<double>(lv.albedo.size() / 4);
    EXPECT_NEAR(a, 1.0, 1e-4) << lv.width << "x" << lv.height;
  }
  EXPECT_LT(p.levels.back().proj_error, 1e-6);
  ASSERT_GE(p.first_projected, 1);
  for (size_t l = static_cast<size_t>(p.first_projected); l < p.levels.size(); ++l) EXPECT_LE(p.levels[l].proj_error, p.levels[l].rel_error);
  if (p.first_projected > 1) {
    EXPECT_GT(p.levels[static_cast<size_t>(p.first_projected) - 1].proj_error, p.levels[static_cast<size_t>(p.first_projected) - 1].rel_error);
  }
}

// The sky table: each (H, U) pair a texel uses has a row, and k V(v) T_jk(v) is the CPU
// decoder's sum over every light sample, sum_l B(x, l, v) w_l, for every texel and view.
TEST(BtfSurfaceTest, SkyTableIsTheSumOverEveryLightSample) {
  roadlux::scenarios::BtfSurface s;
  s.dry = "roadlux:materials/marking-paint.btfc";
  auto d = load_btf_surface(s, "marking");
  ASSERT_TRUE(d) << d.message();
  const BtfSet& set = *d->dry;
  const btf::CmfTables& t = set.tables;
  const BtfSkyTable sky = btf_sky_table(t, set.file.lights);
  const std::vector<double> w = sky_quadrature_weights(set.file.lights);
  auto dec = btf::Decoder::create(set.file);
  ASSERT_TRUE(dec) << dec.message();
  ASSERT_LE(sky.rows, t.texels);
  double worst = 0;
  for (size_t x = 0; x < t.texels; x += 37)
    for (size_t v = 0; v < t.views; v += 5) {
      const uint16_t* id = &t.index[x * t.factors()];
      const uint32_t row = sky.row[static_cast<size_t>(id[0]) * t.ku + id[1]];
      ASSERT_NE(row, kNoSkyRow);
      double want[3] = {0, 0, 0};
      for (size_t l = 0; l < t.lights; ++l) {
        float rgb[3];
        (*dec)->sample(x, l, v, rgb);
        for (int c = 0; c < 3; ++c) want[c] += rgb[c] * w[l];
      }
      for (int c = 0; c < 3; ++c) {
        const double got = t.texel_factor(x) * t.vtab[(id[2] * t.views + v) * 3 + static_cast<size_t>(c)] * sky.values[(row * t.views + v) * 4 + static_cast<size_t>(c)];
        if (want[c] > 1e-9) worst = std::max(worst, std::abs(got - want[c]) / want[c]);
      }
    }
  EXPECT_LT(worst, 1e-5);
  std::printf("sky table: %zu rows for %zu texels, worst relative difference to the sum %.2e\n", sky.rows, t.texels, worst);
  // The size load_btf_surface bounds (kMaxBtfSkyTableBytes) is the table's, counted apart.
  EXPECT_EQ(btf_sky_table_bytes(t), sky.rows * t.views * 16);
  EXPECT_EQ(sky.values.size() * sizeof(float), sky.rows * t.views * 16);
}
