#pragma once
// The sun: its position (from azimuth/elevation, or from UTC and a WGS84 position) and a
// clear-sky daylight model in photometric units.

#include <glm/vec3.hpp>

namespace roadlux::visual_server {

struct SunPosition {
  double azimuth_rad = 0;    // clockwise from true north
  double elevation_rad = 0;  // apparent (refracted) elevation above the horizon
};

// NREL's Solar Position Algorithm (Reda & Andreas 2004, revised 2008), written from the report:
// +-0.0003 deg for the years -2000 to 6000. The observer's height, the air's pressure and
// temperature (refraction) and Delta T = TT - UT are inputs.
struct SpaAtmosphere {
  double elevation_m = 0;        // observer, above the ellipsoid (the report's "elevation")
  double pressure_hpa = 1013.25; // annual mean local pressure
  double temperature_c = 12.0;   // annual mean local temperature
  double delta_t_s = 69.2;       // TT - UT1, s (about 69.2 s in 2024-2026)
};
// Refraction is added only at or above this true elevation: the upper limb (0.26667 deg) plus
// the refraction at the horizon (0.5667 deg). Below it the elevation is the true one.
inline constexpr double kSpaRefractionLimitDeg = 0.8333;
SunPosition sun_position_spa(double utc_unix_s, double lat_deg, double lon_deg, const SpaAtmosphere& atmosphere = {},
                             double* true_elevation_deg = nullptr);

// Unit vector towards the sun in the ENU frame.
glm::dvec3 sun_direction_enu(const SunPosition& p);

// Kasten & Young (1989) relative optical air mass; finite (about 38) at the horizon.
double relative_air_mass(double elevation_rad);

struct Daylight {
  glm::dvec3 sun_direction_enu{0, 0, 1};
  // Illuminance on a plane perpendicular to the sun, per linear Rec.709 channel, lx; its
  // luminance-weighted sum (Y) is the photometric illuminance E_perp.
  glm::dvec3 sun_illuminance_rgb{0.0};
  double sun_illuminance_lx = 0;  // Y of the above
  // Diffuse sky illuminance on a horizontal plane, lx, and the sky's chromaticity (Y = 1).
  double sky_illuminance_lx = 0;
  glm::dvec3 sky_tint_rgb{1.0};
  // Illuminance on the horizontal ground, sun plus sky, lx (for exposure).
  double horizontal_illuminance_lx = 0;
};

// clearness in [0, 1]: 1 = clear sky. Direct light scales with clearness, sky light does not
// drop below 30 % of its clear value (an overcast sky still lights the scene).
Daylight clear_sky_daylight(const SunPosition& p, double clearness = 1.0);

// Luminance of the Rec.709 linear colour, Y = 0.2126 R + 0.7152 G + 0.0722 B.
double luminance(const glm::dvec3& rgb);

}  // namespace roadlux::visual_server
