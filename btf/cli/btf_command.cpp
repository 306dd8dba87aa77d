// roadlux btf: make, import and look at BTFs.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <numbers>

#include <CLI/CLI.hpp>
#include <glm/geometric.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "roadlux/btf/btf_file.hpp"
#include "roadlux/btf/cli.hpp"
#include "roadlux/btf/import.hpp"
#include "roadlux/support/progress.hpp"
#include "roadlux/btf/synth.hpp"
#include "roadlux/support/atomic_file.hpp"

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>

namespace roadlux::btf {
namespace {

[[noreturn]] void fail(const std::string& message, int code = 2) { throw CLI::RuntimeError("roadlux btf: " + message, code); }

std::vector<Direction> sampling_from_name(const std::string& name) {
  if (name == "ubo2003") return ubo2003_directions();
  if (name == "ubo2014") return ubo2014_directions();
  int nt = 0, np = 0;
  double max_t = 0;
  if (std::sscanf(name.c_str(), "regular:%d,%d,%lf", &nt, &np, &max_t) == 3 && nt >= 2 && np >= 1 && max_t > 0 && max_t < 89)
    return regular_directions(nt, np, max_t);
  fail(fmt::format("--sampling {}: expected ubo2003, ubo2014 or regular:N_THETA,N_PHI,MAX_THETA_DEG (e.g. regular:7,12,75)", name));
}

// Writes an image (top row first, RGB float) as EXR (values kept) or PNG (display).
void write_image(const std::string& path, int w, int h, const std::vector<float>& rgb, bool png_display) {
  OIIO::ImageSpec spec(w, h, 3, OIIO::TypeDesc::FLOAT);
  OIIO::ImageBuf buf(spec, const_cast<float*>(rgb.data()));
  OIIO::ImageBuf out;
  if (png_display) {
    out = OIIO::ImageBufAlgo::colorconvert(buf, "linear", "sRGB");
  } else {
    out.copy(buf);
  }
  support::AtomicFile file(path, support::AtomicFile::Extension::kKeep);
  if (!out.write(file.temp_path().string(), png_display ? OIIO::TypeDesc::UINT8 : OIIO::TypeDesc::FLOAT))
    fail(fmt::format("cannot write {}: {}", path, out.geterror()));
  if (auto done = file.commit(); !done) fail(done.message());
}

bool is_png(const std::string& path) {
  std::string e = std::filesystem::path(path).extension().string();
  std::transform(e.begin(), e.end(), e.begin(), ::tolower);
  if (e == ".png") return true;
  if (e == ".exr") return false;
  fail(fmt::format("{}: the output must end in .png (display) or .exr (stored values)", path));
}

// Reads one light/view image of a BTF by streaming its chunks. Top row first.
std::vector<float> slice(BtfReader& r, size_t light, size_t view) {
  const BtfHeader& h = r.header();
  std::vector<float> img(h.texel_count() * 3), chunk;
  support::ProgressBar bar("slice", h.texel_count() > 65536);
  for (size_t c = 0; c < r.chunk_count(); ++c) {
    size_t first = 0, count = 0;
    if (auto rc = r.read_chunk(c, &chunk, &first, &count); !rc) fail(rc.message());
    for (size_t t = 0; t < count; ++t) {
      const size_t texel = first + t, x = texel % h.width, y = texel / h.width;
      const size_t row = static_cast<size_t>(h.height) - 1 - y;  // texture y up, image rows down
      for (int ch = 0; ch < 3; ++ch) img[(row * h.width + x) * 3 + ch] = chunk[t * h.values_per_texel() + h.index(light, view, ch)];
    }
    bar.update(static_cast<double>(c + 1), static_cast<double>(r.chunk_count()));
  }
  return img;
}

// For display: the apparent albedo pi B / cos(theta_i), so a Lambertian texel of albedo rho
// shows as rho whatever the light's elevation.
void to_apparent_albedo(std::vector<float>& img, const Direction& light) {
  const float s = static_cast<float>(std::numbers::pi / std::max(std::cos(light.theta_deg * std::numbers::pi / 180.0), 0.1));
  for (float& v : img) v = std::min(v * s, 1.0f);
}

size_t direction_index(const std::vector<Direction>& dirs, double theta, double phi) {
  size_t best = 0;
  double bd = 1e9;
  for (size_t i = 0; i < dirs.size(); ++i) {
    const double d = glm::length(dirs[i].vector() - Direction{theta, phi}.vector());
    if (d < bd) bd = d, best = i;
  }
  return best;
}

}  // namespace

void add_btf_command(CLI::App& app) {
  auto* btf = app.add_subcommand("btf", "BTF materials: synthesise, import, inspect");
  btf->require_subcommand(1);

  // synth
  {
    struct O {
      std::string material, material_file, heightfield, sampling = "ubo2003", out;
      double height_scale = 0.002, albedo = 0.3, tile_size = 0.05;
      std::string smooth_normals;  // "on", "off"; empty: the source's own choice
      std::string water_layer = "on";
      int size = 64, spp = 4, bounces = 0, resolution = 0;
      uint64_t seed = 1;
      bool as_float = false, no_zstd = false, quiet = false;
    };
    auto o = std::make_shared<O>();
    auto* c = btf->add_subcommand("synth", "Virtual acquisition: ray-trace a mesostructure under every light and view");
    c->footer("Materials: lambert, asphalt-dry, asphalt-wet, marking-paint, pavement-puddles (parameters: docs/formats.md).\n"
              "Example: roadlux btf synth --material asphalt-wet --size 64 --sampling ubo2003 --spp 4 -o wet.btf");
    auto* mat = c->add_option("--material", o->material, "Built-in material");
    auto* mfile = c->add_option("--material-file", o->material_file, "Material file (JSON with \"material\" and parameters)")
                      ->check(CLI::ExistingFile);
    auto* hf = c->add_option("--heightfield", o->heightfield, "Height map (16-bit PNG or EXR), square")->check(CLI::ExistingFile);
    mat->excludes(mfile)->excludes(hf);
    mfile->excludes(hf);
    c->add_option("--height-scale", o->height_scale, "With --heightfield: metres per unit of the map's value (PNG: 0..1)")
        ->capture_default_str();
    c->add_option("--albedo", o->albedo, "With --heightfield: Lambertian albedo")->capture_default_str()->check(CLI::Range(0.0, 1.0));
    c->add_option("--tile-size", o->tile_size, "With --heightfield: the map's side, metres")->capture_default_str();
    c->add_option("--smooth-normals", o->smooth_normals,
                  "on: interpolate vertex normals (a smooth surface); off: flat facets (a faceted profile, e.g. a V-groove, "
                  "exactly). Default: on, except lambert")
        ->check(CLI::IsMember({"on", "off"}));
    c->add_option("--water-layer", o->water_layer,
                  "on: a material with a water surface (asphalt-wet, pavement-puddles) gets the water's mirror reflection as an "
                  "analytic layer beside the BTF, and the BTF is written without it; off: the reflection stays in the BTF")
        ->capture_default_str()
        ->check(CLI::IsMember({"on", "off"}));
    c->add_option("--size", o->size, "Texels per side")->capture_default_str()->check(CLI::Range(1, 4096));
    c->add_option("--sampling", o->sampling, "ubo2003 | ubo2014 | regular:N_THETA,N_PHI,MAX_THETA_DEG")->capture_default_str();
    c->add_option("--spp", o->spp, "Jittered samples per texel and view")->capture_default_str()->check(CLI::Range(1, 4096));
    c->add_option("--bounces", o->bounces, "Interreflection bounces")->capture_default_str()->check(CLI::Range(0, 16));
    c->add_option("--seed", o->seed, "Random seed (same seed, same file)")->capture_default_str();
    c->add_option("--resolution", o->resolution, "Heightfield samples per side (default: 2 x size, 64..1024)");
    c->add_flag("--float", o->as_float, "Store float32 values (default half)");
    c->add_flag("--no-zstd", o->no_zstd, "Do not compress the chunks");
    c->add_flag("--quiet", o->quiet, "No progress bar");
    c->add_option("-o,--out", o->out, "Output .btf")->required();
    c->callback([o] {
      const int res = o->resolution > 0 ? o->resolution : std::clamp(2 * o->size, 64, 1024);
      std::optional<Result<Mesostructure>> m;
      nlohmann::json provenance = {{"tool", "roadlux btf synth"}, {"seed", o->seed}, {"spp", o->spp}, {"bounces", o->bounces},
                                   {"heightfield_resolution", res}};
      if (!o->heightfield.empty()) {
        m = heightfield_from_image(o->heightfield, o->height_scale, o->albedo, o->tile_size);
        provenance["heightfield"] = o->heightfield;
        provenance["height_scale_m"] = o->height_scale;
        provenance["albedo"] = o->albedo;
      } else if (!o->material_file.empty()) {
        m = load_material_file(o->material_file, res, o->seed);
        provenance["material_file"] = o->material_file;
      } else if (!o->material.empty()) {
        m = make_material(o->material, nlohmann::json::object(), res, o->seed, "--material");
        provenance["material"] = o->material;
      } else {
        fail("say what to acquire: --material NAME, --material-file F or --heightfield H.png");
      }
      if (!*m) fail(m->message());
      if (!o->smooth_normals.empty()) (*m)->smooth_normals = o->smooth_normals == "on";
      const Mesostructure& meso = **m;
      provenance["tile_size_m"] = meso.tile_size_m;
      // The mesh the rays met: its true resolution (an image's own size for --heightfield) and
      // its normal model.
      provenance["heightfield_resolution"] = meso.n;
      provenance["smooth_normals"] = meso.smooth_normals;
      const bool layer = o->water_layer == "on" && meso.water_level.has_value();
      provenance["water_layer"] = layer;
      WaterLayer water;
      SynthOptions so;
      so.water = layer ? &water : nullptr;
      so.size = o->size;
      so.lights = so.views = sampling_from_name(o->sampling);
      so.spp = o->spp;
      so.bounces = o->bounces;
      so.seed = o->seed;
      support::ProgressBar bar("synth", !o->quiet);
      so.progress = [&](int done, int total, double) { bar.update(done, total); };
      BtfHeader h;
      h.width = h.height = o->size;
      h.lights = so.lights;
      h.views = so.views;
      h.sampling_name = o->sampling;
      h.value_type = o->as_float ? ValueType::kFloat : ValueType::kHalf;
      h.tileable = true;
      h.zstd = !o->no_zstd;
      h.provenance_json = provenance.dump();
      auto w = BtfWriter::create(o->out, h);
      if (!w) fail(w.message());
      auto synth = synthesize(meso, so, [&](const float* v, size_t n) { return (*w)->write_texels(v, n); });
      if (!synth) fail(synth.message());
      const SynthStats& st = *synth;
      if (layer)
        if (auto set = (*w)->set_water_layer(water); !set) fail(set.message());
      if (auto fin = (*w)->finish(); !fin) fail(fin.message());
      fmt::print("{}: {}x{} texels, {} lights x {} views{}, {:.1f} s, {:.2f} Mrays/s ({} primary, {} shadow, {} bounce), "
                 "peak memory {:.0f} MB\n",
                 o->out, o->size, o->size, h.lights.size(), h.views.size(), layer ? ", and the water layer" : "", st.seconds,
                 st.rays() / st.seconds / 1e6, st.primary_rays, st.shadow_rays, st.bounce_rays, support::peak_rss_mb());
    });
  }

  // info
  {
    auto file = std::make_shared<std::string>();
    auto json = std::make_shared<bool>(false);
    auto* c = btf->add_subcommand("info", "Dimensions, sampling, value range, size, non-finite values");
    c->add_option("file", *file, ".btf file")->required()->check(CLI::ExistingFile);
    c->add_flag("--json", *json, "Print JSON");
    c->callback([file, json] {
      auto opened = BtfReader::open(*file);
      if (!opened) fail(opened.message());
      auto& r = *opened;
      const BtfHeader& h = r->header();
      double lo = std::numeric_limits<double>::infinity(), hi = -lo, sum = 0;
      uint64_t nonfinite = 0, count = 0;
      std::vector<float> chunk;
      support::ProgressBar bar("info", !*json && h.texel_count() > 65536);
      for (size_t i = 0; i < r->chunk_count(); ++i) {
        size_t first = 0, n = 0;
        if (auto rc = r->read_chunk(i, &chunk, &first, &n); !rc) fail(rc.message());
        for (float v : chunk) {
          if (!std::isfinite(v)) {
            ++nonfinite;
            continue;
          }
          lo = std::min<double>(lo, v), hi = std::max<double>(hi, v), sum += v, ++count;
        }
        bar.update(static_cast<double>(i + 1), static_cast<double>(r->chunk_count()));
      }
      nlohmann::json lights = nlohmann::json::array(), views = nlohmann::json::array();
      for (const auto& d : h.lights) lights.push_back({d.theta_deg, d.phi_deg});
      for (const auto& d : h.views) views.push_back({d.theta_deg, d.phi_deg});
      const double raw8 = static_cast<double>(h.texel_count()) * h.values_per_texel();
      nlohmann::json j = {{"file", *file}, {"width", h.width}, {"height", h.height}, {"num_lights", h.lights.size()},
                          {"num_views", h.views.size()}, {"sampling", h.sampling_name},
                          {"value_type", h.value_type == ValueType::kHalf ? "half" : "float"}, {"tileable", h.tileable},
                          {"min", lo}, {"max", hi}, {"mean", count ? sum / count : 0.0}, {"nonfinite", nonfinite},
                          {"file_bytes", r->file_bytes()}, {"rgb8_bytes", raw8}, {"float_bytes", raw8 * 4},
                          {"compression", h.zstd ? "zstd" : "none"}, {"chunks", r->chunk_count()},
                          {"provenance", nlohmann::json::parse(h.provenance_json)}, {"lights", lights}, {"views", views}};
      if (const WaterLayer* wl = r->water_layer()) {
        double mean = 0;
        for (float v : wl->visibility) mean += v;
        j["water_layer"] = {{"ior", wl->params.ior}, {"level_m", wl->params.level_m},
                            {"source_half_angle_deg", wl->params.source_half_angle_deg},
                            {"mean_visibility", mean / std::max<size_t>(1, wl->visibility.size())}};
      }
      if (*json) {
        fmt::print("{}\n", j.dump(2));
        return;
      }
      fmt::print("{}: {}x{} texels, {} lights x {} views ({}), {} values, tileable {}\n", *file, h.width, h.height,
                 h.lights.size(), h.views.size(), h.sampling_name, j["value_type"].get<std::string>(), h.tileable);
      fmt::print("  B in [{:.4g}, {:.4g}] sr^-1, mean {:.4g}, non-finite {}\n", lo, hi, count ? sum / count : 0.0, nonfinite);
      fmt::print("  {:.2f} MB on disk ({} chunks, {}), {:.2f} MB as 8-bit RGB, {:.2f} MB as float\n", r->file_bytes() / 1e6,
                 r->chunk_count(), j["compression"].get<std::string>(), raw8 / 1e6, raw8 * 4 / 1e6);
      if (j.contains("water_layer"))
        fmt::print("  water layer: mean visibility {:.3f}, IOR {}, level {:.4g} m, acquired under a {} deg source\n",
                   j["water_layer"]["mean_visibility"].get<double>(), j["water_layer"]["ior"].get<double>(),
                   j["water_layer"]["level_m"].get<double>(), j["water_layer"]["source_half_angle_deg"].get<double>());
      fmt::print("  provenance: {}\n", h.provenance_json);
    });
  }

  // slice
  {
    struct O {
      std::string file, out;
      int light = 0, view = 0;
      bool with_water = false;
    };
    auto o = std::make_shared<O>();
    auto* c = btf->add_subcommand("slice", "One image of the BTF: .exr keeps the stored values, .png shows pi B / cos(theta_i)");
    c->add_flag("--with-water", o->with_water,
                "A file with a water layer: add W B_water (the water's mirror under the acquisition's source), as a renderer "
                "would; --light I --view J with J the mirror of I shows the peaks");
    c->add_option("file", o->file, ".btf file")->required()->check(CLI::ExistingFile);
    c->add_option("--light", o->light, "Light direction index")->required();
    c->add_option("--view", o->view, "View direction index")->required();
    c->add_option("-o,--out", o->out, "Output .exr or .png")->required();
    c->callback([o] {
      const bool png = is_png(o->out);
      auto opened = BtfReader::open(o->file);
      if (!opened) fail(opened.message());
      auto& r = *opened;
      const BtfHeader& h = r->header();
      if (o->light < 0 || o->light >= static_cast<int>(h.lights.size()) || o->view < 0 || o->view >= static_cast<int>(h.views.size()))
        fail(fmt::format("--light must be in 0..{} and --view in 0..{}", h.lights.size() - 1, h.views.size() - 1));
      auto img = slice(*r, static_cast<size_t>(o->light), static_cast<size_t>(o->view));
      if (o->with_water) {
        const WaterLayer* w = r->water_layer();
        if (!w) fail(o->file + " has no water layer (--with-water needs one: btf synth of a material with water)");
        const double b = water_lobe(h.lights[static_cast<size_t>(o->light)].vector(), h.views[static_cast<size_t>(o->view)].vector(),
                                    WaterLobe{w->params.ior, w->params.source_half_angle_deg * std::numbers::pi / 180.0, 0.0});
        for (size_t t = 0; t < h.texel_count(); ++t) {
          const size_t x = t % h.width, row = static_cast<size_t>(h.height) - 1 - t / h.width;  // as slice()
          for (int ch = 0; ch < 3; ++ch) img[(row * h.width + x) * 3 + ch] += static_cast<float>(w->at(t, static_cast<size_t>(o->view)) * b);
        }
      }
      if (png) to_apparent_albedo(img, h.lights[static_cast<size_t>(o->light)]);
      write_image(o->out, h.width, h.height, img, png);
      fmt::print("{}: light {} (theta {}, phi {}), view {} (theta {}, phi {})\n", o->out, o->light,
                 h.lights[static_cast<size_t>(o->light)].theta_deg, h.lights[static_cast<size_t>(o->light)].phi_deg, o->view,
                 h.views[static_cast<size_t>(o->view)].theta_deg, h.views[static_cast<size_t>(o->view)].phi_deg);
    });
  }

  // sheet
  {
    auto file = std::make_shared<std::string>();
    auto out = std::make_shared<std::string>();
    auto* c = btf->add_subcommand("sheet", "Contact sheet of 8 telling light/view pairs (PNG, apparent albedo)");
    c->add_option("file", *file, ".btf file")->required()->check(CLI::ExistingFile);
    c->add_option("-o,--out", *out, "Output .png")->required();
    c->callback([file, out] {
      auto opened = BtfReader::open(*file);
      if (!opened) fail(opened.message());
      auto& r = *opened;
      const BtfHeader& h = r->header();
      // Overhead, oblique and grazing light; retro (view along the light) and mirror pairs.
      struct Pair {
        double lt, lp, vt, vp;
        const char* what;
      };
      const Pair pairs[] = {{0, 0, 0, 0, "light 0, view 0"},          {45, 0, 0, 0, "light 45, view 0"},
                            {75, 0, 0, 0, "light 75, view 0"},        {60, 0, 60, 0, "retro 60 (back-scatter)"},
                            {60, 0, 60, 180, "mirror 60 (specular)"}, {75, 0, 75, 180, "mirror 75 (grazing)"},
                            {45, 90, 30, 270, "light 45/90, view 30/270"}, {30, 0, 75, 180, "light 30, view 75"}};
      const int cols = 4, rows = 2, w = h.width, hh = h.height;
      std::vector<float> sheet(static_cast<size_t>(cols * (w + 2)) * rows * (hh + 2) * 3, 0.15f);
      const int sw = cols * (w + 2);
      int k = 0;
      for (const auto& p : pairs) {
        const size_t li = direction_index(h.lights, p.lt, p.lp), vi = direction_index(h.views, p.vt, p.vp);
        auto img = slice(*r, li, vi);
        to_apparent_albedo(img, h.lights[li]);
        const int ox = (k % cols) * (w + 2) + 1, oy = (k / cols) * (hh + 2) + 1;
        for (int y = 0; y < hh; ++y)
          for (int x = 0; x < w; ++x)
            for (int ch = 0; ch < 3; ++ch)
              sheet[(static_cast<size_t>(oy + y) * sw + ox + x) * 3 + ch] = img[(static_cast<size_t>(y) * w + x) * 3 + ch];
        fmt::print("tile {} (row {}, column {}): {}: light {} (theta {}, phi {}), view {} (theta {}, phi {})\n", k, k / cols,
                   k % cols, p.what, li, h.lights[li].theta_deg, h.lights[li].phi_deg, vi, h.views[vi].theta_deg,
                   h.views[vi].phi_deg);
        ++k;
      }
      if (!is_png(*out)) fail("the contact sheet is a .png");
      write_image(*out, sw, rows * (hh + 2), sheet, true);
      fmt::print("{}\n", *out);
    });
  }

  add_import_commands(*btf);
  add_compress_commands(*btf);
}

}  // namespace roadlux::btf
