// roadlux bench latency|frame: end-to-end measurements of the visual server that print their
// figures (never timed tests). The other modules add theirs under `bench` (codec, lamp, btf,
// btfc); main.cpp wires them.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>
#include <numbers>
#include <optional>
#include <string_view>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cli_util.hpp"
#include "roadlux/protocol/bench.hpp"
#include "roadlux/protocol/codec.hpp"
#include "roadlux/protocol/pose.hpp"
#include "roadlux/protocol/transport.hpp"
#include "roadlux/protocol/validate.hpp"
#include "roadlux/scenarios/road_scene.hpp"
#include "roadlux/support/atomic_file.hpp"
#include "roadlux/support/plot.hpp"
#include "roadlux/visual_server/airlight.hpp"
#include "roadlux/visual_server/cli.hpp"
#include "roadlux/visual_server/gl_context.hpp"
#include "roadlux/visual_server/in_process_server.hpp"
#include "roadlux/visual_server/lamp_tiles.hpp"
#include "roadlux/visual_server/renderer.hpp"

namespace roadlux::visual_server {
namespace {

using Clock = std::chrono::steady_clock;

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const double idx = q * (v.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(idx)), hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (v[hi] - v[lo]) * (idx - lo);
}

// An in-process server on loopback with a publisher that has been seen subscribing and a
// control client: what the server benches start from.
struct LoopbackServer {
  explicit LoopbackServer(const ServerConfig& cfg) : server(cfg) {
    if (!server.ok()) {
      fmt::print(stderr, "roadlux bench: {}\n", server.error());
      return;
    }
    pub.emplace(ctx, server.endpoints().state);
    control.emplace(ctx, server.endpoints().control);
    ready = pub->wait_for_subscriber(std::chrono::seconds(10));
  }
  InProcessServer server;
  zmq::context_t ctx;
  std::optional<protocol::StatePublisher> pub;
  std::optional<protocol::ControlClient> control;
  bool ready = false;
};

int bench_latency(int w, int h, int poses, double fps, bool png, bool json) {
  ServerConfig cfg;
  cfg.width = w;
  cfg.height = h;
  cfg.fps = fps;
  cfg.quiet = true;
  LoopbackServer ls(cfg);
  if (!ls.ready) return 3;
  protocol::StatePublisher& pub = *ls.pub;
  protocol::ControlClient& control = *ls.control;
  std::vector<double> ms;
  for (int i = 1; i <= poses + 5; ++i) {
    const auto t0 = Clock::now();
    pub.publish(protocol::typical_state(static_cast<uint64_t>(i)));
    v1::ControlRequest req;
    req.mutable_capture()->set_min_seq(static_cast<uint64_t>(i));
    req.mutable_capture()->set_timeout_s(30);
    req.mutable_capture()->set_format(png ? v1::IMAGE_FORMAT_PNG : v1::IMAGE_FORMAT_NONE);
    auto r = control.call(req, std::chrono::seconds(35));
    if (!r || !r->ok() || r->capture().seq() < static_cast<uint64_t>(i)) {
      fmt::print(stderr, "roadlux bench: capture {} failed: {}\n", i, r ? r->error() : r.message());
      return 4;
    }
    if (i > 5) ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());  // 5 warm-up
  }
  const double med = percentile(ms, 0.5), p99 = percentile(ms, 0.99);
  if (json) {
    fmt::print("{}\n", nlohmann::json{{"width", w}, {"height", h}, {"fps", fps}, {"png", png}, {"poses", poses},
                                      {"median_ms", med}, {"p99_ms", p99}, {"max_ms", percentile(ms, 1.0)}}
                           .dump());
  } else {
    fmt::print("latency send -> captured frame, {}x{}, server {} , {} poses, {}:\n", w, h,
               fps > 0 ? fmt::format("paced at {} fps", fps) : std::string("rendering on arrival"), poses,
               png ? "PNG encoded and returned" : "frame metadata only");
    fmt::print("  median {:.2f} ms, p99 {:.2f} ms, max {:.2f} ms\n", med, p99, percentile(ms, 1.0));
  }
  return 0;
}

// Frame time of the day baseline, per pass (GPU timer queries) and whole (glFinish), with two
// references measured in the same run: a flat full-screen colour (the fill limit of the machine)
// and one full-screen Phong shading pass. Frames are reported as multiples of both, since this
// machine's speed varies by 2x from day to day. Also the compile time of every program.
// The night state of `bench frame --night`: dusk over, low beams on both units, four oncoming
// vehicles with their lamps on, fog V = 100 m, a wet road with a 0.5 mm film (the built-in Phong
// road draws no wetness; a BTF scene, --scene, draws its dry and wet sets blended), or dry.
v1::FrameState night_state(bool lamps_on, int vehicles = 4, bool dry = false) {
  v1::FrameState s;
  protocol::set_pose({50.0, -1.75, 0.0}, {0.0, 0.0, 0.0}, s.mutable_ego_pose());
  s.mutable_sun()->mutable_direction()->set_azimuth_rad(4.7);
  s.mutable_sun()->mutable_direction()->set_elevation_rad(-0.3);  // 17 deg below: night
  s.mutable_weather()->set_fog_visibility_m(100.0);
  if (!dry) {
    s.mutable_weather()->set_road_surface(v1::ROAD_SURFACE_WET);
    s.mutable_weather()->set_water_film_depth_m(0.0005);
  }
  for (uint32_t unit : {0u, 1u}) {
    auto* l = s.add_headlamps();
    l->set_id(unit);
    l->set_on(lamps_on);
    l->set_beam(v1::BEAM_LOW);
  }
  for (int i = 0; i < vehicles; ++i) {
    auto* t = s.add_traffic();
    t->set_id(static_cast<uint32_t>(i + 1));
    t->set_lamps_on(lamps_on);
    // Four at 60 m spacing from 110 m; beyond four, queued every 8 m behind them.
    const double x = i < 4 ? 110.0 + 60.0 * i : 290.0 + 8.0 * (i - 3);
    protocol::set_pose({x, 1.75, 0.0}, {std::numbers::pi, 0.0, 0.0}, t->mutable_pose());
  }
  return s;
}

// A headless context, a renderer of the built-in road and its lamps, for the frame benchmarks.
// Members in this order: the renderer goes before the context it lives in.
struct BenchRenderer {
  std::unique_ptr<GlContext> gl;
  std::unique_ptr<Renderer> renderer;
  VehicleLamps lamps;
};

