#include "roadlux/support/read_file.hpp"
#include "roadlux/headlamps/assessment.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "roadlux/support/atomic_file.hpp"
#include "roadlux/support/resources.hpp"

namespace roadlux::headlamps {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

bool inside(const std::vector<std::pair<double, double>>& poly, double x, double y) {
  bool in = false;
  for (size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const auto [xi, yi] = poly[i];
    const auto [xj, yj] = poly[j];
    if ((yi > y) != (yj > y) && x < (xj - xi) * (y - yi) / (yj - yi) + xi) in = !in;
  }
  return in;
}

glm::dvec3 screen_point(const MountedLamp& lamp, double distance_m, double h_deg, double v_deg) {
  return lamp.position_m + distance_m * direction_from_angles(PhotometricType::kA, h_deg, v_deg);
}

json grid_json(const IsoluxGrid& g) {
  return {{"x0", g.x0}, {"x1", g.x1}, {"y0", g.y0}, {"y1", g.y1}, {"nx", g.nx}, {"ny", g.ny}, {"lx", g.lx}};
}

json road_json(const RoadLayout& r) {
  json lines = json::array();
  for (int k = 0; k <= r.lanes; ++k) lines.push_back(r.right_edge_y() + k * r.lane_width_m);
  return {{"lane_lines_y", lines}, {"right_edge_y", r.right_edge_y()}, {"left_edge_y", r.left_edge_y()}};
}

struct Assessed {
  json j;
  IsoluxGrid grid;
  std::optional<IsoluxGrid> rendered;
  std::vector<LampTestResult> screen;
};

Assessed assess_one(const LampSet& set, const AssessOptions& opt, const TestTable& table, const std::string& exr_path) {
  Assessed a;
  json lamps = json::array();
  for (const auto& l : set.lamps) {
    const auto s = summarize(*l.photometry);
    lamps.push_back({{"id", l.id}, {"name", l.name}, {"beam", role_name(l.role)}, {"file", l.file},
                     {"position_m", {l.position_m.x, l.position_m.y, l.position_m.z}}, {"yaw_deg", l.yaw_deg},
                     {"pitch_deg", l.pitch_deg}, {"dimming", l.dimming}, {"flux_lm", s.flux_lm}, {"max_cd", s.max_cd}});
  }
  a.j = {{"lamp_set", set.name}, {"source", set.source}, {"beam", role_name(opt.role)},
         {"levelling_pitch_deg", set.levelling_pitch_deg}, {"lamps", lamps}};
  if (opt.role == BeamRole::kLow) {
    a.screen = screen_test(set, opt.role, table);
    json screen = json::array();
    bool all = true;
    for (const auto& r : a.screen) {
      json pts = json::array();
      for (const auto& p : r.points)
        pts.push_back({{"name", p.name}, {"h_deg", p.h_deg}, {"v_deg", p.v_deg}, {"cd", p.cd},
                       {"limit", p.is_max ? "max" : "min"}, {"limit_cd", p.limit_cd}, {"pass", p.pass}});
      screen.push_back({{"lamp_id", r.lamp_id}, {"lamp", r.lamp_name}, {"points", pts}, {"pass", r.pass}});
      all = all && r.pass;
    }
    a.j["unece"] = {{"table", table.name}, {"source", table.source}, {"screen_distance_m", table.screen_distance_m},
                    {"lamps", screen}, {"pass", all}};
  }
  a.grid = isolux_grid(set, opt.role, 0.0, 120.0, -20.0, 20.0, 481, 161);
  if (opt.render_isolux) {
    auto r = opt.render_isolux(set, opt.role, a.grid, exr_path);
    if (!r) {
      a.j["rendered"] = {{"error", r.message()}};
    } else {
      a.rendered = std::move(*r);
      const IsoluxComparison c = compare_isolux(*a.rendered, a.grid, 1.0);
      a.j["rendered"] = {{"exr", fs::path(exr_path).filename().string()}, {"where", "CPU illuminance >= 1 lx"},
                         {"nodes", c.nodes}, {"max_abs_diff_lx", c.max_abs_diff_lx}, {"rel_diff_p95", c.rel_diff_p95},
                         {"rel_diff_max", c.rel_diff_max}};
    }
  }
  double emax = 0;
  for (double e : a.grid.lx) emax = std::max(emax, e);
  a.j["isolux"] = {{"x_range_m", {a.grid.x0, a.grid.x1}}, {"y_range_m", {a.grid.y0, a.grid.y1}},
                   {"step_m", (a.grid.x1 - a.grid.x0) / (a.grid.nx - 1)}, {"max_lx", emax}};
  json ranges = json::object();
  for (const auto& r : edge_ranges(set, opt.role, {5.0, 3.0, 1.0}))
    ranges[fmt::format("{:g}_lx", r.threshold_lx)] = {{"right_edge_m", r.right_edge_m}, {"left_edge_m", r.left_edge_m}};
  a.j["range_m"] = ranges;
  a.j["range_note"] = "farthest distance ahead of the vehicle origin where the threshold is met, 0.25 m above the road "
                      "edge, sensor facing the vehicle";
  json glare = json::array();
  for (const auto& g : oncoming_glare(set, opt.role)) glare.push_back({{"distance_m", g.distance_m}, {"lx", g.lx}});
  a.j["oncoming_eye_lx"] = glare;
  return a;
}

std::string fmt_cd(double v) { return fmt::format("{:.0f}", v); }

std::string markdown(const json& a, const json* b) {
  std::string md = fmt::format("# Headlight assessment: {}\n\n", a["lamp_set"].get<std::string>());
  if (b) md = fmt::format("# Headlight assessment: {} (A) against {} (B)\n\n", a["lamp_set"].get<std::string>(),
                          (*b)["lamp_set"].get<std::string>());
  md += fmt::format("Beam: {}. Flat road, vehicle in the right lane of a {}-lane road. Numbers from the photometric "
                    "model (no rendering).\n\n", a["beam"].get<std::string>(), 2);
  auto sets = b ? std::vector<std::pair<std::string, const json*>>{{"A", &a}, {"B", b}}
                : std::vector<std::pair<std::string, const json*>>{{"", &a}};
  if (a.contains("unece")) {
    md += "## UNECE test points (25 m screen)\n\n";
    md += a["unece"]["source"].get<std::string>() + "\n\n";
    md += "| set | lamp | point | H (deg) | V (deg) | cd | limit | result |\n|---|---|---|---|---|---|---|---|\n";
    for (const auto& [tag, s] : sets)
      for (const auto& l : (*s)["unece"]["lamps"])
        for (const auto& p : l["points"])
          md += fmt::format("| {} | {} | {} | {:.2f} | {:.2f} | {} | {} {} | {} |\n", tag.empty() ? "-" : tag,
                            l["lamp"].get<std::string>(), p["name"].get<std::string>(), p["h_deg"].get<double>(),
                            p["v_deg"].get<double>(), fmt_cd(p["cd"].get<double>()),
                            p["limit"].get<std::string>() == "max" ? "≤" : "≥", fmt_cd(p["limit_cd"].get<double>()),
                            p["pass"].get<bool>() ? "pass" : "**FAIL**");
    md += "\n";
  }
  md += "## Range along the road edges (0.25 m high, facing the vehicle)\n\n| set | threshold | right edge (m) | left edge (m) |\n|---|---|---|---|\n";
  for (const auto& [tag, s] : sets)
    for (const auto& [k, v] : (*s)["range_m"].items())
      md += fmt::format("| {} | {} | {:.1f} | {:.1f} |\n", tag.empty() ? "-" : tag, k, v["right_edge_m"].get<double>(),
                        v["left_edge_m"].get<double>());
  md += "\n## Illuminance at an oncoming driver's eye (1.1 m, oncoming lane)\n\n| distance (m) |";
  for (const auto& [tag, s] : sets) md += fmt::format(" {} lx |", tag.empty() ? "" : tag);
  md += "\n|---|";
  for (size_t k = 0; k < sets.size(); ++k) md += "---|";
  md += "\n";
  for (size_t i = 0; i < a["oncoming_eye_lx"].size(); ++i) {
    md += fmt::format("| {:.0f} |", a["oncoming_eye_lx"][i]["distance_m"].get<double>());
    for (const auto& [tag, s] : sets) md += fmt::format(" {:.3f} |", (*s)["oncoming_eye_lx"][i]["lx"].get<double>());
    md += "\n";
  }
  md += "\n## Isolux diagrams\n\n";
  md += b ? "![A](isolux_A.png)\n![B](isolux_B.png)\n![A - B](isolux_difference.png)\n" : "![isolux](isolux.png)\n";
  if (a.contains("unece")) md += b ? "\n![screen A](screen_A.png)\n![screen B](screen_B.png)\n" : "\n![screen](screen.png)\n";
  if (a.contains("rendered")) {
    md += "\n## Rendered by the server's renderer\n\nA white Lambertian road (rho = 1) under the same lamps, drawn from above; "
          "E = pi L. Against the CPU model where it gives at least 1 lx:\n\n| set | nodes | max abs diff (lx) | p95 relative | max relative |\n|---|---|---|---|---|\n";
    for (const auto& [tag, s] : sets) {
      const json& r = (*s)["rendered"];
      md += fmt::format("| {} | {} | {:.4f} | {:.2e} | {:.2e} |\n", tag.empty() ? "-" : tag, r["nodes"].get<size_t>(),
                        r["max_abs_diff_lx"].get<double>(), r["rel_diff_p95"].get<double>(), r["rel_diff_max"].get<double>());
    }
    md += b ? "\n![rendered A](isolux_rendered_A.png)\n![rendered A minus CPU](isolux_rendered_minus_cpu_A.png)\n"
              "![rendered B](isolux_rendered_B.png)\n![rendered B minus CPU](isolux_rendered_minus_cpu_B.png)\n"
            : "\n![rendered](isolux_rendered.png)\n![rendered minus CPU](isolux_rendered_minus_cpu.png)\n";
  }
  return md;
}

json screen_json(const LampSet& set, const Assessed& a, const TestTable& table) {
  json lamps = json::array();
  for (const auto& lamp : set.lamps) {
    if (lamp.role != BeamRole::kLow) continue;
    const int nh = 401, nv = 141;  // H -20..20, V -8..6 by 0.1 deg
    std::vector<double> cd(static_cast<size_t>(nh) * nv);
    for (int j = 0; j < nv; ++j)
      for (int i = 0; i < nh; ++i)
        cd[static_cast<size_t>(j) * nh + i] =
            set.intensity_towards(lamp, screen_point(lamp, table.screen_distance_m, -20.0 + 0.1 * i, -8.0 + 0.1 * j));
    json pts = json::array();
    for (const auto& r : a.screen)
      if (r.lamp_id == lamp.id)
        for (const auto& p : r.points) pts.push_back({{"name", p.name}, {"h", p.h_deg}, {"v", p.v_deg}, {"pass", p.pass}});
    json zones = json::array();
    for (const auto& z : table.zones) {
      json poly = json::array();
      for (const auto& [h, v] : z.polygon_deg) poly.push_back({h, v});
      zones.push_back({{"name", z.name}, {"polygon", poly}});
    }
    lamps.push_back({{"name", lamp.name}, {"h0", -20.0}, {"h1", 20.0}, {"v0", -8.0}, {"v1", 6.0}, {"nh", nh}, {"nv", nv},
                     {"cd", cd}, {"points", pts}, {"zones", zones}});
  }
  return {{"title", set.name}, {"lamps", lamps}};
}

}  // namespace

