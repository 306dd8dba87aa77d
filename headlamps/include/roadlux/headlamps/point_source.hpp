#pragma once
// A headlamp seen from the road is a point source of intensity I (cd) in a direction.

#include <glm/vec3.hpp>

namespace roadlux::headlamps {

// Illuminance on a plane perpendicular to the ray from the source, E_perp = I / d^2, lx.
double normal_illuminance_lx(double intensity_cd, double distance_m);

// Illuminance on a surface at `point` with unit normal `normal` from a source at `source`
// with intensity `intensity_cd` towards the point: E = I cos(theta) / d^2, lx; 0 when the
// surface faces away. Points closer than 1 mm get the 1 mm value (no division by zero).
double surface_illuminance_lx(double intensity_cd, const glm::dvec3& source, const glm::dvec3& point,
                              const glm::dvec3& normal);

}  // namespace roadlux::headlamps
