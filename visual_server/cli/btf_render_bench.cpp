// roadlux bench btf-render: the BTF road's cost per frame against the Phong baseline of the same
// views in the same run, and what leaving out each set saves (dry alone, wet alone, both blended).

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cli_util.hpp"
#include "roadlux/protocol/pose.hpp"
#include "roadlux/support/resources.hpp"
#include "roadlux/visual_server/cli.hpp"
#include "roadlux/visual_server/gl_context.hpp"
#include "roadlux/visual_server/btf_surface.hpp"
#include "roadlux/visual_server/renderer.hpp"
#include "roadlux/visual_server/sun.hpp"

namespace roadlux::visual_server {

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// A view of the road ahead from the driver's seat: sun, weather and beams.
v1::FrameState view_state(double sun_az_deg, double sun_el_deg, bool wet, double film_mm, bool lamps) {
  v1::FrameState s;
  protocol::set_pose({20.0, -1.75, 0.0}, {0.0, 0.0, 0.0}, s.mutable_ego_pose());
  s.mutable_sun()->mutable_direction()->set_azimuth_rad(sun_az_deg * kDeg);
  s.mutable_sun()->mutable_direction()->set_elevation_rad(sun_el_deg * kDeg);
  if (wet) {
    s.mutable_weather()->set_road_surface(v1::ROAD_SURFACE_WET);
    s.mutable_weather()->set_water_film_depth_m(film_mm * 1e-3);
  }
  for (uint32_t unit : {0u, 1u}) {
    auto* l = s.add_headlamps();
    l->set_id(unit);
    l->set_on(lamps);
    l->set_beam(v1::BEAM_LOW);
  }
  return s;
}

struct Row {
  std::string view, method, variant;
  double road_ms = 0, frame_ms = 0;
};

int bench_btf_render(int w, int h, int frames, const std::string& scene_arg, bool json) {
  std::string scene_path = scene_arg;
  if (scene_path.empty()) {
    auto found = support::find_resource("scenes/btf-country-road.json");
    if (!found) {
      fmt::print(stderr, "roadlux bench btf-render: {}\n", found.message());
      return 3;
    }
    scene_path = found->string();
  }
  auto scene = scenarios::load_scene_file(scene_path);
  if (!scene) {
    fmt::print(stderr, "roadlux bench btf-render: {}\n", scene.message());
    return 2;
  }
  scenarios::SceneDescription phong_scene = *scene;
  for (auto& m : phong_scene.materials) m.btf = {};
  auto gl = create_headless_context(w, h);
  if (!gl) {
    fmt::print(stderr, "roadlux bench btf-render: {}\n", gl.message());
    return 3;
  }
  auto btf_r = Renderer::create(w, h, *scene);
  auto phong_r = Renderer::create(w, h, phong_scene);
  if (!btf_r || !phong_r) {
    fmt::print(stderr, "roadlux bench btf-render: {}\n", btf_r ? phong_r.message() : btf_r.message());
    return 2;
  }
  auto lamps = VehicleLamps::for_scene(*scene);
  if (!lamps) {
    fmt::print(stderr, "roadlux bench btf-render: {}\n", lamps.message());
    return 2;
  }
  (*btf_r)->set_lamps(*lamps);
  (*phong_r)->set_lamps(*lamps);
  struct View {
    const char* name;
    v1::FrameState state;
  } views[] = {
      {"day, dry", view_state(200, 35, false, 0, false)},
      {"dusk, wet 2 mm", view_state(280, 4, true, 2.0, false)},
      {"dusk, wet 0.5 mm (blend)", view_state(280, 4, true, 0.5, false)},
      {"night, dry, low beams", view_state(280, -12, false, 0, true)},
      {"night, wet 2 mm, low beams", view_state(280, -12, true, 2.0, true)},
  };
  // The road pass alone (glFinish around it) and the whole frame, interleaved in rounds so that
  // the machine's noise falls on every row alike.
  std::vector<Row> rows;
  std::vector<std::vector<double>> road(2 * std::size(views)), frame(2 * std::size(views));
  for (int round = 0; round < 3; ++round)
    for (size_t v = 0; v < std::size(views); ++v)
      for (int which = 0; which < 2; ++which) {
        Renderer& r = which == 0 ? **phong_r : **btf_r;
        const FrameInputs in = frame_inputs_from_state(views[v].state, r.scene(), *lamps, w, h);
        r.set_serialized_pass_timing(true);
        for (int i = 0; i < 2; ++i) (void)r.render(in, true);  // warm-up: uploads, first use
        r.reset_timings();
        for (int i = 0; i < frames; ++i) {
          auto t = r.render(in, true);
          if (!t) {
            fmt::print(stderr, "roadlux bench btf-render: {}\n", t.message());
            return 3;
          }
          frame[2 * v + which].push_back(t->cpu_ms);
        }
        for (const PassTiming& p : r.pass_timings())
          if (p.name == "road") road[2 * v + which].push_back(p.gpu_ms);
        if (round == 2) {
          Row row;
          row.view = views[v].name;
          row.method = which == 0 ? "phong" : "cmf";
          for (const std::string& n : variant_names(r.last_variant())) row.variant += (row.variant.empty() ? "" : "|") + n;
          rows.push_back(row);
        }
      }
  for (size_t i = 0; i < rows.size(); ++i) {
    const size_t k = (i / 2) * 2 + (i % 2);
    rows[i].road_ms = median(road[k]);
    rows[i].frame_ms = median(frame[k]);
  }
  if (json) {
    for (size_t i = 0; i < rows.size(); ++i) {
      const Row& r = rows[i];
      fmt::print("{}\n", nlohmann::json{{"view", r.view}, {"material", "asphalt"}, {"method", r.method},
                                        {"param", r.method == "cmf" ? nlohmann::json("shipped (k = 64)") : nlohmann::json(nullptr)},
                                        {"variant", r.variant}, {"gpu_ms", r.road_ms}, {"frame_ms", r.frame_ms},
                                        {"ratio_to_phong", r.road_ms / std::max(rows[i - i % 2].road_ms, 1e-9)},
                                        // Image error against an uncompressed reference: not built yet.
                                        {"rmse_cd_m2", nullptr}, {"flip", nullptr}, {"width", w}, {"height", h},
                                        {"renderer", (*gl)->description()}, {"scene", scene_path}}
                             .dump());
    }
    return 0;
  }
  fmt::print("BTF road against Phong, {}x{}, {} frames a row and round, 3 rounds, {}; road pass by glFinish:\n", w, h, frames,
             (*gl)->description());
  fmt::print("  {:<28} {:<6} {:>10} {:>10} {:>8}  {}\n", "view", "road", "road ms", "frame ms", "x phong", "variant");
  for (size_t i = 0; i < rows.size(); ++i) {
    const Row& r = rows[i];
    fmt::print("  {:<28} {:<6} {:>10.2f} {:>10.2f} {:>8.2f}  {}\n", r.view, r.method, r.road_ms, r.frame_ms,
               r.road_ms / std::max(rows[i - i % 2].road_ms, 1e-9), r.variant);
  }
  return 0;
}

// Mip-mapping against aliasing: the day view rendered under sub-pixel camera jitter, level 0
// only (the seed paper's renderer), the nearest level and trilinear, each against a supersampled
// reference (level 0, 16 x 16 jittered samples a pixel, averaged). RMSE in cd/m2 of one frame
// against the reference, and flicker: the RMS over pixels of each pixel's standard deviation over
// 16 jittered frames. Over the lower half of the image (the road; the sky does not change).
int bench_btf_mip(int w, int h, const std::string& scene_path, bool json) {
  auto scene = scenarios::load_scene_file(scene_path);
  if (!scene) {
    fmt::print(stderr, "roadlux bench btf-render --mip: {}\n", scene.message());
    return 2;
  }
  auto gl = create_headless_context(w, h);
  if (!gl) {
    fmt::print(stderr, "roadlux bench btf-render --mip: {}\n", gl.message());
    return 3;
  }
  auto made = Renderer::create(w, h, *scene);
  if (!made) {
    fmt::print(stderr, "roadlux bench btf-render --mip: {}\n", made.message());
    return 2;
  }
  Renderer& r = **made;
  auto lamps = VehicleLamps::for_scene(*scene);
  if (!lamps) return 2;
  r.set_lamps(*lamps);
  const FrameInputs base = frame_inputs_from_state(view_state(200, 35, false, 0, false), r.scene(), *lamps, w, h);
  // The frame shifted by (dx, dy) pixels: a translation in clip space after the projection.
  auto render_jittered = [&](double dx, double dy, std::vector<float>& out) -> bool {
    FrameInputs in = base;
    glm::dmat4 shift(1.0);
    shift[3] = glm::dvec4(2.0 * dx / w, 2.0 * dy / h, 0.0, 1.0);
    in.camera.clip_from_eye = shift * in.camera.clip_from_eye;
    if (!r.render(in, true)) return false;
    out = r.read_linear_rgb();
    return true;
  };
  const size_t first = static_cast<size_t>(h / 2) * w, count = static_cast<size_t>(w) * h - first;  // rows from the top: lower half
  auto lum = [&](const std::vector<float>& rgb, size_t p) {
    return 0.2126 * rgb[p * 3] + 0.7152 * rgb[p * 3 + 1] + 0.0722 * rgb[p * 3 + 2];
  };
  std::vector<double> ref(count, 0.0);
  std::vector<float> img;
  r.set_btf_filter(BtfFilter::kNone);
  constexpr int kRef = 16;
  for (int j = 0; j < kRef; ++j)
    for (int i = 0; i < kRef; ++i) {
      if (!render_jittered((i + 0.5) / kRef - 0.5, (j + 0.5) / kRef - 0.5, img)) return 3;
      for (size_t p = 0; p < count; ++p) ref[p] += lum(img, first + p) / (kRef * kRef);
    }
  struct Result {
    const char* name;
    double rmse = 0, flicker = 0, road_ms = 0, mean = 0;
  } results[] = {{"level 0 only"}, {"nearest level"}, {"trilinear"}};
  const BtfFilter filters[] = {BtfFilter::kNone, BtfFilter::kNearestLevel, BtfFilter::kTrilinear};
  double ref_mean = 0;
  for (double x : ref) ref_mean += x / count;
  for (int f = 0; f < 3; ++f) {
    r.set_btf_filter(filters[f]);
    r.set_serialized_pass_timing(true);
    r.reset_timings();
    constexpr int kJitter = 16;
    std::vector<double> sum(count, 0.0), sum2(count, 0.0);
    double se = 0;
    for (int k = 0; k < kJitter; ++k) {
      // A 4 x 4 stratified jitter, offset from the reference's samples.
      if (!render_jittered((k % 4 + 0.25) / 4 - 0.5, (k / 4 + 0.25) / 4 - 0.5, img)) return 3;
      for (size_t p = 0; p < count; ++p) {
        const double y = lum(img, first + p);
        sum[p] += y, sum2[p] += y * y;
        se += (y - ref[p]) * (y - ref[p]);
      }
    }
    double var = 0;
    for (size_t p = 0; p < count; ++p) var += std::max(sum2[p] / kJitter - (sum[p] / kJitter) * (sum[p] / kJitter), 0.0);
    results[f].rmse = std::sqrt(se / (kJitter * static_cast<double>(count)));
    results[f].flicker = std::sqrt(var / count);
    for (size_t p = 0; p < count; ++p) results[f].mean += sum[p] / kJitter / count;
    for (const PassTiming& p : r.pass_timings())
      if (p.name == "road") results[f].road_ms = p.gpu_ms;
  }
  r.set_btf_filter(BtfFilter::kTrilinear);
  // The reference's own noise: level 0's per-pixel spread over jitter, averaged over its samples.
  const double ref_noise = results[0].flicker / kRef;
  if (json) {
    for (const Result& x : results)
      fmt::print("{}\n", nlohmann::json{{"mip", x.name}, {"rmse_cd_m2", x.rmse}, {"flicker_cd_m2", x.flicker}, {"road_ms", x.road_ms},
                                        {"mean_cd_m2", x.mean}, {"reference_mean_cd_m2", ref_mean},
                                        {"reference_noise_cd_m2", ref_noise}, {"width", w}, {"height", h},
                                        {"reference_samples", kRef * kRef}, {"jitters", 16}}
                               .dump());
    return 0;
  }
  fmt::print("BTF mip-mapping, day view {}x{}, lower half (mean {:.1f} cd/m2) against level 0 at {} jittered samples a pixel\n"
             "(the reference's own noise: {:.1f} cd/m2 RMS):\n", w, h, ref_mean, kRef * kRef, ref_noise);
  fmt::print("  {:<14} {:>12} {:>14} {:>12} {:>9}\n", "mip", "RMSE cd/m2", "flicker cd/m2", "mean cd/m2", "road ms");
  for (const Result& x : results)
    fmt::print("  {:<14} {:>12.1f} {:>14.1f} {:>12.1f} {:>9.2f}\n", x.name, x.rmse, x.flicker, x.mean, x.road_ms);
  return 0;
}

// No visible repetition: the normalised autocorrelation of a top-down view of 8 x 8 asphalt
// tiles (one pixel a texel, level 0) at the tile's period, periodic tiling against the random
// tile offsets; and what the offsets cost on the driver's day view (road pass, same run).
int bench_btf_tiling(const std::string& scene_path, bool json) {
  auto scene = scenarios::load_scene_file(scene_path);
  if (!scene) {
    fmt::print(stderr, "roadlux bench btf-render --tiling: {}\n", scene.message());
    return 2;
  }
  auto data = load_btf_surface(scene->materials[scenarios::kAsphalt].btf, "asphalt");
  if (!data || !data->dry) {
    fmt::print(stderr, "roadlux bench btf-render --tiling: the scene's asphalt needs a dry BTF{}\n", data ? "" : ": " + data.message());
    return 2;
  }
  const int n = data->dry->file.width, side = 8 * n;
  const double tile = data->tile_along_m;
  auto gl = create_headless_context(side, side);
  if (!gl) {
    fmt::print(stderr, "roadlux bench btf-render --tiling: {}\n", gl.message());
    return 3;
  }
  auto made = Renderer::create(side, side, *scene);
  if (!made) {
    fmt::print(stderr, "roadlux bench btf-render --tiling: {}\n", made.message());
    return 2;
  }
  Renderer& r = **made;
  // Straight down on the right lane at s = 20 m (the first straight), the image's up along the road.
  const scenarios::CenterlinePoint c = scenarios::centerline_at(*scene, 20.0);
  const glm::dvec3 t(std::cos(c.heading_rad), std::sin(c.heading_rad), 0.0), b(-t.y, t.x, 0.0);
  View top;
  top.world_from_vehicle = glm::dmat4(1.0);
  top.eye_point_vehicle = c.position_enu - 1.75 * b + glm::dvec3(0, 0, 5.0);
  top.vehicle_from_eye = glm::dmat3(glm::dvec3(0, 0, -1), glm::normalize(glm::cross(t, glm::dvec3(0, 0, -1))), t);
  top.orthographic = Orthographic{4 * tile, 4 * tile, 50.0};
  Lighting sun;
  sun.daylight = clear_sky_daylight({200 * kDeg, 40 * kDeg});
  const FrameInputs in = frame_inputs(top, sun, r.scene(), side, side);
  auto rho = [&]() {
    (void)r.render(in, true);
    return luminance_autocorrelation(r.read_linear_rgb(), side, side, n);
  };
  r.set_btf_random_tiling(false);
  const double periodic = rho();
  r.set_btf_random_tiling(true);
  const double random = rho();
  // The cost, on the driver's day view at the same size.
  auto lamps = VehicleLamps::for_scene(*scene);
  if (!lamps) return 2;
  const FrameInputs day = frame_inputs_from_state(view_state(200, 35, false, 0, false), r.scene(), *lamps, side, side);
  double ms[2] = {0, 0};
  for (int round = 0; round < 3; ++round)
    for (int on = 0; on < 2; ++on) {
      r.set_btf_random_tiling(on == 1);
      r.set_serialized_pass_timing(true);
      for (int i = 0; i < 2; ++i) (void)r.render(day, true);
      r.reset_timings();
      for (int i = 0; i < 5; ++i) (void)r.render(day, true);
      for (const PassTiming& p : r.pass_timings())
        if (p.name == "road") ms[on] += p.gpu_ms / 3;
    }
  r.set_btf_random_tiling(true);
  if (json) {
    fmt::print("{}\n", nlohmann::json{{"autocorrelation_periodic", periodic}, {"autocorrelation_random_offsets", random},
                                      {"tile_texels", n}, {"tiles", 8}, {"road_ms_periodic", ms[0]}, {"road_ms_random_offsets", ms[1]},
                                      {"size", side}}
                           .dump());
    return 0;
  }
  fmt::print("BTF tiling, top-down asphalt, 8 x 8 tiles of {} texels, one pixel a texel ({}x{}):\n", n, side, side);
  fmt::print("  autocorrelation at the tile period: periodic {:.3f}, random tile offsets {:.3f}\n", periodic, random);
  fmt::print("  road pass on the driver's day view ({}x{}): periodic {:.2f} ms, random offsets {:.2f} ms ({:+.1f} %)\n", side, side, ms[0],
             ms[1], 100 * (ms[1] / ms[0] - 1));
  return 0;
}

}  // namespace

