#include "roadlux/visual_server/airlight.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>

namespace roadlux::visual_server {

namespace {

constexpr double kPi = std::numbers::pi;

// 16-point Gauss-Legendre nodes and weights on [-1, 1] (positive half).
constexpr std::array<double, 8> kX = {0.0950125098376374, 0.2816035507792589, 0.4580167776572274, 0.6178762444026438,
                                      0.7554044083550030, 0.8656312023878318, 0.9445750230732326, 0.9894009349916499};
constexpr std::array<double, 8> kW = {0.1894506104550685, 0.1826034150449236, 0.1691565193950025, 0.1495959888165767,
                                      0.1246289712555339, 0.0951585116824928, 0.0622535239386479, 0.0271524594117541};

template <class Fn>
double gauss16(Fn&& f, double a, double b) {
  const double m = 0.5 * (a + b), r = 0.5 * (b - a);
  double s = 0;
  for (size_t k = 0; k < kX.size(); ++k) s += kW[k] * (f(m - r * kX[k]) + f(m + r * kX[k]));
  return s * r;
}

}  // namespace

double airlight_f(double u, double v) {
  if (v <= 0) return 0.0;
  v = std::min(v, 0.5 * kPi);
  // The integrand exp(-u tan xi) falls off where tan xi ~ 1/u: panels refined towards 0 for large u.
  auto f = [u](double xi) { return std::exp(-u * std::tan(xi)); };
  double s = 0, a = 0;
  const int panels = 64;
  for (int k = 1; k <= panels; ++k) {
    // Geometric spacing when u is large (the mass lies below xi ~ 1/u), uniform otherwise.
    const double frac = double(k) / panels;
    const double b = u > 1.0 ? v * (std::expm1(frac * std::log1p(u)) / u) : v * frac;
    s += gauss16(f, a, b);
    a = b;
  }
  return s;
}

AirlightTable make_airlight_table(int ns, int nv) {
  AirlightTable t;
  t.ns = std::max(ns, 2);
  t.nv = std::max(nv, 2);
  t.g.resize(static_cast<size_t>(t.ns) * t.nv);
  for (int j = 0; j < t.nv; ++j)
    for (int i = 0; i < t.ns; ++i) {
      const double s = double(i) / (t.ns - 1), v = 0.5 * kPi * j / (t.nv - 1);
      // s = 1 is u = infinity, where (1 + u) F tends to 1 for any v > 0.
      const double g = i == t.ns - 1 ? (j > 0 ? 1.0 : 0.0) : (1.0 + s / (1.0 - s)) * airlight_f(s / (1.0 - s), v);
      t.g[static_cast<size_t>(j) * t.ns + i] = static_cast<float>(g);
    }
  return t;
}

double AirlightTable::f(double u, double v) const {
  const float s = static_cast<float>(u / (1.0 + u)) * float(ns - 1);
  const float w = std::clamp(static_cast<float>(v / (0.5 * kPi)), 0.0f, 1.0f) * float(nv - 1);
  const int i = std::min(static_cast<int>(s), ns - 2), j = std::min(static_cast<int>(w), nv - 2);
  const float fs = s - float(i), fw = w - float(j);
  auto at = [&](int a, int b) { return g[static_cast<size_t>(b) * ns + a]; };
  const float lo = at(i, j) + (at(i + 1, j) - at(i, j)) * fs, hi = at(i, j + 1) + (at(i + 1, j + 1) - at(i, j + 1)) * fs;
  return (lo + (hi - lo) * fw) / (1.0 + u);
}

double point_airlight(double beta, double i0, double dist, double gamma, double ray_length, const AirlightTable* table) {
  const double sin_g = std::sin(gamma), cos_g = std::cos(gamma);
  const double h = dist * sin_g;
  if (h <= 1e-9 * dist) return std::numeric_limits<double>::infinity();  // looking straight at the source
  const double T = beta * dist;
  const double a0 = beta * beta * i0 * std::exp(-T * cos_g) / (2.0 * kPi * T * sin_g);
  const double a1 = T * sin_g;
  const double xi_vp = std::isinf(ray_length) ? 0.5 * kPi : 0.25 * kPi + 0.5 * std::atan((ray_length - dist * cos_g) / h);
  auto F = [&](double v) { return table ? table->f(a1, v) : airlight_f(a1, v); };
  // Behind the lamp (gamma > 90 deg) in thick fog A0 grows as exp(T |cos gamma|) while the F
  // difference shrinks: the difference loses its digits. Every x + d along the ray is at least
  // D and the integral of dx / d^2 at most pi / h, so L <= beta I0 exp(-T) / (4 h): the clamp
  // keeps the lost digits from showing (where it bites, L is below exp(-T) of the fog-free scale).
  const double bound = beta * i0 * std::exp(-T) / (4.0 * h);
  return std::clamp(a0 * (F(xi_vp) - F(0.5 * gamma)), 0.0, bound);
}

double point_airlight_quadrature(double beta, double i0, double dist, double gamma, double ray_length, int panels) {
  const double xc = dist * std::cos(gamma), h = std::max(dist * std::sin(gamma), 1e-12);
  const double end = std::min(ray_length, std::max(xc, 0.0) + 60.0 / beta + 100.0 * h);
  auto f = [&](double x) {
    const double d2 = dist * dist + x * x - 2.0 * x * dist * std::cos(gamma);
    return beta * i0 * std::exp(-beta * (x + std::sqrt(d2))) / (4.0 * kPi * d2);
  };
  // Breakpoints: geometric around the closest approach xc (width h), uniform elsewhere.
  std::vector<double> cuts = {0.0, end};
  for (double k = 1e-3; k < 1e6; k *= 1.5)
    for (double sgn : {-1.0, 1.0})
      if (const double x = xc + sgn * k * h; x > 0 && x < end) cuts.push_back(x);
  for (int k = 1; k < panels; ++k) cuts.push_back(end * k / panels);
  std::sort(cuts.begin(), cuts.end());
  double s = 0;
  for (size_t k = 1; k < cuts.size(); ++k)
    if (cuts[k] > cuts[k - 1]) s += gauss16(f, cuts[k - 1], cuts[k]);
  return s;
}

}  // namespace roadlux::visual_server