Result<TestTable> load_test_table(const std::string& path) {
  try {
    auto text = support::read_regular_file(path, 1u << 20, "test-point table");
    if (!text) return text.error();
    const json j = json::parse(*text);
    TestTable t;
    t.name = j.at("name");
    t.source = j.at("source");
    t.screen_distance_m = j.value("screen_distance_m", 25.0);
    for (const auto& p : j.at("points"))
      t.points.push_back({p.at("name"), p.at("h_deg"), p.at("v_deg"), p.at("limit") == "max", p.at("cd")});
    for (const auto& z : j.value("zones", json::array())) {
      TestZone zone{z.at("name"), z.at("limit") == "max", z.at("cd"), {}};
      for (const auto& v : z.at("polygon_deg")) zone.polygon_deg.push_back({v.at(0), v.at(1)});
      t.zones.push_back(zone);
    }
    return t;
  } catch (const json::exception& e) {
    return make_error(fmt::format("{}: {}", path, e.what()));
  }
}

std::vector<LampTestResult> screen_test(const LampSet& set, BeamRole role, const TestTable& table) {
  std::vector<LampTestResult> out;
  for (const auto& lamp : set.lamps) {
    if (lamp.role != role) continue;
    LampTestResult r{lamp.id, lamp.name, {}, true};
    for (const auto& p : table.points) {
      const double cd = set.intensity_towards(lamp, screen_point(lamp, table.screen_distance_m, p.h_deg, p.v_deg));
      const bool pass = p.is_max ? cd <= p.limit_cd : cd >= p.limit_cd;
      r.points.push_back({p.name, p.h_deg, p.v_deg, cd, p.limit_cd, p.is_max, pass});
      r.pass = r.pass && pass;
    }
    for (const auto& z : table.zones) {
      double hmin = 1e9, hmax = -1e9, vmin = 1e9, vmax = -1e9;
      for (const auto& [h, v] : z.polygon_deg) hmin = std::min(hmin, h), hmax = std::max(hmax, h), vmin = std::min(vmin, v), vmax = std::max(vmax, v);
      PointResult worst{z.name, 0, 0, z.is_max ? -1.0 : 1e30, z.limit_cd, z.is_max, true};
      for (double h = hmin; h <= hmax + 1e-9; h += 0.1)
        for (double v = vmin; v <= vmax + 1e-9; v += 0.1) {
          if (!inside(z.polygon_deg, h, v)) continue;
          const double cd = set.intensity_towards(lamp, screen_point(lamp, table.screen_distance_m, h, v));
          if (z.is_max ? cd > worst.cd : cd < worst.cd) worst.cd = cd, worst.h_deg = h, worst.v_deg = v;
        }
      worst.pass = z.is_max ? worst.cd <= z.limit_cd : worst.cd >= z.limit_cd;
      worst.name = z.name + " (worst point)";
      r.points.push_back(worst);
      r.pass = r.pass && worst.pass;
    }
    out.push_back(std::move(r));
  }
  return out;
}

