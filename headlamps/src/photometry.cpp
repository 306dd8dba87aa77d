#include "roadlux/headlamps/photometry.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include <glm/geometric.hpp>

namespace roadlux::headlamps {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// Index i with a[i] <= x <= a[i+1] and the weight of a[i+1]; nullopt outside [a.front(), a.back()].
struct Bracket {
  size_t i;
  double t;
};
std::optional<Bracket> bracket(const std::vector<double>& a, double x) {
  constexpr double kTol = 1e-9;
  if (a.size() == 1) {
    if (std::abs(x - a[0]) <= kTol) return Bracket{0, 0.0};
    return std::nullopt;
  }
  if (x < a.front() - kTol || x > a.back() + kTol) return std::nullopt;
  x = std::clamp(x, a.front(), a.back());
  size_t i = static_cast<size_t>(std::upper_bound(a.begin(), a.end(), x) - a.begin());
  i = std::clamp<size_t>(i, 1, a.size() - 1) - 1;
  const double span = a[i + 1] - a[i];
  return Bracket{i, span > 0 ? (x - a[i]) / span : 0.0};
}

double wrap360(double d) {
  d = std::fmod(d, 360.0);
  return d < 0 ? d + 360.0 : d;
}

// Maps a horizontal angle of the full domain into the stored range by the file's symmetry.
double fold_horizontal(const Photometry& p, double h) {
  if (p.type == PhotometricType::kC) {
    h = wrap360(h);
    switch (p.symmetry) {
      case HorizontalSymmetry::kRotational: return p.horizontal_deg.front();
      case HorizontalSymmetry::kBilateral: return h > 180.0 ? 360.0 - h : h;
      case HorizontalSymmetry::kBilateral90:
        if (h < 90.0) return 180.0 - h;
        if (h > 270.0) return 540.0 - h;
        return h;
      case HorizontalSymmetry::kQuadrant:
        if (h > 180.0) h = 360.0 - h;
        return h > 90.0 ? 180.0 - h : h;
      case HorizontalSymmetry::kNone: return h;
    }
  }
  if (p.symmetry == HorizontalSymmetry::kBilateral) return std::abs(h);
  if (p.symmetry == HorizontalSymmetry::kRotational) return p.horizontal_deg.front();
  return h;
}

// The domain of each type's angles and the solid-angle Jacobian.
struct Domain {
  double h0, h1, v0, v1;
};
Domain domain_of(PhotometricType t) {
  switch (t) {
    case PhotometricType::kC: return {0, 360, 0, 180};
    case PhotometricType::kB: return {-180, 180, -90, 90};
    case PhotometricType::kA: return {-90, 90, -180, 180};
  }
  return {0, 360, 0, 180};
}
double jacobian(PhotometricType t, double h_deg, double v_deg) {
  switch (t) {
    case PhotometricType::kC: return std::sin(v_deg * kDeg);
    case PhotometricType::kB: return std::cos(v_deg * kDeg);
    case PhotometricType::kA: return std::cos(h_deg * kDeg);
  }
  return 0;
}

// Sorted, unique breakpoints inside [lo, hi], with cells split to at most max_step.
std::vector<double> breakpoints(std::vector<double> pts, double lo, double hi, double max_step) {
  pts.push_back(lo);
  pts.push_back(hi);
  std::vector<double> in;
  for (double x : pts)
    if (x >= lo - 1e-9 && x <= hi + 1e-9) in.push_back(std::clamp(x, lo, hi));
  std::sort(in.begin(), in.end());
  in.erase(std::unique(in.begin(), in.end(), [](double a, double b) { return b - a < 1e-9; }), in.end());
  std::vector<double> out;
  for (size_t i = 0; i + 1 < in.size(); ++i) {
    const int n = std::max(1, static_cast<int>(std::ceil((in[i + 1] - in[i]) / max_step)));
    for (int k = 0; k < n; ++k) out.push_back(in[i] + (in[i + 1] - in[i]) * k / n);
  }
  out.push_back(in.back());
  return out;
}

}  // namespace

std::optional<double> Photometry::file_lumens() const {
  if (lumens_per_lamp < 0) return std::nullopt;
  return num_lamps * lumens_per_lamp;
}

