#pragma once
// Direction samplings of measured BTFs and the parabolic map used to store directional data.

#include <string>
#include <vector>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

namespace roadlux::btf {

struct Direction {
  double theta_deg = 0;  // from the surface normal
  double phi_deg = 0;    // azimuth in the tangent plane, from the tangent t towards b
  glm::dvec3 vector() const;  // unit vector in the (t, b, n) frame
};

// Bonn UBO2003: 81 directions, theta 0..75 deg in 15 deg rings of 1, 6, 12, 18, 20, 24 azimuths.
std::vector<Direction> ubo2003_directions();
// Bonn UBO2014: 151 directions, 10 rings with the offsets of DESIGN.md.
std::vector<Direction> ubo2014_directions();
// A regular grid: n_theta rings from 0 to max_theta_deg (the pole once), n_phi azimuths each.
std::vector<Direction> regular_directions(int n_theta, int n_phi, double max_theta_deg);

// Parabolic map of a unit vector with z >= 0: p = (x, y) / (1 + z), |p| <= 1.
glm::dvec2 parabolic_from_direction(const glm::dvec3& w);
// Inverse: ((2 px, 2 py, 1 - |p|^2) / (1 + |p|^2)).
glm::dvec3 direction_from_parabolic(const glm::dvec2& p);

}  // namespace roadlux::btf
