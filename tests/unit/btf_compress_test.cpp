// Compression: the stiff cases, each with a finite result and a stated bound; PCA against the
// optimum of a truncated SVD; k-means.

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>

#include <Eigen/Dense>
#include <nlohmann/json.hpp>

#include "../../btf/src/kmeans.hpp"
#include "roadlux/btf/compress.hpp"
#include "roadlux/btf/mesostructure.hpp"
#include "roadlux/btf/synth.hpp"

using namespace roadlux::btf;
using roadlux::Result;
namespace fs = std::filesystem;

namespace {

fs::path tmp(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("roadlux-cmp-" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d / name;
}

using Fn = std::function<float(size_t texel, const Direction& l, const Direction& v, int c)>;

std::string make_btf(const std::string& name, int size, const std::vector<Direction>& dirs, const Fn& f) {
  Btf b;
  b.header.width = b.header.height = size;
  b.header.lights = b.header.views = dirs;
  b.header.value_type = ValueType::kFloat;
  b.values.resize(b.header.texel_count() * b.header.values_per_texel());
  for (size_t t = 0; t < b.header.texel_count(); ++t)
    for (size_t l = 0; l < dirs.size(); ++l)
      for (size_t v = 0; v < dirs.size(); ++v)
        for (int c = 0; c < 3; ++c) b.values[t * b.header.values_per_texel() + b.header.index(l, v, c)] = f(t, dirs[l], dirs[v], c);
  const std::string p = tmp(name).string();
  const auto written = write_btf(p, b);
  EXPECT_TRUE(written) << written.message();
  return p;
}

ErrorReport run(const std::string& btf, Method m, int k, int c, Compressed* out = nullptr) {
  CompressOptions o;
  o.method = m;
  o.clusters = k;
  o.components = c;
  auto cb = compress(btf, o);
  EXPECT_TRUE(cb) << cb.message();
  if (!cb) return {};
  auto r = evaluate(btf, *cb);
  EXPECT_TRUE(r) << r.message();
  if (!r) return {};
  EXPECT_TRUE(std::isfinite(r->rmse)) << method_name(m);
  if (out) *out = *cb;
  return *r;
}

double cos_t(const Direction& d) { return std::cos(d.theta_deg * 3.14159265358979 / 180.0); }

// RMS of the data, to state bounds relative to it.
double rms_of(const std::string& btf) {
  auto b = read_btf(btf);
  EXPECT_TRUE(b) << b.message();
  double s = 0;
  for (float x : b->values) s += double(x) * x;
  return std::sqrt(s / b->values.size());
}

}  // namespace

TEST(BtfCompressTest, ConstantBtfComesBackAlmostExactly) {
  const auto p = make_btf("const.btf", 8, ubo2003_directions(), [](size_t, const Direction&, const Direction&, int) { return 0.25f; });
  // pca/lpca: half floats (2^-11 relative); cmf: 8-bit maps and the 16-bit log scale (< 0.5 %).
  EXPECT_LT(run(p, Method::kPca, 0, 1).rmse, 0.25 * 1e-3);
  EXPECT_LT(run(p, Method::kLpca, 4, 1).rmse, 0.25 * 1e-3);
  EXPECT_LT(run(p, Method::kCmf, 16, 0).rmse, 0.25 * 5e-3);
}

TEST(BtfCompressTest, RankOneBtfComesBackAlmostExactly) {
  // Every texel the same ABRDF shape, scaled: rank 1 as a texel x ABRDF matrix.
  const auto p = make_btf("rank1.btf", 8, ubo2003_directions(), [](size_t t, const Direction& l, const Direction& v, int c) {
    return static_cast<float>((0.2 + 0.1 * (t % 7)) * (0.5 + 0.2 * c) * cos_t(l) * (0.6 + 0.4 * cos_t(v)) / 3.14159);
  });
  const double rms = rms_of(p);
  EXPECT_LT(run(p, Method::kPca, 0, 1).rmse, 2e-3 * rms);   // half storage
  EXPECT_LT(run(p, Method::kLpca, 2, 1).rmse, 2e-3 * rms);
  // cmf keeps a per-texel scale, so the scale is exact; the shape goes through H(h) U V, which
  // fits this separable shape to a few percent.
  EXPECT_LT(run(p, Method::kCmf, 16, 0).rmse, 0.05 * rms);
}

TEST(BtfCompressTest, ShadowedTexelsStayFiniteAndDark) {
  // Half of the texels in full shadow (1e-12), the rest lit; the division by H must not blow up.
  const auto p = make_btf("shadow.btf", 8, ubo2003_directions(), [](size_t t, const Direction& l, const Direction&, int) {
    return (t % 2) ? 1e-12f : static_cast<float>(0.3 * cos_t(l) / 3.14159);
  });
  Compressed cb;
  const ErrorReport r = run(p, Method::kCmf, 8, 0, &cb);
  EXPECT_LT(r.max_abs, 0.02);  // of a peak of 0.095: the shadowed texels decode to about 0
  auto dec = Decoder::create(cb);
  ASSERT_TRUE(dec) << dec.message();
  float rgb[3];
  (*dec)->sample(1, 40, 40, rgb);
  EXPECT_LT(rgb[1], 1e-6);
}

TEST(BtfCompressTest, WetPeakTenToTheFiveAboveDiffuseStaysFinite) {
  // Diffuse 0.01 and a mirror peak of 1000 at every mirror pair: 10^5 dynamic range.
  const auto p = make_btf("peak.btf", 8, ubo2003_directions(), [](size_t t, const Direction& l, const Direction& v, int) {
    const bool mirror = l.theta_deg == v.theta_deg && (l.theta_deg == 0 || std::abs(std::remainder(l.phi_deg + 180 - v.phi_deg, 360.0)) < 1e-9);
    return mirror ? 1000.0f : static_cast<float>(0.01 * (1 + 0.1 * (t % 3)));
  });
  for (Method m : {Method::kPca, Method::kLpca, Method::kCmf}) {
    const ErrorReport r = run(p, m, m == Method::kCmf ? 16 : 4, 4);
    EXPECT_TRUE(std::isfinite(r.psnr_db));
    // The peak dominates the error; every method keeps it within 10 % of its height in RMS.
    EXPECT_LT(r.rmse, 100.0) << method_name(m);
  }
}

TEST(BtfCompressTest, GrazingDataAndFewerDistinctTexelsThanClusters) {
  // A regular sampling to 85 deg, and only 4 distinct texels for 256 clusters.
  const auto p = make_btf("grazing.btf", 8, regular_directions(6, 8, 85), [](size_t t, const Direction& l, const Direction& v, int c) {
    return static_cast<float>((0.1 + 0.05 * (t % 4)) * (1 + 0.1 * c) * cos_t(l) * (1.2 - 0.5 * cos_t(v)));
  });
  Compressed cb;
  const ErrorReport r = run(p, Method::kCmf, 256, 0, &cb);
  EXPECT_TRUE(std::isfinite(r.rmse_grazing));
  EXPECT_LT(r.rmse, 0.05 * rms_of(p));
  EXPECT_LT(run(p, Method::kLpca, 16, 2).rmse, 2e-3 * rms_of(p));
}

TEST(BtfCompressTest, NanInTheInputIsRejectedWithAClearError) {
  // A float file whose first value is patched to NaN, with its chunk checksum made to match.
  const auto p = make_btf("nan.btf", 2, regular_directions(2, 3, 45), [](size_t, const Direction&, const Direction&, int) { return 0.5f; });
  {
    // Re-write without compression so the payload can be patched in place.
    auto b = read_btf(p);
    ASSERT_TRUE(b) << b.message();
    b->header.zstd = false;
    ASSERT_TRUE(write_btf(p, *b));
  }
  std::fstream f(p, std::ios::in | std::ios::out | std::ios::binary);
  uint32_t n = 0;
  f.seekg(12);
  f.read(reinterpret_cast<char*>(&n), 4);
  const std::streamoff chunk = 16 + n + 4, payload = chunk + 32;
  uint32_t raw_bytes = 0;
  f.seekg(chunk + 20);
  f.read(reinterpret_cast<char*>(&raw_bytes), 4);
  std::vector<char> raw(raw_bytes);
  f.seekg(payload);
  f.read(raw.data(), raw_bytes);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(raw.data(), &nan, 4);
  const uint32_t crc = crc32(raw.data(), raw.size());
  f.seekp(payload);
  f.write(raw.data(), raw_bytes);
  f.seekp(chunk + 28);
  f.write(reinterpret_cast<const char*>(&crc), 4);
  f.close();
  CompressOptions o;
  const auto failed = compress(p, o);
  EXPECT_FALSE(failed);
  const std::string err = failed.message();
  EXPECT_NE(err.find("non-finite"), std::string::npos) << err;
  EXPECT_NE(err.find("nan.btf"), std::string::npos) << err;
}

TEST(BtfCompressTest, PcaErrorEqualsTheTruncatedSvdOptimumWithinOnePercent) {
  // A BTF with a slowly decaying spectrum; the optimum is the exact SVD's tail.
  const auto p = make_btf("spectrum.btf", 12, regular_directions(4, 6, 70), [](size_t t, const Direction& l, const Direction& v, int c) {
    const double x = static_cast<double>(t % 12) / 12, y = static_cast<double>(t / 12) / 12;
    return static_cast<float>(0.5 + 0.2 * std::sin(7 * x + l.phi_deg * 0.02) * cos_t(v) + 0.1 * std::cos(11 * y * (1 + c)) * cos_t(l) +
                              0.05 * std::sin(3 * x * y + v.phi_deg * 0.05) + 0.02 * std::cos(x * l.theta_deg * 0.1));
  });
  auto b = read_btf(p);
  ASSERT_TRUE(b) << b.message();
  const Eigen::Index N = static_cast<Eigen::Index>(b->header.texel_count()), M = static_cast<Eigen::Index>(b->header.values_per_texel());
  const Eigen::MatrixXd X = Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(b->values.data(), N, M).cast<double>();
  const Eigen::VectorXd s = Eigen::BDCSVD<Eigen::MatrixXd>(X).singularValues();
  for (int c : {1, 3, 6}) {
    const double optimum = std::sqrt(s.tail(s.size() - c).squaredNorm() / (static_cast<double>(N) * M));
    const double got = run(p, Method::kPca, 0, c).rmse;
    EXPECT_GE(got, optimum * 0.999) << c;  // nothing beats the optimum
    EXPECT_LE(got, optimum * 1.01) << c;
  }
}

TEST(KMeansTest, FindsSeparatedClustersAndSurvivesFewerDistinctPointsThanK) {
  RowMatrixXf X(300, 2);
  for (int i = 0; i < 300; ++i) X.row(i) << static_cast<float>((i % 3) * 10 + 0.01 * (i % 7)), static_cast<float>(i % 3);
  const KMeans km = kmeans(X, 3, 10, 1);
  EXPECT_EQ(km.used, 3);
  EXPECT_LT(km.sse, 300 * 0.01);
  for (int i = 0; i < 300; ++i) EXPECT_EQ(km.labels[i], km.labels[i % 3]);
  RowMatrixXf same = RowMatrixXf::Ones(50, 4);
  const KMeans k2 = kmeans(same, 16, 5, 1);
  EXPECT_EQ(k2.used, 1);
  EXPECT_EQ(k2.sse, 0.0);
}

namespace {

// Rewrites a .btfc's header JSON through `edit` (the sections after it keep their offsets,
// which count from the end of the header).
void edit_btfc_header(const std::string& path, const std::function<void(nlohmann::json&)>& edit) {
  std::ifstream in(path, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  uint32_t n = 0;
  std::memcpy(&n, bytes.data() + 12, 4);
  nlohmann::json j = nlohmann::json::parse(bytes.substr(16, n));
  edit(j);
  const std::string h = j.dump();
  const uint32_t m = static_cast<uint32_t>(h.size());
  std::string out = bytes.substr(0, 12);
  out.append(reinterpret_cast<const char*>(&m), 4);
  out += h;
  out += bytes.substr(16 + n);
  std::ofstream(path, std::ios::binary) << out;
}

}  // namespace

TEST(BtfCompressTest, CraftedBtfcHeadersAreRefusedNotCrashed) {
  const auto p = make_btf("crafted-src.btf", 8, ubo2003_directions(), [](size_t t, const Direction& l, const Direction&, int c) {
    return 0.1f + 0.01f * static_cast<float>(t % 5) + 0.02f * static_cast<float>(c) * static_cast<float>(std::cos(l.theta_deg * 0.017));
  });
  CompressOptions o;
  o.method = Method::kCmf;
  o.clusters = 4;
  auto cb = compress(p, o);
  ASSERT_TRUE(cb) << cb.message();
  const std::string good = tmp("crafted.btfc").string();
  auto error_after = [&](const std::function<void(nlohmann::json&)>& edit) {
    EXPECT_TRUE(write_btfc(good, *cb));
    edit_btfc_header(good, edit);
    auto r = read_btfc(good);
    if (r) {  // read: then the decoder must refuse it, not crash
      auto d = Decoder::create(*r);
      EXPECT_FALSE(d);
      return d ? std::string() : d.message();
    }
    return r.message();
  };
  ASSERT_TRUE(write_btfc(good, *cb));
  EXPECT_TRUE(read_btfc(good));  // the file itself is fine
  // An empty shape (a SIGSEGV in CmfDecoder::init before).
  std::string e = error_after([](nlohmann::json& j) {
    for (auto& s : j["sections"])
      if (s["name"] == "u_tables") s["shape"] = nlohmann::json::array();
  });
  EXPECT_NE(e.find("shape must list 1 to 4 dimensions"), std::string::npos) << e;
  // A width of 1e10 (a float-to-int cast before).
  e = error_after([](nlohmann::json& j) { j["width"] = 1e10; });
  EXPECT_NE(e.find("width must be a whole number"), std::string::npos) << e;
  // An offset near 2^64: base + offset + bytes wrapped past the truncation check.
  e = error_after([](nlohmann::json& j) { j["sections"][0]["offset"] = 18446744073709551000ull; });
  EXPECT_FALSE(e.empty());
  // A dimension that overflows the size product.
  e = error_after([](nlohmann::json& j) { j["sections"][0]["shape"] = {1 << 30, 1 << 30, 1 << 30}; });
  EXPECT_FALSE(e.empty());
}

TEST(BtfCompressTest, CmfOnWetAsphaltStaysBoundedAndDoesNotWorsenWithClusters) {
  // The case of the wet-BTF issue at 16x16: synthesised wet asphalt (as `btf synth --material
  // asphalt-wet --size 16 --sampling ubo2003 --spp 1`), whose mirror peaks the clustered H and U
  // cannot hold. Before the V refit was regularised and bounded, this BTF gave k = 16 RMSE 14,
  // k = 64 RMSE 604 with a decoded value of 4.6e5 (peak 222).
  auto m = make_material("asphalt-wet", nlohmann::json::object(), 64, 1, "test");
  ASSERT_TRUE(m) << m.message();
  SynthOptions so;
  so.size = 16;
  so.lights = so.views = ubo2003_directions();
  so.spp = 1;
  so.seed = 1;
  Btf b;
  b.header.width = b.header.height = 16;
  b.header.lights = b.header.views = so.lights;
  b.header.value_type = ValueType::kFloat;
  auto ran = synthesize(*m, so, [&](const float* v, size_t n) -> Result<void> {
    b.values.insert(b.values.end(), v, v + n * b.header.values_per_texel());
    return {};
  });
  ASSERT_TRUE(ran) << ran.message();
  const std::string p = tmp("wet16.btf").string();
  ASSERT_TRUE(write_btf(p, b));
  double first_rmse = 0;
  for (int k : {16, 64, 256}) {  // 256 = the texel count
    const ErrorReport r = run(p, Method::kCmf, k, 0);
    if (k == 16) first_rmse = r.rmse;
    // No decoded value above max_overshoot times the peak (the 8-bit tables and the 16-bit
    // scale add under 1 %); more clusters never worse (5 %: k-means starts differ); the error
    // a small part of the peak (PCA with one component: 5.7 of 222 at 32x32).
    EXPECT_LE(r.max_decoded, CompressOptions{}.max_overshoot * r.peak * 1.01) << "k " << k;
    EXPECT_LE(r.rmse, 1.05 * first_rmse) << "k " << k;
    EXPECT_LT(r.rmse, 0.05 * r.peak) << "k " << k;
  }
  // The strict bound holds every value within 10 % of the peak; a bound below 1 is refused.
  CompressOptions o;
  o.method = Method::kCmf;
  o.clusters = 64;
  o.max_overshoot = 1.1;
  auto cb = compress(p, o);
  ASSERT_TRUE(cb) << cb.message();
  auto r = evaluate(p, *cb);
  ASSERT_TRUE(r);
  EXPECT_LE(r->max_decoded, 1.1 * r->peak * 1.01);
  o.max_overshoot = 0.5;
  EXPECT_FALSE(compress(p, o));
}

TEST(BtfCompressTest, EvalAgainstAReferenceSeesTheNoiseFloorAndRelativeErrorPerPair) {
  // Reference: 0.25 everywhere. Source: the reference with +-10 % per texel (its "noise"),
  // which PCA keeps (rank 1). So against the reference every pair is 10 % off, RMS 0.025: the
  // noise floor; against the source itself, only the half-float storage is.
  const auto dirs = ubo2003_directions();
  const auto ref = make_btf("ref.btf", 8, dirs, [](size_t, const Direction&, const Direction&, int) { return 0.25f; });
  const auto src = make_btf("noisy.btf", 8, dirs, [](size_t t, const Direction&, const Direction&, int) {
    return t % 2 ? 0.275f : 0.225f;
  });
  CompressOptions o;
  o.method = Method::kPca;
  o.components = 2;
  auto cb = compress(src, o);
  ASSERT_TRUE(cb) << cb.message();
  auto vs_ref = evaluate(src, *cb, ref);
  ASSERT_TRUE(vs_ref) << vs_ref.message();
  EXPECT_NEAR(vs_ref->noise_floor, 0.025, 1e-6);
  EXPECT_NEAR(vs_ref->rmse_vs_target, 0.025, 2e-4);
  EXPECT_NEAR(vs_ref->rel_rmse, 0.1, 1e-3);
  EXPECT_NEAR(vs_ref->rel_err_above_floor, 0.1, 1e-3);
  EXPECT_NEAR(vs_ref->rmse_mirror, 0.025, 2e-4);
  EXPECT_EQ(vs_ref->mirror_pairs, 81u);  // UBO2003: one mirror view per light
  EXPECT_EQ(vs_ref->reference, ref);
  auto vs_src = evaluate(src, *cb);
  ASSERT_TRUE(vs_src);
  EXPECT_LT(vs_src->rel_rmse, 2e-3);
  EXPECT_EQ(vs_src->noise_floor, -1.0);
  // A reference of another size is refused with the reason.
  const auto small = make_btf("small.btf", 4, dirs, [](size_t, const Direction&, const Direction&, int) { return 0.25f; });
  auto bad = evaluate(src, *cb, small);
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.message().find("does not match"), std::string::npos) << bad.message();
}

TEST(BtfCompressTest, DirectionsBetweenTheSamplesAreExactOnThemContinuousAndBetterThanNearest) {
  const auto dirs = ubo2003_directions();
  const DirectionInterpolator interp(dirs);
  // On a sample: that sample alone.
  for (size_t i : {size_t(0), size_t(7), size_t(80)}) {
    const auto w = interp.weights(dirs[i].vector());
    ASSERT_EQ(w.count, 1);
    EXPECT_EQ(w.index[0], i);
  }
  // A smooth BTF (Lambert with a view term), compressed losslessly enough by PCA; decoded on a
  // sweep of the light from theta 10 to 70 deg in 0.05 deg steps: no jump larger than the
  // slope allows (continuity), and on a regular sampling the data never saw, interpolation beats
  // nearest-sample lookup.
  const auto f = [](const Direction& l, const Direction& v) {
    return static_cast<float>(0.3 / 3.14159 * cos_t(l) * (0.8 + 0.2 * cos_t(v)));
  };
  const auto p = make_btf("smooth.btf", 4, dirs, [&](size_t, const Direction& l, const Direction& v, int) { return f(l, v); });
  CompressOptions o;
  o.method = Method::kPca;
  o.components = 4;
  auto cb = compress(p, o);
  ASSERT_TRUE(cb) << cb.message();
  auto dec = Decoder::create(*cb);
  ASSERT_TRUE(dec) << dec.message();
  float prev = -1, rgb[3];
  double worst_jump = 0;
  for (double th = 10; th <= 70; th += 0.05) {
    const Direction l{th, 37.0};
    sample_between(**dec, interp, interp, 0, l.vector(), Direction{0, 0}.vector(), rgb);
    if (prev >= 0) worst_jump = std::max(worst_jump, static_cast<double>(std::abs(rgb[1] - prev)));
    prev = rgb[1];
  }
  // d/dtheta of 0.3/pi cos(theta) is at most 0.095 per rad: 8e-5 per 0.05 deg; allow the
  // interpolant's steeper parts (3x) but not a step (a nearest switch is 0.095 x 15 deg ~ 0.02).
  EXPECT_LT(worst_jump, 3 * 0.095 * 0.05 * 3.14159 / 180) << "a jump while the light swept";
  const auto held = make_btf("held.btf", 4, regular_directions(5, 9, 70),
                             [&](size_t, const Direction& l, const Direction& v, int) { return f(l, v); });
  auto ho = evaluate_held_out(held, *cb);
  ASSERT_TRUE(ho) << ho.message();
  EXPECT_LT(ho->rmse, 0.6 * ho->rmse_nearest) << ho->rmse << " against " << ho->rmse_nearest;
  EXPECT_LT(ho->rel_rmse, 0.1);
}
