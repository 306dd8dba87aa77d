#include "roadlux/visual_server/btf_surface.hpp"

#include <algorithm>
#include <array>
#include <cstring>
#include <filesystem>
#include <cmath>
#include <numbers>

#include <fmt/format.h>
#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>

#include "roadlux/btf/btf_file.hpp"
#include "roadlux/btf/half.hpp"
#include "roadlux/support/resources.hpp"

namespace roadlux::visual_server {

namespace {
// The angle between two unit vectors, accurate near 0 (acos loses half the digits there).
double angle_between(const glm::dvec3& a, const glm::dvec3& b) { return std::atan2(glm::length(glm::cross(a, b)), glm::dot(a, b)); }
}  // namespace

std::array<int, 2> direction_cell(const glm::dvec3& d, int side) {
  const double z = std::max(d.z, 0.0);
  const double px = d.x / (1.0 + z), py = d.y / (1.0 + z);
  auto cell = [&](double p) { return std::clamp(static_cast<int>(std::floor((p * 0.5 + 0.5) * side)), 0, side - 1); };
  return {cell(px), cell(py)};
}

std::vector<uint16_t> direction_candidates(const std::vector<btf::Direction>& samples, int side) {
  std::vector<glm::dvec3> dirs;
  for (const auto& s : samples) dirs.push_back(s.vector());
  constexpr size_t K = kDirectionCandidates;
  std::vector<uint16_t> out(static_cast<size_t>(side) * side * K, 0);
  std::vector<std::pair<double, uint16_t>> by_angle(dirs.size());
  for (int j = 0; j < side; ++j)
    for (int i = 0; i < side; ++i) {
      glm::dvec2 p((i + 0.5) / side * 2 - 1, (j + 0.5) / side * 2 - 1);
      if (glm::length(p) > 1) p = glm::normalize(p);  // outside the hemisphere's disc: its rim
      const glm::dvec3 c = btf::direction_from_parabolic(p);
      for (size_t k = 0; k < dirs.size(); ++k) by_angle[k] = {angle_between(dirs[k], c), static_cast<uint16_t>(k)};
      const size_t n = std::min(K, by_angle.size());
      std::partial_sort(by_angle.begin(), by_angle.begin() + static_cast<std::ptrdiff_t>(n), by_angle.end());
      uint16_t* cell = &out[(static_cast<size_t>(j) * side + i) * K];
      for (size_t k = 0; k < K; ++k) cell[k] = by_angle[std::min(k, n - 1)].second;
    }
  return out;
}

btf::DirectionInterpolator::Weights candidate_weights(const std::vector<btf::Direction>& samples, const uint16_t* cand,
                                                      const glm::dvec3& d) {
  // The 4 nearest of the candidates, nearest first (an insertion list, as the shader's).
  constexpr int K = kDirectionCandidates;
  double a[4] = {1e30, 1e30, 1e30, 1e30};
  uint16_t id[4] = {cand[0], cand[0], cand[0], cand[0]};
  for (int k = 0; k < K; ++k) {
    const double x = angle_between(samples[cand[k]].vector(), d);
    if (x >= a[3] || (k > 0 && cand[k] == cand[k - 1])) continue;  // a repeat pads a short sampling
    int at = 3;
    while (at > 0 && a[at - 1] > x) {
      a[at] = a[at - 1], id[at] = id[at - 1];
      --at;
    }
    a[at] = x, id[at] = cand[k];
  }
  btf::DirectionInterpolator::Weights w;
  if (a[0] < 1e-6 || !(a[3] < 1e29) || a[3] <= a[0]) {  // on a sample, fewer than 4, or equidistant
    w.count = 1;
    w.index[0] = id[0];
    w.weight[0] = 1.0f;
    return w;
  }
  double raw[3], sum = 0;
  for (int k = 0; k < 3; ++k) sum += (raw[k] = std::max(1.0 / a[k] - 1.0 / a[3], 0.0));
  w.count = 3;
  for (int k = 0; k < 3; ++k) w.index[k] = id[k], w.weight[k] = static_cast<float>(raw[k] / sum);
  return w;
}

std::vector<double> sky_quadrature_weights(const std::vector<btf::Direction>& samples) {
  std::vector<double> rings;
  for (const auto& s : samples)
    if (std::find(rings.begin(), rings.end(), s.theta_deg) == rings.end()) rings.push_back(s.theta_deg);
  std::sort(rings.begin(), rings.end());
  std::vector<int> count(rings.size(), 0);
  for (const auto& s : samples) ++count[static_cast<size_t>(std::find(rings.begin(), rings.end(), s.theta_deg) - rings.begin())];
  constexpr double kDeg = std::numbers::pi / 180.0;
  // Per ring: the integral of L(theta) cos(theta) over its band (2 pi sin cos dtheta), by the
  // midpoint rule on 256 steps (the sky model is smooth: 1e-6 relative).
  std::vector<double> band(rings.size());
  for (size_t r = 0; r < rings.size(); ++r) {
    const double lo = r == 0 ? 0.0 : 0.5 * (rings[r - 1] + rings[r]) * kDeg;
    const double hi = r + 1 == rings.size() ? std::numbers::pi / 2 : 0.5 * (rings[r] + rings[r + 1]) * kDeg;
    constexpr int kSteps = 256;
    double sum = 0;
    for (int i = 0; i < kSteps; ++i) {
      const double th = lo + (hi - lo) * (i + 0.5) / kSteps;
      sum += sky_luminance_per_lux(std::cos(th)) * std::cos(th) * std::sin(th);
    }
    band[r] = 2 * std::numbers::pi * sum * (hi - lo) / kSteps;
  }
  std::vector<double> w;
  for (const auto& s : samples) {
    const size_t r = static_cast<size_t>(std::find(rings.begin(), rings.end(), s.theta_deg) - rings.begin());
    w.push_back(band[r] / (count[r] * std::max(std::cos(s.theta_deg * kDeg), 1e-3)));
  }
  return w;
}

double sky_luminance_per_lux(double mu) {
  const double N = 1.0 + (1.0 - 9.0 * std::exp(-8.0)) / 16.0;
  return (1.0 + 2.0 * std::exp(-8.0 * std::max(mu, 0.0))) / (std::numbers::pi * N);
}

uint64_t btf_sky_table_bytes(const btf::CmfTables& t) {
  std::vector<uint8_t> seen(t.kh * t.ku, 0);
  uint64_t rows = 0;
  for (size_t x = 0; x < t.texels; ++x) {
    uint8_t& s8 = seen[static_cast<size_t>(t.index[x * t.factors()]) * t.ku + t.index[x * t.factors() + 1]];
    if (!s8) s8 = 1, ++rows;
  }
  return rows * t.views * 16;
}

BtfSkyTable btf_sky_table(const btf::CmfTables& t, const std::vector<btf::Direction>& lights) {
  const std::vector<double> lw = sky_quadrature_weights(lights);
  BtfSkyTable out;
  out.row.assign(t.kh * t.ku, kNoSkyRow);
  std::vector<std::pair<uint32_t, uint32_t>> used;
  for (size_t x = 0; x < t.texels; ++x) {
    const uint16_t* id = &t.index[x * t.factors()];
    uint32_t& r = out.row[static_cast<size_t>(id[0]) * t.ku + id[1]];
    if (r == kNoSkyRow) r = static_cast<uint32_t>(used.size()), used.push_back({id[0], id[1]});
  }
  out.rows = used.size();
  const size_t L = t.lights, V = t.views, R2 = static_cast<size_t>(t.R) * t.R;
  out.values.assign(out.rows * V * 4, 0.0f);
  for (size_t r = 0; r < out.rows; ++r) {
    const uint8_t* H = &t.hmaps[used[r].first * R2 * 3];
    const uint8_t* U = &t.utab[used[r].second * L * 3];
    for (size_t v = 0; v < V; ++v) {
      double acc[3] = {0, 0, 0};
      for (size_t l = 0; l < L; ++l) {
        const uint8_t* h = &H[static_cast<size_t>(t.hcell[l * V + v]) * 3];
        for (size_t c = 0; c < 3; ++c) acc[c] += static_cast<double>(h[c]) * U[l * 3 + c] * lw[l];
      }
      for (size_t c = 0; c < 3; ++c) out.values[(r * V + v) * 4 + c] = static_cast<float>(acc[c]);
    }
  }
  return out;
}

double wet_weight(const Wetness& w, double full_wet_film_mm) {
  if (!w.wet) return 0.0;
  const double d_mm = std::isfinite(w.water_film_m) ? std::max(w.water_film_m * 1e3, 0.0) : 0.0;
  const double full = full_wet_film_mm > 0 ? full_wet_film_mm : 1.0;
  return kDampWetWeight + (1.0 - kDampWetWeight) * std::min(1.0, d_mm / full);
}

glm::dvec2 btf_tile_offset(int ix, int iy, int width, int height) {
  // A 32-bit integer hash (xor-shift-multiply), the same operations as the shader's in uint.
  uint32_t h = static_cast<uint32_t>(ix) * 0x8da6b343u ^ static_cast<uint32_t>(iy) * 0xd8163841u;
  h ^= h >> 13;
  h *= 0x2c1b3c6du;
  h ^= h >> 12;
  h *= 0x297a2d39u;
  h ^= h >> 15;
  const uint32_t ox = (h & 0xffffu) % static_cast<uint32_t>(width), oy = (h >> 16) % static_cast<uint32_t>(height);
  return {static_cast<double>(ox) / width, static_cast<double>(oy) / height};
}

double luminance_autocorrelation(const std::vector<float>& rgb, int w, int h, int lag) {
  const size_t n = static_cast<size_t>(w) * h;
  std::vector<double> y(n);
  double mean = 0;
  for (size_t p = 0; p < n; ++p) mean += (y[p] = 0.2126 * rgb[3 * p] + 0.7152 * rgb[3 * p + 1] + 0.0722 * rgb[3 * p + 2]) / n;
  double var = 0, cx = 0, cy = 0;
  size_t nx = 0, ny = 0;
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < w; ++i) {
      const double a = y[static_cast<size_t>(j) * w + i] - mean;
      var += a * a;
      if (i + lag < w) cx += a * (y[static_cast<size_t>(j) * w + i + lag] - mean), ++nx;
      if (j + lag < h) cy += a * (y[static_cast<size_t>(j + lag) * w + i] - mean), ++ny;
    }
  var /= static_cast<double>(n);
  if (!(var > 0) || nx == 0 || ny == 0) return 0.0;
  return 0.5 * (cx / nx + cy / ny) / var;
}

