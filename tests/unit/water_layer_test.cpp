// The water layer outside the BTF (water_layer.hpp): its lobe against closed forms and energy,
// the weather's roughness, BTF + layer against the full synthesis at every UBO2003 pair, the
// layer in .btf files, and its compression.

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>

#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>

#include "roadlux/btf/btf_file.hpp"
#include "roadlux/btf/compress.hpp"
#include "roadlux/btf/mesostructure.hpp"
#include "roadlux/btf/synth.hpp"
#include "roadlux/btf/water_layer.hpp"

using namespace roadlux::btf;
namespace fs = std::filesystem;
constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;

namespace {

fs::path tmp(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("roadlux-water-" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d / name;
}

// A BTF file from a synthesis in memory (float values, so nothing is rounded).
std::string write(const std::string& name, const std::vector<float>& values, const WaterLayer& water, int size) {
  Btf b;
  b.header.width = b.header.height = size;
  b.header.lights = b.header.views = ubo2003_directions();
  b.header.value_type = ValueType::kFloat;
  b.header.texels_per_chunk = 16;
  b.values = values;
  b.water = water;
  const std::string p = tmp(name).string();
  const auto w = write_btf(p, b);
  EXPECT_TRUE(w) << w.message();
  return p;
}

glm::dvec3 dir(double theta_deg, double phi_deg) { return Direction{theta_deg, phi_deg}.vector(); }

// The integral over the sphere of wi of B_water(wi, wo): the water's directional reflectance
// towards wo (B is per unit E_perp, so no cosine). Bands in the angle from the mirror direction
// r on a geometric grid from 1e-6 rad to pi (each band 0.25 % wider than the last, so a 1 deg
// cone's rim falls within 0.5 % of its solid angle), n_psi azimuths a band.
using LobeFn = double (*)(const glm::dvec3&, const glm::dvec3&, const WaterLobe&);
double reflectance(const glm::dvec3& wo, const WaterLobe& lobe, int n_gamma = 6000, int n_psi = 32, LobeFn f = water_lobe) {
  const glm::dvec3 r(-wo.x, -wo.y, wo.z);
  const glm::dvec3 t = glm::normalize(glm::cross(r, std::abs(r.z) < 0.9 ? glm::dvec3(0, 0, 1) : glm::dvec3(1, 0, 0)));
  const glm::dvec3 b = glm::cross(r, t);
  double sum = 0;
  const double g0 = 1e-6, ratio = std::pow(kPi / g0, 1.0 / n_gamma);
  double lo = 0, hi = g0;
  for (int k = 0; k <= n_gamma; ++k, lo = hi, hi *= ratio) {
    const double g = 0.5 * (lo + std::min(hi, kPi)), band = 2 * kPi * (std::cos(lo) - std::cos(std::min(hi, kPi)));
    double ring = 0;
    for (int j = 0; j < n_psi; ++j) {
      const double p = 2 * kPi * (j + 0.5) / n_psi;
      ring += f(std::cos(g) * r + std::sin(g) * (std::cos(p) * t + std::sin(p) * b), wo, lobe);
    }
    sum += band * ring / n_psi;
  }
  return sum;
}

struct Acquired {
  std::vector<float> values;  // [texel][light][view][rgb]
  WaterLayer water;
};

Acquired synth(const Mesostructure& m, int size, int spp, uint64_t seed, bool layer) {
  SynthOptions o;
  o.size = size;
  o.lights = o.views = ubo2003_directions();
  o.spp = spp;
  o.seed = seed;
  Acquired r;
  o.water = layer ? &r.water : nullptr;
  const auto ran = synthesize(m, o, [&](const float* v, size_t n) -> roadlux::Result<void> {
    r.values.insert(r.values.end(), v, v + n * 81 * 81 * 3);
    return {};
  });
  EXPECT_TRUE(ran) << ran.message();
  return r;
}

// B + W B_water at the samples, under the acquisition's source (alpha 0).
std::vector<float> with_layer(const Acquired& r) {
  const auto dirs = ubo2003_directions();
  std::vector<double> lobe(81 * 81);
  const WaterLobe p{r.water.params.ior, r.water.params.source_half_angle_deg * kDeg, 0.0};
  for (size_t l = 0; l < 81; ++l)
    for (size_t v = 0; v < 81; ++v) lobe[l * 81 + v] = water_lobe(dirs[l].vector(), dirs[v].vector(), p);
  std::vector<float> out = r.values;
  for (size_t t = 0; t < r.water.texels; ++t)
    for (size_t l = 0; l < 81; ++l)
      for (size_t v = 0; v < 81; ++v)
        for (int c = 0; c < 3; ++c)
          out[((t * 81 + l) * 81 + v) * 3 + c] += static_cast<float>(r.water.at(t, v) * lobe[l * 81 + v]);
  return out;
}

Mesostructure wet(int n = 64) {
  auto m = make_material("asphalt-wet", nlohmann::json::object(), n, 7, "test");
  EXPECT_TRUE(m) << m.message();
  return *m;
}

}  // namespace

TEST(WaterLayerTest, MirrorLobeIsFresnelOverTheSourceSolidAngleInsideItsCone) {
  const double delta = 1.0 * kDeg, omega = 2 * kPi * (1 - std::cos(delta));
  const WaterLobe p{1.333, delta, 0.0};
  for (double theta : {0.0, 30.0, 60.0, 75.0}) {
    const glm::dvec3 wo = dir(theta, 40), r = dir(theta, 220);
    EXPECT_NEAR(water_lobe(r, wo, p), fresnel_dielectric(std::cos(theta * kDeg), 1.333) / omega, 1e-9) << theta;
    EXPECT_EQ(water_lobe(dir(theta + 1.2, 220), wo, p), 0.0) << "outside the 1 deg cone, theta " << theta;
  }
  // Normal incidence: ((n - 1) / (n + 1))^2 = 0.02037 for water.
  EXPECT_NEAR(water_lobe(dir(0, 0), dir(0, 0), p) * omega, std::pow(0.333 / 2.333, 2), 1e-6);
  // A point source on a mirror is a Dirac: no pair of directions sees it.
  EXPECT_EQ(water_lobe(dir(30, 180), dir(30, 0), WaterLobe{1.333, 0.0, 0.0}), 0.0);
  // Below the horizon, nothing.
  EXPECT_EQ(water_lobe(glm::dvec3(0, 0, -1), dir(0, 0), WaterLobe{1.333, delta, 0.1}), 0.0);
}

TEST(WaterLayerTest, LobeReflectsFresnelsShareOfTheLightAndNeverMore) {
  // The directional reflectance of a smooth or slightly rough water surface is F(theta_o); GGX
  // with Smith masking loses a little at grazing angles and larger roughness, never gains.
  struct Case {
    double alpha, delta_deg, tol;
  };
  // Each branch of water_lobe: the mirror; a lobe much narrower than the source (the mirror's
  // answer); the disc average; a point source.
  for (const Case k : {Case{0.0, 1.0, 0.01}, Case{0.0012, 1.0, 0.01}, Case{0.003, 0.1, 0.01}, Case{0.02, 0.0, 0.01},
                       Case{0.05, 1.0, 0.015},
                       // At alpha 0.2 single-scattering GGX keeps 0.895 of the light at 60 deg (with F = 1;
                       // computed independently), and facets tilted towards the viewer see less grazing,
                       // less reflective incidence: R = 0.0488 against F = 0.0597 there.
                       Case{0.2, 0.5, 0.2}}) {
    for (double theta : {0.0, 30.0, 60.0}) {
      const glm::dvec3 wo = dir(theta, 15);
      const double F = fresnel_dielectric(std::cos(theta * kDeg), 1.333);
      const double R = reflectance(wo, WaterLobe{1.333, k.delta_deg * kDeg, k.alpha});
      EXPECT_LT(R, F * 1.01) << "alpha " << k.alpha << " theta " << theta;
      EXPECT_GT(R, F * (1 - k.tol)) << "alpha " << k.alpha << " theta " << theta;
    }
  }
}

TEST(WaterLayerTest, RoughnessFollowsRainAndFilmContinuouslyAndMonotonically) {
  EXPECT_NEAR(water_alpha(0, 2), 0.005, 1e-12);    // calm: a near mirror
  EXPECT_NEAR(water_alpha(10, 1e6), 0.1, 1e-3);    // 10 mm/h on a deep film: about 6 deg ripples
  EXPECT_NEAR(water_alpha(10, 0), 0.005, 1e-12);   // no film, nothing to ripple
  double last = 0;
  for (double r = 0; r <= 100; r += 5) {
    EXPECT_GE(water_alpha(r, 1.0), last);
    last = water_alpha(r, 1.0);
  }
  last = 0;
  for (double d = 0; d <= 10; d += 0.25) {
    EXPECT_GE(water_alpha(20, d), last);
    last = water_alpha(20, d);
  }
  // Continuous: no step between neighbouring inputs.
  EXPECT_NEAR(water_alpha(20, 0.5), water_alpha(20, 0.5001), 1e-4);
}

TEST(WaterLayerTest, BtfPlusLayerEqualsTheFullSynthesisAtEveryPair) {
  const Mesostructure m = wet();
  const Acquired full = synth(m, 8, 4, 3, false);
  const Acquired split = synth(m, 8, 4, 3, true);
  ASSERT_EQ(split.water.texels, 64u);
  ASSERT_EQ(split.water.views, 81u);
  const auto sum = with_layer(split);
  ASSERT_EQ(sum.size(), full.values.size());
  // The same paths with the same random numbers: equal up to float rounding, at all 6561 pairs.
  double full_peak = 0, split_peak = 0, worst = 0;
  for (size_t i = 0; i < sum.size(); ++i) {
    full_peak = std::max<double>(full_peak, full.values[i]);
    split_peak = std::max<double>(split_peak, split.values[i]);
    worst = std::max(worst, std::abs(sum[i] - full.values[i]) / std::max(1e-3, static_cast<double>(full.values[i])));
  }
  EXPECT_LT(worst, 1e-5);
  // Not a trivial equality: the layer held the peaks (F / Omega = 21 sr^-1 at normal incidence),
  // and what is left in the BTF is far below them.
  EXPECT_GT(full_peak, 15.0);
  EXPECT_LT(split_peak, full_peak / 10);
  double mean_w = 0;
  for (float w : split.water.visibility) mean_w += w;
  mean_w /= static_cast<double>(split.water.visibility.size());
  EXPECT_GT(mean_w, 0.2);  // water_fill 0.6: most of the tile is open water
  EXPECT_LT(mean_w, 0.8);
}

TEST(WaterLayerTest, BtfPlusLayerAgreesWithTheFullSynthesisWithinMonteCarloNoise) {
  // Other random numbers: the difference must be the Monte Carlo noise of two full syntheses,
  // over all pairs and over the 81 mirror pairs (the peaks) alone, per pair on the tile mean.
  const Mesostructure m = wet();
  const auto a = synth(m, 8, 2, 11, false).values;
  const auto b = synth(m, 8, 2, 12, false).values;
  const auto c = with_layer(synth(m, 8, 2, 13, true));
  const auto dirs = ubo2003_directions();
  auto pair_means = [](const std::vector<float>& v) {
    std::vector<double> p(81 * 81, 0.0);
    for (size_t i = 0; i < v.size(); ++i) p[(i / 3) % (81 * 81)] += v[i];
    return p;
  };
  const auto pa = pair_means(a), pb = pair_means(b), pc = pair_means(c);
  double nn = 0, nl = 0, mn = 0, ml = 0;
  for (size_t l = 0; l < 81; ++l)
    for (size_t v = 0; v < 81; ++v) {
      const size_t k = l * 81 + v;
      const bool mirror = std::abs(dirs[l].theta_deg - dirs[v].theta_deg) < 1e-9 &&
                          (dirs[l].theta_deg == 0 || std::abs(std::remainder(dirs[l].phi_deg + 180 - dirs[v].phi_deg, 360.0)) < 1e-9);
      const double dn = pa[k] - pb[k], dl = pa[k] - pc[k];
      nn += dn * dn, nl += dl * dl;
      if (mirror) mn += dn * dn, ml += dl * dl;
    }
  EXPECT_GT(mn, 0.0);
  EXPECT_LT(std::sqrt(nl / nn), 1.5) << "all pairs: the layer's difference against the noise";
  EXPECT_GT(std::sqrt(nl / nn), 0.67);
  EXPECT_LT(std::sqrt(ml / mn), 1.5) << "mirror pairs";
  EXPECT_GT(std::sqrt(ml / mn), 0.67);
}

TEST(WaterLayerTest, TheLayerRoundTripsThroughBtfFilesAndCraftedBlocksAreRefused) {
  const Mesostructure m = wet();
  const Acquired split = synth(m, 4, 1, 5, true);
  const std::string p = write("layer.btf", split.values, split.water, 4);
  auto back = read_btf(p);
  ASSERT_TRUE(back) << back.message();
  ASSERT_EQ(back->water.texels, 16u);
  EXPECT_EQ(back->water.visibility, split.water.visibility);
  EXPECT_DOUBLE_EQ(back->water.params.level_m, split.water.params.level_m);
  EXPECT_DOUBLE_EQ(back->water.params.ior, 1.333);
  // A file without one has none.
  const std::string q = write("none.btf", split.values, WaterLayer{}, 4);
  auto none = read_btf(q);
  ASSERT_TRUE(none) << none.message();
  EXPECT_TRUE(none->water.empty());

  // Broken: a flipped byte in the layer's data (just before the 16-byte end marker), a cut in
  // the middle of the block, a layer of the wrong size, visibility outside [0, 1].
  const std::vector<char> bytes = [&] {
    std::ifstream f(p, std::ios::binary);
    return std::vector<char>((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  }();
  {
    std::vector<char> b = bytes;
    b[b.size() - 17] ^= 0x5a;
    std::ofstream(tmp("flipped.btf"), std::ios::binary).write(b.data(), static_cast<std::streamsize>(b.size()));
    auto r = BtfReader::open(tmp("flipped.btf").string());
    ASSERT_FALSE(r);
    EXPECT_NE(r.message().find("water layer"), std::string::npos) << r.message();
  }
  {
    std::ofstream(tmp("cut.btf"), std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size() - 40));
    auto r = BtfReader::open(tmp("cut.btf").string());
    ASSERT_FALSE(r);
    EXPECT_NE(r.message().find("water layer"), std::string::npos) << r.message();
  }
  WaterLayer wrong = split.water;
  wrong.views = 80;
  wrong.visibility.resize(16 * 80);
  Btf b;
  b.header.width = b.header.height = 4;
  b.header.lights = b.header.views = ubo2003_directions();
  b.header.value_type = ValueType::kFloat;
  b.values = split.values;
  b.water = wrong;
  auto w = write_btf(tmp("wrong.btf").string(), b);
  ASSERT_FALSE(w);
  EXPECT_NE(w.message().find("does not fit"), std::string::npos) << w.message();
  EXPECT_FALSE(fs::exists(tmp("wrong.btf")));
  b.water = split.water;
  b.water.visibility[7] = 1.5f;
  w = write_btf(tmp("over.btf").string(), b);
  ASSERT_FALSE(w);
  EXPECT_NE(w.message().find("texel 0, view 7"), std::string::npos) << w.message();
}

TEST(WaterLayerTest, CompressedVisibilityErrorFallsWithRankToTheQuantisationStep) {
  // W of rank 3 about its mean: rank 3 recovers it to the 8-bit steps of the coefficients,
  // fewer components leave the rest, and rank 0 is the mean alone.
  WaterLayer w;
  w.texels = 500, w.views = 81;
  w.visibility.resize(w.texels * w.views);
  for (size_t t = 0; t < w.texels; ++t)
    for (size_t v = 0; v < w.views; ++v) {
      const double a = std::sin(0.37 * t), b = std::cos(0.11 * t * t), c = std::sin(1.3 * t + 0.5);
      w.visibility[t * w.views + v] = static_cast<float>(0.5 + 0.2 * a * std::cos(0.1 * v) + 0.15 * b * std::sin(0.07 * v * v) +
                                                         0.1 * c * ((v % 3) - 1.0));
    }
  std::vector<double> err;
  for (int rank : {0, 1, 2, 3}) {
    auto c = compress_water(w, rank);
    ASSERT_TRUE(c) << c.message();
    err.push_back(water_rmse(*c, w));
  }
  EXPECT_GT(err[0], err[1]);
  EXPECT_GT(err[1], err[2]);
  EXPECT_GT(err[2], err[3]);
  EXPECT_LT(err[3], 0.003);  // 8-bit steps over a coefficient range of about 2: 0.008 / sqrt(12) each
  EXPECT_FALSE(compress_water(w, kMaxWaterRank + 1));
  EXPECT_FALSE(compress_water(WaterLayer{}, 1));
}

TEST(WaterLayerTest, CompressionCarriesTheLayerAndEvaluationScoresTheTotal) {
  const Mesostructure m = wet();
  const Acquired split = synth(m, 8, 2, 9, true), full = synth(m, 8, 2, 9, false);
  const std::string src = write("src.btf", split.values, split.water, 8);
  const std::string ref = write("ref-full.btf", full.values, WaterLayer{}, 8);
  CompressOptions o;
  o.method = Method::kPca;
  o.components = 4;
  o.water_rank = 4;
  auto c = compress(src, o);
  ASSERT_TRUE(c) << c.message();
  const std::string cp = tmp("src.btfc").string();
  ASSERT_TRUE(write_btfc(cp, *c));
  auto back = read_btfc(cp);
  ASSERT_TRUE(back) << back.message();
  auto water = water_of(*back);
  ASSERT_TRUE(water) << water.message();
  ASSERT_TRUE(water->has_value());
  EXPECT_EQ((*water)->rank, 4);
  EXPECT_LT(water_rmse(**water, split.water), 0.5);
  // Against the full synthesis of the same paths the source's total is exact: no noise floor,
  // and the peaks (F / Omega) are in the target.
  auto e = evaluate(src, *back, ref);
  ASSERT_TRUE(e) << e.message();
  EXPECT_TRUE(e->water_layer);
  EXPECT_LT(e->noise_floor, 1e-5 * e->target_peak);
  EXPECT_GT(e->target_peak, 15.0);
  EXPECT_GT(e->water_bytes, 0u);
  EXPECT_LE(e->max_decoded, 1.1 * e->target_peak);
  // Against itself (no reference), the split is known: the BTF alone is scored too.
  auto self = evaluate(src, *back);
  ASSERT_TRUE(self) << self.message();
  EXPECT_GE(self->rel_rmse_btf, 0.0);
  EXPECT_GE(self->water_rmse, 0.0);
  // A .btfc without the layer cannot be scored against a source with one.
  Compressed stripped = *back;
  std::erase_if(stripped.sections, [](const Compressed::Section& s) { return s.name.rfind("water_", 0) == 0; });
  auto refused = evaluate(src, stripped);
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.message().find("compress it again"), std::string::npos) << refused.message();
}

TEST(WaterLayerTest, CmfClusteredOnACubeRootHoldsTheCoatGlintsTheLayerLeaves) {
  // What the layer leaves in a wet BTF: the coat's glints on stone tops (up to 10 sr^-1 against
  // a diffuse 0.01). Plain k-means lets them decide every cluster and doubles cmf's per-pair
  // relative error; distances on factor^(1/3) (the default) hold it (docs/benchmarks.md:
  // 32x32, 2.22 against 1.18). Here 16x16, k = 16, against the source.
  const Mesostructure m = wet();
  const Acquired split = synth(m, 16, 1, 1, true);
  const std::string src = write("glints.btf", split.values, split.water, 16);
  double rel[2] = {0, 0};
  for (int i = 0; i < 2; ++i) {
    CompressOptions o;
    o.method = Method::kCmf;
    o.clusters = 16;
    o.cluster_power = i == 0 ? 1.0 : 3.0;
    auto c = compress(src, o);
    ASSERT_TRUE(c) << c.message();
    auto e = evaluate(src, *c);
    ASSERT_TRUE(e) << e.message();
    rel[i] = e->rel_rmse;
    EXPECT_LE(e->max_decoded, 1.01 * e->target_peak) << "power " << o.cluster_power;
  }
  EXPECT_LT(rel[1], 0.75 * rel[0]) << "plain " << rel[0] << ", cube root " << rel[1];
}

TEST(WaterLayerTest, TheClosedFormLobeForAShaderKeepsTheEnergyAndThePeak) {
  // The shader's lobe folds the source's disc into the roughness. Against the disc average: the
  // directional reflectance within 2 %; the value at the mirror direction exact for a mirror
  // (both F / Omega) and within 15 % where the roughness is comparable to the source (a disc's
  // flat top convolved with GGX peaks lower than one GGX of the combined width: measured worst
  // +14 % at theta_o 70 deg, delta 1 deg, alpha 0.02; docs/formats.md). Never a Dirac under a
  // finite source.
  for (const double delta_deg : {0.1, 1.0}) {
    for (const double alpha : {0.0, 0.02, 0.1}) {
      for (const double theta : {0.0, 70.0}) {
        const glm::dvec3 wo = dir(theta, 30), r(-wo.x, -wo.y, wo.z);
        const WaterLobe p{1.333, delta_deg * kDeg, alpha};
        const double exact = reflectance(wo, p, 6000, 16), fast = reflectance(wo, p, 6000, 16, water_lobe_closed_form);
        EXPECT_NEAR(fast / exact, 1.0, 0.02) << "delta " << delta_deg << " alpha " << alpha << " theta " << theta;
        const double peak = water_lobe(r, wo, p), peak_fast = water_lobe_closed_form(r, wo, p);
        EXPECT_NEAR(peak_fast / peak, 1.0, alpha == 0 ? 0.01 : 0.15) << "delta " << delta_deg << " alpha " << alpha << " theta " << theta;
      }
    }
  }
  EXPECT_EQ(water_lobe_closed_form(dir(30, 180), dir(30, 0), WaterLobe{1.333, 0.0, 0.0}), 0.0);
}

TEST(WaterLayerTest, OutOfRangeRoughnessAndOptionsAreAnswersNotUndefined) {
  // A NaN or huge roughness or source is never cast to a ring count; the weather's NaN is calm.
  const glm::dvec3 wo = dir(30, 0), r(-wo.x, -wo.y, wo.z);
  for (const double a : {std::nan(""), 1e300, -1.0})
    for (const double d : {0.0, 1.0 * kDeg, 3.0, std::nan("")}) EXPECT_TRUE(std::isfinite(water_lobe(r, wo, WaterLobe{1.333, d, a})));
  EXPECT_NEAR(water_alpha(std::nan(""), std::nan("")), 0.005, 1e-12);
  EXPECT_NEAR(water_alpha(-5, 2), 0.005, 1e-12);
  // A water rank asked for on a BTF without a layer, and a cluster power out of range, are errors.
  auto dm = make_material("asphalt-dry", nlohmann::json::object(), 32, 1, "test");
  ASSERT_TRUE(dm) << dm.message();
  const Acquired dry = synth(*dm, 2, 1, 1, true);
  ASSERT_TRUE(dry.water.empty());
  const std::string p = write("dry.btf", dry.values, WaterLayer{}, 2);
  CompressOptions o;
  o.method = Method::kPca;
  o.components = 1;
  o.water_rank_given = true;
  auto c = compress(p, o);
  ASSERT_FALSE(c);
  EXPECT_NE(c.message().find("no water layer"), std::string::npos) << c.message();
  o.water_rank_given = false;
  o.method = Method::kCmf;
  o.clusters = 2;
  o.cluster_power = 0.0;
  EXPECT_FALSE(compress(p, o));
}
