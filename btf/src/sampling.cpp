#include "roadlux/btf/sampling.hpp"

#include <cmath>
#include <numbers>

namespace roadlux::btf {
namespace {
constexpr double kDeg = std::numbers::pi / 180.0;

std::vector<Direction> rings(const std::vector<double>& thetas, const std::vector<int>& counts,
                             const std::vector<double>& offsets) {
  std::vector<Direction> out;
  for (size_t r = 0; r < thetas.size(); ++r) {
    const double step = 360.0 / counts[r];
    for (int k = 0; k < counts[r]; ++k) out.push_back({thetas[r], offsets[r] + k * step});
  }
  return out;
}
}  // namespace

glm::dvec3 Direction::vector() const {
  const double t = theta_deg * kDeg, p = phi_deg * kDeg;
  return {std::sin(t) * std::cos(p), std::sin(t) * std::sin(p), std::cos(t)};
}

std::vector<Direction> ubo2003_directions() {
  return rings({0, 15, 30, 45, 60, 75}, {1, 6, 12, 18, 20, 24}, {0, 0, 0, 0, 0, 0});
}

std::vector<Direction> ubo2014_directions() {
  return rings({0, 11, 23.5, 30, 37.5, 45, 52.5, 60, 67.5, 75}, {1, 6, 12, 12, 12, 18, 18, 24, 24, 24},
               {0, 15, 0, 15, 0, 0, 7.5, 0, 7.5, 0});
}

std::vector<Direction> regular_directions(int n_theta, int n_phi, double max_theta_deg) {
  std::vector<Direction> out{{0.0, 0.0}};
  for (int i = 1; i < n_theta; ++i)
    for (int k = 0; k < n_phi; ++k) out.push_back({max_theta_deg * i / (n_theta - 1), 360.0 * k / n_phi});
  return out;
}

glm::dvec2 parabolic_from_direction(const glm::dvec3& w) { return glm::dvec2(w.x, w.y) / (1.0 + w.z); }

glm::dvec3 direction_from_parabolic(const glm::dvec2& p) {
  const double r2 = p.x * p.x + p.y * p.y;
  return glm::dvec3(2 * p.x, 2 * p.y, 1 - r2) / (1 + r2);
}

}  // namespace roadlux::btf
