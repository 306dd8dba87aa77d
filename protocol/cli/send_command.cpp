// roadlux send: publish frame states on the state stream.

#include <chrono>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <thread>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "roadlux/protocol/cli.hpp"
#include "roadlux/protocol/codec.hpp"
#include "roadlux/protocol/pose.hpp"
#include "roadlux/protocol/state_json.hpp"
#include "roadlux/protocol/transport.hpp"
#include "roadlux/protocol/validate.hpp"

namespace roadlux::protocol {
namespace {

struct SendOptions {
  std::string endpoint = "tcp://127.0.0.1:5555";
  bool bind = false;
  CurveClientConfig curve;
  uint64_t seq = 1;
  double sim_time_s = 0.0;
  std::vector<double> pose;  // x,y,z m
  std::vector<double> ypr;   // deg
  std::vector<double> eye;   // m, vehicle frame
  std::vector<double> sun;   // azimuth, elevation deg
  std::optional<double> utc_s;
  std::optional<double> fog_m;
  std::string headlamps;                 // low, high, off; empty: as in --json
  std::optional<std::string> lamp_set;   // FrameState.ego_lamp_set (v1.2)
  std::vector<std::string> traffic;      // "X,Y,YAW" each
  bool wet = false;
  double water_film_m = 0.001;
  std::string json_file;
  std::string raw_file;
  int count = 1;
  double rate_hz = 60.0;
  double wait_s = 5.0;
  bool no_validate = false;
};

std::string read_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw CLI::ValidationError(fmt::format("cannot open {}", path));
  std::ostringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

v1::FrameState build_state(const SendOptions& o) {
  v1::FrameState s;
  if (!o.json_file.empty()) {
    auto parsed = state_from_json(read_file(o.json_file), o.json_file);
    if (!parsed) throw CLI::ValidationError(parsed.message());
    s = *parsed;
  }
  if (!o.pose.empty() || !o.ypr.empty() || !s.has_ego_pose()) {
    glm::dvec3 p = s.has_ego_pose() ? to_glm(s.ego_pose().position()) : glm::dvec3(0);
    YawPitchRoll ypr;
    if (s.has_ego_pose() && s.ego_pose().has_orientation()) ypr = ypr_from_quat(to_glm(s.ego_pose().orientation()));
    if (!o.pose.empty()) p = {o.pose[0], o.pose[1], o.pose[2]};
    if (!o.ypr.empty()) ypr = {deg_to_rad(o.ypr[0]), deg_to_rad(o.ypr[1]), deg_to_rad(o.ypr[2])};
    set_pose(p, ypr, s.mutable_ego_pose());
  }
  if (!o.eye.empty()) to_proto(glm::dvec3(o.eye[0], o.eye[1], o.eye[2]), s.mutable_eye_point());
  if (!o.sun.empty()) {
    s.mutable_sun()->mutable_direction()->set_azimuth_rad(deg_to_rad(o.sun[0]));
    s.mutable_sun()->mutable_direction()->set_elevation_rad(deg_to_rad(o.sun[1]));
  }
  if (o.utc_s) s.mutable_sun()->set_utc_unix_s(*o.utc_s);
  if (o.fog_m) s.mutable_weather()->set_fog_visibility_m(*o.fog_m);
  if (!o.headlamps.empty()) {
    s.clear_headlamps();
    for (uint32_t unit : {0u, 1u}) {  // the default units: left and right
      auto* h = s.add_headlamps();
      h->set_id(unit);
      h->set_on(o.headlamps != "off");
      h->set_beam(o.headlamps == "high" ? v1::BEAM_HIGH : v1::BEAM_LOW);
    }
  }
  if (o.lamp_set) s.set_ego_lamp_set(*o.lamp_set);
  for (size_t i = 0; i < o.traffic.size(); ++i) {
    std::vector<double> v;
    std::stringstream ss(o.traffic[i]);
    for (std::string part; std::getline(ss, part, ',');) {
      try {
        size_t used = 0;
        v.push_back(std::stod(part, &used));
        if (used != part.size()) throw std::invalid_argument(part);
      } catch (const std::exception&) {
        throw CLI::ValidationError(fmt::format("--traffic {}: expected X,Y,YAW (m, m, deg), got \"{}\"", o.traffic[i], part));
      }
    }
    if (v.size() != 3) throw CLI::ValidationError(fmt::format("--traffic {}: expected X,Y,YAW (m, m, deg)", o.traffic[i]));
    auto* t = s.add_traffic();
    t->set_id(static_cast<uint32_t>(i + 1));
    t->set_lamps_on(true);
    const double z = s.has_ego_pose() ? s.ego_pose().position().z() : 0.0;
    set_pose({v[0], v[1], z}, {deg_to_rad(v[2]), 0.0, 0.0}, t->mutable_pose());
  }
  if (o.wet) {
    s.mutable_weather()->set_road_surface(v1::ROAD_SURFACE_WET);
    s.mutable_weather()->set_water_film_depth_m(o.water_film_m);
  }
  return s;
}

int run_send(const SendOptions& o) {
  zmq::context_t ctx;
  StatePublisher pub(ctx, o.endpoint, o.bind, curve_client_keys_or_throw(o.curve, "send"));
  const auto wait = std::chrono::milliseconds(static_cast<int64_t>(o.wait_s * 1000));
  if (!pub.wait_for_subscriber(wait)) {
    fmt::print(stderr, "roadlux send: no subscriber at {} within {} s; is `roadlux serve --state-bind {}` running?\n",
               o.endpoint, o.wait_s, o.endpoint);
    return 2;
  }
  if (!o.raw_file.empty()) {
    pub.publish_bytes(read_file(o.raw_file));
    return 0;
  }
  const v1::FrameState base = build_state(o);
  if (!o.no_validate) {
    ValidationContext vctx;
    vctx.known_lamp_ids.clear();
    for (const auto& l : base.headlamps()) vctx.known_lamp_ids.insert(l.id());  // the server checks ids
    if (!base.ego_lamp_set().empty()) vctx.ego_lamp_sets[base.ego_lamp_set()] = vctx.known_lamp_ids;  // and the tag
    auto problems = validate_state(base, vctx);
    if (!problems.empty()) {
      fmt::print(stderr, "roadlux send: the state is invalid: {}\n(--no-validate sends it anyway)\n",
                 format_problems(problems));
      return 2;
    }
  }
  const auto period = std::chrono::duration<double>(1.0 / std::max(o.rate_hz, 1e-3));
  auto next = std::chrono::steady_clock::now();
  for (int i = 0; i < o.count; ++i) {
    v1::Envelope env = make_envelope(o.seq + static_cast<uint64_t>(i), o.sim_time_s + i * period.count());
    *env.mutable_state() = base;
    pub.publish(env);
    if (i + 1 < o.count) {
      next += std::chrono::duration_cast<std::chrono::steady_clock::duration>(period);
      std::this_thread::sleep_until(next);
    }
  }
  return 0;
}

}  // namespace

void add_send_command(CLI::App& app) {
  auto o = std::make_shared<SendOptions>();
  auto* cmd = app.add_subcommand("send", "Publish frame states on the state stream (PUB side)");
  cmd->footer(
      "Angles in degrees. Frames: world ENU (x east, y north, z up), vehicle ISO 8855 (x forward, y left).\n"
      "yaw is counter-clockwise from east, pitch positive nose down, roll positive right side down.\n"
      "Example: roadlux send --connect tcp://127.0.0.1:5555 --seq 7 --pose 0,0,0 --ypr 90,0,0\n"
      "Night:   roadlux send --seq 8 --pose 0,-1.75,0 --ypr 0,0,0 --sun 270,-10 --headlamps low --traffic 80,1.75,180");
  cmd->add_option("--connect", o->endpoint, "State endpoint of the server")->capture_default_str();
  cmd->add_flag("--bind", o->bind, "Bind the endpoint instead of connecting to it");
  add_curve_client_options(*cmd, o->curve);
  cmd->add_option("--seq", o->seq, "Sequence number (of the first state with --count): at least 1, and greater than any the server took before")
      ->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--sim-time", o->sim_time_s, "Simulation time, s")->capture_default_str();
  cmd->add_option("--pose", o->pose, "Ego position X,Y,Z in the world frame, m")->delimiter(',')->expected(3);
  cmd->add_option("--ypr", o->ypr, "Ego yaw,pitch,roll, degrees")->delimiter(',')->expected(3);
  cmd->add_option("--eye", o->eye, "Eye point X,Y,Z in the vehicle frame, m")->delimiter(',')->expected(3);
  cmd->add_option("--sun", o->sun, "Sun azimuth (clockwise from north),elevation, degrees")->delimiter(',')->expected(2);
  cmd->add_option("--utc", o->utc_s, "Sun from this UTC time (Unix seconds) and the scene's geo-reference");
  cmd->add_option("--fog", o->fog_m, "Fog: meteorological optical range, m")->check(CLI::Range(1.0, 1e6));
  cmd->add_option("--lamp-set", o->lamp_set, "The ego lamp set for this state: a tag of the scene's lamps.ego_sets (\"\": lamps.ego)");
  cmd->add_option("--headlamps", o->headlamps, "Both headlamp units (0 left, 1 right) on low or high beam, or off")
      ->check(CLI::IsMember({"low", "high", "off"}));
  cmd->add_option("--traffic", o->traffic, "A traffic vehicle X,Y,YAW (m, m, deg; yaw counter-clockwise from east) with its lamps on; repeat for more")
      ->take_all();
  cmd->add_flag("--wet", o->wet, "Wet road");
  auto* film_m = cmd->add_option("--water-film", o->water_film_m, "Water film depth with --wet, m")->capture_default_str();
  cmd->add_option_function<double>(
         "--film-mm", [o](double mm) { o->water_film_m = mm * 1e-3; },
         "Water film depth with --wet, mm (the same as --water-film in m; the renderer draws the wet BTF alone from the "
         "scene's full_wet_film_mm, 1 mm by default, and blends it with the dry one below)")
      ->excludes(film_m);
  cmd->add_option("--json", o->json_file, "Start from a FrameState in proto3 JSON; flags override it")
      ->check(CLI::ExistingFile);
  cmd->add_option("--raw-file", o->raw_file, "Publish this file's bytes unchanged (for testing receivers)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--count", o->count, "Publish this many states, seq incrementing")->check(CLI::PositiveNumber);
  cmd->add_option("--rate", o->rate_hz, "States per second with --count, Hz")->capture_default_str();
  cmd->add_option("--wait", o->wait_s, "Wait this long for a subscriber, s")->capture_default_str();
  cmd->add_flag("--no-validate", o->no_validate, "Send even if the state fails validation");
  cmd->callback([o] {
    const int rc = run_send(*o);
    if (rc != 0) throw CLI::RuntimeError(rc);
  });
}

}  // namespace roadlux::protocol