BtfPyramid build_btf_pyramid(const BtfSet& set, size_t pair_count) {
  const btf::CmfTables& t = set.tables;
  const int W = set.file.width, H = set.file.height;
  // Level 1's means are the largest array held: (texels / 4) x pairs x 3 floats, kept within
  // kPyramidFloats (64 MiB) by taking fewer pairs for a larger BTF (at most 1024 x 1024 texels:
  // load_btf_surface), never fewer than 27; the decodes, 2 x texels x pairs, stay within 4.3e7.
  const size_t L = t.lights, V = t.views;
  const size_t by_memory = std::max<size_t>(27, kPyramidFloats / (3 * std::max<size_t>(t.texels / 4, 1)));
  const size_t P = std::min({pair_count, L * V, by_memory});
  BtfPyramid out;
  out.pairs = P;
  // The pairs, spread evenly over all L x V.
  std::vector<std::pair<uint32_t, uint32_t>> pairs(P);
  for (size_t i = 0; i < P; ++i) {
    const size_t q = i * (L * V) / P;
    pairs[i] = {static_cast<uint32_t>(q / V), static_cast<uint32_t>(q % V)};
  }
  auto dec = btf::Decoder::create(set.file);
  if (!dec) return out;  // the set was checked when it was loaded
  const size_t M = P * 3;
  // The unit product of a triple at the pairs: H U V without k (so rep = k * unit).
  const size_t R2 = static_cast<size_t>(t.R) * t.R;
  auto unit = [&](const uint32_t* id, float* dst) {
    for (size_t i = 0; i < P; ++i) {
      const auto [l, v] = pairs[i];
      const uint8_t* h = &t.hmaps[(id[0] * R2 + static_cast<size_t>(t.hcell[l * V + v])) * 3];
      const uint8_t* u = &t.utab[(id[1] * L + l) * 3];
      const uint8_t* w = &t.vtab[(id[2] * V + v) * 3];
      for (int c = 0; c < 3; ++c) dst[i * 3 + c] = static_cast<float>(h[c]) * u[c] * w[c];
    }
  };
  // Level 0: the file's texels; their means are their own decoded values, decoded where they are
  // needed (twice: for the weights, then for level 1), never held for every texel at once.
  BtfPyramid::Level l0;
  l0.width = W, l0.height = H;
  const size_t N = t.texels;
  l0.index.resize(N * 4);
  auto decode = [&](size_t x, float* dst) {
    for (size_t i = 0; i < P; ++i) (*dec)->sample(x, pairs[i].first, pairs[i].second, &dst[i * 3]);
  };
  // Each pair's weight in the fits: 1 / its mean square over the texels, so that every pair
  // counts by its relative error rather than the few pairs of the stones' glints deciding k.
  // The projected representation: the material's mean ABRDF at every pair, and at the fit's
  // pairs; each texel's a = its mean over the pairs / the BRDF's, per channel (formed in the
  // same pass over the texels as the weights).
  out.brdf = btf_mean_abrdf(set);
  std::vector<double> bsub(M), bsum(3, 0.0);
  for (size_t i = 0; i < P; ++i)
    for (int c = 0; c < 3; ++c) {
      bsub[i * 3 + c] = out.brdf[(pairs[i].first * V + pairs[i].second) * 4 + c];
      bsum[c] += bsub[i * 3 + c];
    }
  l0.albedo.assign(N * 4, 0.0f);
  std::vector<double> wgt(M, 0.0);
  std::vector<float> u(M), kid_mean(4 * M);
  for (size_t x = 0; x < N; ++x) {
    const uint16_t* id = &t.index[x * t.factors()];
    for (int f = 0; f < 3; ++f) l0.index[x * 4 + f] = id[f];
    const float k = t.texel_factor(x);
    std::memcpy(&l0.index[x * 4 + 3], &k, sizeof k);
    decode(x, u.data());
    double s3[3] = {0, 0, 0};
    for (size_t j = 0; j < M; ++j) {
      wgt[j] += static_cast<double>(u[j]) * u[j] / static_cast<double>(N);
      s3[j % 3] += u[j];
    }
    for (int c = 0; c < 3; ++c) l0.albedo[x * 4 + static_cast<size_t>(c)] = bsum[c] > 0 ? static_cast<float>(s3[c] / bsum[c]) : 0.0f;
    l0.albedo[x * 4 + 3] = 1.0f;
  }
  for (double& g : wgt) g = g > 0 ? 1.0 / g : 0.0;
  const btf::CompressedWater* water = set.water ? &*set.water : nullptr;
  if (water) {
    l0.water.assign(N * 4, 0);
    for (size_t x = 0; x < N; ++x)
      for (int r = 0; r < water->rank; ++r) l0.water[x * 4 + static_cast<size_t>(r)] = water->coef[x * static_cast<size_t>(water->rank) + static_cast<size_t>(r)];
  }
  out.levels.push_back(std::move(l0));
  std::vector<float> mean;  // the true means of the level below; empty below level 1 (decoded)
  while (out.levels.back().width > 1 || out.levels.back().height > 1) {
    const BtfPyramid::Level& below = out.levels.back();
    BtfPyramid::Level lv;
    lv.width = std::max(1, below.width / 2), lv.height = std::max(1, below.height / 2);
    const size_t n = static_cast<size_t>(lv.width) * lv.height;
    lv.index.resize(n * 4);
    lv.albedo.assign(n * 4, 0.0f);
    if (water) lv.water.assign(n * 4, 0);
    std::vector<float> lmean(n * M, 0.0f);
    double rel2 = 0, proj2 = 0;
    size_t counted = 0;
    for (int y = 0; y < lv.height; ++y)
      for (int x = 0; x < lv.width; ++x) {
        const size_t o = static_cast<size_t>(y) * lv.width + x;
        size_t kids[4];
        const float* km[4];
        for (int k = 0; k < 4; ++k) {
          const int cx = std::min(2 * x + (k & 1), below.width - 1), cy = std::min(2 * y + (k >> 1), below.height - 1);
          kids[k] = static_cast<size_t>(cy) * below.width + cx;
          if (mean.empty()) {
            decode(kids[k], &kid_mean[static_cast<size_t>(k) * M]);
            km[k] = &kid_mean[static_cast<size_t>(k) * M];
          } else {
            km[k] = &mean[kids[k] * M];
          }
        }
        float* m = &lmean[o * M];
        for (const float* c : km)
          for (size_t j = 0; j < M; ++j) m[j] += 0.25f * c[j];
        // The child triple whose refitted product is nearest the mean.
        double best = 1e300, best_k = 0;
        size_t best_kid = kids[0];
        for (size_t kid : kids) {
          unit(&below.index[kid * 4], u.data());
          double mu = 0, uu = 0;
          for (size_t j = 0; j < M; ++j) mu += wgt[j] * m[j] * u[j], uu += wgt[j] * u[j] * u[j];
          const double k = uu > 0 ? std::max(mu / uu, 0.0) : 0.0;
          double e = 0;
          for (size_t j = 0; j < M; ++j) e += wgt[j] * (m[j] - k * u[j]) * (m[j] - k * u[j]);
          if (e < best) best = e, best_k = k, best_kid = kid;
        }
        for (int f = 0; f < 3; ++f) lv.index[o * 4 + f] = below.index[best_kid * 4 + f];
        const float kf = static_cast<float>(best_k);
        std::memcpy(&lv.index[o * 4 + 3], &kf, sizeof kf);
        // The projection a B: a the children's mean (a is linear in the texel's values).
        float* a = &lv.albedo[o * 4];
        for (size_t kid : kids)
          for (int c = 0; c < 4; ++c) a[c] += 0.25f * below.albedo[kid * 4 + static_cast<size_t>(c)];
        double ep = 0, mm = 0;
        for (size_t j = 0; j < M; ++j) {
          const double d = m[j] - a[j % 3] * bsub[j];
          ep += wgt[j] * d * d;
          mm += wgt[j] * m[j] * m[j];
        }
        if (mm > 0) rel2 += best / mm, proj2 += ep / mm, ++counted;
        if (water)
          for (size_t r = 0; r < 4; ++r) {
            int sum = 0;
            for (size_t kid : kids) sum += below.water[kid * 4 + r];
            lv.water[o * 4 + r] = static_cast<uint8_t>((sum + 2) / 4);
          }
      }
    lv.rel_error = counted ? std::sqrt(rel2 / counted) : 0.0;
    lv.proj_error = counted ? std::sqrt(proj2 / counted) : 0.0;
    mean = std::move(lmean);
    out.levels.push_back(std::move(lv));
  }
  // The projection from the first level where it, and every level above, is no worse.
  out.first_projected = static_cast<int>(out.levels.size());
  for (int l = static_cast<int>(out.levels.size()) - 1; l >= 1 && out.levels[static_cast<size_t>(l)].proj_error <= out.levels[static_cast<size_t>(l)].rel_error; --l)
    out.first_projected = l;
  return out;
}

