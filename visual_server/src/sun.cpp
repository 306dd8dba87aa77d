#include "roadlux/visual_server/sun.hpp"

#include <algorithm>
#include <cmath>
#include <initializer_list>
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

namespace {

struct PeriodicTerm {
  double a, b, c;
};
struct NutationTerm {
  int y[5];
  double a, b, c, d;
};
#include "spa_terms.inc"

template <size_t N>
double series(const PeriodicTerm (&terms)[N], double jme) {
  double s = 0;
  for (const PeriodicTerm& t : terms) s += t.a * std::cos(t.b + t.c * jme);
  return s;
}

// sum_k X_k JME^k / 1e8 over the L0..L5 (or B, R) series, radians (Eq. 11).
double polynomial(std::initializer_list<double> x, double jme) {
  double s = 0, p = 1;
  for (double v : x) {
    s += v * p;
    p *= jme;
  }
  return s / 1e8;
}

double third_order(double a, double b, double c, double d, double x) { return a + x * (b + x * (c + x * d)); }

}  // namespace

SunPosition sun_position_spa(double utc_unix_s, double lat_deg, double lon_deg, const SpaAtmosphere& atm, double* true_elevation_deg) {
  // 3.1: Julian day from Unix time (UTC, taken as UT1: |UT1 - UTC| < 0.9 s moves the sun by < 4e-3 deg
  // in hour angle... of which the elevation changes by at most that), ephemeris day with Delta T.
  const double jd = utc_unix_s / 86400.0 + 2440587.5;
  const double jde = jd + atm.delta_t_s / 86400.0;
  const double jc = (jd - 2451545.0) / 36525.0, jce = (jde - 2451545.0) / 36525.0, jme = jce / 10.0;
  // 3.2: Earth heliocentric longitude, latitude, radius vector.
  const double L = wrap360(polynomial({series(kL0, jme), series(kL1, jme), series(kL2, jme), series(kL3, jme), series(kL4, jme),
                                       series(kL5, jme)},
                                      jme) /
                           kDeg);
  const double B = polynomial({series(kB0, jme), series(kB1, jme)}, jme) / kDeg;
  const double R = polynomial({series(kR0, jme), series(kR1, jme), series(kR2, jme), series(kR3, jme), series(kR4, jme)}, jme);
  // 3.3: geocentric longitude and latitude.
  const double theta = wrap360(L + 180.0), beta = -B;
  // 3.4: nutation.
  const double x[5] = {third_order(297.85036, 445267.111480, -0.0019142, 1.0 / 189474.0, jce),
                       third_order(357.52772, 35999.050340, -0.0001603, -1.0 / 300000.0, jce),
                       third_order(134.96298, 477198.867398, 0.0086972, 1.0 / 56250.0, jce),
                       third_order(93.27191, 483202.017538, -0.0036825, 1.0 / 327270.0, jce),
                       third_order(125.04452, -1934.136261, 0.0020708, 1.0 / 450000.0, jce)};
  double dpsi = 0, deps = 0;
  for (const NutationTerm& t : kNutation) {
    double arg = 0;
    for (int j = 0; j < 5; ++j) arg += x[j] * t.y[j];
    dpsi += (t.a + t.b * jce) * std::sin(arg * kDeg);
    deps += (t.c + t.d * jce) * std::cos(arg * kDeg);
  }
  dpsi /= 36000000.0;
  deps /= 36000000.0;
  // 3.5: true obliquity.
  const double u = jme / 10.0;
  double eps0 = 0, p = 1;
  for (double c : {84381.448, -4680.93, -1.55, 1999.25, -51.38, -249.67, -39.05, 7.12, 27.87, 5.79, 2.45}) {
    eps0 += c * p;
    p *= u;
  }
  const double eps = eps0 / 3600.0 + deps;
  // 3.6-3.7: aberration, apparent longitude.
  const double lambda = theta + dpsi - 20.4898 / (3600.0 * R);
  // 3.8: apparent sidereal time at Greenwich.
  const double nu0 = wrap360(280.46061837 + 360.98564736629 * (jd - 2451545.0) + jc * jc * (0.000387933 - jc / 38710000.0));
  const double nu = nu0 + dpsi * std::cos(eps * kDeg);
  // 3.9-3.10: geocentric right ascension and declination.
  const double lr = lambda * kDeg, er = eps * kDeg, br = beta * kDeg;
  const double alpha = wrap360(std::atan2(std::sin(lr) * std::cos(er) - std::tan(br) * std::sin(er), std::cos(lr)) / kDeg);
  const double delta = std::asin(std::sin(br) * std::cos(er) + std::cos(br) * std::sin(er) * std::sin(lr)) / kDeg;
  // 3.11: local hour angle (westward from south).
  const double H = wrap360(nu + lon_deg - alpha);
  // 3.12: topocentric right ascension and declination (parallax).
  const double xi = 8.794 / (3600.0 * R);
  const double phi = lat_deg * kDeg;
  const double uu = std::atan(0.99664719 * std::tan(phi));
  const double xx = std::cos(uu) + atm.elevation_m / 6378140.0 * std::cos(phi);
  const double yy = 0.99664719 * std::sin(uu) + atm.elevation_m / 6378140.0 * std::sin(phi);
  const double hr = H * kDeg, dr = delta * kDeg, xir = xi * kDeg;
  const double dalpha = std::atan2(-xx * std::sin(xir) * std::sin(hr), std::cos(dr) - xx * std::sin(xir) * std::cos(hr));
  const double delta_t = std::atan2((std::sin(dr) - yy * std::sin(xir)) * std::cos(dalpha), std::cos(dr) - xx * std::sin(xir) * std::cos(hr));
  // 3.13-3.14: topocentric hour angle and elevation; refraction (Eq. 42) only when the sun's
  // upper limb can be seen: at or above -(0.26667 deg radius + 0.5667 deg refraction at the horizon).
  const double hp = hr - dalpha;
  const double e0 = std::asin(std::sin(phi) * std::sin(delta_t) + std::cos(phi) * std::cos(delta_t) * std::cos(hp)) / kDeg;
  double de = 0;
  if (e0 >= -kSpaRefractionLimitDeg)
    de = atm.pressure_hpa / 1010.0 * 283.0 / (273.0 + atm.temperature_c) * 1.02 / (60.0 * std::tan((e0 + 10.3 / (e0 + 5.11)) * kDeg));
  if (true_elevation_deg) *true_elevation_deg = e0;
  // 3.15: azimuth, eastward from north.
  const double gamma = std::atan2(std::sin(hp), std::cos(hp) * std::sin(phi) - std::tan(delta_t) * std::cos(phi)) / kDeg;
  SunPosition sp;
  sp.elevation_rad = (e0 + de) * kDeg;
  sp.azimuth_rad = wrap360(gamma + 180.0) * kDeg;
  return sp;
}

double luminance(const glm::dvec3& c) { return 0.2126 * c.r + 0.7152 * c.g + 0.0722 * c.b; }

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
