// roadlux lamp: read, query, generate and assess headlamp photometry.

#include <cstdio>
#include <filesystem>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "roadlux/headlamps/assessment.hpp"
#include "roadlux/headlamps/cli.hpp"
#include "roadlux/headlamps/generate.hpp"
#include "roadlux/headlamps/lamp_table.hpp"
#include "roadlux/headlamps/photometry_io.hpp"
#include "roadlux/headlamps/point_source.hpp"
#include "roadlux/support/atomic_file.hpp"
#include "roadlux/support/plot.hpp"

namespace roadlux::headlamps {
namespace {

const char* type_name(PhotometricType t) {
  switch (t) {
    case PhotometricType::kA: return "A";
    case PhotometricType::kB: return "B";
    case PhotometricType::kC: return "C";
  }
  return "?";
}
const char* symmetry_name(HorizontalSymmetry s) {
  switch (s) {
    case HorizontalSymmetry::kNone: return "none";
    case HorizontalSymmetry::kRotational: return "rotational";
    case HorizontalSymmetry::kBilateral: return "bilateral";
    case HorizontalSymmetry::kBilateral90: return "bilateral-90-270";
    case HorizontalSymmetry::kQuadrant: return "quadrant";
  }
  return "?";
}

Photometry load_or_throw(const std::string& path) {
  auto p = load_photometry(path);
  if (!p) throw CLI::RuntimeError("roadlux lamp: " + p.message(), 2);
  return *p;
}

void write_atomically(const std::string& path, const std::string& text) {
  if (auto w = support::write_file_atomically(path, text); !w) throw CLI::RuntimeError("roadlux lamp: " + w.message(), 2);
}

}  // namespace

namespace {
RenderIsolux g_isolux_renderer;
}  // namespace

void set_isolux_renderer(RenderIsolux render) { g_isolux_renderer = std::move(render); }

void add_lamp_command(CLI::App& app) {
  auto* lamp = app.add_subcommand("lamp", "Headlamp photometry: read IES/EULUMDAT, query, generate, assess");
  lamp->require_subcommand(1);

  // info
  {
    struct O {
      std::string file;
      bool json = false;
      std::vector<int> texture;
      std::vector<double> half{30.0, 15.0};
      bool renderer_table = false;
    };
    auto o = std::make_shared<O>();
    auto* c = lamp->add_subcommand("info", "Format, grid, flux (integrated and the file's), maximum, beam spread");
    c->add_option("file", o->file, "IES (.ies) or EULUMDAT (.ldt) file")->required()->check(CLI::ExistingFile);
    c->add_flag("--json", o->json, "Print JSON");
    c->add_option("--texture", o->texture, "Also sample an intensity texture of WxH nodes and report its error")
        ->delimiter('x')->expected(2);
    c->add_option("--texture-half", o->half, "Half range H,V of the texture, degrees (Type A angles)")->delimiter(',')->expected(2);
    c->add_flag("--renderer-table", o->renderer_table,
                "Also report the error of the renderer's intensity table (fine core + periphery, see lamp_table.hpp)");
    c->callback([o] {
      const Photometry p = load_or_throw(o->file);
      const PhotometrySummary s = summarize(p);
      nlohmann::json j = {
          {"file", o->file},
          {"format", p.format == FileFormat::kEulumdat ? "EULUMDAT" : "IES"},
          {"format_version", p.format_version},
          {"photometric_type", type_name(p.type)},
          {"num_vertical", p.nv()},
          {"num_horizontal", p.nh()},
          {"vertical_range_deg", {p.vertical_deg.front(), p.vertical_deg.back()}},
          {"horizontal_range_deg", {p.horizontal_deg.front(), p.horizontal_deg.back()}},
          {"symmetry", symmetry_name(p.symmetry)},
          {"vertical_mirror", p.vertical_mirror},
          {"tilt", p.tilt},
          {"max_cd", s.max_cd},
          {"max_at_deg", {s.max_horizontal_deg, s.max_vertical_deg}},
          {"flux_lm", s.flux_lm},
          {"file_lumens", p.file_lumens() ? nlohmann::json(*p.file_lumens()) : nlohmann::json(nullptr)},
          {"beam_spread_deg", {{"horizontal_50pct", s.spread50_horizontal_deg}, {"vertical_50pct", s.spread50_vertical_deg},
                               {"horizontal_10pct", s.spread10_horizontal_deg}, {"vertical_10pct", s.spread10_vertical_deg}}},
      };
      if (p.file_lumens()) j["flux_to_file_lumens"] = s.flux_lm / *p.file_lumens();
      nlohmann::json kw = nlohmann::json::object();
      for (const auto& [k, v] : p.keywords)
        if (!k.empty()) kw[k] = v;
      j["keywords"] = kw;
      if (o->texture.size() == 2) {
        const auto t = sample_intensity_texture(p, o->texture[0], o->texture[1], o->half[0], o->half[1]);
        const auto e = texture_error(p, t, 20000);
        j["texture"] = {{"width", t.width}, {"height", t.height}, {"half_range_deg", {t.half_h_deg, t.half_v_deg}},
                        {"bytes", t.cd.size() * sizeof(float)}, {"max_abs_error_cd", e.max_abs_cd}, {"rms_error_cd", e.rms_cd},
                        {"max_relative_error_where_above_1pct", e.max_relative_above_1pct}, {"samples", e.samples}};
      }
      if (o->renderer_table) {
        const LampTable t = sample_lamp_table(p);
        const LampTableError e = lamp_table_error(p, t, 20000);
        auto region = [](const TextureError& r, const AngularGrid& g) {
          return nlohmann::json{{"h_range_deg", {g.h0_deg, g.h1_deg()}}, {"v_range_deg", {g.v0_deg, g.v1_deg()}},
                                {"step_deg", {g.step_h_deg, g.step_v_deg}}, {"nodes", {g.nh, g.nv}},
                                {"max_abs_error_cd", r.max_abs_cd}, {"rms_error_cd", r.rms_cd},
                                {"max_relative_error_where_above_1pct", r.max_relative_above_1pct}, {"samples", r.samples}};
        };
        j["renderer_table"] = {{"core", region(e.core, kLampTableCore)},
                               {"periphery", region(e.periphery, kLampTablePeriphery)},
                               {"bytes", (t.core.size() + t.periphery.size()) * sizeof(float)},
                               {"flux_behind_lamp_lm", e.flux_outside_lm}};
      }
      if (o->json) {
        fmt::print("{}\n", j.dump(2));
        return;
      }
      fmt::print("{}: {} {}, Type {}, {} vertical x {} horizontal angles (V {}..{}, H {}..{}), symmetry {}\n", o->file,
                 j["format"].get<std::string>(), p.format_version, type_name(p.type), p.nv(), p.nh(), p.vertical_deg.front(),
                 p.vertical_deg.back(), p.horizontal_deg.front(), p.horizontal_deg.back(), symmetry_name(p.symmetry));
      fmt::print("  maximum {:.0f} cd at H {:g}, V {:g}\n", s.max_cd, s.max_horizontal_deg, s.max_vertical_deg);
      fmt::print("  flux {:.1f} lm (integrated){}\n", s.flux_lm,
                 p.file_lumens() ? fmt::format(", file says {:.1f} lm (ratio {:.4f})", *p.file_lumens(), s.flux_lm / *p.file_lumens())
                                 : std::string(", absolute photometry (no lumens in the file)"));
      fmt::print("  beam spread: 50 % {:.2f} x {:.2f} deg, 10 % {:.2f} x {:.2f} deg (horizontal x vertical)\n",
                 s.spread50_horizontal_deg, s.spread50_vertical_deg, s.spread10_horizontal_deg, s.spread10_vertical_deg);
      if (j.contains("texture"))
        fmt::print("  texture {}x{} over +-{} x +-{} deg: max error {:.2f} cd, rms {:.3f} cd, max relative {:.4f} where I > 1 % max\n",
                   o->texture[0], o->texture[1], o->half[0], o->half[1], j["texture"]["max_abs_error_cd"].get<double>(),
                   j["texture"]["rms_error_cd"].get<double>(), j["texture"]["max_relative_error_where_above_1pct"].get<double>());
      if (j.contains("renderer_table")) {
        const auto& rt = j["renderer_table"];
        for (const char* name : {"core", "periphery"}) {
          const auto& r = rt[name];
          fmt::print("  renderer table {} (H {}..{}, V {}..{} deg by {} x {}): max error {:.2f} cd, rms {:.3f} cd, max relative {:.4f} where I > 1 % max\n",
                     name, r["h_range_deg"][0].get<double>(), r["h_range_deg"][1].get<double>(), r["v_range_deg"][0].get<double>(),
                     r["v_range_deg"][1].get<double>(), r["step_deg"][0].get<double>(), r["step_deg"][1].get<double>(),
                     r["max_abs_error_cd"].get<double>(), r["rms_error_cd"].get<double>(),
                     r["max_relative_error_where_above_1pct"].get<double>());
        }
        fmt::print("  renderer table: {:.1f} MB float; flux behind the lamp (not rendered) {:.2f} lm\n",
                   rt["bytes"].get<double>() / 1e6, rt["flux_behind_lamp_lm"].get<double>());
      }
    });
  }

  // intensity
  {
    auto file = std::make_shared<std::string>();
    auto at = std::make_shared<std::vector<double>>();
    auto* c = lamp->add_subcommand("intensity", "Intensity (cd) at angles in the file's own convention");
    c->add_option("file", *file, "IES or EULUMDAT file")->required()->check(CLI::ExistingFile);
    c->add_option("--at", *at, "H,V in degrees (Type C: C,gamma)")->delimiter(',')->expected(2)->required();
    c->callback([file, at] {
      const Photometry p = load_or_throw(*file);
      fmt::print("{:.6g}\n", p.intensity_at_angles((*at)[0], (*at)[1]));
    });
  }

  // illuminance
  {
    struct O {
      std::string file;
      std::vector<double> mount, at, normal;
    };
    auto o = std::make_shared<O>();
    auto* c = lamp->add_subcommand("illuminance", "Illuminance (lx) at a point from one lamp mounted on the vehicle");
    c->footer("Vehicle frame (ISO 8855: x forward, y left, z up), metres; yaw positive to the left, pitch positive down.\n"
              "Without --normal: the illuminance on a plane perpendicular to the ray (E = I / d^2).");
    c->add_option("file", o->file, "IES or EULUMDAT file")->required()->check(CLI::ExistingFile);
    c->add_option("--mount", o->mount, "Lamp position X,Y,Z (m) and aim YAW,PITCH (deg)")->delimiter(',')->expected(5)->required();
    c->add_option("--at", o->at, "Point X,Y,Z (m)")->delimiter(',')->expected(3)->required();
    c->add_option("--normal", o->normal, "Surface normal NX,NY,NZ")->delimiter(',')->expected(3);
    c->callback([o] {
      LampSet set;
      MountedLamp m;
      m.photometry = std::make_shared<const Photometry>(load_or_throw(o->file));
      m.position_m = {o->mount[0], o->mount[1], o->mount[2]};
      m.yaw_deg = o->mount[3];
      m.pitch_deg = o->mount[4];
      const glm::dvec3 at(o->at[0], o->at[1], o->at[2]);
      const double cd = set.intensity_towards(m, at);
      double lx = 0;
      if (o->normal.empty()) {
        lx = normal_illuminance_lx(cd, glm::length(at - m.position_m));
      } else {
        const glm::dvec3 n(o->normal[0], o->normal[1], o->normal[2]);
        if (glm::length(n) == 0) throw CLI::ValidationError("--normal", "must not be the zero vector");
        lx = surface_illuminance_lx(cd, m.position_m, at, n);
      }
      fmt::print("{:.6g}\n", lx);
    });
  }

  // assess
  {
    struct O {
      std::string lampset, compare, report, beam = "low", table;
      bool no_plots = false, rendered = false;
    };
    auto o = std::make_shared<O>();
    auto* c = lamp->add_subcommand("assess", "UNECE screen points, isolux, range, glare: JSON, PNGs, report.md");
    c->add_option("lampset", o->lampset, "Lamp set (JSON)")->required()->check(CLI::ExistingFile);
    c->add_option("--compare", o->compare, "A second lamp set to compare against")->check(CLI::ExistingFile);
    c->add_option("--report", o->report, "Output directory")->required();
    c->add_option("--beam", o->beam, "low or high")->check(CLI::IsMember({"low", "high", "fog"}))->capture_default_str();
    c->add_option("--table", o->table, "Test-point table (JSON; default: the shipped UNECE R112 class B table)")
        ->check(CLI::ExistingFile);
    c->add_flag("--no-plots", o->no_plots, "Skip the PNGs (they need python3-matplotlib)");
    c->add_flag("--rendered", o->rendered,
                "Also render the road illuminance with the server's renderer (EXR in lx, its isolux, rendered minus CPU; "
                "report.json gains \"rendered\")");
    c->callback([o] {
      auto a = load_lamp_set(o->lampset);
      if (!a) throw CLI::RuntimeError("roadlux lamp assess: " + a.message(), 2);
      std::optional<LampSet> b;
      if (!o->compare.empty()) {
        auto loaded = load_lamp_set(o->compare);
        if (!loaded) throw CLI::RuntimeError("roadlux lamp assess: " + loaded.message(), 2);
        b = std::move(*loaded);
      }
      AssessOptions opt;
      opt.role = o->beam == "high" ? BeamRole::kHigh : o->beam == "fog" ? BeamRole::kFog : BeamRole::kLow;
      opt.report_dir = o->report;
      opt.test_table_path = o->table;
      if (o->rendered) {
        if (!g_isolux_renderer) throw CLI::RuntimeError("roadlux lamp assess: --rendered: this build has no renderer", 2);
        opt.render_isolux = g_isolux_renderer;
      }
      const bool plots = !o->no_plots;
      fmt::print(stderr, "roadlux lamp assess: computing{}...\n", plots ? " and plotting" : "");
      auto out = assess(*a, b ? &*b : nullptr, opt);
      if (!out) throw CLI::RuntimeError("roadlux lamp assess: " + out.message(), 2);
      for (const PlotJob& p : out->plots) {
        if (plots) {
          auto r = support::run_plot_script("plot_photometry.py", {p.kind, p.data_path, p.png_path});
          if (!r) throw CLI::RuntimeError("roadlux lamp assess: " + r.message() + " (or --no-plots)", 2);
        }
        std::filesystem::remove(p.data_path);
      }
      fmt::print("{}/report.json, report.md{}\n", o->report, plots ? " and PNGs" : "");
    });
  }

  // generate
  {
    struct O {
      std::string kind, out;
      BeamParameters params;
      std::optional<double> peak;
    };
    auto o = std::make_shared<O>();
    auto* c = lamp->add_subcommand("generate", "Write a synthetic Type A IES lamp (low-beam or high-beam)");
    c->add_option("kind", o->kind, "low-beam or high-beam")->required()->check(CLI::IsMember({"low-beam", "high-beam"}));
    c->add_option("-o,--out", o->out, "Output .ies file")->required();
    c->add_option("--peak-cd", o->peak, "Peak intensity, cd (default 20000 low, 60000 high)");
    c->add_option("--spread", o->params.spread, "Scale of every angular width")->capture_default_str();
    c->callback([o] {
      BeamParameters p = o->params;
      if (o->kind == "high-beam") p.peak_cd = 60000;
      if (o->peak) p.peak_cd = *o->peak;
      const Photometry ph = o->kind == "low-beam" ? generate_low_beam(p) : generate_high_beam(p);
      write_atomically(o->out, write_ies(ph));
      fmt::print("{}: {} ({}x{} angles, max {:.0f} cd, {:.0f} lm)\n", o->out, o->kind, ph.nh(), ph.nv(), summarize(ph).max_cd,
                 luminous_flux_lm(ph));
    });
  }
}

}  // namespace roadlux::headlamps