std::vector<float> btf_mean_abrdf(const BtfSet& set) {
  // Grouped by the texels' (H, U) pairs, as the sky table is (whose 64 MiB bound, checked at
  // load, bounds the rows): W_ju(v) = sum over the pair's texels of k V(v), then
  // B(l, v) = sum_ju H_j(cell(l, v)) U_u(l) W_ju(v) / N. Rows x pairs instead of texels x pairs.
  const btf::CmfTables& t = set.tables;
  const size_t L = t.lights, V = t.views, R2 = static_cast<size_t>(t.R) * t.R;
  std::vector<uint32_t> row(t.kh * t.ku, kNoSkyRow);
  std::vector<std::pair<uint32_t, uint32_t>> used;
  std::vector<double> kv;  // [row][view][3]
  for (size_t x = 0; x < t.texels; ++x) {
    const float k = t.texel_factor(x);
    if (k == 0.0f) continue;
    const uint16_t* id = &t.index[x * t.factors()];
    uint32_t& r = row[static_cast<size_t>(id[0]) * t.ku + id[1]];
    if (r == kNoSkyRow) r = static_cast<uint32_t>(used.size()), used.push_back({id[0], id[1]}), kv.resize(used.size() * V * 3, 0.0);
    const uint8_t* w = &t.vtab[id[2] * V * 3];
    for (size_t i = 0; i < V * 3; ++i) kv[r * V * 3 + i] += static_cast<double>(k) * w[i];
  }
  std::vector<double> acc(L * V * 3, 0.0);
  for (size_t r = 0; r < used.size(); ++r) {
    const uint8_t* h = &t.hmaps[used[r].first * R2 * 3];
    const uint8_t* u = &t.utab[used[r].second * L * 3];
    for (size_t l = 0; l < L; ++l)
      for (size_t v = 0; v < V; ++v) {
        const uint8_t* hc = &h[static_cast<size_t>(t.hcell[l * V + v]) * 3];
        for (size_t c = 0; c < 3; ++c) acc[(l * V + v) * 3 + c] += static_cast<double>(hc[c]) * u[l * 3 + c] * kv[(r * V + v) * 3 + c];
      }
  }
  std::vector<float> out(L * V * 4, 0.0f);
  for (size_t p = 0; p < L * V; ++p)
    for (size_t c = 0; c < 3; ++c) out[p * 4 + c] = static_cast<float>(acc[p * 3 + c] / static_cast<double>(std::max<size_t>(t.texels, 1)));
  return out;
}

