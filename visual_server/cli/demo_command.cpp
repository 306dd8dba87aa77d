// roadlux demo: start a server in-process, drive the built-in route headless, write PNG
// frames and summary.json to out/demo/. The clock runs fast: afternoon, dusk, then night with
// low beams, oncoming traffic and a fog bank.

#include <chrono>
#include <filesystem>
#include <numbers>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cli_util.hpp"
#include "roadlux/protocol/codec.hpp"
#include "roadlux/protocol/pose.hpp"
#include "roadlux/protocol/transport.hpp"
#include "roadlux/scenarios/road_scene.hpp"
#include "roadlux/scenarios/route_drive.hpp"
#include "roadlux/support/atomic_file.hpp"
#include "roadlux/support/progress.hpp"
#include "roadlux/support/resources.hpp"
#include "roadlux/visual_server/cli.hpp"
#include "roadlux/visual_server/in_process_server.hpp"
#include "roadlux/visual_server/sun.hpp"

namespace roadlux::visual_server {
namespace {

struct DemoOptions {
  std::string out_dir = "out/demo";
  std::string size = "640x360";
  int frames = 12;
  std::string scene_path;
  double utc_s = 1781272800.0;  // 2026-06-12 14:00 UTC: a summer afternoon
  // The clock runs this many hours over the drive (a time-lapse): from the afternoon through
  // dusk into the night (sunset near Paris in June is about 19:58 UTC).
  double time_lapse_h = 8.5;
};

// The demo's night: low beams below this sun elevation, oncoming traffic, a fog bank at the end.
constexpr double kLampsOnBelowDeg = 2.0;
constexpr double kFogBankVisibilityM = 120.0;
// From dusk on the road is wet: a 1.5 mm film (past the shipped materials' full_wet_film_mm, so
// the wet BTF alone) under light rain.
constexpr double kWetBelowDeg = 8.0;
constexpr double kDuskFilmM = 0.0015, kDuskRainMmPerH = 2.0;

int run_demo(const DemoOptions& o) {
  namespace fs = std::filesystem;
  ServerConfig cfg;
  parse_size(o.size, &cfg.width, &cfg.height);
  cfg.fps = 0;  // render as each state arrives
  cfg.quiet = true;
  // The shipped BTF road (scenes/btf-country-road.json) unless a scene is given; the built-in
  // Phong road if the shipped files are not found.
  scenarios::SceneDescription scene = scenarios::builtin_scene();
  std::string scene_path = o.scene_path;
  if (scene_path.empty()) {
    if (auto shipped = support::find_resource("scenes/btf-country-road.json"))
      scene_path = shipped->string();
    else
      fmt::print(stderr, "roadlux demo: {}; driving the built-in Phong road instead\n", shipped.message());
  }
  if (!scene_path.empty()) {
    auto s = scenarios::load_scene_file(scene_path);
    if (!s) {
      fmt::print(stderr, "roadlux demo: {}\n", s.message());
      return 2;
    }
    scene = *s;
  }
  cfg.scene = scene;  // loaded once, here; the server takes it as it is
  fs::create_directories(o.out_dir);
  const auto t_start = std::chrono::steady_clock::now();
  InProcessServer server(cfg);
  if (!server.ok()) {
    fmt::print(stderr, "roadlux demo: the server did not start: {}\n", server.error());
    return 3;
  }
  zmq::context_t ctx;
  protocol::StatePublisher pub(ctx, server.endpoints().state);
  protocol::ControlClient control(ctx, server.endpoints().control);
  if (!pub.wait_for_subscriber(std::chrono::seconds(10))) {
    fmt::print(stderr, "roadlux demo: the server did not subscribe\n");
    return 3;
  }

  scenarios::Route route;
  route.length_m = scene.road_length_m();
  route.at = [&scene](double s) {
    const scenarios::CenterlinePoint c = scenarios::centerline_at(scene, s);
    return scenarios::RoutePoint{c.position_enu.x, c.position_enu.y, c.position_enu.z, c.heading_rad};
  };
  scenarios::DriveProfile profile;
  profile.count = o.frames;
  profile.speed_mps = 25.0;
  profile.lateral_offset_m = -0.5 * scene.lane_width_m;
  profile.dt_s = std::max(route.length_m - 200.0, 0.0) / std::max(o.frames - 1, 1) / profile.speed_mps;
  const auto drive = scenarios::drive(route, profile);
  const double clock_per_sim_s = drive.size() > 1 ? o.time_lapse_h * 3600.0 / drive.back().sim_time_s : 0.0;

  nlohmann::json frames = nlohmann::json::array();
  support::ProgressBar bar("demo");
  uint64_t seq = 0;
  for (const auto& ts : drive) {
    ++seq;
    v1::Envelope env = protocol::make_envelope(seq, ts.sim_time_s);
    *env.mutable_state() = ts.state;
    const double utc = o.utc_s + ts.sim_time_s * clock_per_sim_s;
    env.mutable_state()->mutable_sun()->set_utc_unix_s(utc);
    const SunPosition sun_now = sun_position_spa(utc, scene.geo_reference.lat_deg, scene.geo_reference.lon_deg,
                                                 {scene.geo_reference.height_m, scene.pressure_hpa, scene.temperature_c});
    const bool night = sun_now.elevation_rad * 180 / std::numbers::pi < kLampsOnBelowDeg;
    const bool fog = night && seq + 2 > drive.size();  // the last two frames: into a fog bank
    v1::FrameState& st = *env.mutable_state();
    if (night) {
      for (uint32_t unit : {0u, 1u}) {
        auto* l = st.add_headlamps();
        l->set_id(unit);
        l->set_on(true);
        l->set_beam(v1::BEAM_LOW);
      }
      // Two oncoming vehicles in the other lane, 70 and 160 m ahead along the road.
      const double s_here = profile.start_s_m + profile.speed_mps * ts.sim_time_s;
      for (double ahead : {70.0, 160.0}) {
        const scenarios::CenterlinePoint c = scenarios::centerline_at(scene, std::min(s_here + ahead, route.length_m));
        const double off = 0.5 * scene.lane_width_m;  // left of the centreline
        auto* t = st.add_traffic();
        t->set_id(static_cast<uint32_t>(ahead));
        t->set_lamps_on(true);
        protocol::set_pose({c.position_enu.x - std::sin(c.heading_rad) * off, c.position_enu.y + std::cos(c.heading_rad) * off,
                            c.position_enu.z},
                           {c.heading_rad + std::numbers::pi, 0.0, 0.0}, t->mutable_pose());
      }
    }
    const bool wet = sun_now.elevation_rad * 180 / std::numbers::pi < kWetBelowDeg;
    if (wet) {
      st.mutable_weather()->set_road_surface(v1::ROAD_SURFACE_WET);
      st.mutable_weather()->set_water_film_depth_m(kDuskFilmM);
      st.mutable_weather()->set_precipitation(v1::PRECIPITATION_RAIN);
      st.mutable_weather()->set_precipitation_rate_mm_per_h(kDuskRainMmPerH);
    }
    if (fog) st.mutable_weather()->set_fog_visibility_m(kFogBankVisibilityM);
    const auto t0 = std::chrono::steady_clock::now();
    pub.publish(env);
    v1::ControlRequest req;
    req.mutable_capture()->set_min_seq(seq);
    req.mutable_capture()->set_timeout_s(60);
    req.mutable_capture()->set_format(v1::IMAGE_FORMAT_PNG);
    auto reply = control.call(req, std::chrono::seconds(65));
    const double latency_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    if (!reply || !reply->ok()) {
      fmt::print(stderr, "\nroadlux demo: capture of seq {} failed: {}\n", seq, reply ? reply->error() : reply.message());
      return 4;
    }
    const std::string name = fmt::format("frame_{:04}.png", seq);
    if (auto w = support::write_file_atomically(fs::path(o.out_dir) / name, reply->capture().image()); !w) {
      fmt::print(stderr, "\nroadlux demo: {}\n", w.message());
      return 4;
    }
    const SunPosition& sun = sun_now;
    const auto& p = ts.state.ego_pose().position();
    frames.push_back({{"file", name},
                      {"seq", seq},
                      {"sim_time_s", ts.sim_time_s},
                      {"position_m", {p.x(), p.y(), p.z()}},
                      {"sun_azimuth_deg", sun.azimuth_rad * 180 / std::numbers::pi},
                      {"sun_elevation_deg", sun.elevation_rad * 180 / std::numbers::pi},
                      {"utc_unix_s", utc},
                      {"headlamps", night ? "low" : "off"},
                      {"road_surface", wet ? "wet" : "dry"},
                      {"oncoming_vehicles", night ? 2 : 0},
                      {"fog_visibility_m", fog ? nlohmann::json(kFogBankVisibilityM) : nlohmann::json(nullptr)},
                      {"render_ms", reply->capture().render_ms()},
                      {"send_to_capture_ms", latency_ms}});
    bar.update(static_cast<double>(seq), static_cast<double>(drive.size()), name);
  }
  v1::ControlRequest stats_req;
  stats_req.mutable_stats();
  auto stats = control.call(stats_req, std::chrono::seconds(10));
  nlohmann::json summary = {
      {"scene", scene.name},
      {"size", {cfg.width, cfg.height}},
      {"frames", frames},
      {"wall_s", std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count()},
  };
  if (stats && stats->has_stats()) {
    const auto& s = stats->stats();
    summary["server"] = {{"frames_rendered", s.frames_rendered()}, {"last_seq", s.last_seq()},
                         {"messages_rejected", s.messages_rejected()}, {"mean_frame_ms", s.mean_frame_ms()},
                         {"renderer", s.renderer()},
                         {"materials_uploaded", std::vector<std::string>(s.materials_uploaded().begin(), s.materials_uploaded().end())}};
  }
  const std::string summary_path = (fs::path(o.out_dir) / "summary.json").string();
  if (auto w = support::write_file_atomically(summary_path, summary.dump(2) + "\n"); !w) {
    fmt::print(stderr, "roadlux demo: {}\n", w.message());
    return 4;
  }
  fmt::print("roadlux demo: {} frames and summary.json in {}\n", frames.size(), o.out_dir);
  return 0;
}

}  // namespace

void add_demo_command(CLI::App& app) {
  auto o = std::make_shared<DemoOptions>();
  auto* cmd = app.add_subcommand("demo", "Drive the shipped BTF road headless into out/demo/ (PNG frames, summary.json): dry in the afternoon, wet from dusk");
  cmd->add_option("-o,--out", o->out_dir, "Output directory")->capture_default_str();
  cmd->add_option("--size", o->size, "Frame size WIDTHxHEIGHT")->capture_default_str();
  cmd->add_option("--frames", o->frames, "Number of frames along the route")->capture_default_str()
      ->check(CLI::Range(1, 10000));
  cmd->add_option("--scene", o->scene_path, "Scene file instead of the shipped scenes/btf-country-road.json")->check(CLI::ExistingFile);
  cmd->add_option("--utc", o->utc_s, "UTC time of the drive's start, Unix seconds (sets the sun)")->capture_default_str();
  cmd->add_option("--time-lapse", o->time_lapse_h,
                  "Hours the clock runs over the drive: the default takes it from the afternoon into the night (low beams, "
                  "oncoming traffic and its glare, a fog bank at the end); 0 keeps the sun where it is")
      ->capture_default_str()->check(CLI::Range(0.0, 48.0));
  cmd->callback([o] {
    if (int rc = run_demo(*o)) throw CLI::RuntimeError(rc);
  });
}

}  // namespace roadlux::visual_server
