// Scripted drives: see drive_spec.hpp and docs/formats.md#drive-json.

#include "roadlux/scenarios/drive_spec.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numbers>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "roadlux/protocol/pose.hpp"
#include "roadlux/support/read_file.hpp"

namespace roadlux::scenarios {
namespace {

using json = nlohmann::json;
constexpr double kDeg = std::numbers::pi / 180.0;

struct Fail {
  std::string message;
};

struct In {
  const json& j;
  std::string file, path;
  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    throw Fail{fmt::format("{}: {}: {}", file, path.empty() ? key : path + "." + key, what)};
  }
  void only(std::initializer_list<const char*> keys) const {
    for (const auto& [k, v] : j.items())
      if (std::none_of(keys.begin(), keys.end(), [&](const char* n) { return k == n; })) fail(k, "unknown key");
  }
  bool has(const char* k) const { return j.contains(k); }
  double num(const char* k, double fallback, double lo, double hi, bool required = false) const {
    if (!has(k)) {
      if (required) fail(k, "missing (a number)");
      return fallback;
    }
    if (!j.at(k).is_number()) fail(k, "expected a number");
    const double d = j.at(k).get<double>();
    if (!std::isfinite(d) || d < lo || d > hi) fail(k, fmt::format("{} is outside [{}, {}]", d, lo, hi));
    return d;
  }
  std::string str(const char* k, const std::string& fallback, bool required = false) const {
    if (!has(k)) {
      if (required) fail(k, "missing (a string)");
      return fallback;
    }
    if (!j.at(k).is_string()) fail(k, "expected a string");
    return j.at(k).get<std::string>();
  }
  In obj(const char* k) const {
    if (!j.at(k).is_object()) fail(k, "expected an object");
    return In{j.at(k), file, path.empty() ? k : path + "." + k};
  }
};

std::string beam_checked(const In& in, const char* key, const std::string& b) {
  if (b != "low" && b != "high" && b != "off") in.fail(key, "\"" + b + "\": expected \"low\", \"high\" or \"off\"");
  return b;
}

void set_beam(v1::FrameState& s, const std::string& beam) {
  s.clear_headlamps();
  for (uint32_t unit : {0u, 1u}) {
    auto* h = s.add_headlamps();
    h->set_id(unit);
    h->set_on(beam != "off");
    h->set_beam(beam == "high" ? v1::BEAM_HIGH : v1::BEAM_LOW);
  }
}

}  // namespace

std::optional<double> fog_bank_visibility(const FogBank& b, double s) {
  constexpr double kEdge = 2000.0;  // m: the visibility where the ramp starts (light haze)
  if (s >= b.from_s_m && s <= b.to_s_m) return b.visibility_m;
  const double d = s < b.from_s_m ? b.from_s_m - s : s - b.to_s_m;
  if (b.ramp_m <= 0 || d >= b.ramp_m) return std::nullopt;
  const double f = d / b.ramp_m;  // 0 at the bank, 1 at the ramp's outer end
  return std::exp((1 - f) * std::log(b.visibility_m) + f * std::log(kEdge));
}