const char* btf_set_method_name(BtfSetMethod m) {
  switch (m) {
    case BtfSetMethod::kPca: return "pca";
    case BtfSetMethod::kRaw: return "raw";
    case BtfSetMethod::kCmf: break;
  }
  return "cmf";
}

namespace {

// The texels [lo, hi) of block b of a level of n texels, over level 0's `full` (the last block
// reaches the edge, so no texel is left out where full is not a multiple of the block).
std::pair<int, int> block_span(int b, int n, int level, int full) {
  const int lo = b << level;
  return {lo, b + 1 == n ? full : std::min(full, (b + 1) << level)};
}

// Calls f(x, y, level-0 texel) for every level-0 texel of every texel (x, y) of a level of
// w x h over W x H, then done(x, y, 1 / the block's texel count).
template <class Texel, class Done>
void each_block(int W, int H, int level, Texel&& f, Done&& done) {
  const int w = std::max(1, W >> level), h = std::max(1, H >> level);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const auto [y0, y1] = block_span(y, h, level, H);
      const auto [x0, x1] = block_span(x, w, level, W);
      for (int yy = y0; yy < y1; ++yy)
        for (int xx = x0; xx < x1; ++xx) f(static_cast<size_t>(yy) * W + xx);
      done(x, y, 1.0 / ((y1 - y0) * (x1 - x0)));
    }
}

