// roadlux bench btf-render: the BTF road's cost per frame against the Phong baseline of the same
// views in the same run, and what leaving out each set saves (dry alone, wet alone, both blended).

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <numbers>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include "cli_util.hpp"
#include "roadlux/protocol/pose.hpp"
#include "roadlux/btf/compress.hpp"
#include "roadlux/support/atomic_file.hpp"
#include "roadlux/support/plot.hpp"
#include "roadlux/support/resources.hpp"
#include "roadlux/visual_server/image_io.hpp"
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
  double road_ms = 0, frame_ms = 0, shown_ms = 0;
};

// The views of --variants, by the names --views takes.
constexpr const char* kViewKeys[] = {"day", "dusk-wet", "dusk-blend", "night", "night-wet", "night-blend"};

int bench_btf_render(int w, int h, int frames, int rounds, const std::string& scene_arg, const std::vector<std::string>& only, bool json) {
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
  auto textured_r = Renderer::create(w, h, *scene);
  if (!btf_r || !phong_r || !textured_r) {
    fmt::print(stderr, "roadlux bench btf-render: {}\n", !btf_r ? btf_r.message() : !phong_r ? phong_r.message() : textured_r.message());
    return 2;
  }
  (*textured_r)->set_btf_textured_phong(true);
  auto lamps = VehicleLamps::for_scene(*scene);
  if (!lamps) {
    fmt::print(stderr, "roadlux bench btf-render: {}\n", lamps.message());
    return 2;
  }
  Renderer* renderers[] = {phong_r->get(), textured_r->get(), btf_r->get()};
  // "btf": the scene's own BTF sets, read as their files say (the variant column names how).
  const char* method_names[] = {"phong", "phong-textured", "btf"};
  constexpr size_t kMethods = std::size(renderers);
  for (Renderer* r : renderers) r->set_lamps(*lamps);
  struct View {
    const char* name;
    v1::FrameState state;
  };
  const View all_views[] = {
      {"day, dry", view_state(200, 35, false, 0, false)},
      {"dusk, wet 2 mm", view_state(280, 4, true, 2.0, false)},
      {"dusk, wet 0.5 mm (blend)", view_state(280, 4, true, 0.5, false)},
      {"night, dry, low beams", view_state(280, -12, false, 0, true)},
      {"night, wet 2 mm, low beams", view_state(280, -12, true, 2.0, true)},
      {"night, wet 0.5 mm (blend), low beams", view_state(280, -12, true, 0.5, true)},
  };
  static_assert(std::size(all_views) == std::size(kViewKeys));
  std::vector<View> views;
  for (size_t i = 0; i < std::size(all_views); ++i)
    if (only.empty() || std::find(only.begin(), only.end(), kViewKeys[i]) != only.end()) views.push_back(all_views[i]);
  // The road pass alone (glFinish around it), the whole frame, and the frame as shown (with
  // the tone map into the display target, as `bench frame` times it), interleaved in rounds so
  // that the machine's noise falls on every row alike. The textured Phong baseline draws the
  // BTF surfaces' albedo maps (dry: it has no wet form).
  std::vector<Row> rows;
  std::vector<std::vector<double>> road(kMethods * std::size(views)), frame(kMethods * std::size(views)),
      shown(kMethods * std::size(views));
  for (int round = 0; round < rounds; ++round)
    for (size_t v = 0; v < std::size(views); ++v)
      for (size_t which = 0; which < kMethods; ++which) {
        Renderer& r = *renderers[which];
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
          auto d = r.display(true);
          if (!d) {
            fmt::print(stderr, "roadlux bench btf-render: {}\n", d.message());
            return 3;
          }
          frame[kMethods * v + which].push_back(t->cpu_ms);
          shown[kMethods * v + which].push_back(t->cpu_ms + d->cpu_ms);
        }
        for (const PassTiming& p : r.pass_timings())
          if (p.name == "road") road[kMethods * v + which].push_back(p.gpu_ms);
        if (round == rounds - 1) {
          Row row;
          row.view = views[v].name;
          row.method = method_names[which];
          for (const std::string& n : variant_names(r.last_variant())) row.variant += (row.variant.empty() ? "" : "|") + n;
          rows.push_back(row);
        }
      }
  // Each row against the textured Phong road of the same view (the target's baseline): the
  // median over rounds of the two in the same round, a few seconds apart, so that a slow spell
  // of the machine falls on both (the ratio of the medians took 1.16 and 1.90 in two runs of
  // the same build on a noisy day).
  // The same for the whole frame (road, sky and ground, and the night's passes), which is what
  // the target names; the road pass alone is the stricter figure.
  std::vector<double> ratio(rows.size(), 0.0), frame_ratio(rows.size(), 0.0), shown_ratio(rows.size(), 0.0);
  auto per_round_median = [&](const std::vector<double>& a, const std::vector<double>& b) {
    std::vector<double> per_round;
    for (size_t k = 0; k < a.size() && k < b.size(); ++k) per_round.push_back(a[k] / std::max(b[k], 1e-9));
    return median(per_round);
  };
  for (size_t i = 0; i < rows.size(); ++i) {
    rows[i].road_ms = median(road[i]);
    rows[i].frame_ms = median(frame[i]);
    rows[i].shown_ms = median(shown[i]);
    const size_t textured = i - i % kMethods + 1;
    ratio[i] = per_round_median(road[i], road[textured]);
    frame_ratio[i] = per_round_median(frame[i], frame[textured]);
    shown_ratio[i] = per_round_median(shown[i], shown[textured]);
  }
  auto base = [&](size_t i) { return rows[i].road_ms / std::max(ratio[i], 1e-12); };
  if (json) {
    for (size_t i = 0; i < rows.size(); ++i) {
      const Row& r = rows[i];
      fmt::print("{}\n", nlohmann::json{{"view", r.view}, {"material", "asphalt"}, {"method", r.method},
                                        {"param", r.method == "btf" ? nlohmann::json("the scene's sets") : nlohmann::json(nullptr)},
                                        {"variant", r.variant}, {"gpu_ms", r.road_ms}, {"frame_ms", r.frame_ms},
                                        {"ratio_to_phong_textured", r.road_ms / base(i)},
                                        {"frame_ratio_to_phong_textured", frame_ratio[i]},
                                        {"shown_ms", r.shown_ms}, {"shown_ratio_to_phong_textured", shown_ratio[i]},
                                        // No uncompressed wet BTF to hold the frames to: the error rows are the sweep's.
                                        {"rmse_cd_m2", nullptr}, {"flip", nullptr}, {"width", w}, {"height", h},
                                        {"renderer", (*gl)->description()}, {"scene", scene_path}}
                             .dump());
    }
    return 0;
  }
  fmt::print("BTF road against the Phong baselines, {}x{}, {} frames a row and round, {} rounds, {}; road pass by glFinish:\n", w, h, frames,
             rounds, (*gl)->description());
  fmt::print("  {:<36} {:<15} {:>10} {:>10} {:>10} {:>11} {:>8} {:>8}  {}\n", "view", "road", "road ms", "frame ms", "shown ms", "x textured",
             "(frame)", "(shown)", "variant");
  fmt::print("  (road ms, frame ms, shown ms: medians over rounds, shown = the frame and its tone map; x textured: the median over rounds of "
             "the road pass against the textured Phong one of the same round; (frame), (shown): the same for the whole frame)\n");
  for (size_t i = 0; i < rows.size(); ++i) {
    const Row& r = rows[i];
    fmt::print("  {:<36} {:<15} {:>10.2f} {:>10.2f} {:>10.2f} {:>11.2f} {:>8.2f} {:>8.2f}  {}\n", r.view, r.method, r.road_ms, r.frame_ms,
               r.shown_ms, r.road_ms / base(i), frame_ratio[i], shown_ratio[i], r.variant);
  }
  return 0;
}