Result<DriveSpec> load_drive_spec(const std::string& path) {
  auto text = support::read_regular_file(path, 1u << 20, "drive file");
  if (!text) return text.error();
  try {
    const json j = json::parse(*text);
    if (!j.is_object()) return make_error(path + ": expected a JSON object");
    const In top{j, path, ""};
    top.only({"name", "scene", "duration_s", "rate_hz", "speed_mps", "start_s_m", "sun", "weather", "headlamps", "lamp_set",
              "oncoming", "events", "fog_bank"});
    DriveSpec d;
    d.source = path;
    d.name = top.str("name", "", true);
    const std::filesystem::path rel(top.str("scene", "", true));
    d.scene_path = rel.is_absolute() ? rel.string() : (std::filesystem::path(path).parent_path() / rel).lexically_normal().string();
    auto scene = load_scene_file(d.scene_path);
    if (!scene) top.fail("scene", scene.message());
    d.scene = *scene;
    d.duration_s = top.num("duration_s", d.duration_s, 0.05, 86400);
    d.rate_hz = top.num("rate_hz", d.rate_hz, 0.1, 1000);
    if (d.duration_s * d.rate_hz > kMaxDriveStates) top.fail("duration_s", fmt::format("{} states (at most {})", d.duration_s * d.rate_hz, kMaxDriveStates));
    d.speed_mps = top.num("speed_mps", d.speed_mps, 0, 100);
    d.start_s_m = top.num("start_s_m", d.start_s_m, 0, d.scene.road_length_m());
    if (top.has("sun")) {
      const In sun = top.obj("sun");
      sun.only({"azimuth_deg", "elevation_deg", "utc_unix_s", "clearness"});
      if (sun.has("utc_unix_s")) {
        d.base.mutable_sun()->set_utc_unix_s(sun.num("utc_unix_s", 0, 0, 4.1e9));
      } else {
        d.base.mutable_sun()->mutable_direction()->set_azimuth_rad(sun.num("azimuth_deg", 180, -720, 720) * kDeg);
        d.base.mutable_sun()->mutable_direction()->set_elevation_rad(sun.num("elevation_deg", 45, -90, 90) * kDeg);
      }
      if (sun.has("clearness")) d.base.mutable_sun()->set_clearness(sun.num("clearness", 1, 0, 1));
    }
    if (top.has("weather")) {
      const In w = top.obj("weather");
      w.only({"road_surface", "water_film_mm", "rain_mm_per_h", "fog_visibility_m"});
      auto* ws = d.base.mutable_weather();
      const std::string surface = w.str("road_surface", "dry");
      if (surface != "dry" && surface != "wet") w.fail("road_surface", "expected \"dry\" or \"wet\"");
      ws->set_road_surface(surface == "wet" ? v1::ROAD_SURFACE_WET : v1::ROAD_SURFACE_DRY);
      ws->set_water_film_depth_m(w.num("water_film_mm", 0, 0, 10) / 1000.0);
      const double rain = w.num("rain_mm_per_h", 0, 0, 500);
      if (rain > 0) {
        ws->set_precipitation(v1::PRECIPITATION_RAIN);
        ws->set_precipitation_rate_mm_per_h(rain);
      }
      if (w.has("fog_visibility_m")) ws->set_fog_visibility_m(w.num("fog_visibility_m", 0, 1, 1e6));
    }
    set_beam(d.base, beam_checked(top, "headlamps", top.str("headlamps", "low")));
    if (top.has("lamp_set")) d.base.set_ego_lamp_set(top.str("lamp_set", ""));
    if (top.has("oncoming")) {
      if (!j["oncoming"].is_array() || j["oncoming"].size() > 64) top.fail("oncoming", "expected an array of at most 64 vehicles");
      for (size_t i = 0; i < j["oncoming"].size(); ++i) {
        const In o{j["oncoming"][i], path, fmt::format("oncoming[{}]", i)};
        if (!o.j.is_object()) o.fail("", "expected an object");
        o.only({"start_s_m", "speed_mps", "lamps_on"});
        DriveOncoming v;
        v.start_s_m = o.num("start_s_m", 0, 0, d.scene.road_length_m(), true);
        v.speed_mps = o.num("speed_mps", 20, 0, 100);
        if (o.has("lamps_on")) {
          if (!o.j["lamps_on"].is_boolean()) o.fail("lamps_on", "expected true or false");
          v.lamps_on = o.j["lamps_on"].get<bool>();
        }
        d.oncoming.push_back(v);
      }
    }
    if (top.has("events")) {
      if (!j["events"].is_array() || j["events"].size() > 1000) top.fail("events", "expected an array of at most 1000 events");
      double last = -1;
      for (size_t i = 0; i < j["events"].size(); ++i) {
        const In e{j["events"][i], path, fmt::format("events[{}]", i)};
        if (!e.j.is_object()) e.fail("", "expected an object");
        e.only({"t_s", "lamp_set", "beam"});
        DriveEvent ev;
        ev.t_s = e.num("t_s", 0, 0, d.duration_s, true);
        if (ev.t_s < last) e.fail("t_s", "events must be in time order");
        last = ev.t_s;
        if (e.has("lamp_set")) ev.lamp_set = e.str("lamp_set", "");
        if (e.has("beam")) ev.beam = beam_checked(e, "beam", e.str("beam", ""));
        d.events.push_back(ev);
      }
    }
    // Lamp set tags must be the scene's.
    const auto known = [&](const std::string& tag) {
      return tag.empty() || std::any_of(d.scene.ego_lamp_sets.begin(), d.scene.ego_lamp_sets.end(),
                                        [&](const auto& p) { return p.first == tag; });
    };
    if (!known(d.base.ego_lamp_set())) top.fail("lamp_set", "\"" + d.base.ego_lamp_set() + "\" is not one of the scene's lamps.ego_sets");
    for (size_t i = 0; i < d.events.size(); ++i)
      if (d.events[i].lamp_set && !known(*d.events[i].lamp_set))
        top.fail(fmt::format("events[{}].lamp_set", i), "\"" + *d.events[i].lamp_set + "\" is not one of the scene's lamps.ego_sets");
    if (top.has("fog_bank")) {
      const In f = top.obj("fog_bank");
      f.only({"from_s_m", "to_s_m", "visibility_m", "ramp_m"});
      FogBank b;
      b.from_s_m = f.num("from_s_m", 0, 0, 1e7, true);
      b.to_s_m = f.num("to_s_m", 0, b.from_s_m, 1e7, true);
      b.visibility_m = f.num("visibility_m", 100, 1, 1e6, true);
      b.ramp_m = f.num("ramp_m", 50, 0, 1e4);
      d.fog_bank = b;
    }
    return d;
  } catch (const Fail& f) {
    return make_error(f.message);
  } catch (const json::exception& e) {
    return make_error(fmt::format("{}: {}", path, e.what()));
  }
}