IsoluxComparison compare_isolux(const IsoluxGrid& rendered, const IsoluxGrid& cpu, double floor_lx) {
  IsoluxComparison c;
  std::vector<double> rel;
  for (size_t i = 0; i < cpu.lx.size() && i < rendered.lx.size(); ++i) {
    if (!(cpu.lx[i] >= floor_lx)) continue;
    const double d = std::abs(rendered.lx[i] - cpu.lx[i]);
    c.max_abs_diff_lx = std::max(c.max_abs_diff_lx, d);
    rel.push_back(d / cpu.lx[i]);
  }
  c.nodes = rel.size();
  if (!rel.empty()) {
    std::sort(rel.begin(), rel.end());
    c.rel_diff_p95 = rel[static_cast<size_t>(0.95 * static_cast<double>(rel.size() - 1))];
    c.rel_diff_max = rel.back();
  }
  return c;
}

IsoluxGrid isolux_grid(const LampSet& set, BeamRole role, double x0, double x1, double y0, double y1, int nx, int ny) {
  IsoluxGrid g{x0, x1, y0, y1, nx, ny, {}};
  g.lx.resize(static_cast<size_t>(nx) * ny);
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const glm::dvec3 p(x0 + (x1 - x0) * i / (nx - 1), y0 + (y1 - y0) * j / (ny - 1), 0.0);
      g.lx[static_cast<size_t>(j) * nx + i] = set.illuminance_lx(role, p, {0, 0, 1});
    }
  return g;
}

