// The renderer's intensity table (lamp_table.hpp): what the GPU looks up, checked on the CPU.

#include <gtest/gtest.h>

#include <cmath>

#include "roadlux/headlamps/generate.hpp"
#include "roadlux/headlamps/lamp_table.hpp"

using namespace roadlux::headlamps;

TEST(LampTableTest, CoreNodesAndFileNodesComeBackExactly) {
  const Photometry p = generate_low_beam();
  const LampTable t = sample_lamp_table(p);
  // Every node of the generated grid inside the core is a core node: the table returns the
  // file's value there to float precision (relative 1e-6), cut-off included.
  int checked = 0;
  for (double h : p.horizontal_deg)
    for (double v : p.vertical_deg) {
      if (std::abs(h) > 45 || v < -5 || v > 2) continue;
      const double exact = p.intensity_at_angles(h, v);
      ASSERT_NEAR(t.lookup(h, v), exact, 1e-6 * exact + 1e-4) << "H " << h << " V " << v;
      ++checked;
    }
  EXPECT_GT(checked, 1000);
}

TEST(LampTableTest, ErrorOfTheShippedBeamsIsSmallInTheCoreAndReported) {
  for (const Photometry& p : {generate_low_beam(), generate_high_beam()}) {
    const LampTableError e = lamp_table_error(p, sample_lamp_table(p), 20000);
    // The core holds the file's nodes: only float rounding remains.
    EXPECT_LT(e.core.max_relative_above_1pct, 1e-5);
    // The periphery steps (0.25 x 0.2 deg) hold the generated H nodes (0.5 deg) and V nodes
    // (0.2 deg) too; the rest is float rounding and the few coarse V nodes below -20 deg.
    EXPECT_LT(e.periphery.max_relative_above_1pct, 1e-3);
    EXPECT_EQ(e.core.samples, 20000);
    EXPECT_NEAR(e.flux_outside_lm, 0.0, 1e-9);
  }
}

TEST(LampTableTest, NothingBehindTheLampAndZeroOutsideThePeriphery) {
  const LampTable t = sample_lamp_table(generate_high_beam());
  EXPECT_GT(t.lookup(glm::dvec3(1, 0, 0)), 1000.0);
  EXPECT_EQ(t.lookup(glm::dvec3(-1, 0, 0)), 0.0);
  EXPECT_EQ(t.lookup(glm::dvec3(-1e-9, 1, 0)), 0.0);
  EXPECT_EQ(t.lookup(0.0, 95.0), 0.0);
}

TEST(LampTableTest, CoarseTableErrorIsSeenByTheMeasure) {
  // A lamp whose light lies between periphery nodes: the measure must show the error, so that
  // a table too coarse for a file cannot pass unnoticed. A 0.1 deg wide spike at V = 10.1 deg
  // (between the 0.2 deg nodes 10.0 and 10.2).
  Photometry p = generate_high_beam();
  for (size_t h = 0; h < p.nh(); ++h)
    for (size_t v = 0; v < p.nv(); ++v) p.candela[h * p.nv() + v] = 1000.0;
  const LampTableError e = lamp_table_error(p, sample_lamp_table(p), 2000);
  EXPECT_LT(e.periphery.max_abs_cd, 0.01);  // uniform: exact
  // Now a sharp ridge off the table's nodes: insert file nodes at 10.05 and 10.15 deg.
  Photometry q = p;
  std::vector<double> vs;
  for (double v : p.vertical_deg) {
    vs.push_back(v);
    if (std::abs(v - 10.0) < 1e-9) vs.insert(vs.end(), {10.05, 10.1, 10.15});
  }
  q.vertical_deg = vs;
  q.candela.assign(q.nh() * q.nv(), 1000.0);
  for (size_t h = 0; h < q.nh(); ++h)
    for (size_t v = 0; v < q.nv(); ++v)
      if (std::abs(q.vertical_deg[v] - 10.1) < 1e-9) q.candela[h * q.nv() + v] = 50000.0;
  const LampTableError f = lamp_table_error(q, sample_lamp_table(q), 20000);
  EXPECT_GT(f.periphery.max_abs_cd, 10000.0);
}
