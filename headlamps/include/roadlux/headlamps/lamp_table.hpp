#pragma once
// The renderer's intensity table of one photometry, and its exact CPU twin: the shader
// (visual_server/shaders/lamps.glsl) performs the same arithmetic, so this is what the GPU
// sees and its error against the file's model is what the renderer's error is.
//
// Two corner-aligned float grids in Type A angles (H > 0 right, V > 0 up, degrees):
//   core       H in [-45, 45], V in [-5, 2] by 0.05 deg: the cut-off across its whole width and
//              the hot spot, at the UNECE scan step (with a core of only +-10 deg in H the
//              shipped low beam's cut-off beyond it was off by 140 cd, 25 %); the shipped lamps' nodes (0.5 deg in H, 0.05 deg in V across
//              the cut-off) are all core nodes, so there the table is exact.
//   periphery  H in [-90, 90] by 0.25 deg, V in [-90, 90] by 0.2 deg; the rest of the
//              hemisphere in front of the lamp.
// Behind the lamp (direction with x < 0 in the lamp frame) the table is 0: an automotive lamp
// sends nothing backwards; flux_outside_lm says what a given file loses there.
// Lookup: bilinear on the grid in float, by four fetches (texelFetch in the shader, no
// fixed-point filtering weights), the core where the angles lie inside it.

#include <vector>

#include "roadlux/headlamps/photometry.hpp"

namespace roadlux::headlamps {

struct AngularGrid {
  double h0_deg, v0_deg, step_h_deg, step_v_deg;
  int nh, nv;
  double h1_deg() const { return h0_deg + step_h_deg * (nh - 1); }
  double v1_deg() const { return v0_deg + step_v_deg * (nv - 1); }
};

inline constexpr AngularGrid kLampTableCore{-45.0, -5.0, 0.05, 0.05, 1801, 141};
inline constexpr AngularGrid kLampTablePeriphery{-90.0, -90.0, 0.25, 0.2, 721, 901};

struct LampTable {
  std::vector<float> core;       // [v * nh + h], cd
  std::vector<float> periphery;  // [v * nh + h], cd
  // Bilinear lookup exactly as the shader does it, cd; 0 behind the lamp.
  double lookup(double h_deg, double v_deg) const;
  double lookup(const glm::dvec3& direction_lamp) const;
};

LampTable sample_lamp_table(const Photometry& p);

struct LampTableError {
  TextureError core, periphery;   // the measure of `lamp info --texture`, in each region
  double flux_outside_lm = 0;     // flux of the file behind the lamp plane, which the table drops
};
LampTableError lamp_table_error(const Photometry& p, const LampTable& t, int samples, unsigned seed = 1);

}  // namespace roadlux::headlamps
