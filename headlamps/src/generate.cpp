#include "roadlux/headlamps/generate.hpp"

#include <cmath>
#include <functional>
#include <numbers>

#include <fmt/format.h>

namespace roadlux::headlamps {
namespace {

double gauss(double x, double sigma) { return std::exp(-0.5 * (x / sigma) * (x / sigma)); }

std::vector<double> grid(std::initializer_list<double> outer_lo, double lo, double hi, double step,
                         std::initializer_list<double> outer_hi) {
  std::vector<double> g(outer_lo);
  const int n = static_cast<int>(std::lround((hi - lo) / step));
  for (int i = 0; i <= n; ++i) g.push_back(std::round((lo + i * step) * 1000.0) / 1000.0);
  g.insert(g.end(), outer_hi);
  return g;
}

Photometry sample(const std::function<double(double, double)>& f, const std::string& name, const std::string& what) {
  Photometry p;
  p.format = FileFormat::kGenerated;
  p.format_version = "roadlux-generated";
  p.source = name;
  p.type = PhotometricType::kA;
  p.symmetry = HorizontalSymmetry::kNone;
  p.horizontal_deg = grid({-90, -75, -60, -50}, -45, 45, 0.5, {50, 60, 75, 90});
  // V: 0.05 deg steps across the cut-off region (its edge is 0.1 deg wide), 0.2 deg elsewhere.
  p.vertical_deg = grid({-90, -60, -45, -35, -30, -25}, -20, -3.2, 0.2, {});
  const auto fine = grid({}, -3.0, 2.0, 0.05, {});
  const auto upper = grid({}, 2.2, 20, 0.2, {25, 30, 35, 45, 60, 90});
  p.vertical_deg.insert(p.vertical_deg.end(), fine.begin(), fine.end());
  p.vertical_deg.insert(p.vertical_deg.end(), upper.begin(), upper.end());
  p.candela.reserve(p.nh() * p.nv());
  for (double h : p.horizontal_deg)
    for (double v : p.vertical_deg) {
      // Round to 0.1 cd: the file stays readable and round-trips exactly.
      p.candela.push_back(std::round(f(h, v) * 10.0) / 10.0);
    }
  p.num_lamps = 1;
  p.lumens_per_lamp = -1;  // absolute photometry
  p.keywords = {{"TEST", "roadlux-generated"},
                {"MANUFAC", "roadlux (synthetic photometry, not a real product)"},
                {"LUMCAT", name},
                {"LUMINAIRE", what},
                {"ISSUEDATE", "2026-12-12"}};
  return p;
}

}  // namespace

double low_beam_cd(const BeamParameters& p, double h, double v) {
  const double s = p.spread;
  // Cut-off: -0.57° (1 % down) on the left, rising at 15° from the elbow at H = 0 to +0.1° at
  // H = 2.5°, flat beyond; a logistic edge 0.1° wide.
  const double cut = h <= 0 ? -0.57 : std::min(-0.57 + h * std::tan(15.0 * std::numbers::pi / 180.0), 0.10);
  const double below = 1.0 / (1.0 + std::exp((v - cut) / 0.1));
  const double hot = p.peak_cd * gauss(h - 1.5, 3.0 * s) * gauss(v + 1.3, 1.0 * s);
  const double wide = 0.3 * p.peak_cd * gauss(h, 14.0 * s) * gauss(v + 3.0, 3.0 * s);
  const double foreground = 0.1 * p.peak_cd * gauss(h, 30.0 * s) * gauss(v + 8.0, 6.0 * s);
  const double stray = p.stray_cd * gauss(h, 25.0) * gauss(std::max(v, 0.0), 15.0) * gauss(std::min(v + 30.0, 0.0), 10.0);
  const double front = std::cos(std::min(std::abs(h), 90.0) * std::numbers::pi / 180.0);  // nothing sideways
  return ((hot + wide + foreground) * below + stray) * front;
}

double high_beam_cd(const BeamParameters& p, double h, double v) {
  const double s = p.spread;
  const double hot = p.peak_cd * gauss(h, 4.0 * s) * gauss(v, 2.0 * s);
  const double wide = 0.2 * p.peak_cd * gauss(h, 12.0 * s) * gauss(v + 1.0, 4.0 * s);
  const double foreground = 0.025 * p.peak_cd * gauss(h, 30.0 * s) * gauss(v + 6.0, 8.0 * s);
  const double front = std::cos(std::min(std::abs(h), 90.0) * std::numbers::pi / 180.0);
  return (hot + wide + foreground) * front;
}

Photometry generate_low_beam(const BeamParameters& p) {
  return sample([&](double h, double v) { return low_beam_cd(p, h, v); }, "low-beam",
                fmt::format("synthetic LED low beam, right-hand traffic, peak {} cd, spread x{}", p.peak_cd, p.spread));
}

Photometry generate_high_beam(const BeamParameters& p) {
  return sample([&](double h, double v) { return high_beam_cd(p, h, v); }, "high-beam",
                fmt::format("synthetic LED high beam, peak {} cd, spread x{}", p.peak_cd, p.spread));
}

}  // namespace roadlux::headlamps
