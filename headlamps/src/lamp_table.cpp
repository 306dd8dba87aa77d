#include "roadlux/headlamps/lamp_table.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

namespace roadlux::headlamps {

namespace {

std::vector<float> sample(const Photometry& p, const AngularGrid& g) {
  std::vector<float> out(static_cast<size_t>(g.nh) * g.nv);
  for (int j = 0; j < g.nv; ++j)
    for (int i = 0; i < g.nh; ++i) {
      // Node angles as h0 + i * step (the shader's formula), not by accumulation.
      const double h = g.h0_deg + i * g.step_h_deg, v = g.v0_deg + j * g.step_v_deg;
      out[static_cast<size_t>(j) * g.nh + i] = static_cast<float>(p.intensity(direction_from_angles(PhotometricType::kA, h, v)));
    }
  return out;
}

bool inside(const AngularGrid& g, double h, double v) {
  return h >= g.h0_deg && h <= g.h1_deg() && v >= g.v0_deg && v <= g.v1_deg();
}

// Bilinear on the grid, in float as the shader computes it.
double bilinear(const std::vector<float>& cd, const AngularGrid& g, double h_deg, double v_deg) {
  const float u = std::clamp(static_cast<float>((h_deg - g.h0_deg) / g.step_h_deg), 0.0f, float(g.nh - 1));
  const float w = std::clamp(static_cast<float>((v_deg - g.v0_deg) / g.step_v_deg), 0.0f, float(g.nv - 1));
  const int i = std::min(static_cast<int>(u), g.nh - 2), j = std::min(static_cast<int>(w), g.nv - 2);
  const float fu = u - float(i), fw = w - float(j);
  auto at = [&](int a, int b) { return cd[static_cast<size_t>(b) * g.nh + a]; };
  const float bottom = at(i, j) + (at(i + 1, j) - at(i, j)) * fu;
  const float top = at(i, j + 1) + (at(i + 1, j + 1) - at(i, j + 1)) * fu;
  return bottom + (top - bottom) * fw;
}

TextureError region_error(const Photometry& p, const LampTable& t, const AngularGrid& g, const AngularGrid* hole,
                          int samples, std::mt19937& rng) {
  std::uniform_real_distribution<double> uh(g.h0_deg, g.h1_deg()), uv(g.v0_deg, g.v1_deg());
  const double max_cd = summarize(p).max_cd;
  TextureError e;
  double sq = 0;
  while (e.samples < samples) {
    const double h = uh(rng), v = uv(rng);
    if (hole && inside(*hole, h, v)) continue;
    const double exact = p.intensity(direction_from_angles(PhotometricType::kA, h, v));
    const double err = std::abs(t.lookup(h, v) - exact);
    e.max_abs_cd = std::max(e.max_abs_cd, err);
    sq += err * err;
    if (exact > 0.01 * max_cd) e.max_relative_above_1pct = std::max(e.max_relative_above_1pct, err / exact);
    ++e.samples;
  }
  e.rms_cd = e.samples ? std::sqrt(sq / e.samples) : 0;
  return e;
}

}  // namespace

double LampTable::lookup(double h_deg, double v_deg) const {
  if (inside(kLampTableCore, h_deg, v_deg)) return bilinear(core, kLampTableCore, h_deg, v_deg);
  if (inside(kLampTablePeriphery, h_deg, v_deg)) return bilinear(periphery, kLampTablePeriphery, h_deg, v_deg);
  return 0.0;
}

double LampTable::lookup(const glm::dvec3& d) const {
  if (d.x < 0.0) return 0.0;
  const auto [h, v] = angles_from_direction(PhotometricType::kA, d);
  return lookup(h, v);
}

LampTable sample_lamp_table(const Photometry& p) {
  return {sample(p, kLampTableCore), sample(p, kLampTablePeriphery)};
}

LampTableError lamp_table_error(const Photometry& p, const LampTable& t, int samples, unsigned seed) {
  std::mt19937 rng(seed);
  LampTableError e;
  e.core = region_error(p, t, kLampTableCore, nullptr, samples, rng);
  e.periphery = region_error(p, t, kLampTablePeriphery, &kLampTableCore, samples, rng);
  // Behind the lamp: midpoint rule on 0.5 deg cells of Type A angles, dOmega = cos H dH dV.
  constexpr double kStep = 0.5, kRad = std::numbers::pi / 180.0;
  double flux = 0;
  for (double h = -90 + 0.5 * kStep; h < 90; h += kStep)
    for (double v = 90 + 0.5 * kStep; v < 270; v += kStep)
      flux += p.intensity(direction_from_angles(PhotometricType::kA, h, v > 180 ? v - 360 : v)) * std::cos(h * kRad);
  e.flux_outside_lm = flux * kStep * kStep * kRad * kRad;
  return e;
}

}  // namespace roadlux::headlamps