// half -> float for every half (the dense levels convert 10^8 of them).
const std::vector<float>& half_table() {
  static const std::vector<float> t = [] {
    std::vector<float> v(65536);
    for (uint32_t h = 0; h < 65536; ++h) v[h] = btf::half_to_float(static_cast<uint16_t>(h));
    return v;
  }();
  return t;
}

const uint16_t* pca_section(const BtfSet& set, const char* name) {
  return reinterpret_cast<const uint16_t*>(set.file.section(name)->bytes.data());
}

}  // namespace

int btf_dense_levels(const BtfSet& set) {
  int levels = 1;
  while ((std::max(set.file.width, set.file.height) >> levels) > 0) ++levels;
  return levels;
}

std::vector<uint16_t> btf_raw_level(const BtfSet& set, int level) {
  const int N = set.file.width, n = std::max(1, N >> level);
  const size_t L = set.file.lights.size(), V = set.file.views.size(), per = L * V * 3;
  const auto& h2f = half_table();
  std::vector<uint16_t> out(L * V * static_cast<size_t>(n) * n * 4, 0);
  std::vector<float> acc(per, 0.0f);
  each_block(
      N, N, level,
      [&](size_t t) {
        const uint16_t* src = &set.raw[t * per];
        for (size_t i = 0; i < per; ++i) acc[i] += h2f[src[i]];
      },
      [&](int x, int y, double inv) {
        for (size_t l = 0; l < L; ++l)
          for (size_t v = 0; v < V; ++v) {
            uint16_t* dst = &out[((l * V + v) * n + static_cast<size_t>(y)) * n * 4 + static_cast<size_t>(x) * 4];
            for (int c = 0; c < 3; ++c) dst[c] = btf::float_to_half(acc[(l * V + v) * 3 + c] * static_cast<float>(inv));
          }
        std::fill(acc.begin(), acc.end(), 0.0f);
      });
  return out;
}