double Photometry::intensity_at_angles(double h, double v) const {
  if (candela.empty()) return 0.0;
  double hf = fold_horizontal(*this, h);
  if (vertical_mirror) v = std::abs(v);
  const auto vb = bracket(vertical_deg, v);
  if (!vb) return 0.0;
  auto column = [&](size_t hi) {
    const double a = at(hi, vb->i);
    return vb->t == 0.0 ? a : a + (at(hi, vb->i + 1) - a) * vb->t;
  };
  if (nh() == 1) return column(0);
  auto hb = bracket(horizontal_deg, hf);
  if (!hb) {
    // Type C stored over [0, last < 360] without symmetry: the gap to 360 closes on plane 0.
    if (type == PhotometricType::kC && symmetry == HorizontalSymmetry::kNone && horizontal_deg.front() == 0.0 &&
        hf > horizontal_deg.back()) {
      const double t = (hf - horizontal_deg.back()) / (360.0 - horizontal_deg.back());
      const double a = column(nh() - 1);
      return a + (column(0) - a) * t;
    }
    return 0.0;
  }
  const double a = column(hb->i);
  return hb->t == 0.0 ? a : a + (column(hb->i + 1) - a) * hb->t;
}

std::pair<double, double> angles_from_direction(PhotometricType type, const glm::dvec3& dir) {
  const glm::dvec3 d = glm::normalize(dir);
  switch (type) {
    case PhotometricType::kA:
      return {std::asin(std::clamp(-d.y, -1.0, 1.0)) / kDeg, std::atan2(d.z, d.x) / kDeg};
    case PhotometricType::kB:
      return {std::atan2(-d.y, d.x) / kDeg, std::asin(std::clamp(d.z, -1.0, 1.0)) / kDeg};
    case PhotometricType::kC:
      return {wrap360(std::atan2(d.y, d.x) / kDeg), std::acos(std::clamp(-d.z, -1.0, 1.0)) / kDeg};
  }
  return {0, 0};
}

glm::dvec3 direction_from_angles(PhotometricType type, double h_deg, double v_deg) {
  const double h = h_deg * kDeg, v = v_deg * kDeg;
  switch (type) {
    case PhotometricType::kA: return {std::cos(h) * std::cos(v), -std::sin(h), std::cos(h) * std::sin(v)};
    case PhotometricType::kB: return {std::cos(v) * std::cos(h), -std::cos(v) * std::sin(h), std::sin(v)};
    case PhotometricType::kC: return {std::sin(v) * std::cos(h), std::sin(v) * std::sin(h), -std::cos(v)};
  }
  return {1, 0, 0};
}

double Photometry::intensity(const glm::dvec3& direction_lamp) const {
  const auto [h, v] = angles_from_direction(type, direction_lamp);
  return intensity_at_angles(h, v);
}

double luminous_flux_lm(const Photometry& p) {
  const Domain dom = domain_of(p.type);
  // Horizontal breakpoints: the stored angles and their images under the symmetry.
  std::vector<double> hs;
  for (double h : p.horizontal_deg) {
    hs.push_back(h);
    if (p.type == PhotometricType::kC) {
      hs.insert(hs.end(), {360.0 - h, 180.0 - h, 180.0 + h, wrap360(540.0 - h)});
    } else {
      hs.push_back(-h);
    }
  }
  std::vector<double> vs;
  for (double v : p.vertical_deg) {
    vs.push_back(v);
    if (p.vertical_mirror) vs.push_back(-v);
  }
  const auto hb = breakpoints(hs, dom.h0, dom.h1, 5.0);
  const auto vb = breakpoints(vs, dom.v0, dom.v1, 5.0);
  // 3-point Gauss-Legendre on [-1, 1].
  constexpr double x3[3] = {-0.7745966692414834, 0.0, 0.7745966692414834};
  constexpr double w3[3] = {5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0};
  double sum = 0;
  for (size_t i = 0; i + 1 < hb.size(); ++i) {
    const double hm = 0.5 * (hb[i] + hb[i + 1]), hr = 0.5 * (hb[i + 1] - hb[i]);
    for (size_t j = 0; j + 1 < vb.size(); ++j) {
      const double vm = 0.5 * (vb[j] + vb[j + 1]), vr = 0.5 * (vb[j + 1] - vb[j]);
      double cell = 0;
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) {
          const double h = hm + hr * x3[a], v = vm + vr * x3[b];
          cell += w3[a] * w3[b] * p.intensity_at_angles(h, v) * jacobian(p.type, h, v);
        }
      sum += cell * hr * vr;
    }
  }
  return sum * kDeg * kDeg;  // dH dV in radians
}