std::vector<TimedState> make_drive(const DriveSpec& d) {
  Route route;
  route.length_m = d.scene.road_length_m();
  route.at = [&](double s) {
    const CenterlinePoint c = centerline_at(d.scene, s);
    return RoutePoint{c.position_enu.x, c.position_enu.y, c.position_enu.z, c.heading_rad};
  };
  DriveProfile p;
  p.speed_mps = d.speed_mps;
  p.start_s_m = d.start_s_m;
  p.dt_s = 1.0 / d.rate_hz;
  p.lateral_offset_m = -0.5 * d.scene.lane_count * d.scene.lane_width_m + 0.5 * d.scene.lane_width_m;
  p.count = static_cast<int>(std::floor(d.duration_s * d.rate_hz + 1e-9)) + 1;
  std::vector<TimedState> states = drive(route, p);
  const double oncoming_lateral = p.lateral_offset_m + (d.scene.lane_count >= 2 ? d.scene.lane_width_m : 0.0);
  size_t next_event = 0;
  v1::FrameState current = d.base;
  for (TimedState& ts : states) {
    while (next_event < d.events.size() && d.events[next_event].t_s <= ts.sim_time_s + 1e-9) {
      const DriveEvent& e = d.events[next_event++];
      if (e.lamp_set) current.set_ego_lamp_set(*e.lamp_set);
      if (e.beam) set_beam(current, *e.beam);
    }
    v1::Pose pose = ts.state.ego_pose();
    ts.state = current;
    *ts.state.mutable_ego_pose() = pose;
    if (d.fog_bank) {
      const double s = d.start_s_m + d.speed_mps * ts.sim_time_s;
      if (auto v = fog_bank_visibility(*d.fog_bank, s)) ts.state.mutable_weather()->set_fog_visibility_m(*v);
    }
    uint32_t id = 1;
    for (const DriveOncoming& o : d.oncoming) {
      const double s = o.start_s_m - o.speed_mps * ts.sim_time_s;
      const uint32_t this_id = id++;
      if (s < 0 || s > route.length_m) continue;  // not on the road (yet, or any more)
      const CenterlinePoint c = centerline_at(d.scene, s);
      const glm::dvec3 left(-std::sin(c.heading_rad), std::cos(c.heading_rad), 0.0);
      auto* v = ts.state.add_traffic();
      v->set_id(this_id);
      v->set_lamps_on(o.lamps_on);
      protocol::set_pose(c.position_enu + oncoming_lateral * left, {c.heading_rad + std::numbers::pi, 0.0, 0.0}, v->mutable_pose());
    }
  }
  return states;
}

}  // namespace roadlux::scenarios