void add_btf_render_bench(CLI::App& bench) {
  auto size = std::make_shared<std::string>("1280x1024");
  auto frames = std::make_shared<int>(5);
  auto scene = std::make_shared<std::string>();
  auto mip = std::make_shared<bool>(false);
  auto tiling = std::make_shared<bool>(false);
  auto* b = bench.add_subcommand("btf-render", "BTF road frame time against the Phong baseline of the same views, dry, wet and blended");
  auto* size_opt = b->add_option("--size", *size, "Frame size (not with --tiling: one pixel a texel of 8 x 8 tiles)")->capture_default_str();
  auto* frames_opt = b->add_option("--frames", *frames, "Frames per row and round (not with --mip or --tiling: their counts are fixed)")
                         ->capture_default_str()
                         ->check(CLI::Range(1, 10000));
  b->add_option("--scene", *scene, "A scene with BTF surfaces (default: the shipped scenes/btf-country-road.json)")->check(CLI::ExistingFile);
  auto* mip_opt = b->add_flag("--mip", *mip,
              "Instead: mip-mapping's RMSE and flicker under sub-pixel jitter against a supersampled reference (level 0 only, "
              "nearest level, trilinear)");
  auto* tiling_opt = b->add_flag("--tiling", *tiling,
                                 "Instead: the autocorrelation at the tile period of a top-down view, periodic against random tile offsets, and their cost");
  // An option a mode does not read is refused, not ignored.
  mip_opt->excludes(frames_opt)->excludes(tiling_opt);
  tiling_opt->excludes(frames_opt)->excludes(size_opt);
  b->fallthrough();
  b->callback([size, frames, scene, mip, tiling, b] {
    int w = 0, h = 0;
    parse_size(*size, &w, &h);
    const bool json = b->get_parent()->count("--json") > 0;
    std::string path = *scene;
    if (path.empty()) {
      auto found = support::find_resource("scenes/btf-country-road.json");
      if (!found) {
        fmt::print(stderr, "roadlux bench btf-render: {}\n", found.message());
        throw CLI::RuntimeError(3);
      }
      path = found->string();
    }
    const int rc = *tiling ? bench_btf_tiling(path, json) : *mip ? bench_btf_mip(w, h, path, json) : bench_btf_render(w, h, *frames, path, json);
    if (rc) throw CLI::RuntimeError(rc);
  });
}

}  // namespace roadlux::visual_server