// Mip-mapping against aliasing: each view rendered under sub-pixel camera jitter, level 0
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
  // Each view: the day (the sun's glints on the dry stones), dusk on the wet road (the sky in the
  // water), and the night under the low beams, dry and wet (their glints).
  const struct {
    const char* name;
    v1::FrameState state;
  } views[] = {{"day, dry", view_state(200, 35, false, 0, false)},
               {"dusk, wet 2 mm", view_state(280, 4, true, 2.0, false)},
               {"night, dry, low beams", view_state(280, -12, false, 0, true)},
               {"night, wet 2 mm, low beams", view_state(280, -12, true, 2.0, true)}};
  for (const auto& view : views) {
    const FrameInputs base = frame_inputs_from_state(view.state, r.scene(), *lamps, w, h);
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
    } results[] = {{"level 0 only"}, {"nearest level"}, {"trilinear"}, {"trilinear, triples"}};
    // The last: every coarse level a refitted cluster triple (the projection off), as before it.
    const BtfFilter filters[] = {BtfFilter::kNone, BtfFilter::kNearestLevel, BtfFilter::kTrilinear, BtfFilter::kTrilinear};
    double ref_mean = 0;
    for (double x : ref) ref_mean += x / count;
    for (int f = 0; f < 4; ++f) {
      r.set_btf_filter(filters[f]);
      r.set_btf_projection(f != 3);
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
    r.set_btf_projection(true);
    // The reference's own noise: level 0's per-pixel spread over jitter, averaged over its samples.
    const double ref_noise = results[0].flicker / kRef;
    if (json) {
      for (const Result& x : results)
        fmt::print("{}\n", nlohmann::json{{"view", view.name}, {"mip", x.name}, {"rmse_cd_m2", x.rmse}, {"flicker_cd_m2", x.flicker}, {"road_ms", x.road_ms},
                                          {"mean_cd_m2", x.mean}, {"reference_mean_cd_m2", ref_mean},
                                          {"reference_noise_cd_m2", ref_noise}, {"width", w}, {"height", h},
                                          {"reference_samples", kRef * kRef}, {"jitters", 16}}
                                 .dump());
      continue;
    }
    fmt::print("BTF mip-mapping, {} view {}x{}, lower half (mean {:.4g} cd/m2) against level 0 at {} jittered samples a pixel\n"
               "(the reference's own noise: {:.4g} cd/m2 RMS):\n", view.name, w, h, ref_mean, kRef * kRef, ref_noise);
    fmt::print("  {:<20} {:>12} {:>14} {:>12} {:>9}\n", "mip", "RMSE cd/m2", "flicker cd/m2", "mean cd/m2", "road ms");
    for (const Result& x : results)
      fmt::print("  {:<20} {:>12.4g} {:>14.4g} {:>12.4g} {:>9.2f}\n", x.name, x.rmse, x.flicker, x.mean, x.road_ms);
    for (const std::string& line : r.materials_uploaded()) fmt::print("  {}\n", line);
  }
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