std::vector<float> btf_raw_sky_level(const BtfSet& set, int level) {
  const int N = set.file.width, n = std::max(1, N >> level);
  const size_t L = set.file.lights.size(), V = set.file.views.size(), per = L * V * 3;
  const std::vector<double> lw = sky_quadrature_weights(set.file.lights);
  const auto& h2f = half_table();
  std::vector<float> out(V * static_cast<size_t>(n) * n * 4, 0.0f);
  std::vector<double> acc(V * 3, 0.0);
  each_block(
      N, N, level,
      [&](size_t t) {
        const uint16_t* src = &set.raw[t * per];
        for (size_t l = 0; l < L; ++l)
          for (size_t i = 0; i < V * 3; ++i) acc[i] += h2f[src[l * V * 3 + i]] * lw[l];
      },
      [&](int x, int y, double inv) {
        for (size_t v = 0; v < V; ++v)
          for (size_t c = 0; c < 3; ++c)
            out[((v * n + static_cast<size_t>(y)) * n + static_cast<size_t>(x)) * 4 + c] = static_cast<float>(acc[v * 3 + c] * inv);
        std::fill(acc.begin(), acc.end(), 0.0);
      });
  return out;
}

std::vector<float> btf_pca_coef_level(const BtfSet& set, int level) {
  const int W = set.file.width, H = set.file.height, w = std::max(1, W >> level), h = std::max(1, H >> level);
  const size_t k = static_cast<size_t>(set.components), layers = (k + 3) / 4;
  const uint16_t* co = pca_section(set, "coefficients");
  const auto& h2f = half_table();
  std::vector<float> out(layers * static_cast<size_t>(w) * h * 4, 0.0f);
  std::vector<double> acc(k, 0.0);
  each_block(
      W, H, level,
      [&](size_t t) {
        for (size_t c = 0; c < k; ++c) acc[c] += h2f[co[t * k + c]];
      },
      [&](int x, int y, double inv) {
        for (size_t c = 0; c < k; ++c)
          out[(((c / 4) * h + static_cast<size_t>(y)) * w + static_cast<size_t>(x)) * 4 + c % 4] = static_cast<float>(acc[c] * inv);
        std::fill(acc.begin(), acc.end(), 0.0);
      });
  return out;
}

std::vector<uint8_t> btf_dense_water_level(const BtfSet& set, int level) {
  const int W = set.file.width, H = set.file.height, w = std::max(1, W >> level), h = std::max(1, H >> level);
  std::vector<uint8_t> out(static_cast<size_t>(w) * h * 4, 0);
  if (!set.water) return out;
  const btf::CompressedWater& cw = *set.water;
  const size_t rank = static_cast<size_t>(std::min(cw.rank, kMaxBtfWaterRank));
  std::array<uint32_t, 4> acc{};
  each_block(
      W, H, level,
      [&](size_t t) {
        for (size_t r = 0; r < rank; ++r) acc[r] += cw.coef[t * static_cast<size_t>(cw.rank) + r];
      },
      [&](int x, int y, double inv) {
        for (size_t r = 0; r < rank; ++r)
          out[(static_cast<size_t>(y) * w + static_cast<size_t>(x)) * 4 + r] = static_cast<uint8_t>(std::min(255.0, std::floor(acc[r] * inv + 0.5)));
        acc.fill(0);
      });
  return out;
}

std::vector<float> btf_pca_basis(const BtfSet& set) {
  const size_t k = static_cast<size_t>(set.components), L = set.file.lights.size(), V = set.file.views.size();
  const uint16_t* b = pca_section(set, "basis");
  std::vector<float> out(k * L * V * 4, 0.0f);
  for (size_t c = 0; c < k; ++c)
    for (size_t p = 0; p < L * V; ++p)
      for (size_t ch = 0; ch < 3; ++ch) out[(c * L * V + p) * 4 + ch] = btf::half_to_float(b[(c * L * V + p) * 3 + ch]);
  return out;
}

std::vector<float> btf_pca_sky(const BtfSet& set) {
  const size_t k = static_cast<size_t>(set.components), L = set.file.lights.size(), V = set.file.views.size();
  const std::vector<double> lw = sky_quadrature_weights(set.file.lights);
  const uint16_t* b = pca_section(set, "basis");
  std::vector<float> out(k * V * 4, 0.0f);
  for (size_t c = 0; c < k; ++c)
    for (size_t v = 0; v < V; ++v)
      for (size_t ch = 0; ch < 3; ++ch) {
        double acc = 0;
        for (size_t l = 0; l < L; ++l) acc += btf::half_to_float(b[(c * L * V + l * V + v) * 3 + ch]) * lw[l];
        out[(c * V + v) * 4 + ch] = static_cast<float>(acc);
      }
  return out;
}

std::vector<float> btf_albedo_map(const BtfSet& set) {
  const size_t N = static_cast<size_t>(set.file.width) * set.file.height;
  auto top = [](const std::vector<btf::Direction>& d) {
    size_t best = 0;
    for (size_t i = 1; i < d.size(); ++i)
      if (d[i].vector().z > d[best].vector().z) best = i;
    return best;
  };
  const size_t l = top(set.file.lights), v = top(set.file.views), V = set.file.views.size();
  std::unique_ptr<btf::Decoder> dec;
  if (set.method != BtfSetMethod::kRaw)
    if (auto d = btf::Decoder::create(set.file)) dec = std::move(*d);
  std::vector<float> out(N * 4, 0.0f);
  for (size_t t = 0; t < N; ++t) {
    float B[3] = {0, 0, 0};
    if (dec)
      dec->sample(t, l, v, B);
    else if (!set.raw.empty())
      for (int c = 0; c < 3; ++c) B[c] = btf::half_to_float(set.raw[t * set.file.lights.size() * V * 3 + (l * V + v) * 3 + static_cast<size_t>(c)]);
    for (int c = 0; c < 3; ++c) out[t * 4 + static_cast<size_t>(c)] = std::clamp(static_cast<float>(std::numbers::pi) * B[c], 0.0f, 1.0f);
    out[t * 4 + 3] = 1.0f;
  }
  return out;
}