std::optional<BenchRenderer> make_bench_renderer(int w, int h, const std::string& scene_path = "") {
  BenchRenderer b;
  scenarios::SceneDescription scene = scenarios::builtin_scene();
  if (!scene_path.empty()) {
    auto loaded = scenarios::load_scene_file(scene_path);
    if (!loaded) {
      fmt::print(stderr, "roadlux bench: {}\n", loaded.message());
      return std::nullopt;
    }
    scene = std::move(*loaded);
  }
  auto gl = create_headless_context(w, h);
  if (!gl) {
    fmt::print(stderr, "roadlux bench: {}\n", gl.message());
    return std::nullopt;
  }
  b.gl = std::move(*gl);
  auto created = Renderer::create(w, h, scene);
  if (!created) {
    fmt::print(stderr, "roadlux bench: {}\n", created.message());
    return std::nullopt;
  }
  b.renderer = std::move(*created);
  auto lamps = VehicleLamps::for_scene(b.renderer->scene());
  if (!lamps) {
    fmt::print(stderr, "roadlux bench: {}\n", lamps.message());
    return std::nullopt;
  }
  b.lamps = std::move(*lamps);
  b.renderer->set_lamps(b.lamps);
  return b;
}

int bench_frame(int w, int h, int frames, bool night, double cull, const std::string& scene_path, bool dry, bool json) {
  auto bench = make_bench_renderer(w, h, scene_path);
  if (!bench) return 3;
  Renderer& renderer = *bench->renderer;
  renderer.set_lamp_cull_threshold(cull);
  const VehicleLamps* lamps = &bench->lamps;
  const auto& gl = bench->gl;
  View view;
  view.world_from_vehicle = glm::dmat4(1.0);
  view.world_from_vehicle[3] = glm::dvec4(50.0, -1.75, 0.0, 1.0);
  Lighting clear;
  clear.daylight = clear_sky_daylight({3.0, 0.6});
  // With visibility given as very large, the fog code runs but changes almost nothing: the
  // difference to `clear` is what leaving fog out saves.
  Lighting fog_far = clear;
  fog_far.fog_visibility_m = 1e6;
  const FrameInputs day = frame_inputs(view, clear, renderer.scene(), w, h);
  const FrameInputs fog = frame_inputs(view, fog_far, renderer.scene(), w, h);
  // The server's own path from a FrameState.
  const FrameInputs night_lit = frame_inputs_from_state(night_state(true, 4, dry), renderer.scene(), *lamps, w, h);
  const FrameInputs night_dark = frame_inputs_from_state(night_state(false, 4, dry), renderer.scene(), *lamps, w, h);
  // What leaving each out saves: the same night without the airlight code, without the glare
  // code; and with 200 oncoming vehicles (lamps, glare sources and bodies bounded).
  FrameInputs night_no_airlight = night_lit, night_no_glare = night_lit;
  night_no_airlight.variant.bits &= ~uint32_t(kHeadlampAirlight);
  night_no_glare.variant.bits &= ~uint32_t(kGlare);
  const FrameInputs night_200 = frame_inputs_from_state(night_state(true, 200, dry), renderer.scene(), *lamps, w, h);
  struct Series {
    std::vector<double> ms;
    std::vector<PassTiming> passes;
  };
  // Frame times with the default timer (no glFinish between passes), then the same number of
  // frames with every pass bracketed by glFinish for the per-pass breakdown (on llvmpipe the
  // timer queries miss the rasterisation; on a GPU both series use the queries' figures).
  // A frame is what the server shows: the render and the tone map into the display target
  // (without its read-back), each waited for.
  auto shown = [&](const FrameInputs& in) -> std::optional<double> {
    auto t = renderer.render(in, true);
    if (!t) return std::nullopt;
    auto d = renderer.display(true);
    if (!d) return std::nullopt;
    return t->cpu_ms + d->cpu_ms;
  };
  auto run_frames = [&](const FrameInputs& in, Series& s) -> bool {
    renderer.set_serialized_pass_timing(false);
    for (int i = 0; i < 3; ++i)
      if (!shown(in)) return false;  // warm-up
    for (int i = 0; i < frames; ++i) {
      auto t = shown(in);
      if (!t) return false;
      s.ms.push_back(*t);
    }
    const bool queries_cover_gpu = std::string_view(renderer.timer_method()).find("queries") != std::string_view::npos;
    if (!queries_cover_gpu) {
      renderer.set_serialized_pass_timing(true);
      for (int i = 0; i < frames; ++i)
        if (!shown(in)) return false;
    }
    s.passes = renderer.pass_timings();
    renderer.set_serialized_pass_timing(false);
    return true;
  };
  auto run_reference = [&](Renderer::Reference r, std::vector<double>& ms) -> bool {
    renderer.set_serialized_pass_timing(true);  // one pass: the bracket costs nothing extra
    for (int i = 0; i < 3; ++i)
      if (!renderer.render_reference(r, true)) return false;
    for (int i = 0; i < frames; ++i) {
      auto t = renderer.render_reference(r, true);
      if (!t) return false;
      ms.push_back(t->cpu_ms);
    }
    return true;
  };
  // Interleave everything in rounds so that machine noise hits all alike.
  Series base, with_fog, lit, dark, no_airlight, no_glare, crowd, every_lamp, crowd_every_lamp;
  std::vector<double> flat, shading;
  // The night with every lamp on every pixel (no tile lists, lamp_tiles.hpp): what the lists save.
  auto run_every_lamp = [&](const FrameInputs& in, Series& s) {
    renderer.set_lamp_cull_threshold(0.0);
    const bool ok = run_frames(in, s);
    renderer.set_lamp_cull_threshold(cull);
    return ok;
  };
  for (int round = 0; round < 3; ++round) {
    if (!run_reference(Renderer::Reference::kFlat, flat) || !run_frames(day, base) ||
        !run_reference(Renderer::Reference::kFullscreenShading, shading) || !run_frames(fog, with_fog) ||
        (night && (!run_frames(night_lit, lit) || !run_every_lamp(night_lit, every_lamp) || !run_frames(night_dark, dark) ||
                   !run_frames(night_no_airlight, no_airlight) || !run_frames(night_no_glare, no_glare) ||
                   !run_frames(night_200, crowd) || !run_every_lamp(night_200, crowd_every_lamp)))) {
      fmt::print(stderr, "roadlux bench: rendering failed\n");
      return 4;
    }
  }
  // What the tile lists change: each night frame with and without them, pixel by pixel (cd/m2).
  struct ListError {
    double kept = 1, max_abs_cd_m2 = 0, bound_cd_m2 = 0, cpu_ms = 0;
  };
  auto list_error = [&](const FrameInputs& in) -> std::optional<ListError> {
    ListError e;
    renderer.set_lamp_cull_threshold(0.0);
    if (!renderer.render(in, true)) return std::nullopt;
    const std::vector<float> all = renderer.read_linear_rgb();
    renderer.set_lamp_cull_threshold(cull);
    if (!renderer.render(in, true)) return std::nullopt;
    const std::vector<float> listed = renderer.read_linear_rgb();
    e.kept = renderer.lamp_tile_fraction();
    e.cpu_ms = renderer.lamp_tile_cpu_ms();
    for (size_t i = 0; i < all.size(); ++i) e.max_abs_cd_m2 = std::max(e.max_abs_cd_m2, std::abs(double(all[i]) - listed[i]));
    e.bound_cd_m2 = cull * static_cast<double>(in.lamps.size());
    return e;
  };
  std::optional<ListError> lit_lists, crowd_lists;
  // What the night frame draws of what it asks: the renderer's implemented bits, and a BTF
  // scene's surfaces' (dry, wet or blend), as its last night frame drew them.
  Variant drawn{night_lit.variant.bits & Renderer::implemented_bits().bits};
  if (night) {
    lit_lists = list_error(night_lit);
    drawn = renderer.last_variant();
    crowd_lists = list_error(night_200);
    if (!lit_lists || !crowd_lists) {
      fmt::print(stderr, "roadlux bench: rendering failed\n");
      return 4;
    }
  }
  // The flat pass's result, read back: the whole target holds its constant colour.
  if (!renderer.render_reference(Renderer::Reference::kFlat, true)) return 4;
  const auto pixels = renderer.read_linear_rgb();
  const bool flat_ok = std::all_of(pixels.begin(), pixels.end(), [i = 0](float v) mutable {
    const float want[3] = {1.0f, 0.5f, 0.25f};
    return v == want[i++ % 3];
  });
  const auto refs = renderer.reference_timings();
  auto ref_gpu = [&](const char* name) {
    for (const auto& r : refs)
      if (r.name == name) return r.gpu_ms;
    return 0.0;
  };
  const double mb = percentile(base.ms, 0.5), mf = percentile(with_fog.ms, 0.5);
  const double mflat = percentile(flat, 0.5), mshade = percentile(shading, 0.5);
  auto pass_json = [](const std::vector<PassTiming>& passes) {
    nlohmann::json j = nlohmann::json::object();
    for (const auto& p : passes) j[p.name] = {{"gpu_ms", p.gpu_ms}, {"frames", p.frames}};
    return j;
  };
  auto gpu_sum = [](const std::vector<PassTiming>& passes) {
    double t = 0;
    for (const auto& p : passes) t += p.gpu_ms;
    return t;
  };
  nlohmann::json programs = nlohmann::json::array();
  for (const auto& p : renderer.program_timings())
    programs.push_back({{"program", p.name}, {"variant", variant_names(p.variant)}, {"compile_ms", p.compile_ms}});
  const bool all_drawn = (night_lit.variant.bits & ~drawn.bits) == 0;
  nlohmann::json night_json = nullptr;
  if (night) {
    const double ml = percentile(lit.ms, 0.5), md = percentile(dark.ms, 0.5);
    night_json = {{"median_ms", ml}, {"p99_ms", percentile(lit.ms, 0.99)}, {"fps", 1000.0 / ml},
                  {"passes", pass_json(lit.passes)}, {"over_day_baseline", ml / mb}, {"over_flat", ml / mflat},
                  {"over_fullscreen_shading", ml / mshade}, {"lamps_lighting", night_lit.lamps.size()},
                  {"glare_sources", night_lit.glare_sources.size()}, {"road", dry ? "dry" : "wet, 0.5 mm film"},
                  {"airlight_march", {{"target", {renderer.airlight_target().first, renderer.airlight_target().second}},
                                      {"samples", renderer.airlight_samples()}}},
                  {"variant_asked", variant_names(night_lit.variant)}, {"variant_drawn", variant_names(drawn)},
                  {"lamps_off_median_ms", md}, {"lamps_off_passes", pass_json(dark.passes)},
                  {"headlamp_cost_ratio", ml / md},
                  {"without_airlight_median_ms", percentile(no_airlight.ms, 0.5)},
                  {"airlight_cost_ratio", ml / percentile(no_airlight.ms, 0.5)},
                  {"without_glare_median_ms", percentile(no_glare.ms, 0.5)},
                  {"glare_cost_ratio", ml / percentile(no_glare.ms, 0.5)},
                  {"vehicles_200_median_ms", percentile(crowd.ms, 0.5)}, {"vehicles_200_passes", pass_json(crowd.passes)},
                  {"lamp_tiles", {{"tile_px", kLampTilePx}, {"threshold_cd_m2", cull},
                                  {"pairs_kept_fraction", lit_lists->kept}, {"cpu_ms", lit_lists->cpu_ms},
                                  {"every_lamp_median_ms", percentile(every_lamp.ms, 0.5)},
                                  {"every_lamp_passes", pass_json(every_lamp.passes)},
                                  {"max_abs_diff_cd_m2", lit_lists->max_abs_cd_m2}, {"diff_bound_cd_m2", lit_lists->bound_cd_m2},
                                  {"vehicles_200_pairs_kept_fraction", crowd_lists->kept},
                                  {"vehicles_200_every_lamp_median_ms", percentile(crowd_every_lamp.ms, 0.5)},
                                  {"vehicles_200_max_abs_diff_cd_m2", crowd_lists->max_abs_cd_m2}}}};
  }
  if (json) {
    fmt::print("{}\n", nlohmann::json{{"night", night_json}, {"width", w}, {"height", h}, {"frames", base.ms.size()}, {"renderer", gl->description()},
                                      {"frame", "the render and the tone map into the display target"},
                                      {"baseline_median_ms", mb}, {"baseline_p99_ms", percentile(base.ms, 0.99)},
                                      {"baseline_passes", pass_json(base.passes)},
                                      {"baseline_variant", variant_names(day.variant)},
                                      {"with_fog_median_ms", mf}, {"fog_cost_ratio", mf / mb},
                                      {"with_fog_passes", pass_json(with_fog.passes)},
                                      {"flat_pass_median_ms", mflat}, {"flat_pass_gpu_ms", ref_gpu("flat")},
                                      {"flat_pass_read_back_ok", flat_ok},
                                      {"fullscreen_shading_median_ms", mshade}, {"fullscreen_shading_gpu_ms", ref_gpu("fullscreen_shading")},
                                      {"baseline_over_flat", mb / mflat}, {"baseline_over_fullscreen_shading", mb / mshade},
                                      {"programs", programs}, {"pass_timer", renderer.timer_method()},
                                      {"road_vertices", renderer.road_vertex_count()}, {"road_tiles_drawn", renderer.tiles_drawn()}}
                           .dump());
    return flat_ok ? 0 : 5;
  }
  fmt::print("frame time (the render and the tone map into the display target, as the server shows a frame), {}x{}, {} frames each, {}; "
             "pass times by {}:\n",
             w, h, base.ms.size(), gl->description(), renderer.timer_method());
  fmt::print("  flat full-screen pass (one colour, RGBA32F; the fill limit): median {:.2f} ms (GPU {:.2f} ms), read back {}\n", mflat,
             ref_gpu("flat"), flat_ok ? "correct" : "WRONG");
  fmt::print("  one full-screen Lambert + Blinn-Phong pass: median {:.2f} ms (GPU {:.2f} ms) = {:.2f} x flat\n", mshade,
             ref_gpu("fullscreen_shading"), mshade / mflat);
  fmt::print("  day baseline (road, sky and ground; no fog code): median {:.2f} ms, p99 {:.2f} ms ({:.1f} fps)\n", mb,
             percentile(base.ms, 0.99), 1000.0 / mb);
  fmt::print("    = {:.2f} x flat, {:.2f} x one shading pass; {} road tiles in view\n", mb / mflat, mb / mshade,
             renderer.tiles_drawn());
  for (const auto& p : base.passes) fmt::print("    pass {:<8} GPU {:7.2f} ms\n", p.name, p.gpu_ms);
  fmt::print("    sum of passes {:.2f} ms\n", gpu_sum(base.passes));
  fmt::print("  same frame with the fog code compiled in (V = 1000 km): median {:.2f} ms, ratio {:.3f}\n", mf, mf / mb);
  for (const auto& p : with_fog.passes) fmt::print("    pass {:<8} GPU {:7.2f} ms\n", p.name, p.gpu_ms);
  if (night) {
    const double ml = percentile(lit.ms, 0.5), md = percentile(dark.ms, 0.5);
    fmt::print("  night: {} lamps lighting (2 ego low beams, 4 oncoming vehicles), fog V = 100 m, road {}: median {:.2f} ms, p99 {:.2f} ms ({:.1f} fps)\n",
               night_lit.lamps.size(), dry ? "dry" : "wet (0.5 mm film)", ml, percentile(lit.ms, 0.99), 1000.0 / ml);
    fmt::print("    = {:.2f} x the day baseline, {:.2f} x flat, {:.2f} x one shading pass\n", ml / mb, ml / mflat, ml / mshade);
    fmt::print("    variant asked {}, drawn {}{}\n", fmt::join(variant_names(night_lit.variant), "|"),
               fmt::join(variant_names(drawn), "|"), all_drawn ? "" : " (the rest is not implemented yet)");
    for (const auto& p : lit.passes) fmt::print("    pass {:<14} GPU {:7.2f} ms\n", p.name, p.gpu_ms);
    const double me = percentile(every_lamp.ms, 0.5);
    fmt::print("  same night, every lamp on every pixel (no tile lists): median {:.2f} ms; the lists (tiles of {} px, {:g} cd/m2) "
               "keep {:.1f} % of the (tile, lamp) pairs and save x{:.2f} (their CPU time {:.2f} ms a frame); largest pixel difference "
               "{:.2g} cd/m2 (bound {:.2g})\n",
               me, kLampTilePx, cull, 100.0 * lit_lists->kept, me / ml, lit_lists->cpu_ms, lit_lists->max_abs_cd_m2,
               lit_lists->bound_cd_m2);
    for (const auto& p : every_lamp.passes) fmt::print("    pass {:<14} GPU {:7.2f} ms\n", p.name, p.gpu_ms);
    fmt::print("  same night, lamps off (no HEADLAMPS code): median {:.2f} ms; the lamps cost x{:.2f}\n", md, ml / md);
    for (const auto& p : dark.passes) fmt::print("    pass {:<8} GPU {:7.2f} ms\n", p.name, p.gpu_ms);
    const double mna = percentile(no_airlight.ms, 0.5), mng = percentile(no_glare.ms, 0.5), mc = percentile(crowd.ms, 0.5);
    fmt::print("  same night without the airlight code: median {:.2f} ms (airlight x{:.2f}); without the glare code: {:.2f} ms (glare x{:.2f})\n",
               mna, ml / mna, mng, ml / mng);
    fmt::print("  the airlight march: {} x {} texels, {} samples a lamp\n", renderer.airlight_target().first, renderer.airlight_target().second,
               renderer.airlight_samples());
    fmt::print("  200 oncoming vehicles ({} lamps lighting, {} glare sources, at most {} with a veil): median {:.2f} ms (x{:.2f} the 4-vehicle night)\n",
               night_200.lamps.size(), night_200.glare_sources.size(), kMaxGlareSources, mc, mc / ml);
    for (const auto& p : crowd.passes) fmt::print("    pass {:<14} GPU {:7.2f} ms\n", p.name, p.gpu_ms);
    const double mce = percentile(crowd_every_lamp.ms, 0.5);
    fmt::print("    with every lamp on every pixel: median {:.2f} ms (the lists keep {:.1f} % of the pairs, save x{:.2f}; largest pixel "
               "difference {:.2g} cd/m2)\n",
               mce, 100.0 * crowd_lists->kept, mce / mc, crowd_lists->max_abs_cd_m2);
  }
  fmt::print("  programs compiled (ahead, at scene load):\n");
  for (const auto& p : renderer.program_timings())
    fmt::print("    {:<40} {:<18} {:7.1f} ms\n", p.name, fmt::format("{}", fmt::join(variant_names(p.variant), "|")), p.compile_ms);
  return flat_ok ? 0 : 5;
}