// Error against frame time: the same day and night views of the dry road rendered with the
// uncompressed BTF (the reference: BTF_RAW, exact box-filtered mip levels), with cmf at k = 16 ...
// 1024 and PCA at c = 1 ... 16 made from it, and with the Phong baselines (plain, and textured
// with the BTF's albedo map). All from one btf synth of asphalt-dry, 64 x 64 texels (the largest
// raw BTF the renderer holds). Error over the road half of the frame (the lower half; the sky
// is the same in every row): RMSE of luminance in cd/m2, and HDR-FLIP (flip_eval.py, the
// flip-evaluator package that scripts/setup.sh installs in .venv-flip) at the camera's own pixels
// per degree. Road pass time: median of `frames` frames a round, 3 rounds interleaved.
struct SweepRow {
  std::string view, method, variant;
  std::optional<int> param;
  uint64_t bytes = 0;
  std::vector<double> road, frame;
  double road_ms = 0, frame_ms = 0, rmse = 0, mean = 0;
  std::optional<double> rmse_level0;  // BTF rows: both at mip level 0 (the compression alone)
  std::optional<double> flip;
};

// The venv's python for FLIP: --flip-python, else $ROADLUX_FLIP_PYTHON, else .venv-flip beside
// the build or install tree; empty when none exists.
std::string find_flip_python(const std::string& given) {
  if (!given.empty()) return given;
  if (const char* env = std::getenv("ROADLUX_FLIP_PYTHON"); env && *env) return env;
  const std::filesystem::path exe = support::executable_dir();
  for (const auto& p : {exe / "../../.venv-flip/bin/python", exe / "../.venv-flip/bin/python"}) {
    std::error_code ec;
    if (std::filesystem::exists(p, ec)) return p.lexically_normal().string();  // not canonical: the venv is its link
  }
  return "";
}