PhotometrySummary summarize(const Photometry& p) {
  PhotometrySummary s;
  s.flux_lm = luminous_flux_lm(p);
  for (size_t h = 0; h < p.nh(); ++h)
    for (size_t v = 0; v < p.nv(); ++v)
      if (p.at(h, v) > s.max_cd) {
        s.max_cd = p.at(h, v);
        s.max_horizontal_deg = p.horizontal_deg[h];
        s.max_vertical_deg = p.vertical_deg[v];
      }
  s.max_direction = direction_from_angles(p.type, s.max_horizontal_deg, s.max_vertical_deg);
  if (s.max_cd <= 0) return s;
  const Domain dom = domain_of(p.type);
  // Walks from the maximum along one angle until the intensity drops below frac * max.
  auto width = [&](bool horizontal, double frac) {
    double ext[2] = {0, 0};
    for (int dir = 0; dir < 2; ++dir) {
      const double sign = dir ? 1.0 : -1.0;
      double x = 0;
      const double lim = horizontal ? (dom.h1 - dom.h0) : (dom.v1 - dom.v0);
      for (; x < lim; x += 0.01) {
        const double h = s.max_horizontal_deg + (horizontal ? sign * x : 0.0);
        const double v = s.max_vertical_deg + (horizontal ? 0.0 : sign * x);
        if (p.intensity_at_angles(h, v) < frac * s.max_cd) break;
      }
      ext[dir] = x;
    }
    return ext[0] + ext[1];
  };
  s.spread50_horizontal_deg = width(true, 0.5);
  s.spread50_vertical_deg = width(false, 0.5);
  s.spread10_horizontal_deg = width(true, 0.1);
  s.spread10_vertical_deg = width(false, 0.1);
  return s;
}

double IntensityTexture::lookup(double h_deg, double v_deg) const {
  if (width < 2 || height < 2) return 0;
  const double u = (h_deg + half_h_deg) / (2 * half_h_deg) * (width - 1);
  const double w = (v_deg + half_v_deg) / (2 * half_v_deg) * (height - 1);
  if (u < 0 || w < 0 || u > width - 1 || w > height - 1) return 0;
  const int i = std::min(static_cast<int>(u), width - 2), j = std::min(static_cast<int>(w), height - 2);
  const double tu = u - i, tw = w - j;
  auto c = [&](int x, int y) { return static_cast<double>(cd[static_cast<size_t>(y) * width + x]); };
  return (c(i, j) * (1 - tu) + c(i + 1, j) * tu) * (1 - tw) + (c(i, j + 1) * (1 - tu) + c(i + 1, j + 1) * tu) * tw;
}

IntensityTexture sample_intensity_texture(const Photometry& p, int width, int height, double half_h, double half_v) {
  IntensityTexture t;
  t.width = std::max(width, 2);
  t.height = std::max(height, 2);
  t.half_h_deg = half_h;
  t.half_v_deg = half_v;
  t.cd.resize(static_cast<size_t>(t.width) * t.height);
  for (int j = 0; j < t.height; ++j)
    for (int i = 0; i < t.width; ++i) {
      const double h = -half_h + 2 * half_h * i / (t.width - 1), v = -half_v + 2 * half_v * j / (t.height - 1);
      t.cd[static_cast<size_t>(j) * t.width + i] =
          static_cast<float>(p.intensity(direction_from_angles(PhotometricType::kA, h, v)));
    }
  return t;
}

TextureError texture_error(const Photometry& p, const IntensityTexture& t, int samples, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uh(-t.half_h_deg, t.half_h_deg), uv(-t.half_v_deg, t.half_v_deg);
  const double max_cd = summarize(p).max_cd;
  TextureError e;
  double sq = 0;
  for (int k = 0; k < samples; ++k) {
    const double h = uh(rng), v = uv(rng);
    const double exact = p.intensity(direction_from_angles(PhotometricType::kA, h, v));
    const double err = std::abs(t.lookup(h, v) - exact);
    e.max_abs_cd = std::max(e.max_abs_cd, err);
    sq += err * err;
    if (exact > 0.01 * max_cd) e.max_relative_above_1pct = std::max(e.max_relative_above_1pct, err / exact);
  }
  e.samples = samples;
  e.rms_cd = samples ? std::sqrt(sq / samples) : 0;
  return e;
}

}  // namespace roadlux::headlamps