// A long road: a straight of km kilometres, a bend of km kilometres (radius 50 km, as the
// shipped road's proportions would not reach past the first kilometre), another straight; the
// day view of bench frame, with and without the tiles below a pixel left out (RoadPass), and
// the shipped road's frame in the same rounds; how many pixels leaving them out changes.
int bench_long_road(int w, int h, int frames, double km, bool json) {
  auto bench = make_bench_renderer(w, h);
  if (!bench) return 3;
  Renderer& renderer = *bench->renderer;
  const SceneDescription shipped = renderer.scene();
  SceneDescription road = shipped;
  road.name = "long-road";
  road.segments = {{scenarios::RoadSegment::Kind::kStraight, km * 1000.0, 0.0},
                   {scenarios::RoadSegment::Kind::kArc, km * 1000.0, 1.0 / 50000.0},
                   {scenarios::RoadSegment::Kind::kStraight, km * 1000.0, 0.0}};
  if (const double v = scenarios::estimated_road_vertices(road); v > static_cast<double>(scenarios::kMaxRoadVertices)) {
    fmt::print(stderr, "roadlux bench long-road: --km {:g} needs about {:.3g} road vertices, more than the {} a scene may have\n", km, v,
               scenarios::kMaxRoadVertices);
    return 2;
  }
  View view;
  view.world_from_vehicle = glm::dmat4(1.0);
  view.world_from_vehicle[3] = glm::dvec4(50.0, -1.75, 0.0, 1.0);
  Lighting clear;
  clear.daylight = clear_sky_daylight({3.0, 0.6});
  struct Series {
    std::vector<double> ms;
    double road_ms = 0;
    size_t drawn = 0, left_out = 0;
  };
  auto run = [&](Series& s, double cull_px) -> bool {
    renderer.set_subpixel_tile_cull(cull_px);
    const FrameInputs in = frame_inputs(view, clear, renderer.scene(), w, h);
    for (int i = 0; i < 3; ++i)
      if (!renderer.render(in, true)) return false;
    for (int i = 0; i < frames; ++i) {
      auto t = renderer.render(in, true);
      if (!t) return false;
      s.ms.push_back(t->cpu_ms);
    }
    renderer.set_serialized_pass_timing(true);
    for (int i = 0; i < frames; ++i)
      if (!renderer.render(in, true)) return false;
    for (const auto& p : renderer.pass_timings())
      if (p.name == "road") s.road_ms = p.gpu_ms;
    renderer.set_serialized_pass_timing(false);
    s.drawn = renderer.tiles_drawn();
    s.left_out = renderer.tiles_subpixel();
    return true;
  };
  Series base, every, culled;
  for (int round = 0; round < 3; ++round) {
    if (!renderer.set_scene(shipped) || !run(base, kDefaultSubpixelTileCullPx) || !renderer.set_scene(road) ||
        !run(every, 0.0) || !run(culled, kDefaultSubpixelTileCullPx)) {
      fmt::print(stderr, "roadlux bench: rendering failed\n");
      return 4;
    }
  }
  // What leaving them out changes, pixel by pixel.
  renderer.set_subpixel_tile_cull(0.0);
  const FrameInputs in = frame_inputs(view, clear, renderer.scene(), w, h);
  if (!renderer.render(in, true)) return 4;
  const std::vector<float> all = renderer.read_linear_rgb();
  renderer.set_subpixel_tile_cull(kDefaultSubpixelTileCullPx);
  if (!renderer.render(in, true)) return 4;
  const std::vector<float> less = renderer.read_linear_rgb();
  size_t changed = 0;
  double largest = 0;
  for (size_t i = 0; i < all.size(); i += 3) {
    double d = 0;
    for (size_t c = 0; c < 3; ++c) d = std::max(d, std::abs(double(all[i + c]) - less[i + c]));
    changed += d > 0;
    largest = std::max(largest, d);
  }
  const double mb = percentile(base.ms, 0.5), me = percentile(every.ms, 0.5), mc = percentile(culled.ms, 0.5);
  if (json) {
    auto series = [](const Series& s) {
      return nlohmann::json{{"median_ms", percentile(s.ms, 0.5)}, {"road_pass_ms", s.road_ms}, {"tiles_drawn", s.drawn},
                            {"tiles_subpixel", s.left_out}};
    };
    fmt::print("{}\n", nlohmann::json{{"width", w}, {"height", h}, {"frames", base.ms.size()}, {"road_km", 3 * km},
                                      {"shipped", series(base)}, {"every_tile", series(every)}, {"subpixel_left_out", series(culled)},
                                      {"pixels_changed", changed}, {"max_abs_diff_cd_m2", largest}}
                           .dump());
    return 0;
  }
  fmt::print("long road ({:g} km straight, {:g} km bend of radius 50 km, {:g} km straight), day view, {}x{}, {} frames each:\n", km,
             km, km, w, h, base.ms.size());
  fmt::print("  shipped road (1.2 km):                   median {:7.2f} ms, road pass {:7.2f} ms, {} tiles drawn\n", mb, base.road_ms,
             base.drawn);
  fmt::print("  long road, every tile in the frustum:    median {:7.2f} ms, road pass {:7.2f} ms, {} tiles drawn ({:.2f} x shipped)\n",
             me, every.road_ms, every.drawn, me / mb);
  fmt::print("  long road, tiles below a pixel left out: median {:7.2f} ms, road pass {:7.2f} ms, {} tiles drawn, {} left out "
             "({:.2f} x shipped; saves x{:.2f})\n",
             mc, culled.road_ms, culled.drawn, culled.left_out, mc / mb, me / mc);
  fmt::print("  pixels that leaving them out changes: {} of {} (largest change {:.3g} cd/m2)\n", changed, all.size() / 3, largest);
  return 0;
}

