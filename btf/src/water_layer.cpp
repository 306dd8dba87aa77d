#include "roadlux/btf/water_layer.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <Eigen/Dense>
#include <fmt/format.h>
#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "roadlux/btf/synth.hpp"

namespace roadlux::btf {
namespace {

constexpr double kPi = std::numbers::pi;

// GGX (Trowbridge-Reitz) normal distribution, h in the surface frame.
double ggx_d(double cos_h, double a2) {
  const double c2 = cos_h * cos_h;
  const double den = c2 * (a2 - 1) + 1;
  return a2 / (kPi * den * den);
}
// Smith's Lambda for GGX.
double ggx_lambda(double cos_t, double a2) {
  const double c2 = std::max(cos_t * cos_t, 1e-12);
  return 0.5 * (-1 + std::sqrt(1 + a2 * (1 - c2) / c2));
}

// f cos(theta_i) of the rough water surface for a point source: F D G2 / (4 cos theta_o).
double rough_point(const glm::dvec3& wi, const glm::dvec3& wo, double ior, double alpha) {
  if (wi.z <= 0 || wo.z <= 0) return 0;
  const glm::dvec3 h = glm::normalize(wi + wo);
  const double a2 = alpha * alpha;
  const double g2 = 1.0 / (1.0 + ggx_lambda(wi.z, a2) + ggx_lambda(wo.z, a2));  // height-correlated
  return fresnel_dielectric(glm::dot(wi, h), ior) * ggx_d(h.z, a2) * g2 / (4 * wo.z);
}

}  // namespace

double water_lobe(const glm::dvec3& wi, const glm::dvec3& wo, const WaterLobe& p) {
  if (wi.z <= 0 || wo.z <= 0) return 0;
  // A source at most a hemisphere; a NaN one is a point.
  const double delta = p.source_half_angle_rad > 0 ? std::min(p.source_half_angle_rad, std::numbers::pi / 2) : 0.0;
  const double cos_delta = std::cos(delta);
  const double omega = 2 * kPi * (1 - cos_delta);
  // Rings across the source's disc that resolve the lobe: about four a lobe width (alpha rad).
  // Where that needs more than 48 the lobe is much narrower than the source, and the mirror's
  // answer (F / Omega inside the cone) is the disc average to within the lobe's width at its rim.
  // Compared as doubles before any cast: a NaN or huge roughness or source cannot become an int.
  // Roughness beyond 10 (facets all but random) is held at 10, where GGX is still finite.
  const bool rough = p.alpha >= kMirrorAlpha && std::isfinite(p.alpha);
  const double alpha = rough ? std::min(p.alpha, 10.0) : 0.0;
  const double ring_count = rough ? std::ceil(4 * delta / alpha) : 0.0;
  if (!rough || !(ring_count <= 48)) {
    if (delta <= 0) return 0;  // a Dirac: no direction pair sees it
    const glm::dvec3 r(-wo.x, -wo.y, wo.z);
    return glm::dot(r, wi) >= cos_delta ? fresnel_dielectric(wo.z, p.ior) / omega : 0.0;
  }
  const int rings = static_cast<int>(ring_count);
  if (delta <= 0 || rings <= 1) return rough_point(wi, wo, p.ior, alpha);
  // The disc average: rings of equal solid angle (equal steps of 1 - cos), points on each ring
  // about as far apart as the rings, every point weighted by its share of the solid angle.
  const glm::dvec3 t = glm::normalize(std::abs(wi.z) < 0.9 ? glm::cross(wi, glm::dvec3(0, 0, 1)) : glm::cross(wi, glm::dvec3(1, 0, 0)));
  const glm::dvec3 b = glm::cross(wi, t);
  double sum = 0;
  for (int k = 0; k < rings; ++k) {
    const double u = (k + 0.5) / rings;
    const double cos_g = 1 - u * (1 - cos_delta), sin_g = std::sqrt(std::max(0.0, 1 - cos_g * cos_g));
    const int m = std::max(8, static_cast<int>(std::ceil(2 * kPi * std::sqrt(u) * rings)));
    double ring = 0;
    for (int q = 0; q < m; ++q) {
      const double psi = 2 * kPi * (q + 0.5 * (k % 2)) / m;
      const glm::dvec3 w = cos_g * wi + sin_g * (std::cos(psi) * t + std::sin(psi) * b);
      ring += rough_point(w, wo, p.ior, alpha);
    }
    sum += ring / m;
  }
  return sum / rings;
}

double water_lobe_closed_form(const glm::dvec3& wi, const glm::dvec3& wo, const WaterLobe& p) {
  if (wi.z <= 0 || wo.z <= 0) return 0;
  const double delta = p.source_half_angle_rad > 0 ? std::min(p.source_half_angle_rad, std::numbers::pi / 2) : 0.0;
  const double alpha = p.alpha > 0 && std::isfinite(p.alpha) ? std::min(p.alpha, 10.0) : 0.0;  // as water_lobe
  const double a2 = alpha * alpha + delta * delta / (4 * wo.z);
  if (a2 < kMirrorAlpha * kMirrorAlpha) return 0;  // a mirror and a point: a Dirac
  return rough_point(wi, wo, p.ior, std::sqrt(a2));
}

WaterLayerParams water_params_from_json(const nlohmann::json& j, const std::string& prefix) {
  auto number = [&](const char* key, double lo, double hi) {
    const auto& v = j.at(key);
    if (!v.is_number() || !(v.get<double>() >= lo && v.get<double>() <= hi))
      throw std::runtime_error(fmt::format("{}{}: expected a number in [{}, {}], got {}", prefix, key, lo, hi, v.dump()));
    return v.get<double>();
  };
  WaterLayerParams p;
  p.ior = number("ior", 1.0, 3.0);
  p.level_m = number("level_m", -1e3, 1e3);
  p.source_half_angle_deg = number("source_half_angle_deg", 1e-6, 90.0);
  return p;
}

double water_alpha(double rain_mm_per_h, double film_mm) {
  constexpr double kCalm = 0.005, kRain = 1e-3, kDamp = 0.5;
  // A NaN or negative input is no rain, no film.
  const double r = rain_mm_per_h > 0 && std::isfinite(rain_mm_per_h) ? rain_mm_per_h : 0.0;
  const double d = film_mm > 0 && std::isfinite(film_mm) ? film_mm : 0.0;
  return std::sqrt(kCalm * kCalm + kRain * r * d / (d + kDamp));
}

float CompressedWater::visibility(size_t texel, size_t view) const {
  float w = mean[view];
  for (int r = 0; r < rank; ++r)
    w += (coef_range[2 * r] + coef_range[2 * r + 1] * coef[texel * rank + r]) * basis[static_cast<size_t>(r) * views + view];
  return std::clamp(w, 0.0f, 1.0f);
}

Result<CompressedWater> compress_water(const WaterLayer& w, int rank) {
  if (w.texels == 0 || w.views == 0 || w.visibility.size() != w.texels * w.views)
    return make_error("compress_water: an empty or inconsistent water layer");
  if (rank < 0 || rank > kMaxWaterRank || static_cast<size_t>(rank) > w.views)
    return make_error(fmt::format("water rank {}: expected 0..{} (at most the {} views)", rank, kMaxWaterRank, w.views));
  CompressedWater c;
  c.params = w.params;
  c.texels = w.texels, c.views = w.views, c.rank = rank;
  const Eigen::Index N = static_cast<Eigen::Index>(w.texels), V = static_cast<Eigen::Index>(w.views);
  Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> X(w.visibility.data(), N, V);
  const Eigen::RowVectorXd mu = X.cast<double>().colwise().mean();
  c.mean.assign(mu.data(), mu.data() + V);
  if (rank == 0) return c;
  // Principal directions of the centred view vectors: eigenvectors of the V x V covariance.
  const Eigen::MatrixXd Xc = X.cast<double>().rowwise() - mu;
  const Eigen::MatrixXd C = (Xc.transpose() * Xc) / static_cast<double>(N);
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(C);
  const Eigen::MatrixXd B = es.eigenvectors().rightCols(rank).rowwise().reverse();  // V x rank, largest first
  const Eigen::MatrixXd coef = Xc * B;                                             // N x rank
  c.basis.resize(static_cast<size_t>(rank) * V);
  for (int r = 0; r < rank; ++r)
    for (Eigen::Index v = 0; v < V; ++v) c.basis[static_cast<size_t>(r) * V + v] = static_cast<float>(B(v, r));
  c.coef_range.resize(2 * static_cast<size_t>(rank));
  c.coef.resize(w.texels * rank);
  for (int r = 0; r < rank; ++r) {
    const double lo = coef.col(r).minCoeff(), hi = coef.col(r).maxCoeff();
    const double step = hi > lo ? (hi - lo) / 255.0 : 1.0;
    c.coef_range[2 * r] = static_cast<float>(lo);
    c.coef_range[2 * r + 1] = static_cast<float>(step);
    for (Eigen::Index t = 0; t < N; ++t)
      c.coef[static_cast<size_t>(t) * rank + r] = static_cast<uint8_t>(std::clamp(std::lround((coef(t, r) - lo) / step), 0L, 255L));
  }
  return c;
}

double water_rmse(const CompressedWater& c, const WaterLayer& target) {
  if (target.texels != c.texels || target.views != c.views) return -1;
  double se = 0;
  for (size_t t = 0; t < c.texels; ++t)
    for (size_t v = 0; v < c.views; ++v) {
      const double d = c.visibility(t, v) - target.at(t, v);
      se += d * d;
    }
  return std::sqrt(se / std::max<double>(1.0, static_cast<double>(c.texels * c.views)));
}

}  // namespace roadlux::btf
