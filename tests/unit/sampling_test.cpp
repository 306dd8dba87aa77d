#include <gtest/gtest.h>

#include <glm/geometric.hpp>

#include "roadlux/btf/sampling.hpp"

using namespace roadlux::btf;

TEST(SamplingTest, BonnSamplingsHaveTheirDirectionCounts) {
  EXPECT_EQ(ubo2003_directions().size(), 81u);
  EXPECT_EQ(ubo2014_directions().size(), 151u);
  const auto d = ubo2003_directions();
  EXPECT_EQ(d[0].theta_deg, 0.0);
  EXPECT_EQ(d.back().theta_deg, 75.0);
  EXPECT_DOUBLE_EQ(d.back().phi_deg, 345.0);  // 24 azimuths, 15 deg steps
  const auto e = ubo2014_directions();
  EXPECT_DOUBLE_EQ(e[1].phi_deg, 15.0);  // first ring offset
}

TEST(SamplingTest, ParabolicMapRoundTripsOverTheHemisphere) {
  for (const auto& dir : ubo2014_directions()) {
    const glm::dvec3 w = dir.vector();
    EXPECT_NEAR(glm::length(w), 1.0, 1e-12);
    const glm::dvec2 p = parabolic_from_direction(w);
    EXPECT_LE(glm::length(p), 1.0);
    const glm::dvec3 back = direction_from_parabolic(p);
    EXPECT_NEAR(glm::length(back - w), 0.0, 1e-12);
  }
  // The horizon maps to the unit circle, the pole to the centre.
  EXPECT_NEAR(glm::length(parabolic_from_direction({1, 0, 0})), 1.0, 1e-15);
  EXPECT_NEAR(glm::length(parabolic_from_direction({0, 0, 1})), 0.0, 1e-15);
}
