#include "roadlux/btf/compress.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <numeric>
#include <random>

#include <Eigen/Dense>
#include <fmt/format.h>
#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>
#include <tbb/parallel_for.h>
#include <unistd.h>

#include "kmeans.hpp"
#include "roadlux/btf/half.hpp"
#include "roadlux/support/progress.hpp"
#include "roadlux/btf/sampling.hpp"

namespace roadlux::btf {
namespace {

using Clock = std::chrono::steady_clock;
using Eigen::Index;
using MatrixXfR = RowMatrixXf;

template <class T>
Compressed::Section make_section(const std::string& name, const std::string& type, std::vector<int> shape, const std::vector<T>& v) {
  Compressed::Section s{name, type, std::move(shape), {}};
  s.bytes.resize(v.size() * sizeof(T));
  std::memcpy(s.bytes.data(), v.data(), s.bytes.size());
  return s;
}

std::vector<uint16_t> to_half(const float* p, size_t n) {
  std::vector<uint16_t> h(n);
  for (size_t i = 0; i < n; ++i) h[i] = float_to_half(p[i]);
  return h;
}

// Streams every chunk of a BTF to fn(first_texel, count, values).
bool for_each_chunk(BtfReader& r, const std::function<void(size_t, size_t, const std::vector<float>&)>& fn, std::string* error) {
  std::vector<float> chunk;
  for (size_t i = 0; i < r.chunk_count(); ++i) {
    size_t first = 0, count = 0;
    if (auto rc = r.read_chunk(i, &chunk, &first, &count); !rc) {
      *error = rc.message();
      return false;
    }
    fn(first, count, chunk);
  }
  return true;
}

MatrixXfR orthonormal_columns(const MatrixXfR& Y) {
  Eigen::HouseholderQR<Eigen::MatrixXf> qr(Y);
  return qr.householderQ() * Eigen::MatrixXf::Identity(Y.rows(), Y.cols());
}

// ------------------------------------------------------------------------------------ PCA
// Truncated SVD of the N x M BTF matrix (texels x ABRDF values) by a randomised range finder
// (Halko, Martinsson & Tropp 2011) with one power iteration: four streaming passes, memory
// O((N + M) l) for l = c + 8.
bool compress_pca(BtfReader& r, const CompressOptions& o, Compressed* out, std::string* error) {
  const BtfHeader& h = r.header();
  const Index N = static_cast<Index>(h.texel_count()), M = static_cast<Index>(h.values_per_texel());
  const int c = std::max(1, std::min<int>(o.components, static_cast<int>(std::min(N, M))));
  const Index l = std::min<Index>(c + 8, std::min(N, M));
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<float> g;
  MatrixXfR omega(M, l);
  for (Index i = 0; i < omega.size(); ++i) omega.data()[i] = g(rng);
  auto chunk_map = [&](const std::vector<float>& v, size_t count) {
    return Eigen::Map<const MatrixXfR>(v.data(), static_cast<Index>(count), M);
  };
  MatrixXfR Y = MatrixXfR::Zero(N, l);
  int pass = 0;
  auto report = [&](size_t first) {
    if (o.progress) o.progress("pca", pass * static_cast<double>(N) + static_cast<double>(first), 4.0 * static_cast<double>(N));
  };
  if (!for_each_chunk(r, [&](size_t first, size_t n, const std::vector<float>& v) {
        Y.middleRows(static_cast<Index>(first), static_cast<Index>(n)) = chunk_map(v, n) * omega;
        report(first);
      }, error))
    return false;
  ++pass;
  MatrixXfR Q = orthonormal_columns(Y);
  MatrixXfR Z = MatrixXfR::Zero(M, l);
  if (!for_each_chunk(r, [&](size_t first, size_t n, const std::vector<float>& v) {
        Z.noalias() += chunk_map(v, n).transpose() * Q.middleRows(static_cast<Index>(first), static_cast<Index>(n));
        report(first);
      }, error))
    return false;
  ++pass;
  const MatrixXfR Qz = orthonormal_columns(Z);
  if (!for_each_chunk(r, [&](size_t first, size_t n, const std::vector<float>& v) {
        Y.middleRows(static_cast<Index>(first), static_cast<Index>(n)) = chunk_map(v, n) * Qz;
        report(first);
      }, error))
    return false;
  ++pass;
  Q = orthonormal_columns(Y);
  MatrixXfR B = MatrixXfR::Zero(l, M);
  if (!for_each_chunk(r, [&](size_t first, size_t n, const std::vector<float>& v) {
        B.noalias() += Q.middleRows(static_cast<Index>(first), static_cast<Index>(n)).transpose() * chunk_map(v, n);
        report(first);
      }, error))
    return false;
  Eigen::BDCSVD<Eigen::MatrixXf> svd(B, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const MatrixXfR coeffs = (Q * svd.matrixU().leftCols(c)) * svd.singularValues().head(c).asDiagonal();  // N x c
  const MatrixXfR basis = svd.matrixV().leftCols(c).transpose();                                          // c x M
  out->sections.push_back(make_section("coefficients", "f16", {static_cast<int>(N), c}, to_half(coeffs.data(), coeffs.size())));
  out->sections.push_back(make_section("basis", "f16", {c, static_cast<int>(M)}, to_half(basis.data(), basis.size())));
  out->params_json = nlohmann::json{{"components", c}}.dump();
  return true;
}

// ------------------------------------------------------------------------------- local PCA
// Muller et al. 2003: texels clustered by how well each cluster's mean plus c principal
// components reconstruct them, iterated. Fitted on a random subset of texels (memory bound);
// a final streaming pass assigns every texel and projects it.
struct LocalModel {
  Eigen::RowVectorXf mean;
  MatrixXfR basis;  // c x M, orthonormal rows
};

LocalModel fit_local(const MatrixXfR& X, const std::vector<int>& members, int c) {
  const Index M = X.cols();
  LocalModel lm;
  lm.mean = Eigen::RowVectorXf::Zero(M);
  if (members.empty()) {
    lm.basis = MatrixXfR::Zero(c, M);
    return lm;
  }
  for (int i : members) lm.mean += X.row(i);
  lm.mean /= static_cast<float>(members.size());
  MatrixXfR D(static_cast<Index>(members.size()), M);
  for (size_t k = 0; k < members.size(); ++k) D.row(static_cast<Index>(k)) = X.row(members[k]) - lm.mean;
  // Principal directions through the small Gram matrix D D^T (members x members).
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXf> eig(D * D.transpose());
  lm.basis = MatrixXfR::Zero(c, M);
  const Index n = D.rows();
  for (int j = 0; j < c && j < n; ++j) {
    const float lambda = eig.eigenvalues()(n - 1 - j);
    if (lambda <= 1e-20f) break;
    Eigen::RowVectorXf v = eig.eigenvectors().col(n - 1 - j).transpose() * D;
    const float norm = v.norm();
    if (norm > 0) lm.basis.row(j) = v / norm;
  }
  return lm;
}

float local_error(const LocalModel& lm, const Eigen::RowVectorXf& x, Eigen::RowVectorXf* coeff) {
  const Eigen::RowVectorXf d = x - lm.mean;
  *coeff = d * lm.basis.transpose();
  return d.squaredNorm() - coeff->squaredNorm();
}

bool compress_lpca(BtfReader& r, const CompressOptions& o, Compressed* out, std::string* error) {
  const BtfHeader& h = r.header();
  const Index N = static_cast<Index>(h.texel_count()), M = static_cast<Index>(h.values_per_texel());
  const int c = std::max(1, o.components);
  const Index S = std::min<Index>(N, std::max(o.lpca_sample_texels, 1));
  // A random subset of texels, in memory.
  std::vector<Index> ids(static_cast<size_t>(N));
  std::iota(ids.begin(), ids.end(), 0);
  std::mt19937_64 rng(o.seed);
  std::shuffle(ids.begin(), ids.end(), rng);
  ids.resize(static_cast<size_t>(S));
  std::sort(ids.begin(), ids.end());
  MatrixXfR X(S, M);
  size_t next = 0;
  if (!for_each_chunk(r, [&](size_t first, size_t n, const std::vector<float>& v) {
        while (next < ids.size() && static_cast<size_t>(ids[next]) < first + n) {
          X.row(static_cast<Index>(next)) = Eigen::Map<const Eigen::RowVectorXf>(&v[(static_cast<size_t>(ids[next]) - first) * M], M);
          ++next;
        }
      }, error))
    return false;
  const int k = std::max(1, std::min<int>(o.clusters, static_cast<int>(S)));
  KMeans km = kmeans(X, k, 5, o.seed);
  std::vector<int> labels = km.labels;
  std::vector<LocalModel> models(static_cast<size_t>(k));
  for (int it = 0; it <= o.lpca_iterations; ++it) {
    std::vector<std::vector<int>> members(static_cast<size_t>(k));
    for (Index i = 0; i < S; ++i) members[static_cast<size_t>(labels[static_cast<size_t>(i)])].push_back(static_cast<int>(i));
    tbb::parallel_for(0, k, [&](int j) { models[static_cast<size_t>(j)] = fit_local(X, members[static_cast<size_t>(j)], c); });
    if (o.progress) o.progress("lpca fit", it + 1, o.lpca_iterations + 2);
    if (it == o.lpca_iterations) break;
    tbb::parallel_for(Index(0), S, [&](Index i) {
      Eigen::RowVectorXf coeff;
      float best = std::numeric_limits<float>::infinity();
      for (int j = 0; j < k; ++j) {
        if (members[static_cast<size_t>(j)].empty()) continue;
        const float e = local_error(models[static_cast<size_t>(j)], X.row(i), &coeff);
        if (e < best) best = e, labels[static_cast<size_t>(i)] = j;
      }
    });
  }
  // Every texel: its best cluster and coefficients.
  std::vector<uint16_t> cluster(static_cast<size_t>(N));
  MatrixXfR coeffs(N, c);
  if (!for_each_chunk(r, [&](size_t first, size_t n, const std::vector<float>& v) {
        tbb::parallel_for(size_t(0), n, [&](size_t t) {
          const Eigen::Map<const Eigen::RowVectorXf> x(&v[t * M], M);
          Eigen::RowVectorXf coeff, best_c = Eigen::RowVectorXf::Zero(c);
          float best = std::numeric_limits<float>::infinity();
          int bj = 0;
          for (int j = 0; j < k; ++j) {
            const float e = local_error(models[static_cast<size_t>(j)], x, &coeff);
            if (e < best) best = e, bj = j, best_c = coeff;
          }
          cluster[first + t] = static_cast<uint16_t>(bj);
          coeffs.row(static_cast<Index>(first + t)) = best_c;
        });
        if (o.progress) o.progress("lpca assign", static_cast<double>(first + n), static_cast<double>(N));
      }, error))
    return false;
  MatrixXfR means(k, M), basis(static_cast<Index>(k) * c, M);
  for (int j = 0; j < k; ++j) {
    means.row(j) = models[static_cast<size_t>(j)].mean;
    basis.middleRows(static_cast<Index>(j) * c, c) = models[static_cast<size_t>(j)].basis;
  }
  out->sections.push_back(make_section("cluster", "u16", {static_cast<int>(N)}, cluster));
  out->sections.push_back(make_section("coefficients", "f16", {static_cast<int>(N), c}, to_half(coeffs.data(), coeffs.size())));
  out->sections.push_back(make_section("means", "f16", {k, static_cast<int>(M)}, to_half(means.data(), means.size())));
  out->sections.push_back(make_section("basis", "f16", {k, c, static_cast<int>(M)}, to_half(basis.data(), basis.size())));
  out->params_json = nlohmann::json{{"clusters", k}, {"components", c}, {"fit_texels", S}, {"iterations", o.lpca_iterations}}.dump();
  return true;
}

}  // namespace

// ----------------------------------------------------------------------------------- cmf
namespace cmf {

// Nearest cell of an R x R parabolic map for a unit vector with z >= 0.
int parabolic_cell(const glm::dvec3& w, int R) {
  const glm::dvec2 p = parabolic_from_direction(glm::dvec3(w.x, w.y, std::max(w.z, 0.0)));
  const int i = std::clamp(static_cast<int>((p.x * 0.5 + 0.5) * R), 0, R - 1);
  const int j = std::clamp(static_cast<int>((p.y * 0.5 + 0.5) * R), 0, R - 1);
  return j * R + i;
}

// GSHD (Kautz & McCool 1999): h = normalize(wi + wo); t' = normalize(t - (t.h) h), b' = h x t';
// d = (wi.t', wi.b', wi.h). Returns the cells of h and d.
std::pair<int, int> gshd_cells(const glm::dvec3& wi, const glm::dvec3& wo, int R) {
  const glm::dvec3 h = glm::normalize(wi + wo);
  glm::dvec3 t = glm::dvec3(1, 0, 0) - h.x * h;
  if (glm::length(t) < 1e-9) t = glm::dvec3(0, 1, 0) - h.y * h;  // h along t: take b instead
  t = glm::normalize(t);
  const glm::dvec3 b = glm::cross(h, t);
  const glm::dvec3 d(glm::dot(wi, t), glm::dot(wi, b), glm::dot(wi, h));
  return {parabolic_cell(h, R), parabolic_cell(d, R)};
}

// The direction -> sample lookup map: the nearest sampled direction for each cell's centre.
std::vector<uint8_t> direction_lookup(const std::vector<Direction>& dirs, int R) {
  std::vector<uint8_t> map(static_cast<size_t>(R) * R);
  for (int j = 0; j < R; ++j)
    for (int i = 0; i < R; ++i) {
      glm::dvec2 p((i + 0.5) / R * 2 - 1, (j + 0.5) / R * 2 - 1);
      if (glm::length(p) > 1) p = glm::normalize(p);
      const glm::dvec3 w = direction_from_parabolic(p);
      size_t best = 0;
      double bd = 1e9;
      for (size_t k = 0; k < dirs.size(); ++k) {
        const double dd = glm::length(dirs[k].vector() - w);
        if (dd < bd) bd = dd, best = k;
      }
      map[static_cast<size_t>(j) * R + i] = static_cast<uint8_t>(best);
    }
  return map;
}

constexpr int kLookupRes = 64;

}  // namespace cmf

namespace {

struct CmfLayout {
  int R = 14;
  size_t L = 0, V = 0;
  std::vector<int> hcell, dcell;  // per (light, view) pair
};

CmfLayout cmf_layout(const BtfHeader& h, int R) {
  CmfLayout lay;
  lay.R = R;
  lay.L = h.lights.size();
  lay.V = h.views.size();
  for (const auto& l : h.lights)
    for (const auto& v : h.views) {
      const auto [hc, dc] = cmf::gshd_cells(l.vector(), v.vector(), R);
      lay.hcell.push_back(hc);
      lay.dcell.push_back(dc);
    }
  return lay;
}

// Per texel: ALS rank-1 in (h, d), the regularised division, the residual's leading singular
// pair. Writes normalised shapes and returns the texel's scale.
struct TexelFactors {
  std::vector<float> H, D, U, V;  // R*R*3, R*R*3, L*3, V*3; each with maximum 1
  float scale = 0;
};

void factor_texel(const CmfLayout& lay, const float* a, bool divide_by_hd, bool refine, TexelFactors* f) {
  const int R2 = lay.R * lay.R;
  const size_t L = lay.L, V = lay.V, P = L * V;
  f->H.assign(static_cast<size_t>(R2) * 3, 0.0f);
  f->D.assign(static_cast<size_t>(R2) * 3, 0.0f);
  f->U.assign(L * 3, 0.0f);
  f->V.assign(V * 3, 0.0f);
  std::vector<double> H(static_cast<size_t>(R2)), D(static_cast<size_t>(R2)), num(static_cast<size_t>(R2)), den(static_cast<size_t>(R2));
  std::vector<double> Rm(P), u(L), v(V);
  double hmax = 0, dmax = 0, umax = 0, vmax = 0;
  std::array<std::vector<double>, 3> Hc, Dc, Uc, Vc;
  for (int c = 0; c < 3; ++c) {
    std::fill(H.begin(), H.end(), 1.0);
    std::fill(D.begin(), D.end(), 1.0);
    // Alternating least squares for A(s) ~ H(h(s)) D(d(s)). Starting positive on positive data,
    // the updates (ratios of positive sums) stay positive.
    for (int it = 0; it < 8; ++it) {
      std::fill(num.begin(), num.end(), 0.0), std::fill(den.begin(), den.end(), 0.0);
      for (size_t s = 0; s < P; ++s) {
        const double hh = H[static_cast<size_t>(lay.hcell[s])];
        num[static_cast<size_t>(lay.dcell[s])] += a[s * 3 + c] * hh, den[static_cast<size_t>(lay.dcell[s])] += hh * hh;
      }
      for (int b = 0; b < R2; ++b) D[static_cast<size_t>(b)] = den[static_cast<size_t>(b)] > 0 ? num[static_cast<size_t>(b)] / den[static_cast<size_t>(b)] : 0.0;
      std::fill(num.begin(), num.end(), 0.0), std::fill(den.begin(), den.end(), 0.0);
      for (size_t s = 0; s < P; ++s) {
        const double dd = D[static_cast<size_t>(lay.dcell[s])];
        num[static_cast<size_t>(lay.hcell[s])] += a[s * 3 + c] * dd, den[static_cast<size_t>(lay.hcell[s])] += dd * dd;
      }
      for (int b = 0; b < R2; ++b) H[static_cast<size_t>(b)] = den[static_cast<size_t>(b)] > 0 ? num[static_cast<size_t>(b)] / den[static_cast<size_t>(b)] : 0.0;
    }
    // Residual: A divided by H (or H D), regularised so that shadowed texels (H ~ 0) stay finite:
    // A G / (G^2 + eps^2), eps = 1e-3 of the largest G.
    double gmax = 0;
    for (size_t s = 0; s < P; ++s) {
      const double g = H[static_cast<size_t>(lay.hcell[s])] * (divide_by_hd ? D[static_cast<size_t>(lay.dcell[s])] : 1.0);
      gmax = std::max(gmax, g);
    }
    const double eps = 1e-3 * gmax + 1e-30;
    for (size_t s = 0; s < P; ++s) {
      const double g = H[static_cast<size_t>(lay.hcell[s])] * (divide_by_hd ? D[static_cast<size_t>(lay.dcell[s])] : 1.0);
      Rm[s] = a[s * 3 + c] * g / (g * g + eps * eps);
    }
    // Leading singular pair by power iteration (the residual is non-negative: Perron vectors).
    std::fill(v.begin(), v.end(), 1.0);
    double sigma = 0;
    for (int it = 0; it < 12; ++it) {
      double nu = 0;
      for (size_t i = 0; i < L; ++i) {
        double sum = 0;
        for (size_t j = 0; j < V; ++j) sum += Rm[i * V + j] * v[j];
        u[i] = sum, nu += sum * sum;
      }
      nu = std::sqrt(nu);
      if (nu == 0) break;
      for (auto& x : u) x /= nu;
      double nv = 0;
      for (size_t j = 0; j < V; ++j) {
        double sum = 0;
        for (size_t i = 0; i < L; ++i) sum += Rm[i * V + j] * u[i];
        v[j] = sum, nv += sum * sum;
      }
      sigma = std::sqrt(nv);
      if (sigma == 0) break;
      for (auto& x : v) x /= sigma;
    }
    Hc[c] = H, Dc[c] = D, Uc[c] = u, Vc[c] = v;
    for (auto& x : Uc[c]) x = std::abs(x) * std::sqrt(sigma);
    for (auto& x : Vc[c]) x = std::abs(x) * std::sqrt(sigma);
    // The SVD of the quotient weighs every sample alike, but the reconstruction is G U V: a
    // sample where G is small matters little, one where G is large matters much. So (choice,
    // measured against the plain SVD on 32x32 asphalt-dry: RMSE 0.0057 against 0.0093 before
    // clustering, 0.0102 against 0.0120 after clustering to 64) the factors are then
    // refined by alternating least squares on the product itself, A ~ G(h) U(wi) V(wo), H
    // included (D stays fixed when it is kept).
    if (refine) {
      std::vector<double>& Hh = Hc[c];
      std::vector<double>& U = Uc[c];
      std::vector<double>& Vv = Vc[c];
      auto G = [&](size_t s) {
        return Hh[static_cast<size_t>(lay.hcell[s])] * (divide_by_hd ? Dc[c][static_cast<size_t>(lay.dcell[s])] : 1.0);
      };
      std::vector<double> nu(L), du(L), nv(V), dv(V);
      for (int it = 0; it < 6; ++it) {
        std::fill(nu.begin(), nu.end(), 0.0), std::fill(du.begin(), du.end(), 0.0);
        for (size_t i = 0; i < L; ++i)
          for (size_t j = 0; j < V; ++j) {
            const size_t s = i * V + j;
            const double w = G(s) * Vv[j];
            nu[i] += a[s * 3 + c] * w, du[i] += w * w;
          }
        for (size_t i = 0; i < L; ++i) U[i] = du[i] > 0 ? nu[i] / du[i] : 0.0;
        std::fill(nv.begin(), nv.end(), 0.0), std::fill(dv.begin(), dv.end(), 0.0);
        for (size_t i = 0; i < L; ++i)
          for (size_t j = 0; j < V; ++j) {
            const size_t s = i * V + j;
            const double w = G(s) * U[i];
            nv[j] += a[s * 3 + c] * w, dv[j] += w * w;
          }
        for (size_t j = 0; j < V; ++j) Vv[j] = dv[j] > 0 ? nv[j] / dv[j] : 0.0;
        std::fill(num.begin(), num.end(), 0.0), std::fill(den.begin(), den.end(), 0.0);
        for (size_t i = 0; i < L; ++i)
          for (size_t j = 0; j < V; ++j) {
            const size_t s = i * V + j;
            const double w = U[i] * Vv[j] * (divide_by_hd ? Dc[c][static_cast<size_t>(lay.dcell[s])] : 1.0);
            num[static_cast<size_t>(lay.hcell[s])] += a[s * 3 + c] * w, den[static_cast<size_t>(lay.hcell[s])] += w * w;
          }
        for (int b2 = 0; b2 < R2; ++b2) {
          if (den[static_cast<size_t>(b2)] > 0) Hh[static_cast<size_t>(b2)] = num[static_cast<size_t>(b2)] / den[static_cast<size_t>(b2)];
        }
      }
      for (auto* vec : {&Hh, &U, &Vv})
        for (auto& x : *vec) x = std::max(x, 0.0);
    }
    for (double x : Hc[c]) hmax = std::max(hmax, x);
    for (double x : Dc[c]) dmax = std::max(dmax, x);
    for (double x : Uc[c]) umax = std::max(umax, x);
    for (double x : Vc[c]) vmax = std::max(vmax, x);
  }
  if (!divide_by_hd) dmax = 1;  // D is not part of the product then
  const double scale = hmax * umax * vmax * dmax;
  f->scale = static_cast<float>(scale);
  if (!(scale > 0) || !std::isfinite(scale)) {
    f->scale = 0;
    return;
  }
  for (int c = 0; c < 3; ++c) {
    for (int b = 0; b < R2; ++b) f->H[static_cast<size_t>(b) * 3 + c] = static_cast<float>(Hc[c][static_cast<size_t>(b)] / hmax);
    if (divide_by_hd)
      for (int b = 0; b < R2; ++b) f->D[static_cast<size_t>(b) * 3 + c] = static_cast<float>(Dc[c][static_cast<size_t>(b)] / dmax);
    for (size_t i = 0; i < L; ++i) f->U[i * 3 + c] = static_cast<float>(Uc[c][i] / umax);
    for (size_t j = 0; j < V; ++j) f->V[j * 3 + c] = static_cast<float>(Vc[c][j] / vmax);
  }
}

// 8-bit tables with one scale per cluster: value = byte / 255 * scale.
void quantize(const MatrixXfR& centers, std::vector<uint8_t>* bytes, std::vector<float>* scales) {
  bytes->resize(static_cast<size_t>(centers.size()));
  scales->resize(static_cast<size_t>(centers.rows()));
  for (Index r = 0; r < centers.rows(); ++r) {
    const float m = std::max(centers.row(r).maxCoeff(), 1e-30f);
    (*scales)[static_cast<size_t>(r)] = m;
    for (Index c = 0; c < centers.cols(); ++c)
      (*bytes)[static_cast<size_t>(r * centers.cols() + c)] =
          static_cast<uint8_t>(std::lround(std::clamp(centers(r, c) / m, 0.0f, 1.0f) * 255.0f));
  }
}

// k-means of non-negative factors with distances measured on x^(1/p): p = 1 is plain k-means;
// p = 2 (the Hellinger distance) lets a factor's small values count beside its peak, so a texel
// with a narrow glint is not given the shape of another glint's texel. Centres come back as
// the p-th power of the mean in that space.
KMeans cluster_factors(MatrixXfR& X, int k, int iterations, uint64_t seed, double p) {
  if (p == 1.0) return kmeans(X, k, iterations, seed);
  X = X.array().max(0.0f).pow(static_cast<float>(1.0 / p));
  KMeans km = kmeans(X, k, iterations, seed);
  km.centers = km.centers.array().max(0.0f).pow(static_cast<float>(p));
  return km;
}

bool compress_cmf(BtfReader& r, const CompressOptions& o, Compressed* out, std::string* error) {
  const BtfHeader& h = r.header();
  const size_t N = h.texel_count(), P = h.lights.size() * h.views.size();
  if (h.lights.size() > 256 || h.views.size() > 256) {
    *error = "cmf stores sample indices in 8 bits: at most 256 light and 256 view directions";
    return false;
  }
  if (!(o.cluster_power >= 1.0 && o.cluster_power <= 8.0)) {
    *error = fmt::format("cmf: cluster_power {} must be in [1, 8]", o.cluster_power);
    return false;
  }
  if (!(o.max_overshoot >= 1.0) || !std::isfinite(o.max_overshoot)) {
    *error = fmt::format("cmf: max_overshoot {} must be a finite number of at least 1", o.max_overshoot);
    return false;
  }
  const CmfLayout lay = cmf_layout(h, std::clamp(o.h_resolution, 2, 64));
  const int R2 = lay.R * lay.R;
  MatrixXfR Hs(static_cast<Index>(N), R2 * 3), Ds, Us(static_cast<Index>(N), static_cast<Index>(lay.L * 3));
  if (o.divide_by_hd) Ds.resize(static_cast<Index>(N), R2 * 3);
  // Pass 1: per-texel factors.
  if (!for_each_chunk(r, [&](size_t first, size_t n, const std::vector<float>& v) {
        tbb::parallel_for(size_t(0), n, [&](size_t t) {
          TexelFactors f;
          factor_texel(lay, &v[t * P * 3], o.divide_by_hd, o.refine_als, &f);
          const Index row = static_cast<Index>(first + t);
          Hs.row(row) = Eigen::Map<const Eigen::RowVectorXf>(f.H.data(), R2 * 3);
          if (o.divide_by_hd) Ds.row(row) = Eigen::Map<const Eigen::RowVectorXf>(f.D.data(), R2 * 3);
          Us.row(row) = Eigen::Map<const Eigen::RowVectorXf>(f.U.data(), static_cast<Index>(lay.L * 3));
        });
        if (o.progress) o.progress("cmf factor", static_cast<double>(first + n), static_cast<double>(N));
      }, error))
    return false;
  // Cluster H and U (and D).
  if (o.progress) o.progress("cmf k-means H", 0, 1);
  const KMeans kh = cluster_factors(Hs, o.clusters, o.kmeans_iterations, o.seed, o.cluster_power);
  Hs.resize(0, 0);
  KMeans kd;
  if (o.divide_by_hd) {
    kd = cluster_factors(Ds, o.clusters, o.kmeans_iterations, o.seed + 1, o.cluster_power);
    Ds.resize(0, 0);
  }
  if (o.progress) o.progress("cmf k-means U", 0, 1);
  const KMeans ku = cluster_factors(Us, o.clusters, o.kmeans_iterations, o.seed + 2, o.cluster_power);
  Us.resize(0, 0);
  // Pass 2: V refitted per texel against its clustered H (D) and U, in regularised least
  // squares, per channel c:
  //   V_j = sum_i A_ij w_ij / (sum_i w_ij^2 + lambda),  w_ij = H(h_ij) [D(d_ij)] U_i,
  //   lambda = 1e-4 max_j sum_i w_ij^2   (a view whose weights are all below 1 % of the
  //                                       best-lit view's is pulled to 0, not to num/0),
  //   then V_j <= kappa peak / W,  W = max_ijc w_ijc, peak = the texel's largest value (any
  //   channel), kappa = CompressOptions::max_overshoot.
  // The bound is what the data allow: the decoder multiplies a V cluster centre (at most 1)
  // by the texel's scale (max V) and by weights of at most W, so no decoded value can exceed
  // kappa times the texel's peak, whichever V cluster the texel gets. Without it a view the
  // clustered H and U leave dark (a wet mirror peak they cannot hold) got V = num/den of 1e10
  // and every other sample of the texel decoded 10^7 too bright through a mismatched cluster
  // (32x32 asphalt-wet, k = 256: RMSE 7925, largest value 1.0e7 for a peak of 222). Measured
  // on 32x32 UBO2003 asphalt at spp 1 against the same at spp 16 (docs/benchmarks.md), k = 256:
  // kappa 4 (the default) leaves dry as it was (RMSE 0.0079, rel_rmse 0.384) and gives the
  // lowest wet RMSE (7.01); kappa 2 is 1 % better on dry's rel_rmse (0.379) and halves wet's
  // (118 -> 71), but costs 10 % RMSE on a BTF whose every texel shares one 10^5 peak (a unit
  // test); kappa 1 holds every value at the peak. With the water's mirror in its own layer
  // (water_layer.hpp) the wet BTF keeps the coat's glints (about 10 sr^-1 against 0.01 diffuse);
  // what then held cmf at twice PCA's relative error was k-means, not the 8-bit steps (tables
  // stored as sqrt or cube root changed nothing), hence cluster_power. The maximum of V is the
  // texel's scale.
  MatrixXfR Vs(static_cast<Index>(N), static_cast<Index>(lay.V * 3));
  std::vector<float> scale(N), texel_peak(N);
  if (!for_each_chunk(r, [&](size_t first, size_t n, const std::vector<float>& v) {
        tbb::parallel_for(size_t(0), n, [&](size_t t) {
          const size_t texel = first + t;
          const auto Hc = kh.centers.row(kh.labels[texel]);
          const auto Uc = ku.centers.row(ku.labels[texel]);
          std::vector<double> num(lay.V * 3, 0.0), den(lay.V * 3, 0.0);
          const float* a = &v[t * P * 3];
          double peak = 0, wmax[3] = {0, 0, 0};
          for (size_t i = 0; i < lay.L; ++i)
            for (size_t j = 0; j < lay.V; ++j) {
              const size_t s = i * lay.V + j;
              for (int c = 0; c < 3; ++c) {
                double w = Hc(lay.hcell[s] * 3 + c) * Uc(static_cast<Index>(i * 3 + c));
                if (o.divide_by_hd) w *= kd.centers(kd.labels[texel], lay.dcell[s] * 3 + c);
                num[j * 3 + c] += a[s * 3 + c] * w;
                den[j * 3 + c] += w * w;
                wmax[c] = std::max(wmax[c], w);
                peak = std::max(peak, static_cast<double>(a[s * 3 + c]));
              }
            }
          double dmax[3] = {0, 0, 0};
          for (size_t k = 0; k < den.size(); ++k) dmax[k % 3] = std::max(dmax[k % 3], den[k]);
          // One scale serves the three channels, so the bound takes the largest weight of any.
          const double W = std::max({wmax[0], wmax[1], wmax[2]});
          double vmax = 0;
          for (size_t k = 0; k < num.size(); ++k) {
            const int c = static_cast<int>(k % 3);
            const double lambda = 1e-4 * dmax[c];
            const double fit = den[k] + lambda > 0 ? num[k] / (den[k] + lambda) : 0.0;
            num[k] = W > 0 ? std::clamp(fit, 0.0, o.max_overshoot * peak / W) : 0.0;
            vmax = std::max(vmax, num[k]);
          }
          scale[texel] = static_cast<float>(vmax);
          texel_peak[texel] = static_cast<float>(peak);
          for (size_t k = 0; k < num.size(); ++k)
            Vs(static_cast<Index>(texel), static_cast<Index>(k)) = vmax > 0 ? static_cast<float>(num[k] / vmax) : 0.0f;
        });
        if (o.progress) o.progress("cmf refit V", static_cast<double>(first + n), static_cast<double>(N));
      }, error))
    return false;
  if (o.progress) o.progress("cmf k-means V", 0, 1);
  const KMeans kv = cluster_factors(Vs, o.clusters, o.kmeans_iterations, o.seed + 3, o.cluster_power);
  const int nfac = o.divide_by_hd ? 4 : 3;
  // Cluster ids: 8 bit up to 256 clusters (the paper's case), 16 bit beyond.
  std::vector<uint16_t> index(N * static_cast<size_t>(nfac));
  for (size_t t = 0; t < N; ++t) {
    index[t * nfac + 0] = static_cast<uint16_t>(kh.labels[t]);
    index[t * nfac + 1] = static_cast<uint16_t>(ku.labels[t]);
    index[t * nfac + 2] = static_cast<uint16_t>(kv.labels[t]);
    if (o.divide_by_hd) index[t * nfac + 3] = static_cast<uint16_t>(kd.labels[t]);
  }
  std::vector<uint8_t> hb, ub, vb, db;
  std::vector<float> hsc, usc, vsc, dsc;
  quantize(kh.centers, &hb, &hsc);
  quantize(ku.centers, &ub, &usc);
  quantize(kv.centers, &vb, &vsc);
  if (o.divide_by_hd) quantize(kd.centers, &db, &dsc);
  // The bound once more, on what the decoder multiplies: the 8-bit tables. A V centre is at
  // most 1 and the refit kept scale * W within kappa * peak, but the tables round each value to
  // a step of its row's maximum, which for a value well below that maximum is a few per cent up
  // (16x16 wet asphalt, k = 64, clusters measured on factor^(1/3): 1.13 times the peak for
  // kappa 1.1). So each texel's largest decoded value is measured through its own tables, and
  // its scale lowered where it passes kappa times its peak.
  std::atomic<size_t> rescaled{0};
  const int R2q = lay.R * lay.R;
  tbb::parallel_for(size_t(0), N, [&](size_t t) {
    if (!(scale[t] > 0)) return;
    const size_t ih = static_cast<size_t>(kh.labels[t]), iu = static_cast<size_t>(ku.labels[t]), iv = static_cast<size_t>(kv.labels[t]);
    const uint8_t* Hq = &hb[ih * R2q * 3];
    const uint8_t* Uq = &ub[iu * lay.L * 3];
    const uint8_t* Vq = &vb[iv * lay.V * 3];
    double k3 = static_cast<double>(hsc[ih]) * usc[iu] * vsc[iv] / (255.0 * 255.0 * 255.0);
    const uint8_t* Dq = nullptr;
    if (o.divide_by_hd) {
      const size_t id = static_cast<size_t>(kd.labels[t]);
      Dq = &db[id * R2q * 3];
      k3 *= dsc[id] / 255.0;
    }
    double top = 0;
    for (size_t i = 0; i < lay.L; ++i)
      for (size_t j = 0; j < lay.V; ++j) {
        const size_t sp = i * lay.V + j;
        for (int c = 0; c < 3; ++c) {
          double w = static_cast<double>(Hq[lay.hcell[sp] * 3 + c]) * Uq[i * 3 + c] * Vq[j * 3 + c];
          if (Dq) w *= Dq[lay.dcell[sp] * 3 + c];
          top = std::max(top, w);
        }
      }
    top *= k3;
    const double limit = o.max_overshoot * texel_peak[t];
    if (top * scale[t] > limit) {
      scale[t] = static_cast<float>(limit / top);
      ++rescaled;
    }
  });
  // Per-texel scale: 16-bit log between the smallest and largest positive scale; 0 = black.
  float lo = std::numeric_limits<float>::infinity(), hi = 0;
  for (float s : scale)
    if (s > 0) lo = std::min(lo, s), hi = std::max(hi, s);
  if (!(hi > 0)) lo = hi = 1;
  const double llo = std::log(static_cast<double>(lo)), lhi = std::max(std::log(static_cast<double>(hi)), llo + 1e-6);
  std::vector<uint16_t> scale16(N);
  for (size_t t = 0; t < N; ++t)
    scale16[t] = scale[t] > 0 ? static_cast<uint16_t>(1 + std::lround((std::log(scale[t]) - llo) / (lhi - llo) * 65534.0)) : 0;
  const int k = static_cast<int>(kh.centers.rows());
  if (o.clusters <= 256) {
    std::vector<uint8_t> index8(index.begin(), index.end());
    out->sections.push_back(make_section("index", "u8", {h.height, h.width, nfac}, index8));
  } else {
    out->sections.push_back(make_section("index", "u16", {h.height, h.width, nfac}, index));
  }
  out->sections.push_back(make_section("scale", "u16", {h.height, h.width}, scale16));
  out->sections.push_back(make_section("h_maps", "u8", {k, lay.R, lay.R, 3}, hb));
  out->sections.push_back(make_section("h_scales", "f32", {k}, hsc));
  out->sections.push_back(make_section("u_tables", "u8", {static_cast<int>(ku.centers.rows()), static_cast<int>(lay.L), 3}, ub));
  out->sections.push_back(make_section("u_scales", "f32", {static_cast<int>(ku.centers.rows())}, usc));
  out->sections.push_back(make_section("v_tables", "u8", {static_cast<int>(kv.centers.rows()), static_cast<int>(lay.V), 3}, vb));
  out->sections.push_back(make_section("v_scales", "f32", {static_cast<int>(kv.centers.rows())}, vsc));
  if (o.divide_by_hd) {
    out->sections.push_back(make_section("d_maps", "u8", {static_cast<int>(kd.centers.rows()), lay.R, lay.R, 3}, db));
    out->sections.push_back(make_section("d_scales", "f32", {static_cast<int>(kd.centers.rows())}, dsc));
  }
  out->sections.push_back(make_section("light_lookup", "u8", {cmf::kLookupRes, cmf::kLookupRes}, cmf::direction_lookup(h.lights, cmf::kLookupRes)));
  out->sections.push_back(make_section("view_lookup", "u8", {cmf::kLookupRes, cmf::kLookupRes}, cmf::direction_lookup(h.views, cmf::kLookupRes)));
  out->params_json = nlohmann::json{{"clusters", o.clusters}, {"clusters_used", {kh.used, ku.used, kv.used}},
                                    {"h_resolution", lay.R}, {"max_overshoot", o.max_overshoot}, {"divide", o.divide_by_hd ? "h*d" : "h"},
                                    {"residual_fit", o.refine_als ? "svd+als" : "svd"},
                                    {"scale_log_range", {llo, lhi}}, {"kmeans_iterations", o.kmeans_iterations}, {"cluster_power", o.cluster_power},
                                    {"overshoot_rescaled_texels", rescaled.load()}}
                         .dump();
  return true;
}

}  // namespace

const char* method_name(Method m) {
  switch (m) {
    case Method::kCmf: return "cmf";
    case Method::kPca: return "pca";
    case Method::kLpca: return "lpca";
  }
  return "?";
}

const Compressed::Section* Compressed::section(const std::string& name) const {
  for (const auto& s : sections)
    if (s.name == name) return &s;
  return nullptr;
}

uint64_t btfc_payload_bytes(const Compressed& c) {
  uint64_t b = 0;
  for (const auto& s : c.sections) b += s.bytes.size();
  return b;
}

static bool compress_into(const std::string& in_path, const CompressOptions& o, Compressed* out, std::string* error) {
  const auto t0 = Clock::now();
  auto opened = BtfReader::open(in_path);
  if (!opened) {
    *error = opened.message();
    return false;
  }
  auto& r = *opened;
  out->method = o.method;
  out->width = r->header().width;
  out->height = r->header().height;
  out->lights = r->header().lights;
  out->views = r->header().views;
  out->sections.clear();
  bool ok = false;
  switch (o.method) {
    case Method::kPca: ok = compress_pca(*r, o, out, error); break;
    case Method::kLpca: ok = compress_lpca(*r, o, out, error); break;
    case Method::kCmf: ok = compress_cmf(*r, o, out, error); break;
  }
  if (!ok) return false;
  auto params = nlohmann::json::parse(out->params_json);
  if (o.water_rank_given && !r->water_layer()) {
    *error = fmt::format("{} has no water layer: --water-rank applies to BTFs that btf synth wrote with one", in_path);
    return false;
  }
  if (const WaterLayer* w = r->water_layer()) {
    auto cw = compress_water(*w, o.water_rank);
    if (!cw) {
      *error = fmt::format("{}: {}", in_path, cw.message());
      return false;
    }
    const int R = cw->rank, V = static_cast<int>(cw->views), N = static_cast<int>(cw->texels);
    out->sections.push_back(make_section("water_mean", "f32", {V}, cw->mean));
    if (R > 0) {
      out->sections.push_back(make_section("water_basis", "f32", {R, V}, cw->basis));
      out->sections.push_back(make_section("water_coef_range", "f32", {R, 2}, cw->coef_range));
      out->sections.push_back(make_section("water_coef", "u8", {N, R}, cw->coef));
    }
    params["water"] = {{"ior", w->params.ior},
                       {"level_m", w->params.level_m},
                       {"source_half_angle_deg", w->params.source_half_angle_deg},
                       {"rank", R},
                       {"bytes", cw->bytes()},
                       {"visibility_rmse_vs_source", water_rmse(*cw, *w)}};
  }
  params["compress_seconds"] = std::chrono::duration<double>(Clock::now() - t0).count();
  params["peak_memory_mb"] = support::peak_rss_mb();
  params["source"] = in_path;
  // How the source was made (btf synth's material, tile size, spp...): a renderer takes the
  // tile's physical size from here when its scene does not give one.
  try {
    params["source_provenance"] = nlohmann::json::parse(r->header().provenance_json.empty() ? "{}" : r->header().provenance_json);
  } catch (const nlohmann::json::exception&) {
    params["source_provenance"] = nlohmann::json::object();
  }
  out->params_json = params.dump();
  return true;
}

Result<Compressed> compress(const std::string& in_path, const CompressOptions& options) {
  std::string e;
  Compressed out;
  if (!compress_into(in_path, options, &out, &e)) return make_error(e);
  return out;
}

}  // namespace roadlux::btf
