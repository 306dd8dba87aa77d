// Headlamp airlight (airlight.hpp): the analytic single scattering of Sun et al. 2005 against
// quadrature of the single-scattering integral, exact and with the renderer's table.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include "roadlux/visual_server/airlight.hpp"
#include "roadlux/visual_server/frame_inputs.hpp"

using namespace roadlux::visual_server;
constexpr double kPi = std::numbers::pi;

namespace {

struct Geometry {
  double beta, dist, gamma, ray;
};

// V = 30...1000 m; lamp 2...300 m from the eye; 0.5...150 deg off the ray; rays ending at a
// surface 3...300 m away or going on forever.
std::vector<Geometry> geometries() {
  std::vector<Geometry> g;
  for (double v : {30.0, 60.0, 100.0, 300.0, 1000.0})
    for (double d : {2.0, 8.0, 30.0, 100.0, 300.0})
      for (double deg : {0.5, 2.0, 8.0, 25.0, 60.0, 110.0, 150.0})
        for (double ray : {3.0, 20.0, 80.0, 300.0, std::numeric_limits<double>::infinity()})
          g.push_back({kKoschmiederContrastLog / v, d, deg * kPi / 180.0, ray});
  return g;
}

double percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[static_cast<size_t>(q * static_cast<double>(v.size() - 1))];
}

}  // namespace

TEST(AirlightTest, FHasItsKnownValues) {
  EXPECT_NEAR(airlight_f(0.0, 1.0), 1.0, 1e-12);  // F(0, v) = v
  // F(1, pi/2) = integral_0^inf exp(-t) / (1 + t^2) dt = Ci(1) sin 1 + (pi/2 - Si(1)) cos 1.
  EXPECT_NEAR(airlight_f(1.0, 0.5 * kPi), 0.6214496242358134, 1e-9);
  // Large u: (1 + u) F -> 1.
  EXPECT_NEAR(1001.0 * airlight_f(1000.0, 0.5 * kPi), 1.0, 2e-3);
}

TEST(AirlightTest, AnalyticModelEqualsTheSingleScatteringIntegral) {
  double worst = 0;
  for (const Geometry& g : geometries()) {
    const double ref = point_airlight_quadrature(g.beta, 1000.0, g.dist, g.gamma, g.ray);
    const double got = point_airlight(g.beta, 1000.0, g.dist, g.gamma, g.ray);
    // Where the airlight can be seen (1e-6 cd/m2 per 1000 cd); below, the clamp holds it at
    // its bound, which is smaller still.
    if (ref < 1e-6) {
      EXPECT_LE(got, 1e-5) << g.beta << " " << g.dist << " " << g.gamma << " " << g.ray;
      continue;
    }
    const double rel = std::abs(got - ref) / ref;
    worst = std::max(worst, rel);
  }
  // Both sides are quadratures (F by Gauss-Legendre, the integral along the ray): 1e-4 is their
  // agreement at the sharpest geometry (0.5 deg from a lamp 2 m away: 1.1e-5).
  EXPECT_LT(worst, 1e-4);
}

TEST(AirlightTest, TabulatedModelWithinOnePercentMedianAndThreePercentP95) {
  const AirlightTable table = make_airlight_table(kAirlightTableS, kAirlightTableV);
  std::vector<double> rel;
  for (const Geometry& g : geometries()) {
    const double ref = point_airlight_quadrature(g.beta, 1000.0, g.dist, g.gamma, g.ray);
    // Only where the airlight is visible at all: above 1e-6 cd/m2 per 1000 cd.
    if (ref < 1e-6) continue;
    rel.push_back(std::abs(point_airlight(g.beta, 1000.0, g.dist, g.gamma, g.ray, &table) - ref) / ref);
  }
  ASSERT_GT(rel.size(), 600u);
  const double med = percentile(rel, 0.5), p95 = percentile(rel, 0.95);
  std::printf("table %dx%d: %zu geometries, median %.2e, p95 %.2e, max %.2e\n", kAirlightTableS, kAirlightTableV, rel.size(), med,
              p95, percentile(rel, 1.0));
  EXPECT_LT(med, 0.01);
  EXPECT_LT(p95, 0.03);
}
