#include "roadlux/visual_server/sun.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace roadlux::visual_server {
namespace {
constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;
double wrap360(double d) {
  d = std::fmod(d, 360.0);
  return d < 0 ? d + 360.0 : d;
}
}  // namespace

double luminance(const glm::dvec3& c) { return 0.2126 * c.r + 0.7152 * c.g + 0.0722 * c.b; }

SunPosition sun_position_noaa(double utc_unix_s, double lat_deg, double lon_deg) {
  const double jd = utc_unix_s / 86400.0 + 2440587.5;
  const double t = (jd - 2451545.0) / 36525.0;  // Julian centuries since J2000.0
  const double l0 = wrap360(280.46646 + t * (36000.76983 + t * 0.0003032));
  const double m = 357.52911 + t * (35999.05029 - 0.0001537 * t);
  const double e = 0.016708634 - t * (0.000042037 + 0.0000001267 * t);
  const double mr = m * kDeg;
  const double c = std::sin(mr) * (1.914602 - t * (0.004817 + 0.000014 * t)) +
                   std::sin(2 * mr) * (0.019993 - 0.000101 * t) + std::sin(3 * mr) * 0.000289;
  const double true_long = l0 + c;
  const double omega = 125.04 - 1934.136 * t;
  const double lambda = true_long - 0.00569 - 0.00478 * std::sin(omega * kDeg);
  const double eps0 = 23.0 + (26.0 + (21.448 - t * (46.815 + t * (0.00059 - t * 0.001813))) / 60.0) / 60.0;
  const double eps = (eps0 + 0.00256 * std::cos(omega * kDeg)) * kDeg;
  const double decl = std::asin(std::sin(eps) * std::sin(lambda * kDeg));
  const double y = std::pow(std::tan(eps / 2), 2);
  const double l0r = l0 * kDeg;
  const double eot_min = 4.0 / kDeg *
                         (y * std::sin(2 * l0r) - 2 * e * std::sin(mr) + 4 * e * y * std::sin(mr) * std::cos(2 * l0r) -
                          0.5 * y * y * std::sin(4 * l0r) - 1.25 * e * e * std::sin(2 * mr));
  const double day_s = utc_unix_s - 86400.0 * std::floor(utc_unix_s / 86400.0);
  const double tst_min = std::fmod(day_s / 60.0 + eot_min + 4.0 * lon_deg + 1440.0 * 4, 1440.0);
  const double hour_angle = (tst_min / 4.0 - 180.0) * kDeg;
  const double phi = lat_deg * kDeg;
  const double cos_zen = std::clamp(std::sin(phi) * std::sin(decl) + std::cos(phi) * std::cos(decl) * std::cos(hour_angle), -1.0, 1.0);
  const double elev_deg = 90.0 - std::acos(cos_zen) / kDeg;
  // Azimuth clockwise from north: 0 at north, 90 east, 180 south.
  const double az = std::atan2(std::sin(hour_angle), std::cos(hour_angle) * std::sin(phi) - std::tan(decl) * std::cos(phi));
  // NOAA refraction correction, arc seconds.
  double refr = 0.0;
  if (elev_deg <= 85.0) {
    const double te = std::tan(elev_deg * kDeg);
    if (elev_deg > 5.0) refr = 58.1 / te - 0.07 / (te * te * te) + 0.000086 / std::pow(te, 5);
    else if (elev_deg > -0.575) refr = 1735.0 + elev_deg * (-518.2 + elev_deg * (103.4 + elev_deg * (-12.79 + elev_deg * 0.711)));
    else refr = -20.772 / te;
  }
  SunPosition p;
  p.elevation_rad = (elev_deg + refr / 3600.0) * kDeg;
  p.azimuth_rad = wrap360(az / kDeg + 180.0) * kDeg;
  return p;
}

glm::dvec3 sun_direction_enu(const SunPosition& p) {
  const double ce = std::cos(p.elevation_rad);
  return {std::sin(p.azimuth_rad) * ce, std::cos(p.azimuth_rad) * ce, std::sin(p.elevation_rad)};
}

double relative_air_mass(double elevation_rad) {
  const double h = std::max(elevation_rad / kDeg, 0.0);
  return 1.0 / (std::sin(h * kDeg) + 0.50572 * std::pow(h + 6.07995, -1.6364));
}

Daylight clear_sky_daylight(const SunPosition& p, double clearness) {
  Daylight d;
  clearness = std::clamp(clearness, 0.0, 1.0);
  d.sun_direction_enu = sun_direction_enu(p);
  const double el_deg = p.elevation_rad / kDeg;
  if (el_deg > -1.0) {
    // Direct normal illuminance, E = 127.5 klx * exp(-0.21 m): extraterrestrial luminous solar
    // constant and a clear-sky luminous extinction coefficient (IES daylighting practice).
    // Fades over the last degree below the horizon (the disc's lower limb).
    const double fade = std::clamp(el_deg + 1.0, 0.0, 1.0);
    const double m = relative_air_mass(p.elevation_rad);
    const double e = 127500.0 * std::exp(-0.21 * m) * clearness * fade;
    // Colour: Rayleigh-like extinction (optical depth ~ lambda^-4 at 610/550/465 nm) reddens the
    // low sun; normalised so that the luminance stays exactly e.
    const glm::dvec3 tau = 0.09 * glm::dvec3(std::pow(0.55 / 0.61, 4), 1.0, std::pow(0.55 / 0.465, 4));
    const glm::dvec3 tint{std::exp(-tau.r * m), std::exp(-tau.g * m), std::exp(-tau.b * m)};
    d.sun_illuminance_rgb = tint * (e / luminance(tint));
    d.sun_illuminance_lx = e;
  }
  // Clear-sky diffuse horizontal illuminance: 0.8 + 15.5 sqrt(sin h) klx above the horizon;
  // below it, a twilight decay of about 0.41 decades per degree (800 lx at sunset, ~3 lx at
  // the end of civil twilight, -6 deg), floored at a moonless night's 1 mlx.
  double sky = 0;
  if (el_deg >= 0) sky = 800.0 + 15500.0 * std::sqrt(std::sin(p.elevation_rad));
  else sky = std::max(800.0 * std::pow(10.0, 0.41 * el_deg), 1e-3);
  d.sky_illuminance_lx = sky * (0.3 + 0.7 * clearness);
  // Blue clear sky, greying as it clouds over and reddening a little at sunset.
  const glm::dvec3 blue{0.55, 0.72, 1.0}, grey{1.0, 1.0, 1.0};
  glm::dvec3 tint = blue * clearness + grey * (1.0 - clearness);
  d.sky_tint_rgb = tint / luminance(tint);
  d.horizontal_illuminance_lx = d.sun_illuminance_lx * std::max(d.sun_direction_enu.z, 0.0) + d.sky_illuminance_lx;
  return d;
}

}  // namespace roadlux::visual_server