namespace {

// An uncompressed BTF for the dry role (the reference of bench btf-render): checked from its
// header before its values are read, then held as half floats.
Result<std::unique_ptr<BtfSet>> load_raw_set(const std::string& file, const std::string& path, const std::string& key, bool wet) {
  if (wet)
    return make_error(fmt::format("{}: {} is an uncompressed BTF; the wet role decodes a compressed BTF with its water layer (btf compress --method cmf|pca)",
                                  key, file));
  auto reader = btf::BtfReader::open(file);
  if (!reader) return make_error(fmt::format("{}: {}", key, reader.message()));
  const btf::BtfHeader& h = (*reader)->header();
  if (h.width != h.height || h.width <= 0 || (h.width & (h.width - 1)) != 0)
    return make_error(fmt::format("{}: {} is {}x{} texels; an uncompressed BTF in the renderer is square with a power-of-two side "
                                  "(its mip levels stack the views of a level in one texture)", key, file, h.width, h.height));
  if (h.lights.size() > static_cast<size_t>(kMaxBtfSamples) || h.views.size() > static_cast<size_t>(kMaxBtfSamples))
    return make_error(fmt::format("{}: {}: {} light and {} view samples; the renderer takes at most {} each", key, file, h.lights.size(),
                                  h.views.size(), kMaxBtfSamples));
  const uint64_t values = static_cast<uint64_t>(h.texel_count()) * h.lights.size() * h.views.size();
  if (values > kMaxBtfRawValues)
    return make_error(fmt::format("{}: {} holds {} texel-pairs; the renderer takes at most {} uncompressed (64 x 64 texels at 81 x 81 pairs): "
                                  "compress it (btf compress --method cmf)", key, file, values, kMaxBtfRawValues));
  if ((*reader)->water_layer())
    return make_error(fmt::format("{}: {} has a water layer; a dry material has none: name it as the wet one (compressed)", key, file));
  auto set = std::make_unique<BtfSet>();
  set->path = path;
  set->method = BtfSetMethod::kRaw;
  set->file.width = h.width, set->file.height = h.height;
  set->file.lights = h.lights, set->file.views = h.views;
  try {
    set->file.params_json = nlohmann::json{{"source_provenance", nlohmann::json::parse(h.provenance_json)}}.dump();
  } catch (const nlohmann::json::exception&) {
    set->file.params_json = "{}";  // no tile size from it: the scene must give tile_m
  }
  const size_t per_texel = h.values_per_texel();
  set->raw.resize(h.texel_count() * per_texel);
  std::vector<float> chunk;
  for (size_t i = 0; i < (*reader)->chunk_count(); ++i) {
    size_t first = 0, count = 0;
    if (auto ok = (*reader)->read_chunk(i, &chunk, &first, &count); !ok) return make_error(fmt::format("{}: {}", key, ok.message()));
    if (first + count > h.texel_count() || chunk.size() < count * per_texel)
      return make_error(fmt::format("{}: {}: chunk {} lies outside the texels", key, file, i));
    for (size_t j = 0; j < count * per_texel; ++j) set->raw[first * per_texel + j] = btf::float_to_half(chunk[j]);
  }
  set->payload_bytes = set->raw.size() * sizeof(uint16_t);
  return set;
}

Result<std::unique_ptr<BtfSet>> load_set(const std::string& path, const std::string& key, bool wet) {
  std::string file = path;
  if (path.rfind("roadlux:", 0) == 0) {
    auto found = support::find_resource(path.substr(8));
    if (!found) return make_error(fmt::format("{}: {}", key, found.message()));
    file = found->string();
  }
  if (std::filesystem::path(file).extension() == ".btf") return load_raw_set(file, path, key, wet);
  auto c = btf::read_btfc(file);
  if (!c) return make_error(fmt::format("{}: {}", key, c.message()));
  auto set = std::make_unique<BtfSet>();
  set->path = path;
  set->file = std::move(*c);
  const btf::Compressed& f = set->file;
  if (static_cast<uint64_t>(f.width) * static_cast<uint64_t>(f.height) > kMaxBtfTexels)
    return make_error(fmt::format("{}: {} is {}x{} texels; the renderer takes at most {} (1024 x 1024: 0.3 mm texels on a 30 cm tile)",
                                  key, file, f.width, f.height, kMaxBtfTexels));
  if (f.lights.size() > static_cast<size_t>(kMaxBtfSamples) || f.views.size() > static_cast<size_t>(kMaxBtfSamples))
    return make_error(fmt::format("{}: {}: {} light and {} view samples; the renderer takes at most {} each (UBO2003 has 81, UBO2014 151)",
                                  key, file, f.lights.size(), f.views.size(), kMaxBtfSamples));
  // The water layer: a wet set's, of either method.
  auto water = [&](BtfSet& into) -> Result<void> {
    auto w = btf::water_of(f);
    if (!w) return make_error(fmt::format("{}: {}: {}", key, file, w.message()));
    if (*w && !wet)
      return make_error(fmt::format("{}: {} has a water layer; a dry material has none: name it as the wet one", key, file));
    if (*w && (*w)->rank > kMaxBtfWaterRank)
      return make_error(fmt::format("{}: {}: water rank {}, the shader takes at most {} (btf compress --water-rank)", key, file,
                                    (*w)->rank, kMaxBtfWaterRank));
    into.water = std::move(*w);
    return {};
  };
  if (f.method == btf::Method::kPca) {
    auto dec = btf::Decoder::create(f);  // checks the sections' sizes
    if (!dec) return make_error(fmt::format("{}: {}: {}", key, file, dec.message()));
    const auto* basis = f.section("basis");
    const int k = basis && !basis->shape.empty() ? basis->shape[0] : 0;
    if (k < 1 || k > kMaxBtfPcaComponents || basis->type != "f16" || f.section("coefficients")->type != "f16")
      return make_error(fmt::format("{}: {}: pca with {} components; the renderer takes 1 to {} half-float components", key, file, k,
                                    kMaxBtfPcaComponents));
    if (auto w = water(*set); !w) return w.error();
    set->method = BtfSetMethod::kPca;
    set->components = k;
    set->payload_bytes = btf::btfc_payload_bytes(f);
    return set;
  }
  if (f.method != btf::Method::kCmf)
    return make_error(fmt::format("{}: {} is {}; the renderer decodes cmf or pca (btf compress --method cmf|pca){}", key, file,
                                  btf::method_name(f.method), wet ? "" : ", and on the dry role, for measuring, an uncompressed .btf"));
  auto t = btf::cmf_tables(f);
  if (!t) return make_error(fmt::format("{}: {}: {}", key, file, t.message()));
  if (t->hd)
    return make_error(fmt::format("{}: {} has a D factor (divide_by_hd); the shader multiplies H U V: compress it without", key, file));
  if (t->kh > 65535 || t->ku + t->kv > 65535) return make_error(fmt::format("{}: {}: more than 65535 clusters", key, file));
  if (const uint64_t bytes = btf_sky_table_bytes(*t); bytes > kMaxBtfSkyTableBytes)
    return make_error(fmt::format("{}: {}: its texels use {} (H, U) cluster pairs, a sky table of {} MiB; the renderer takes at most {} MiB "
                                  "(compress it with fewer clusters)", key, file, bytes / (16 * t->views), bytes >> 20,
                                  kMaxBtfSkyTableBytes >> 20));
  set->tables = std::move(*t);
  if (auto w = water(*set); !w) return w.error();
  set->payload_bytes = btf::btfc_payload_bytes(f);
  return set;
}

// The tile size a file's provenance records (btf synth's tile_size_m), 0 if none.
double provenance_tile(const btf::Compressed& c) {
  try {
    const auto j = nlohmann::json::parse(c.params_json);
    if (j.contains("source_provenance") && j["source_provenance"].contains("tile_size_m") && j["source_provenance"]["tile_size_m"].is_number())
      return j["source_provenance"]["tile_size_m"].get<double>();
  } catch (const nlohmann::json::exception&) {
  }
  return 0;
}

}  // namespace