int bench_btf_sweep(int w, int h, int frames, const std::string& scene_path, const std::string& work_arg, const std::string& report_dir,
                    const std::string& flip_arg, bool quick, bool json) {
  namespace fs = std::filesystem;
  const char* who = "roadlux bench btf-render";
  // A renderer a method is held at once (18 with their frame targets, and the uncompressed BTF
  // twice): bound the frame before anything is made.
  if (static_cast<int64_t>(w) * h > int64_t{2560} * 2048) {
    fmt::print(stderr, "{}: --size {}x{}: the sweep holds 18 renderers at once; give at most 2560x2048 pixels (e.g. 1280x1024)\n", who, w, h);
    return 2;
  }
  std::error_code ec;
  const bool keep = !work_arg.empty();
  const fs::path work = keep ? fs::path(work_arg) : fs::temp_directory_path() / fmt::format("roadlux-btf-sweep-{}", ::getpid());
  fs::create_directories(work, ec);
  if (ec) {
    fmt::print(stderr, "{}: cannot make {}: {}\n", who, work.string(), ec.message());
    return 2;
  }
  struct Cleanup {
    fs::path dir;
    bool keep;
    ~Cleanup() {
      std::error_code e;
      if (!keep) fs::remove_all(dir, e);
    }
  } cleanup{work, keep};
  // The materials, made by this same executable's btf synth and btf compress (a file already in
  // --work is reused).
  const std::string self = (support::executable_dir() / "roadlux").string();
  const std::string src = (work / "asphalt-dry-64.btf").string();
  auto make = [&](const std::string& out, std::vector<std::string> args, const std::string& what) -> bool {
    if (fs::exists(out, ec)) return true;
    fmt::print(stderr, "{}: {}\n", who, what);
    args.insert(args.begin(), self);
    args.insert(args.end(), {"--quiet", "-o", out});
    if (auto r = support::run_command(args, true); !r) {
      fmt::print(stderr, "{}: {}\n", who, r.message());
      return false;
    }
    return true;
  };
  if (!make(src, {"btf", "synth", "--material", "asphalt-dry", "--size", "64", "--sampling", "ubo2003", "--spp", "4", "--seed", "1"},
            "btf synth asphalt-dry, 64 x 64 texels, UBO2003, spp 4 (about 10 s)"))
    return 3;
  struct Method {
    std::string method;
    std::optional<int> param;
    std::string path;
  };
  std::vector<Method> methods = {{"raw", std::nullopt, src}};
  const std::vector<int> ks = quick ? std::vector<int>{16, 256} : std::vector<int>{16, 64, 256, 1024};
  const std::vector<int> cs = quick ? std::vector<int>{1, 4} : std::vector<int>{1, 2, 4, 8, 16};
  for (int k : ks) {
    const std::string out = (work / fmt::format("cmf-k{}.btfc", k)).string();
    if (!make(out, {"btf", "compress", src, "--method", "cmf", "--clusters", std::to_string(k)}, fmt::format("btf compress --method cmf --clusters {}", k)))
      return 3;
    methods.push_back({"cmf", k, out});
  }
  for (int c : cs) {
    const std::string out = (work / fmt::format("pca-c{}.btfc", c)).string();
    if (!make(out, {"btf", "compress", src, "--method", "pca", "--components", std::to_string(c)}, fmt::format("btf compress --method pca --components {}", c)))
      return 3;
    methods.push_back({"pca", c, out});
  }
  // The same PCA files drawn factored (BTF_FACTORED: the angular factors at 1/4 resolution, the
  // texel's coefficients sampled by the hardware); the rows above decode every sample pair.
  for (int c : cs) methods.push_back({"pca-factored", c, (work / fmt::format("pca-c{}.btfc", c)).string()});
  // The input's noise floor: the same material at spp 16 (the same seed: the same mesostructure;
  // another seed makes another asphalt), uncompressed, held to
  // the spp-4 reference like every row. A compressed row's error near it is partly noise.
  if (!quick) {
    const std::string src16 = (work / "asphalt-dry-64-spp16.btf").string();
    if (!make(src16, {"btf", "synth", "--material", "asphalt-dry", "--size", "64", "--sampling", "ubo2003", "--spp", "16", "--seed", "1"},
              "btf synth asphalt-dry at spp 16 for the input's noise floor (about 40 s)"))
      return 3;
    methods.push_back({"raw-spp16", 16, src16});
  }
  methods.push_back({"phong-textured", std::nullopt, src});
  methods.push_back({"phong", std::nullopt, ""});
  auto scene = scenarios::load_scene_file(scene_path);
  if (!scene) {
    fmt::print(stderr, "{}: {}\n", who, scene.message());
    return 2;
  }
  const std::string asphalt = scene->materials[scenarios::kAsphalt].btf.dry;
  if (asphalt.empty()) {
    fmt::print(stderr, "{}: {} has no dry asphalt BTF to replace\n", who, scene_path);
    return 2;
  }
  auto gl = create_headless_context(w, h);
  if (!gl) {
    fmt::print(stderr, "{}: {}\n", who, gl.message());
    return 3;
  }
  auto lamps = VehicleLamps::for_scene(*scene);
  if (!lamps) {
    fmt::print(stderr, "{}: {}\n", who, lamps.message());
    return 2;
  }
  // One renderer a method: every surface that wore the scene's dry asphalt wears the method's
  // file (its tile size from the synth's provenance), without a wet set; the others (the
  // markings) are drawn as Phong in every row, so that every row's difference is the asphalt's
  // (the shipped PCA marking paint kept its own would be factored in the factored rows only,
  // and its factors at 1/8 gave those rows 0.5 cd/m2 of night RMSE, 4 times the asphalt's).
  std::vector<std::unique_ptr<Renderer>> renderers;
  for (const Method& m : methods) {
    scenarios::SceneDescription sc = *scene;
    for (auto& mat : sc.materials) {
      if (mat.btf.dry != asphalt) {
        mat.btf = {};
        continue;
      }
      if (m.method == "phong") {
        mat.btf = {};
        continue;
      }
      mat.btf.dry = m.path;
      mat.btf.wet.clear();
      mat.btf.tile_along_m = mat.btf.tile_across_m = 0;
    }
    if (m.method == "phong")
      for (auto& mat : sc.materials) mat.btf = {};
    auto r = Renderer::create(w, h, sc);
    if (!r) {
      fmt::print(stderr, "{}: {} {}: {}\n", who, m.method, m.param ? std::to_string(*m.param) : "", r.message());
      return 2;
    }
    (*r)->set_lamps(*lamps);
    if (m.method == "phong-textured") (*r)->set_btf_textured_phong(true);
    (*r)->set_btf_factor_scale(m.method == "pca-factored" ? Renderer::kDefaultBtfFactorScale : 0);
    renderers.push_back(std::move(*r));
  }
  struct ViewCase {
    const char* name;
    v1::FrameState state;
  } views[] = {{"day, dry", view_state(200, 35, false, 0, false)}, {"night, dry, low beams", view_state(280, -12, false, 0, true)}};
  const size_t V = std::size(views), M = methods.size();
  std::vector<SweepRow> rows(V * M);
  for (size_t v = 0; v < V; ++v)
    for (size_t m = 0; m < M; ++m) {
      SweepRow& row = rows[v * M + m];
      row.view = views[v].name, row.method = methods[m].method, row.param = methods[m].param;
      if (row.method == "raw") {
        row.bytes = uint64_t{64} * 64 * 81 * 81 * 3;  // as 8-bit RGB; the GPU holds it as RGBA16F
      } else if (row.method == "cmf" || row.method.rfind("pca", 0) == 0) {
        if (auto c = btf::read_btfc(methods[m].path)) row.bytes = btf::btfc_payload_bytes(*c);
      }
    }
  fmt::print(stderr, "{}: timing {} methods x {} views, 3 rounds of {} frames\n", who, M, V, frames);
  for (int round = 0; round < 3; ++round)
    for (size_t v = 0; v < V; ++v)
      for (size_t m = 0; m < M; ++m) {
        Renderer& r = *renderers[m];
        SweepRow& row = rows[v * M + m];
        const FrameInputs in = frame_inputs_from_state(views[v].state, r.scene(), *lamps, w, h);
        r.set_serialized_pass_timing(true);
        for (int i = 0; i < 2; ++i) (void)r.render(in, true);
        r.reset_timings();
        for (int i = 0; i < frames; ++i) {
          auto t = r.render(in, true);
          if (!t) {
            fmt::print(stderr, "{}: {}\n", who, t.message());
            return 3;
          }
          row.frame.push_back(t->cpu_ms);
        }
        for (const PassTiming& p : r.pass_timings())
          if (p.name == "road") row.road.push_back(p.gpu_ms);
        row.variant.clear();
        for (const std::string& n : variant_names(r.last_variant())) row.variant += (row.variant.empty() ? "" : "|") + n;
      }
  // The images: the road half of each frame, luminance error against the reference's.
  const size_t first = static_cast<size_t>(h / 2) * w, count = static_cast<size_t>(w) * h - first;
  const int crop_h = h - h / 2;
  const std::string flip_python = find_flip_python(flip_arg);
  std::string flip_note = flip_python.empty() ? "flip-evaluator not found (scripts/setup.sh makes .venv-flip; or --flip-python)" : "";
  double ppd = 0;
  for (size_t v = 0; v < V; ++v) {
    std::vector<std::vector<float>> crops(M);
    for (size_t m = 0; m < M; ++m) {
      Renderer& r = *renderers[m];
      const FrameInputs in = frame_inputs_from_state(views[v].state, r.scene(), *lamps, w, h);
      ppd = (std::numbers::pi / 180.0) / in.camera.pixel_angle_rad;
      if (!r.render(in, true)) return 3;
      const std::vector<float> rgb = r.read_linear_rgb();
      crops[m].assign(rgb.begin() + static_cast<std::ptrdiff_t>(first * 3), rgb.end());
    }
    auto lum = [](const std::vector<float>& c, size_t p) { return 0.2126 * c[p * 3] + 0.7152 * c[p * 3 + 1] + 0.0722 * c[p * 3 + 2]; };
    auto rmse = [&](const std::vector<float>& a, const std::vector<float>& ref) {
      double se = 0;
      for (size_t p = 0; p < count; ++p) se += (lum(a, p) - lum(ref, p)) * (lum(a, p) - lum(ref, p));
      return std::sqrt(se / static_cast<double>(count));
    };
    for (size_t m = 0; m < M; ++m) {
      double mean = 0;
      for (size_t p = 0; p < count; ++p) mean += lum(crops[m], p) / static_cast<double>(count);
      rows[v * M + m].rmse = rmse(crops[m], crops[0]);
      rows[v * M + m].mean = mean;
    }
    // The same at mip level 0 for the BTF rows: what the compression alone costs, apart from
    // each method's coarse levels (cmf's refitted triples; raw's and PCA's are exact).
    std::vector<float> ref0;
    for (size_t m = 0; m < M; ++m) {
      if (methods[m].method.rfind("phong", 0) == 0) continue;
      Renderer& r = *renderers[m];
      r.set_btf_filter(BtfFilter::kNone);
      const FrameInputs in = frame_inputs_from_state(views[v].state, r.scene(), *lamps, w, h);
      const bool ok = static_cast<bool>(r.render(in, true));
      r.set_btf_filter(BtfFilter::kTrilinear);
      if (!ok) return 3;
      const std::vector<float> rgb = r.read_linear_rgb();
      std::vector<float> crop(rgb.begin() + static_cast<std::ptrdiff_t>(first * 3), rgb.end());
      if (m == 0) ref0 = std::move(crop);
      rows[v * M + m].rmse_level0 = m == 0 ? 0.0 : rmse(crop, ref0);
    }
    if (!flip_python.empty()) {
      std::vector<std::string> args = {flip_python, "", (work / "flip.json").string(), fmt::format("{:.3f}", ppd)};
      auto script = support::find_resource("plots/flip_eval.py");
      if (!script) {
        flip_note = script.message();
        continue;
      }
      args[1] = script->string();
      for (size_t m = 0; m < M; ++m) {
        const fs::path exr = work / fmt::format("view{}-{}.exr", v, m);
        auto bytes = encode_exr_rgb(crops[m], w, crop_h);
        if (!bytes || !support::write_file_atomically(exr, *bytes)) {
          flip_note = "cannot write " + exr.string();
          break;
        }
        if (m == 0) args.push_back(exr.string());  // the reference, then every image (the reference too: 0)
        args.push_back(exr.string());
      }
      if (!flip_note.empty()) continue;
      fmt::print(stderr, "{}: HDR-FLIP of {} images, view {}\n", who, M, views[v].name);
      if (auto ran = support::run_command(args, true); !ran) {
        flip_note = ran.message();
        continue;
      }
      try {
        std::ifstream f(work / "flip.json");
        const auto j = nlohmann::json::parse(f);
        if (j.at("results").size() != M) throw std::runtime_error(fmt::format("{} results for {} images", j.at("results").size(), M));
        for (size_t m = 0; m < M; ++m) rows[v * M + m].flip = j.at("results").at(m).at("mean_flip").get<double>();
      } catch (const std::exception& e) {
        flip_note = std::string("flip.json: ") + e.what();
      }
    }
  }
  for (SweepRow& r : rows) r.road_ms = median(r.road), r.frame_ms = median(r.frame);
  const std::string material = "asphalt-dry 64x64 (btf synth, UBO2003, spp 4)";
  auto ratio_to = [&](const SweepRow& r, const char* base) {
    for (const SweepRow& b : rows)
      if (b.view == r.view && b.method == base) return r.road_ms / std::max(b.road_ms, 1e-9);
    return 0.0;
  };
  nlohmann::json out_rows = nlohmann::json::array();
  for (const SweepRow& r : rows) {
    const double values = 64.0 * 64 * 81 * 81 * 3;
    out_rows.push_back({{"view", r.view}, {"material", material}, {"method", r.method},
                        {"param", r.param ? nlohmann::json(*r.param) : nlohmann::json(nullptr)},
                        {"param_name", r.method == "cmf" ? "k" : r.method.rfind("pca", 0) == 0 ? "c" : r.method == "raw-spp16" ? "spp" : ""},
                        {"bytes", r.bytes},
                        {"ratio_8bit", r.bytes ? nlohmann::json(values / static_cast<double>(r.bytes)) : nlohmann::json(nullptr)},
                        {"gpu_ms", r.road_ms}, {"frame_ms", r.frame_ms}, {"ratio_to_phong_textured", ratio_to(r, "phong-textured")},
                        {"rmse_cd_m2", r.rmse}, {"flip", r.flip ? nlohmann::json(*r.flip) : nlohmann::json(nullptr)},
                        {"rmse_level0_cd_m2", r.rmse_level0 ? nlohmann::json(*r.rmse_level0) : nlohmann::json(nullptr)},
                        {"mean_cd_m2", r.mean}, {"variant", r.variant}});
  }
  const nlohmann::json doc = {{"rows", out_rows}, {"width", w}, {"height", h}, {"material", material}, {"renderer", (*gl)->description()},
                              {"ppd", ppd}, {"flip_note", flip_note}, {"error_pixels", "the lower half of the frame (the road)"}};
  if (!report_dir.empty()) {
    fs::create_directories(report_dir, ec);
    const fs::path data = fs::path(report_dir) / "btf-sweep.json";
    if (auto wrote = support::write_file_atomically(data, doc.dump(1)); !wrote) {
      fmt::print(stderr, "{}: {}\n", who, wrote.message());
      return 2;
    }
    if (auto p = support::run_plot_script("plot_btf_sweep.py", {data.string(), (fs::path(report_dir) / "btf-sweep.png").string()}); !p)
      fmt::print(stderr, "{}: no plot: {}\n", who, p.message());
  }
  if (json) {
    for (nlohmann::json row : out_rows) {
      row["width"] = w, row["height"] = h, row["renderer"] = (*gl)->description();
      if (!flip_note.empty()) row["flip_note"] = flip_note;
      fmt::print("{}\n", row.dump());
    }
    return 0;
  }
  fmt::print("BTF road {}x{}, {}: error over the road half against the uncompressed BTF, {} ({} frames a row and round, 3 rounds)\n", w, h,
             material, (*gl)->description(), frames);
  if (!flip_note.empty()) fmt::print("  HDR-FLIP left out: {}\n", flip_note);
  fmt::print("  {:<22} {:<15} {:>5} {:>9} {:>8} {:>9} {:>9} {:>11} {:>7} {:>12} {:>10}\n", "view", "method", "param", "bytes", "ratio",
             "road ms", "x t.phong", "RMSE cd/m2", "FLIP", "RMSE level 0", "mean cd/m2");
  for (const SweepRow& r : rows)
    fmt::print("  {:<22} {:<15} {:>5} {:>9} {:>8} {:>9.2f} {:>9.2f} {:>11.2f} {:>7} {:>12} {:>10.2f}\n", r.view, r.method,
               r.param ? std::to_string(*r.param) : "", r.bytes ? std::to_string(r.bytes) : "",
               r.bytes ? fmt::format("{:.0f}:1", 64.0 * 64 * 81 * 81 * 3 / static_cast<double>(r.bytes)) : "", r.road_ms,
               ratio_to(r, "phong-textured"), r.rmse, r.flip ? fmt::format("{:.4f}", *r.flip) : "-",
               r.rmse_level0 ? fmt::format("{:.2f}", *r.rmse_level0) : "-", r.mean);
  if (!report_dir.empty()) fmt::print("  written: {}/btf-sweep.json, btf-sweep.png\n", report_dir);
  return 0;
}

}  // namespace

