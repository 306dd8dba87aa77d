#include "roadlux/headlamps/point_source.hpp"

#include <algorithm>

#include <glm/geometric.hpp>

namespace roadlux::headlamps {

namespace {
constexpr double kMinDistance_m = 1e-3;
}

double normal_illuminance_lx(double intensity_cd, double distance_m) {
  const double d = std::max(distance_m, kMinDistance_m);
  return intensity_cd / (d * d);
}

double surface_illuminance_lx(double intensity_cd, const glm::dvec3& source, const glm::dvec3& point,
                              const glm::dvec3& normal) {
  const glm::dvec3 to_source = source - point;
  const double d = std::max(glm::length(to_source), kMinDistance_m);
  const double cos_theta = std::max(glm::dot(to_source / d, glm::normalize(normal)), 0.0);
  return intensity_cd * cos_theta / (d * d);
}

}  // namespace roadlux::headlamps