std::vector<EdgeRange> edge_ranges(const LampSet& set, BeamRole role, const std::vector<double>& thresholds) {
  std::vector<EdgeRange> out;
  for (double t : thresholds) out.push_back({t, 0.0, 0.0});
  for (double x = 0.0; x <= 300.0 + 1e-9; x += 0.1) {
    const double er = set.illuminance_lx(role, {x, set.road.right_edge_y(), 0.25}, {-1, 0, 0});
    const double el = set.illuminance_lx(role, {x, set.road.left_edge_y(), 0.25}, {-1, 0, 0});
    for (auto& r : out) {
      if (er >= r.threshold_lx) r.right_edge_m = x;
      if (el >= r.threshold_lx) r.left_edge_m = x;
    }
  }
  return out;
}

std::vector<GlarePoint> oncoming_glare(const LampSet& set, BeamRole role) {
  std::vector<GlarePoint> out;
  for (double d = 25.0; d <= 200.0 + 1e-9; d += 25.0)
    out.push_back({d, set.illuminance_lx(role, {d, set.road.oncoming_lane_y(), 1.1}, {-1, 0, 0})});
  return out;
}

Result<AssessOutput> assess(const LampSet& a, const LampSet* b, const AssessOptions& opt) {
  std::string table_path = opt.test_table_path;
  if (table_path.empty()) {
    auto shipped = support::find_resource("headlamps/unece_r112_class_b_passing_beam.json");
    if (!shipped) return shipped.error();
    table_path = shipped->string();
  }
  auto table = load_test_table(table_path);
  if (!table) return table.error();
  for (const LampSet* s : {&a, b}) {
    if (!s) continue;
    if (std::none_of(s->lamps.begin(), s->lamps.end(), [&](const MountedLamp& l) { return l.role == opt.role; }))
      return make_error(fmt::format("{}: no lamp with beam \"{}\"", s->source, role_name(opt.role)));
  }
  const fs::path dir(opt.report_dir);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return make_error("cannot create " + dir.string() + ": " + ec.message());
  Assessed ra = assess_one(a, opt, *table, (dir / (b ? "rendered_A_lx.exr" : "rendered_lx.exr")).string());
  std::optional<Assessed> rb;
  if (b) rb = assess_one(*b, opt, *table, (dir / "rendered_B_lx.exr").string());
  for (const Assessed* r : {&ra, rb ? &*rb : nullptr})
    if (r && r->j.contains("rendered") && r->j["rendered"].contains("error"))
      return make_error("rendered isolux: " + r->j["rendered"]["error"].get<std::string>());
  json report = b ? json{{"a", ra.j}, {"b", rb->j}} : ra.j;
  AssessOutput out;
  json images = json::object();
  // Plot data: one JSON file per picture; the CLI layer draws them (support::run_plot_script).
  auto add_plot = [&](const std::string& kind, const std::string& png, const json& data) -> Result<void> {
    const fs::path data_path = dir / (png + ".json");
    if (auto w = support::write_file_atomically(data_path, data.dump()); !w) return w;
    out.plots.push_back({kind, data_path.string(), (dir / png).string()});
    return {};
  };
  auto isolux = [&](const Assessed& r, const LampSet& s, const std::string& png) {
    return add_plot("isolux", png,
                    {{"title", fmt::format("{} — {} beam, horizontal illuminance", s.name, role_name(opt.role))},
                     {"grid", grid_json(r.grid)}, {"road", road_json(s.road)}, {"levels_lx", {1, 3, 5, 10, 20}}});
  };
  auto screen = [&](const Assessed& r, const LampSet& s, const std::string& png) {
    return add_plot("screen", png, screen_json(s, r, *table));
  };
  const bool low = opt.role == BeamRole::kLow;
  Result<void> w;
  // With --rendered: the renderer's isolux beside the CPU one, and rendered minus CPU.
  auto rendered = [&](const Assessed& r, const LampSet& s, const std::string& suffix) -> Result<void> {
    if (!r.rendered) return {};
    IsoluxGrid diff = *r.rendered;
    for (size_t i = 0; i < diff.lx.size(); ++i) diff.lx[i] -= r.grid.lx[i];
    if (auto v = add_plot("isolux", "isolux_rendered" + suffix + ".png",
                          {{"title", fmt::format("{} — {} beam, rendered by the server's renderer", s.name, role_name(opt.role))},
                           {"grid", grid_json(*r.rendered)}, {"road", road_json(s.road)}, {"levels_lx", {1, 3, 5, 10, 20}}});
        !v)
      return v;
    if (auto v = add_plot("difference", "isolux_rendered_minus_cpu" + suffix + ".png",
                          {{"title", fmt::format("{}: rendered minus CPU model", s.name)},
                           {"note", " (red: rendered brighter)"}, {"colorbar", "E_rendered - E_CPU (lx)"},
                           {"crop_lx", 0.002},
                           {"grid", grid_json(diff)}, {"road", road_json(s.road)}, {"levels_lx", {-0.01, 0.01}}});
        !v)
      return v;
    images["isolux_rendered" + suffix] = "isolux_rendered" + suffix + ".png";
    images["rendered_minus_cpu" + suffix] = "isolux_rendered_minus_cpu" + suffix + ".png";
    return {};
  };
  if (!(w = rendered(ra, a, b ? "_A" : "")) || (rb && !(w = rendered(*rb, *b, "_B")))) return w.error();
  if (!b) {
    if (!(w = isolux(ra, a, "isolux.png")) || (low && !(w = screen(ra, a, "screen.png")))) return w.error();
    images["isolux"] = "isolux.png";
    if (low) images["screen"] = "screen.png";
  } else {
    if (!(w = isolux(ra, a, "isolux_A.png")) || !(w = isolux(*rb, *b, "isolux_B.png"))) return w.error();
    if (low && (!(w = screen(ra, a, "screen_A.png")) || !(w = screen(*rb, *b, "screen_B.png")))) return w.error();
    IsoluxGrid diff = ra.grid;
    for (size_t i = 0; i < diff.lx.size(); ++i) diff.lx[i] -= rb->grid.lx[i];
    w = add_plot("difference", "isolux_difference.png",
                 {{"title", fmt::format("{} minus {} — {} beam, lx", a.name, b->name, role_name(opt.role))},
                  {"grid", grid_json(diff)}, {"road", road_json(a.road)}, {"levels_lx", {-5, -3, -1, 1, 3, 5}}});
    if (!w) return w.error();
    images["isolux_a"] = "isolux_A.png";
    images["isolux_b"] = "isolux_B.png";
    images["difference"] = "isolux_difference.png";
    if (low) images["screen_a"] = "screen_A.png", images["screen_b"] = "screen_B.png";
  }
  report["images"] = images;
  out.report_json = report.dump(2) + "\n";
  if (!(w = support::write_file_atomically(dir / "report.json", out.report_json))) return w.error();
  if (!(w = support::write_file_atomically(dir / "report.md", markdown(ra.j, b ? &rb->j : nullptr)))) return w.error();
  return out;
}

}  // namespace roadlux::headlamps