Result<BtfSurfaceData> load_btf_surface(const scenarios::BtfSurface& s, const std::string& slot) {
  BtfSurfaceData d;
  d.slot = slot;
  d.full_wet_film_mm = s.full_wet_film_mm;
  const std::string key = "materials." + slot + ".btf";
  if (!s.dry.empty()) {
    auto set = load_set(s.dry, key + ".dry", false);
    if (!set) return set.error();
    d.dry = std::move(*set);
  }
  if (!s.wet.empty()) {
    auto set = load_set(s.wet, key + ".wet", true);
    if (!set) return set.error();
    d.wet = std::move(*set);
  }
  d.tile_along_m = s.tile_along_m, d.tile_across_m = s.tile_across_m;
  if (!(d.tile_along_m > 0)) {
    const double a = d.dry ? provenance_tile(d.dry->file) : 0, b = d.wet ? provenance_tile(d.wet->file) : 0;
    if (a > 0 && b > 0 && std::abs(a - b) > 1e-9 * std::max(a, b))
      return make_error(fmt::format("{}: the dry BTF's tile is {} m and the wet one's {} m: give tile_m", key, a, b));
    d.tile_along_m = d.tile_across_m = a > 0 ? a : b;
    if (!(d.tile_along_m > 0))
      return make_error(fmt::format("{}.tile_m: the files do not record their tile size: give it (m)", key));
  }
  if (!(d.tile_across_m > 0)) d.tile_across_m = d.tile_along_m;
  return d;
}

}  // namespace roadlux::visual_server
