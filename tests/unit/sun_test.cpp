#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include <glm/geometric.hpp>

#include "roadlux/visual_server/sun.hpp"

using namespace roadlux::visual_server;
constexpr double kDeg = std::numbers::pi / 180.0;

namespace {
double az_deg(const SunPosition& p) { return p.azimuth_rad / kDeg; }
double el_deg(const SunPosition& p) { return p.elevation_rad / kDeg; }
// Degrees between two azimuths, wrapping at 360.
double az_diff(double a, double b) { return std::abs(std::remainder(a - b, 360.0)); }
}  // namespace

TEST(SunTest, JuneSolsticeNoonOnTheEquator) {
  // 2020-06-21 12:00 UTC at (0, 0): declination +23.44 deg, equation of time -1.8 min.
  const SunPosition p = sun_position_spa(1592740800.0, 0.0, 0.0);
  EXPECT_NEAR(el_deg(p), 90.0 - 23.44, 0.05);
  EXPECT_LT(az_diff(az_deg(p), 1.0), 1.0);  // just east of north: 0.45 deg before solar noon
}

TEST(SunTest, EquinoxNoonAndSunriseAtGuyancourt) {
  // 2021-03-20 (equinox 09:37 UTC). Scan the day in minutes.
  const double lat = 48.7764, lon = 2.0810, day0 = 1616198400.0;
  double best_el = -90, best_az = 0, rise_az = -1;
  double prev_el = -90;
  for (int m = 0; m < 1440; ++m) {
    const SunPosition p = sun_position_spa(day0 + 60.0 * m, lat, lon);
    if (el_deg(p) > best_el) best_el = el_deg(p), best_az = az_deg(p);
    if (prev_el < 0 && el_deg(p) >= 0) rise_az = az_deg(p);
    prev_el = el_deg(p);
  }
  EXPECT_NEAR(best_el, 90.0 - lat, 0.3);  // declination ~0
  EXPECT_LT(az_diff(best_az, 180.0), 0.5);
  EXPECT_LT(az_diff(rise_az, 90.0), 2.0);  // rises due east, refraction shifts it a little
}

TEST(SunTest, DirectionIsClockwiseFromNorth) {
  const glm::dvec3 east = sun_direction_enu({90 * kDeg, 0});
  EXPECT_NEAR(east.x, 1.0, 1e-12);
  EXPECT_NEAR(east.y, 0.0, 1e-12);
  const glm::dvec3 up = sun_direction_enu({0, 90 * kDeg});
  EXPECT_NEAR(up.z, 1.0, 1e-12);
}

TEST(SunTest, AirMassIsOneAtZenithAndFiniteAtAndBelowTheHorizon) {
  EXPECT_NEAR(relative_air_mass(90 * kDeg), 1.0, 1e-3);
  EXPECT_NEAR(relative_air_mass(0.0), 37.9, 0.2);  // Kasten & Young's horizon value
  EXPECT_TRUE(std::isfinite(relative_air_mass(-5 * kDeg)));
}

TEST(SunTest, DaylightIsPhotometricallyConsistentAndContinuousAtTheHorizon) {
  const Daylight noon = roadlux::visual_server::clear_sky_daylight({0, 90 * kDeg});
  EXPECT_NEAR(noon.sun_illuminance_lx, 127500.0 * std::exp(-0.21), 100.0);
  EXPECT_NEAR(luminance(noon.sun_illuminance_rgb), noon.sun_illuminance_lx, 1e-6 * noon.sun_illuminance_lx);
  EXPECT_NEAR(luminance(noon.sky_tint_rgb), 1.0, 1e-12);
  // A low sun is redder than a high one.
  const Daylight low = roadlux::visual_server::clear_sky_daylight({0, 3 * kDeg});
  EXPECT_GT(low.sun_illuminance_rgb.r / low.sun_illuminance_rgb.b, noon.sun_illuminance_rgb.r / noon.sun_illuminance_rgb.b);
  // No jump as the sun sets: illuminance falls monotonically through the horizon to night.
  double prev = 1e9;
  for (double e = 10.0; e >= -20.0; e -= 0.05) {
    const Daylight d = roadlux::visual_server::clear_sky_daylight({0, e * kDeg});
    EXPECT_TRUE(std::isfinite(d.horizontal_illuminance_lx));
    EXPECT_LE(d.horizontal_illuminance_lx, prev * 1.0001) << e;
    prev = d.horizontal_illuminance_lx;
  }
  EXPECT_EQ(roadlux::visual_server::clear_sky_daylight({0, -2 * kDeg}).sun_illuminance_lx, 0.0);
  EXPECT_NEAR(roadlux::visual_server::clear_sky_daylight({0, -6 * kDeg}).sky_illuminance_lx, 3.0, 0.5);  // end of civil twilight
  EXPECT_GE(roadlux::visual_server::clear_sky_daylight({0, -40 * kDeg}).sky_illuminance_lx, 1e-3);
}

TEST(SunTest, SpaReproducesTheReportsExample) {
  // NREL/TP-560-34302, A.5: 2003-10-17 12:30:30 LST (UTC-7), 39.742476 N, 105.1786 W,
  // 1830.14 m, 820 mbar, 11 C, Delta T 67 s: zenith 50.11162 deg, azimuth 194.34024 deg.
  const double utc = 1066419030.0;  // 2003-10-17 19:30:30 UTC
  SpaAtmosphere atm;
  atm.elevation_m = 1830.14;
  atm.pressure_hpa = 820.0;
  atm.temperature_c = 11.0;
  atm.delta_t_s = 67.0;
  const SunPosition p = sun_position_spa(utc, 39.742476, -105.1786, atm);
  EXPECT_NEAR(90.0 - p.elevation_rad * 180.0 / std::numbers::pi, 50.11162, 1e-5);
  EXPECT_NEAR(p.azimuth_rad * 180.0 / std::numbers::pi, 194.34024, 1e-5);
}

TEST(SunTest, SpaRefractionStopsBelowTheUpperLimb) {
  // Find times around sunset where the true elevation crosses -0.84, -0.83 and 0 deg: refraction
  // is added from -0.8333 deg up, never below; the apparent elevation is continuous above it.
  const double lat = 48.7764, lon = 2.0810;
  double t = 1781290000.0;  // 2026-06-12, evening
  auto at = [&](double s) {
    double e0 = 0;
    const SunPosition p = sun_position_spa(s, lat, lon, {}, &e0);
    return std::pair{e0, p.elevation_rad * 180.0 / std::numbers::pi};
  };
  for (double target : {0.0, -0.83, -0.84}) {
    double lo = t, hi = t + 4 * 3600.0;
    for (int i = 0; i < 60; ++i) {
      const double mid = 0.5 * (lo + hi);
      (at(mid).first > target ? lo : hi) = mid;
    }
    const auto [e0, e] = at(lo);
    ASSERT_NEAR(e0, target, 1e-6);
    if (target < -kSpaRefractionLimitDeg) EXPECT_NEAR(e, e0, 1e-12);
    else EXPECT_GT(e - e0, 0.3);  // about half a degree of refraction at the horizon
    EXPECT_TRUE(std::isfinite(e));
  }
}