void add_btf_render_bench(CLI::App& bench) {
  auto size = std::make_shared<std::string>("1280x1024");
  auto frames = std::make_shared<int>(5);
  auto scene = std::make_shared<std::string>();
  auto mip = std::make_shared<bool>(false);
  auto tiling = std::make_shared<bool>(false);
  auto variants = std::make_shared<bool>(false);
  auto only_views = std::make_shared<std::vector<std::string>>();
  auto rounds = std::make_shared<int>(3);
  auto quick = std::make_shared<bool>(false);
  auto work = std::make_shared<std::string>();
  auto report = std::make_shared<std::string>();
  auto flip_python = std::make_shared<std::string>();
  auto* b = bench.add_subcommand(
      "btf-render",
      "BTF road: image error against frame time, the uncompressed BTF against cmf k = 16..1024, PCA c = 1..16 and the Phong baselines "
      "(RMSE in cd/m2 and HDR-FLIP); --variants, --mip, --tiling for the other measurements");
  auto* size_opt = b->add_option("--size", *size, "Frame size (not with --tiling: one pixel a texel of 8 x 8 tiles)")->capture_default_str();
  auto* frames_opt = b->add_option("--frames", *frames, "Frames per row and round (not with --mip or --tiling: their counts are fixed)")
                         ->capture_default_str()
                         ->check(CLI::Range(1, 10000));
  b->add_option("--scene", *scene, "A scene with BTF surfaces (default: the shipped scenes/btf-country-road.json)")->check(CLI::ExistingFile);
  auto* report_opt = b->add_option("--report", *report, "Write btf-sweep.json and the plot btf-sweep.png here");
  auto* work_opt = b->add_option("--work", *work, "Keep the synthesised and compressed materials here and reuse them (default: a temporary folder)");
  auto* flip_opt = b->add_option("--flip-python", *flip_python,
                                 "Python with flip-evaluator (default: $ROADLUX_FLIP_PYTHON, else .venv-flip made by scripts/setup.sh)");
  auto* quick_opt = b->add_flag("--quick", *quick, "Fewer points: cmf k = 16, 256 and PCA c = 1, 4");
  auto* variants_opt = b->add_flag("--variants", *variants,
                                   "Instead: the shipped BTF road's frame time, dry, wet and blended, against the Phong baselines of the same views");
  auto* views_opt = b->add_option("--views", *only_views, "With --variants: only these views (day, dusk-wet, dusk-blend, night, night-wet, night-blend)")
                        ->delimiter(',')
                        ->check(CLI::IsMember(std::vector<std::string>(std::begin(kViewKeys), std::end(kViewKeys))));
  views_opt->needs(variants_opt);
  b->add_option("--rounds", *rounds, "With --variants: rounds over every row, interleaved so that the machine's noise falls on all alike (the median is reported)")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000))
      ->needs(variants_opt);
  auto* mip_opt = b->add_flag("--mip", *mip,
              "Instead: mip-mapping's RMSE and flicker under sub-pixel jitter against a supersampled reference (level 0 only, "
              "nearest level, trilinear), by day, at dusk on the wet road and at night under the low beams, dry and wet");
  auto* tiling_opt = b->add_flag("--tiling", *tiling,
                                 "Instead: the autocorrelation at the tile period of a top-down view, periodic against random tile offsets, and their cost");
  // An option a mode does not read is refused, not ignored.
  for (CLI::Option* mode : {variants_opt, mip_opt, tiling_opt})
    for (CLI::Option* sweep_only : {report_opt, work_opt, flip_opt, quick_opt}) mode->excludes(sweep_only);
  variants_opt->excludes(mip_opt)->excludes(tiling_opt);
  mip_opt->excludes(frames_opt)->excludes(tiling_opt);
  tiling_opt->excludes(frames_opt)->excludes(size_opt);
  b->fallthrough();
  b->callback([=] {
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
    const int rc = *tiling     ? bench_btf_tiling(path, json)
                   : *mip      ? bench_btf_mip(w, h, path, json)
                   : *variants ? bench_btf_render(w, h, *frames, *rounds, path, *only_views, json)
                               : bench_btf_sweep(w, h, *frames, path, *work, *report, *flip_python, *quick, json);
    if (rc) throw CLI::RuntimeError(rc);
  });
}

}  // namespace roadlux::visual_server