// Fog: error against run time for the analytic airlight's table size (CPU twin against
// quadrature, lookups timed on the CPU) and for the ego beams' march (samples a lamp and
// resolution; GPU pass time against a frame marched at full resolution with 128 samples).
int bench_fog(int w, int h, const std::string& report_dir, bool json) {
  namespace fs = std::filesystem;
  nlohmann::json tables = nlohmann::json::array();
  struct G {
    double beta, dist, gamma, ray, ref;
  };
  std::vector<G> geos;
  for (double v : {30.0, 60.0, 100.0, 300.0, 1000.0})
    for (double d : {2.0, 8.0, 30.0, 100.0, 300.0})
      for (double deg : {0.5, 2.0, 8.0, 25.0, 60.0, 110.0, 150.0})
        for (double ray : {3.0, 20.0, 80.0, 300.0, 1e30}) {
          G g{kKoschmiederContrastLog / v, d, deg * std::numbers::pi / 180.0, ray, 0.0};
          g.ref = point_airlight_quadrature(g.beta, 1000.0, g.dist, g.gamma, g.ray);
          if (g.ref >= 1e-6) geos.push_back(g);
        }
  for (auto [ns, nv] : std::vector<std::pair<int, int>>{{16, 16}, {32, 16}, {64, 32}, {128, 64}, {128, 128}, {256, 128}, {512, 256}}) {
    const auto t0 = Clock::now();
    const AirlightTable t = make_airlight_table(ns, nv);
    const double build_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    std::vector<double> rel;
    double sink = 0;
    const auto t1 = Clock::now();
    for (int rep = 0; rep < 20; ++rep)
      for (const G& g : geos) sink += point_airlight(g.beta, 1000.0, g.dist, g.gamma, g.ray, &t);
    const double ns_per = std::chrono::duration<double, std::nano>(Clock::now() - t1).count() / (20.0 * geos.size());
    for (const G& g : geos) rel.push_back(std::abs(point_airlight(g.beta, 1000.0, g.dist, g.gamma, g.ray, &t) - g.ref) / g.ref);
    tables.push_back({{"nodes", {ns, nv}}, {"bytes", ns * nv * 4}, {"build_ms", build_ms}, {"lookup_ns", ns_per},
                      {"median_rel", percentile(rel, 0.5)}, {"p95_rel", percentile(rel, 0.95)}, {"max_rel", percentile(rel, 1.0)},
                      {"checksum", sink}, {"in_use", ns == kAirlightTableS && nv == kAirlightTableV}});
  }

  auto bench = make_bench_renderer(w, h);
  if (!bench) return 3;
  Renderer& r = *bench->renderer;
  const VehicleLamps* lamps = &bench->lamps;
  const auto& gl = bench->gl;
  v1::FrameState st = night_state(true);
  st.clear_traffic();  // the ego beams alone
  const FrameInputs in = frame_inputs_from_state(st, r.scene(), *lamps, w, h);
  // The march into a target of tw x th texels.
  auto frame = [&](int tw, int th, int samples, int frames, double* pass_ms) -> std::vector<float> {
    r.set_airlight_target(tw, th);
    r.set_airlight_samples(samples);
    r.set_serialized_pass_timing(true);
    for (int i = 0; i < frames; ++i) (void)r.render(in, true);
    *pass_ms = 0;
    for (const auto& p : r.pass_timings())
      if (p.name == "airlight") *pass_ms = p.gpu_ms;
    return r.read_linear_rgb();
  };
  double ref_ms = 0;
  const std::vector<float> ref = frame(w, h, 128, 1, &ref_ms);
  const std::pair<int, int> in_use_target = Renderer::default_airlight_target(w, h);
  // Per pixel, the relative error of the frame's luminance (the march's part dominates in
  // fog); median and p95 over the pixels. A frame RMS would be all the few pixels whose rays
  // pass centimetres from a lamp, where the airlight peaks as 1/h.
  auto row = [&](int tw, int th, int samples) -> nlohmann::json {
    double ms = 0;
    const auto img = frame(tw, th, samples, 8, &ms);
    std::vector<double> rel;
    for (size_t i = 0; i + 2 < img.size(); i += 3) {
      const double a = luminance({img[i], img[i + 1], img[i + 2]}), b = luminance({ref[i], ref[i + 1], ref[i + 2]});
      if (b > 0) rel.push_back(std::abs(a - b) / b);
    }
    const auto [aw, ah] = r.airlight_target();
    return {{"target", {aw, ah}}, {"samples", samples}, {"pass_ms", ms}, {"median_rel", percentile(rel, 0.5)},
            {"p95_rel", percentile(rel, 0.95)},
            {"in_use", std::pair<int, int>{aw, ah} == in_use_target && samples == Renderer::kDefaultAirlightSamples}};
  };
  nlohmann::json marches = nlohmann::json::array();
  for (int down : {2, 4, 8, 16})
    for (int samples : {2, 4, 8, 12, 16, 32}) {
      nlohmann::json m = row((w + down - 1) / down, (h + down - 1) / down, samples);  // 1/down each way
      m["downsample"] = down;
      marches.push_back(std::move(m));
    }
  // Targets of other shapes at the samples in use. On llvmpipe each thread rasterises whole
  // 64 x 64-pixel bins, so the texels per bin, not in all, set the pass's time on a few cores.
  nlohmann::json shapes = nlohmann::json::array();
  struct Shape {
    int w, h, samples;
  };
  for (Shape s : std::vector<Shape>{{80, 64, 32}, {80, 64, 40}, {128, 64, 32}, {128, 32, 32}, {128, 32, 48}, {64, 128, 40},
                                    {40, 128, 32}, {40, 128, 36}, {40, 128, 40}, {40, 128, 48}, {32, 128, 40}})
    shapes.push_back(row(s.w, s.h, s.samples));
  const nlohmann::json out = {{"width", w}, {"height", h}, {"renderer", gl->description()},
                              {"table_geometries", geos.size()}, {"tables", tables},
                              {"march_reference", {{"downsample", 1}, {"samples", 128}, {"pass_ms", ref_ms}}},
                              {"march", marches}, {"march_shapes", shapes}, {"pass_timer", r.timer_method()}};
  if (!report_dir.empty()) {
    fs::create_directories(report_dir);
    const fs::path data = fs::path(report_dir) / "fog.json";
    if (auto wr = support::write_file_atomically(data, out.dump(2) + "\n"); !wr) {
      fmt::print(stderr, "roadlux bench: {}\n", wr.message());
      return 4;
    }
    if (auto p = support::run_plot_script("plot_fog.py", {data.string(), (fs::path(report_dir) / "fog.png").string()}); !p) {
      fmt::print(stderr, "roadlux bench: {}\n", p.message());
      return 4;
    }
  }
  if (json) {
    fmt::print("{}\n", out.dump());
    return 0;
  }
  fmt::print("fog airlight: error against run time ({}x{}, {}):\n", w, h, gl->description());
  fmt::print("  analytic (traffic lamps), F table against quadrature over {} lamp-eye-ray geometries, V 30-1000 m:\n", geos.size());
  for (const auto& t : tables)
    fmt::print("    {:>3} x {:<3} {:8.0f} B  median {:.1e}  p95 {:.1e}  max {:.1e}  lookup {:5.1f} ns (CPU){}\n",
               t["nodes"][0].get<int>(), t["nodes"][1].get<int>(), t["bytes"].get<double>(), t["median_rel"].get<double>(),
               t["p95_rel"].get<double>(), t["max_rel"].get<double>(), t["lookup_ns"].get<double>(), t["in_use"].get<bool>() ? "  <- in use" : "");
  fmt::print("  ego beams' march against full resolution x 128 samples ({:.1f} ms), per-pixel relative error of the frame:\n", ref_ms);
  for (const auto& m : marches)
    fmt::print("    1/{} resolution, {:>2} samples: {:7.2f} ms  median {:.1e}  p95 {:.1e}{}\n", m["downsample"].get<int>(),
               m["samples"].get<int>(), m["pass_ms"].get<double>(), m["median_rel"].get<double>(), m["p95_rel"].get<double>(),
               m["in_use"].get<bool>() ? "  <- in use" : "");
  fmt::print("  the march's target shape (llvmpipe: a thread rasterises whole 64 x 64 bins):\n");
  for (const auto& m : shapes)
    fmt::print("    {:>4} x {:<4} texels, {:>2} samples: {:7.2f} ms  median {:.1e}  p95 {:.1e}{}\n", m["target"][0].get<int>(), m["target"][1].get<int>(),
               m["samples"].get<int>(), m["pass_ms"].get<double>(), m["median_rel"].get<double>(), m["p95_rel"].get<double>(), m["in_use"].get<bool>() ? "  <- in use" : "");
  if (!report_dir.empty()) fmt::print("  {}/fog.json, fog.png\n", report_dir);
  return 0;
}

