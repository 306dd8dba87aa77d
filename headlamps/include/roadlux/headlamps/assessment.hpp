#pragma once
// Headlight assessment on a flat road, in lux and candela, without rendering: the UNECE test
// points on the 25 m screen, an isolux grid of the road, range along the road edges, and the
// illuminance at an oncoming driver's eye.

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "roadlux/headlamps/lamp_set.hpp"
#include "roadlux/support/error.hpp"

namespace roadlux::headlamps {

struct TestPoint {
  std::string name;
  double h_deg = 0, v_deg = 0;
  bool is_max = true;  // limit is a maximum (else a minimum)
  double limit_cd = 0;
};
struct TestZone {
  std::string name;
  bool is_max = true;
  double limit_cd = 0;
  std::vector<std::pair<double, double>> polygon_deg;  // (H, V)
};
struct TestTable {
  std::string name, source;
  double screen_distance_m = 25;
  std::vector<TestPoint> points;
  std::vector<TestZone> zones;
};

Result<TestTable> load_test_table(const std::string& path);

struct PointResult {
  std::string name;
  double h_deg, v_deg;
  double cd;        // measured (model)
  double limit_cd;
  bool is_max;
  bool pass;
};
struct LampTestResult {
  int lamp_id;
  std::string lamp_name;
  std::vector<PointResult> points;  // zones report their worst point
  bool pass = true;
};

// Each lamp of the role alone, as on a goniometer: the direction of screen point (H, V) seen
// from the lamp along the vehicle axes (Type A angles), with its aim and the levelling applied.
std::vector<LampTestResult> screen_test(const LampSet& set, BeamRole role, const TestTable& table);

struct IsoluxGrid {
  double x0 = 0, x1 = 0, y0 = 0, y1 = 0;  // vehicle frame, m
  int nx = 0, ny = 0;
  std::vector<double> lx;                 // [j * nx + i], horizontal illuminance on the road
  double at(int i, int j) const { return lx[static_cast<size_t>(j) * nx + i]; }
};
IsoluxGrid isolux_grid(const LampSet& set, BeamRole role, double x0, double x1, double y0, double y1, int nx, int ny);

struct EdgeRange {
  double threshold_lx;
  double right_edge_m;  // farthest distance ahead where the threshold is still met; 0 if never
  double left_edge_m;
};
// IIHS-style: along the road edges 0.25 m above the ground, sensors facing the vehicle.
std::vector<EdgeRange> edge_ranges(const LampSet& set, BeamRole role, const std::vector<double>& thresholds_lx);

struct GlarePoint {
  double distance_m, lx;
};
// Illuminance at an oncoming driver's eye (1.1 m high, oncoming lane centre), facing the vehicle.
std::vector<GlarePoint> oncoming_glare(const LampSet& set, BeamRole role);

// Renders the road illuminance of `set`'s lamps of `role` on the nodes of `like` (same extent
// and steps), writes it as an EXR in lx to `exr_path`, and returns it. The visual server
// provides it (`lamp assess --rendered`); headlamps/ does not depend on the renderer.
using RenderIsolux = std::function<Result<IsoluxGrid>(const LampSet& set, BeamRole role, const IsoluxGrid& like,
                                                      const std::string& exr_path)>;

struct AssessOptions {
  BeamRole role = BeamRole::kLow;
  std::string report_dir;
  std::string test_table_path;  // default: the shipped R112 table (share/roadlux/headlamps)
  RenderIsolux render_isolux;   // set: also the rendered isolux, compared where E >= 1 lx
};

// Rendered against CPU where the CPU's illuminance is at least `floor_lx`.
struct IsoluxComparison {
  double max_abs_diff_lx = 0;
  double rel_diff_p95 = 0, rel_diff_max = 0;
  size_t nodes = 0;
};
IsoluxComparison compare_isolux(const IsoluxGrid& rendered, const IsoluxGrid& cpu, double floor_lx = 1.0);

// A picture to draw: the CLI runs plot_photometry.py KIND DATA PNG (plots belong to the CLI).
struct PlotJob {
  std::string kind, data_path, png_path;
};
struct AssessOutput {
  std::string report_json;
  std::vector<PlotJob> plots;  // data files written into the report directory
};

// Writes DIR/report.json, report.md and one JSON data file per picture.
Result<AssessOutput> assess(const LampSet& a, const LampSet* b, const AssessOptions& opt);

}  // namespace roadlux::headlamps
