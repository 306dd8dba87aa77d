#pragma once
// Synthetic automotive lamps (no permissively licensed measured photometry is at hand): smooth
// analytic beams sampled onto a Type A grid, fine where the beam changes fast (±45° by 0.5° in
// H; ±20° by 0.2° in V, by 0.05° from -3° to +2° across the cut-off). Plausible, not any real product.

#include "roadlux/headlamps/photometry.hpp"

namespace roadlux::headlamps {

struct BeamParameters {
  double peak_cd = 20000;  // hot spot below the cut-off (low) or on the axis (high)
  double spread = 1.0;     // scales every angular width
  double stray_cd = 180;   // light above the cut-off (low beam)
};

// Low (passing) beam for right-hand traffic: a horizontal cut-off 0.57° below the horizon on
// the left (oncoming) side rising at 15° from the elbow at H = 0 to the right (near side).
Photometry generate_low_beam(const BeamParameters& p = {});
// High (driving) beam: a centred hot spot without cut-off.
Photometry generate_high_beam(const BeamParameters& p = {.peak_cd = 60000});

// The analytic intensities behind the grids, cd, Type A angles in degrees (for tests).
double low_beam_cd(const BeamParameters& p, double h_deg, double v_deg);
double high_beam_cd(const BeamParameters& p, double h_deg, double v_deg);

}  // namespace roadlux::headlamps
