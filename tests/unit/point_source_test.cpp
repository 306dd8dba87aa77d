#include <gtest/gtest.h>

#include <cmath>

#include "roadlux/headlamps/point_source.hpp"

using namespace roadlux::headlamps;

TEST(PointSourceTest, InverseSquareLaw) {
  EXPECT_DOUBLE_EQ(normal_illuminance_lx(625.0, 25.0), 1.0);  // 1 lx at 25 m is 625 cd
  for (double d : {1.0, 2.0, 10.0, 100.0})
    EXPECT_NEAR(normal_illuminance_lx(1000.0, d) * d * d, 1000.0, 1e-9);
  EXPECT_TRUE(std::isfinite(normal_illuminance_lx(1000.0, 0.0)));
}

TEST(PointSourceTest, CosineLawOnTheRoadPlane) {
  // Lamp 0.65 m above the road, point 20 m ahead: cos(theta) = h / d.
  const glm::dvec3 lamp{0, 0, 0.65}, point{20, 0, 0}, up{0, 0, 1};
  const double d = std::sqrt(20.0 * 20.0 + 0.65 * 0.65);
  EXPECT_NEAR(surface_illuminance_lx(10000.0, lamp, point, up), 10000.0 * (0.65 / d) / (d * d), 1e-12);
  EXPECT_EQ(surface_illuminance_lx(10000.0, lamp, point, -up), 0.0);  // facing away
}