// The crafted state of the reliability issue: as many pose-less, same-id vehicles as fit in
// 1 MiB (about 180 000), each an error for the validator.
std::string adversarial_state(uint64_t seq) {
  v1::Envelope env = protocol::typical_state(seq);
  auto* t = env.mutable_state()->mutable_traffic();
  while (env.ByteSizeLong() + 64 < protocol::kMaxStateMessageBytes) {
    for (int i = 0; i < 1000; ++i) t->Add()->set_id(7);
    if (env.ByteSizeLong() > protocol::kMaxStateMessageBytes) t->DeleteSubrange(t->size() - 1000, 1000);
    if (env.ByteSizeLong() + 8000 >= protocol::kMaxStateMessageBytes) break;
  }
  return protocol::encode(env);
}

// Frames rendered per second over `seconds`, read from stats; with `flood` a 1 MiB adversarial
// state arrives every second meanwhile.
double frames_per_second(protocol::ControlClient& control, protocol::StatePublisher& pub, double seconds, bool flood,
                         uint64_t* seq, uint64_t* sent, uint64_t* rejected) {
  v1::ControlRequest st;
  st.mutable_stats();
  auto a = control.call(st, std::chrono::seconds(10));
  const auto t0 = Clock::now();
  auto next_flood = t0;
  while (Clock::now() - t0 < std::chrono::duration<double>(seconds)) {
    if (flood && Clock::now() >= next_flood) {
      // Protobuf merges concatenated messages: the crafted body, then a fresh seq, so that each
      // one passes the seq check and reaches the validator. Built once: the bench must not
      // take the CPU the renderer is measured on.
      static const std::string body = adversarial_state(0);
      v1::Envelope tail;
      tail.set_seq(++*seq);
      pub.publish_bytes(body + protocol::encode(tail));
      ++*sent;
      next_flood += std::chrono::seconds(1);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  auto b = control.call(st, std::chrono::seconds(10));
  const double dt = std::chrono::duration<double>(Clock::now() - t0).count();
  if (!a || !b) return 0;
  *rejected += b->stats().messages_rejected() - a->stats().messages_rejected();
  return static_cast<double>(b->stats().frames_rendered() - a->stats().frames_rendered()) / dt;
}

// Round trips of `ping`, ms.
std::vector<double> ping_times(protocol::ControlClient& control, int n) {
  std::vector<double> ms;
  v1::ControlRequest ping;
  ping.mutable_ping();
  for (int i = 0; i < n; ++i) {
    const auto t0 = Clock::now();
    auto r = control.call(ping, std::chrono::seconds(10));
    ms.push_back(r ? std::chrono::duration<double, std::milli>(Clock::now() - t0).count() : 1e4);
  }
  return ms;
}

int bench_robustness(int w, int h, double seconds, bool json) {
  ServerConfig cfg;
  cfg.width = w;
  cfg.height = h;
  cfg.fps = 1000;  // as fast as it renders: the frame rate is what is measured
  cfg.quiet = true;
  LoopbackServer ls(cfg);
  if (!ls.ready) return 3;
  protocol::StatePublisher& pub = *ls.pub;
  protocol::ControlClient& control = *ls.control;
  uint64_t seq = 1;
  pub.publish(protocol::typical_state(seq));
  const std::string crafted = adversarial_state(2);
  // Validation cost of one crafted message, on this thread.
  const auto tv = Clock::now();
  auto d = protocol::decode(crafted.data(), crafted.size(), protocol::kMaxStateMessageBytes);
  const size_t problems = d ? protocol::validate_envelope(*d, {}).size() : 0;
  const double validate_ms = std::chrono::duration<double, std::milli>(Clock::now() - tv).count();
  // Frame rate A/B/A/B, so that drift in the machine's speed hits both alike.
  double base = 0, flooded = 0;
  uint64_t sent = 0, rejected = 0;
  for (int round = 0; round < 2; ++round) {
    base += frames_per_second(control, pub, seconds, false, &seq, &sent, &rejected) / 2;
    flooded += frames_per_second(control, pub, seconds, true, &seq, &sent, &rejected) / 2;
  }
  // The last one may still be on its way; give it a moment to be counted.
  for (int i = 0; i < 20 && rejected < sent; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    uint64_t dummy = 0;
    (void)frames_per_second(control, pub, 0.0, false, &seq, &dummy, &rejected);
  }
  // Control latency idle, then with 16 captures waiting for a frame that never comes.
  const std::vector<double> idle = ping_times(control, 50);
  std::vector<std::unique_ptr<protocol::ControlClient>> waiting;
  std::vector<std::thread> threads;
  for (int i = 0; i < 16; ++i) {
    waiting.push_back(std::make_unique<protocol::ControlClient>(ls.ctx, ls.server.endpoints().control));
    threads.emplace_back([c = waiting.back().get()] {
      v1::ControlRequest cap;
      cap.mutable_capture()->set_min_seq(uint64_t{1} << 62);
      cap.mutable_capture()->set_timeout_s(600);
      (void)c->call(cap, std::chrono::seconds(8));
    });
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const std::vector<double> busy = ping_times(control, 50);
  for (auto& t : threads) t.join();
  const double ratio = base > 0 ? flooded / base : 0;
  if (json) {
    fmt::print("{}\n", nlohmann::json{{"width", w}, {"height", h}, {"crafted_bytes", crafted.size()}, {"crafted_problems", problems},
                                      {"validate_ms", validate_ms}, {"fps_baseline", base}, {"fps_flooded", flooded},
                                      {"fps_ratio", ratio}, {"crafted_sent", sent}, {"crafted_rejected", rejected}, {"ping_idle_p50_ms", percentile(idle, 0.5)},
                                      {"ping_idle_max_ms", percentile(idle, 1.0)}, {"ping_waiting_p50_ms", percentile(busy, 0.5)},
                                      {"ping_waiting_max_ms", percentile(busy, 1.0)}}
                           .dump());
  } else {
    fmt::print("robustness, {}x{} (target: flooded >= 95 % of baseline; every request answered within 100 ms):\n", w, h);
    fmt::print("  crafted state: {} bytes, {} problems found in {:.1f} ms (reported: the first {} and a count)\n", crafted.size(),
               problems, validate_ms, protocol::kMaxProblemsShown);
    fmt::print("  frame rate: {:.1f} fps baseline, {:.1f} fps with one crafted 1 MiB state a second: {:.1f} % ({} of {} crafted "
               "states rejected)\n", base, flooded, 100 * ratio, rejected, sent);
    fmt::print("  ping: idle p50 {:.2f} ms, max {:.2f} ms; with 16 captures waiting p50 {:.2f} ms, max {:.2f} ms\n",
               percentile(idle, 0.5), percentile(idle, 1.0), percentile(busy, 0.5), percentile(busy, 1.0));
  }
  return 0;
}

}  // namespace

void add_bench_commands(CLI::App& bench) {
  auto size = std::make_shared<std::string>("640x480");
  auto poses = std::make_shared<int>(200);
  auto fps = std::make_shared<double>(0.0);
  auto png = std::make_shared<bool>(false);
  auto* lat = bench.add_subcommand("latency", "Latency from send to a captured frame that reflects it");
  lat->add_option("--size", *size, "Frame size")->capture_default_str();
  lat->add_option("--poses", *poses, "Poses to send")->capture_default_str()->check(CLI::Range(1, 1000000));
  lat->add_option("--fps", *fps, "Server frame pacing; 0 renders on arrival")->capture_default_str()->check(CLI::Range(0.0, 1000.0));
  lat->add_flag("--png", *png, "Also encode and return the PNG (the full `ctl capture` path)");
  lat->fallthrough();
  lat->callback([size, poses, fps, png, lat] {
    int w = 0, h = 0;
    parse_size(*size, &w, &h);
    if (int rc = bench_latency(w, h, *poses, *fps, *png, lat->get_parent()->count("--json") > 0)) throw CLI::RuntimeError(rc);
  });

  auto fsize = std::make_shared<std::string>("1280x1024");
  auto frames = std::make_shared<int>(30);
  auto night = std::make_shared<bool>(false);
  auto* fr = bench.add_subcommand("frame", "Frame time per pass, against a flat pass and one shading pass; compile times");
  fr->add_option("--size", *fsize, "Frame size")->capture_default_str();
  fr->add_flag("--night", *night, "Also a night frame: low beams, 4 oncoming vehicles with lamps, fog V = 100 m; and the same with lamps off");
  fr->add_option("--frames", *frames, "Frames per variant and round")->capture_default_str()->check(CLI::Range(1, 100000));
  auto cull = std::make_shared<double>(kDefaultLampCullCdM2);
  fr->add_option("--lamp-cull", *cull,
                 "Night: leave a lamp out of the 32-pixel tiles where its luminance bound is below this (cd/m2); the frame "
                 "with every lamp on every pixel is measured beside it")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0))
      ->needs(fr->get_option("--night"));
  auto fscene = std::make_shared<std::string>();
  fr->add_option("--scene", *fscene,
                 "A scene file instead of the built-in road (say scenes/btf-country-road.json: the night then draws its BTF road, "
                 "wet with a 0.5 mm film, so dry and wet blended)")
      ->check(CLI::ExistingFile);
  auto fdry = std::make_shared<bool>(false);
  fr->add_flag("--dry", *fdry, "Night: the road dry instead of wet with a 0.5 mm film (a BTF scene draws its dry sets alone)")
      ->needs(fr->get_option("--night"));
  fr->fallthrough();
  auto fog_size = std::make_shared<std::string>("640x512");
  auto fog_report = std::make_shared<std::string>();
  auto* fg = bench.add_subcommand("fog", "Airlight error against run time: F table size (analytic), march samples and resolution");
  fg->add_option("--size", *fog_size, "Frame size for the march")->capture_default_str();
  fg->add_option("--report", *fog_report, "Also write DIR/fog.json and the plot DIR/fog.png");
  fg->fallthrough();
  fg->callback([fog_size, fog_report, fg] {
    int w = 0, h = 0;
    parse_size(*fog_size, &w, &h);
    if (int rc = bench_fog(w, h, *fog_report, fg->get_parent()->count("--json") > 0)) throw CLI::RuntimeError(rc);
  });

  auto rsize = std::make_shared<std::string>("640x480");
  auto rseconds = std::make_shared<double>(4.0);
  auto* rb = bench.add_subcommand("robustness", "Frame rate under crafted 1 MiB states, and control latency while captures wait");
  rb->add_option("--size", *rsize, "Frame size")->capture_default_str();
  rb->add_option("--seconds", *rseconds, "Seconds per frame-rate measurement (4 of them)")->capture_default_str()->check(CLI::Range(0.5, 600.0));
  rb->fallthrough();
  rb->callback([rsize, rseconds, rb] {
    int w = 0, h = 0;
    parse_size(*rsize, &w, &h);
    if (int rc = bench_robustness(w, h, *rseconds, rb->get_parent()->count("--json") > 0)) throw CLI::RuntimeError(rc);
  });

  auto lsize = std::make_shared<std::string>("1280x1024");
  auto lframes = std::make_shared<int>(10);
  auto lkm = std::make_shared<double>(100.0);
  auto* lr = bench.add_subcommand("long-road", "Frame time on a long road: every tile in the frustum against the tiles below a pixel left out");
  lr->add_option("--size", *lsize, "Frame size")->capture_default_str();
  lr->add_option("--frames", *lframes, "Frames per series and round (3 rounds)")->capture_default_str()->check(CLI::Range(1, 100000));
  lr->add_option("--km", *lkm, "Length of each of its three parts (straight, bend, straight), km")
      ->capture_default_str()
      ->check(CLI::Range(0.1, 1000.0));
  lr->fallthrough();
  lr->callback([lsize, lframes, lkm, lr] {
    int w = 0, h = 0;
    parse_size(*lsize, &w, &h);
    if (int rc = bench_long_road(w, h, *lframes, *lkm, lr->get_parent()->count("--json") > 0)) throw CLI::RuntimeError(rc);
  });

  fr->callback([fsize, frames, night, cull, fscene, fdry, fr] {
    int w = 0, h = 0;
    parse_size(*fsize, &w, &h);
    if (int rc = bench_frame(w, h, *frames, *night, *cull, *fscene, *fdry, fr->get_parent()->count("--json") > 0)) throw CLI::RuntimeError(rc);
  });
}

}  // namespace roadlux::visual_server
