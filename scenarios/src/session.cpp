// Headlight-assessment sessions: see session.hpp and docs/formats.md#session-json.

#include "roadlux/scenarios/session.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numbers>
#include <set>

#include <fmt/format.h>
#include <glm/gtc/matrix_transform.hpp>
#include <nlohmann/json.hpp>

#include "roadlux/headlamps/assessment.hpp"
#include "roadlux/protocol/pose.hpp"
#include "roadlux/support/atomic_file.hpp"
#include "roadlux/support/read_file.hpp"
#include "roadlux/visual_server/frame_inputs.hpp"
#include "roadlux/visual_server/gl_context.hpp"
#include "roadlux/visual_server/image_io.hpp"
#include "roadlux/visual_server/rendered_assessment.hpp"
#include "roadlux/visual_server/renderer.hpp"
#include "roadlux/visual_server/vehicle_lamps.hpp"

namespace roadlux::scenarios {
namespace {

namespace fs = std::filesystem;
namespace hl = roadlux::headlamps;
namespace vs = roadlux::visual_server;
using json = nlohmann::json;

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;

// ---- reading the session file ----------------------------------------------------------

struct Reader {
  std::string file;
  std::string err;  // the first problem

  bool fail(const std::string& key, const std::string& what) {
    if (err.empty()) err = fmt::format("{}: {}: {}", file, key, what);
    return false;
  }
  bool number(const json& j, const std::string& key, const std::string& path, double lo, double hi, double& out, bool required) {
    if (!j.contains(key)) return required ? fail(path, "missing (a number)") : true;
    const json& v = j.at(key);
    if (!v.is_number()) return fail(path, "expected a number");
    const double d = v.get<double>();
    if (!std::isfinite(d) || d < lo || d > hi) return fail(path, fmt::format("{} is outside [{}, {}]", d, lo, hi));
    out = d;
    return true;
  }
  bool string(const json& j, const std::string& key, const std::string& path, std::string& out, bool required) {
    if (!j.contains(key)) return required ? fail(path, "missing (a string)") : true;
    if (!j.at(key).is_string()) return fail(path, "expected a string");
    out = j.at(key).get<std::string>();
    return true;
  }
  bool known_keys(const json& j, const std::string& path, std::initializer_list<const char*> keys) {
    for (const auto& [k, v] : j.items()) {
      if (std::none_of(keys.begin(), keys.end(), [&](const char* n) { return k == n; })) {
        std::string list;
        for (const char* n : keys) list += fmt::format("{}{}", list.empty() ? "" : ", ", n);
        return fail(path.empty() ? k : path + "." + k, "unknown key (known: " + list + ")");
      }
    }
    return true;
  }
};

std::string resolve(const std::string& base_file, const std::string& p) {
  const fs::path q(p);
  return q.is_absolute() ? p : (fs::path(base_file).parent_path() / q).lexically_normal().string();
}

// ---- geometry --------------------------------------------------------------------------

struct Place {
  glm::dvec3 position;  // world, on the road
  double heading;       // counter-clockwise from east
  glm::dvec3 left() const { return {-std::sin(heading), std::cos(heading), 0.0}; }
  glm::dvec3 forward() const { return {std::cos(heading), std::sin(heading), 0.0}; }
};

// A point of the road at arc length s, `lateral` to the left of the centreline.
Place road_at(const SceneDescription& scene, double s, double lateral) {
  const CenterlinePoint c = centerline_at(scene, s);
  Place p{c.position_enu, c.heading_rad};
  p.position += lateral * p.left();
  return p;
}

// The ego at a stop: the centre of the rightmost lane (right-hand traffic).
Place ego_place(const SceneDescription& scene, double s) {
  return road_at(scene, s, -0.5 * scene.lane_count * scene.lane_width_m + 0.5 * scene.lane_width_m);
}

// The oncoming vehicle of a stop: the centre of the lane left of the ego's, oncoming_m ahead.
Place oncoming_place(const SceneDescription& scene, const SessionStop& stop) {
  const double lateral = -0.5 * scene.lane_count * scene.lane_width_m + 0.5 * scene.lane_width_m +
                         (scene.lane_count >= 2 ? scene.lane_width_m : 0.0);
  return road_at(scene, std::min(stop.s_m + stop.oncoming_m.value_or(0.0), scene.road_length_m()), lateral);
}

struct EgoFrame {
  glm::dvec3 origin;
  double heading;
  glm::dvec3 to_vehicle(const glm::dvec3& world) const {  // point
    const glm::dvec3 d = world - origin;
    const double c = std::cos(heading), s = std::sin(heading);
    return {c * d.x + s * d.y, -s * d.x + c * d.y, d.z};
  }
  glm::dvec3 dir_to_vehicle(const glm::dvec3& w) const {
    const double c = std::cos(heading), s = std::sin(heading);
    return {c * w.x + s * w.y, -s * w.x + c * w.y, w.z};
  }
};

// Illuminance (lx) at a vehicle-frame point on a surface with a vehicle-frame normal, from the
// lamps of a role, each attenuated by the fog on its way (Koschmieder, sigma = 3.0/V).
double lit_lx(const hl::LampSet& set, hl::BeamRole role, const glm::dvec3& p, const glm::dvec3& n, double sigma) {
  double e = 0;
  for (const hl::MountedLamp& l : set.lamps) {
    if (l.role != role) continue;
    const double t = sigma > 0 ? std::exp(-sigma * glm::length(p - l.position_m)) : 1.0;
    e += hl::surface_illuminance_from(set, l, p, n) * t;
  }
  return e;
}

}  // namespace

StopMetrics measure_stop(const Session& ses, const hl::LampSet& set, const SessionVariant& var, const SessionStop& stop) {
  const SceneDescription& sc = ses.scene;
  const Place ego = ego_place(sc, stop.s_m);
  const EgoFrame frame{ego.position, ego.heading};
  const double sigma = var.fog_visibility_m ? vs::kKoschmiederContrastLog / *var.fog_visibility_m : 0.0;
  const double half = 0.5 * sc.lane_count * sc.lane_width_m;
  const double length = sc.road_length_m();
  StopMetrics m;
  // Along the road edges, 0.1 m steps of arc length ahead of the ego, the sensor facing back
  // along the road (towards the vehicle): the farthest distance where each threshold holds.
  const int steps = static_cast<int>(std::floor(ses.reach_max_m * 10.0 + 1e-6));
  for (int step = 0; step <= steps; ++step) {
    const double u = step / 10.0;  // counted, not summed: 39.4, not 39.400000000000290
    if (stop.s_m + u > length) break;
    for (int side = 0; side < 2; ++side) {
      const Place edge = road_at(sc, stop.s_m + u, side == 0 ? -half : half);
      const glm::dvec3 p = frame.to_vehicle(edge.position + glm::dvec3(0, 0, ses.edge_height_m));
      const glm::dvec3 n = frame.dir_to_vehicle(-edge.forward());
      const double e = lit_lx(set, ses.beam, p, n, sigma);
      double& r5 = side == 0 ? m.reach5_right_m : m.reach5_left_m;
      double& r1 = side == 0 ? m.reach1_right_m : m.reach1_left_m;
      if (e >= 5.0) r5 = u;
      if (e >= 1.0) r1 = u;
    }
  }
  if (stop.oncoming_m) {
    // The oncoming driver's eye: the centre of the lane left of the ego's, 1.1 m high, looking
    // along that lane's direction of travel (against the road's).
    const Place lane = oncoming_place(sc, stop);
    const glm::dvec3 eye_w = lane.position + glm::dvec3(0, 0, ses.eye_height_m);
    const glm::dvec3 eye = frame.to_vehicle(eye_w);
    const glm::dvec3 sight = frame.dir_to_vehicle(-lane.forward());
    double e_plane = 0, veil = 0;
    glm::dvec3 mid(0.0);
    int lit = 0;
    for (const hl::MountedLamp& l : set.lamps)
      if (l.role == ses.beam) {
        mid += l.position_m;
        ++lit;
      }
    if (lit > 0) mid /= lit;
    const glm::dvec3 facing = glm::normalize(mid - eye);  // the plane at the eye faces the ego's lamps
    for (const hl::MountedLamp& l : set.lamps) {
      if (l.role != ses.beam) continue;
      const glm::dvec3 to_lamp = l.position_m - eye;
      const double d = glm::length(to_lamp);
      const double t = sigma > 0 ? std::exp(-sigma * d) : 1.0;
      const double e_normal = set.intensity_towards(l, eye) * t / (d * d);  // on a plane facing this lamp
      e_plane += e_normal * std::max(0.0, glm::dot(facing, to_lamp / d));
      const double theta = std::acos(std::clamp(glm::dot(sight, to_lamp / d), -1.0, 1.0)) / kDeg;
      veil += e_normal * vs::cie146_veil_per_lux(theta, sc.observer_age_years, sc.eye_pigmentation);
    }
    m.oncoming_eye_lx = e_plane;
    m.oncoming_veil_cd_m2 = veil;
  }
  return m;
}

namespace {

// ---- pictures --------------------------------------------------------------------------

std::string base64(const std::string& in) {
  static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((in.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const uint32_t v = uint32_t(uint8_t(in[i])) << 16 | uint32_t(uint8_t(in[i + 1])) << 8 | uint8_t(in[i + 2]);
    out += {k[v >> 18], k[(v >> 12) & 63], k[(v >> 6) & 63], k[v & 63]};
  }
  if (i + 1 == in.size()) {
    const uint32_t v = uint32_t(uint8_t(in[i])) << 16;
    out += {k[v >> 18], k[(v >> 12) & 63], '=', '='};
  } else if (i + 2 == in.size()) {
    const uint32_t v = uint32_t(uint8_t(in[i])) << 16 | uint32_t(uint8_t(in[i + 1])) << 8;
    out += {k[v >> 18], k[(v >> 12) & 63], k[(v >> 6) & 63], '='};
  }
  return out;
}

// False colour of an illuminance, log scale 0.1 ... 100 lx (black below, white above).
std::array<uint8_t, 3> lx_colour(double e) {
  static const std::array<std::array<double, 3>, 6> stops{{{0.05, 0.03, 0.2}, {0.2, 0.1, 0.6}, {0.1, 0.5, 0.8},
                                                           {0.3, 0.8, 0.3}, {0.95, 0.85, 0.2}, {0.9, 0.2, 0.1}}};
  if (e < 0.1) return {0, 0, 0};
  if (e >= 100.0) return {255, 255, 255};
  const double t = (std::log10(e) + 1.0) / 3.0 * (stops.size() - 1);
  const size_t i = std::min(static_cast<size_t>(t), stops.size() - 2);
  const double f = t - i;
  std::array<uint8_t, 3> c{};
  for (int k = 0; k < 3; ++k) c[k] = static_cast<uint8_t>(std::lround(255 * ((1 - f) * stops[i][k] + f * stops[i + 1][k])));
  return c;
}

// The grid as seen from above, the vehicle at the bottom, looking up the image (x up, y left).
Result<std::string> isolux_png(const hl::IsoluxGrid& g, int scale) {
  const int w = g.ny * scale, h = g.nx * scale;
  std::vector<uint8_t> rgba(static_cast<size_t>(w) * h * 4, 255);
  for (int row = 0; row < h; ++row)
    for (int col = 0; col < w; ++col) {
      const int i = g.nx - 1 - row / scale, j = g.ny - 1 - col / scale;
      const auto c = lx_colour(g.at(i, j));
      uint8_t* px = &rgba[(static_cast<size_t>(row) * w + col) * 4];
      px[0] = c[0], px[1] = c[1], px[2] = c[2];
    }
  return vs::encode_png_rgba8(rgba, w, h);
}

std::string html_escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '<') o += "&lt;";
    else if (c == '>') o += "&gt;";
    else if (c == '&') o += "&amp;";
    else if (c == '"') o += "&quot;";
    else o += c;
  }
  return o;
}

// A grouped bar chart (SVG) of one metric: a group per (variant, stop), a bar per set.
std::string bar_chart(const std::string& title, const std::string& unit, const std::vector<std::string>& groups,
                      const std::vector<std::string>& sets, const std::vector<std::vector<double>>& values) {
  static const char* colours[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728"};
  double top = 1e-9;
  for (const auto& g : values)
    for (double v : g) top = std::max(top, v);
  top *= 1.1;
  const int gw = 28 * static_cast<int>(sets.size()) + 30, W = 70 + gw * static_cast<int>(groups.size()), H = 260;
  std::string s = fmt::format("<svg xmlns='http://www.w3.org/2000/svg' width='{}' height='{}' font-family='sans-serif' font-size='11'>", W, H + 70);
  s += fmt::format("<text x='10' y='14' font-size='13'>{} ({})</text>", html_escape(title), html_escape(unit));
  for (int k = 0; k <= 4; ++k) {
    const double v = top * k / 4, y = 30 + H - H * k / 4.0;
    s += fmt::format("<line x1='60' x2='{}' y1='{:.1f}' y2='{:.1f}' stroke='#ddd'/><text x='55' y='{:.1f}' text-anchor='end'>{:.3g}</text>", W, y, y, y + 4, v);
  }
  for (size_t g = 0; g < groups.size(); ++g) {
    const int x0 = 70 + gw * static_cast<int>(g);
    for (size_t k = 0; k < sets.size(); ++k) {
      const double v = values[g][k], bh = H * v / top;
      s += fmt::format("<rect x='{}' y='{:.1f}' width='24' height='{:.1f}' fill='{}'><title>{} {}: {:.3g}</title></rect>", x0 + 28 * k,
                       30 + H - bh, bh, colours[k % 4], html_escape(sets[k]), html_escape(groups[g]), v);
    }
    s += fmt::format("<text x='{}' y='{}' transform='rotate(30 {} {})'>{}</text>", x0, H + 44, x0, H + 44, html_escape(groups[g]));
  }
  for (size_t k = 0; k < sets.size(); ++k)
    s += fmt::format("<rect x='{}' y='20' width='10' height='10' fill='{}'/><text x='{}' y='29'>{}</text>", W - 60, colours[k % 4], W - 46,
                     html_escape(sets[k]));
  return s + "</svg>";
}

Result<void> write_text(const fs::path& p, const std::string& text) { return support::write_file_atomically(p.string(), text); }

std::string slug(const std::string& s) {
  std::string o;
  for (char c : s) o += (std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_') ? c : '_';
  return o;
}

}  // namespace

Result<Session> load_session(const std::string& path) {
  auto text = support::read_regular_file(path, 1u << 20, "session file");
  if (!text) return text.error();
  json j;
  try {
    j = json::parse(*text);
  } catch (const json::exception& e) {
    return make_error(fmt::format("{}: not JSON: {}", path, e.what()));
  }
  if (!j.is_object()) return make_error(path + ": expected a JSON object");
  Reader r{path, {}};
  Session s;
  s.source = path;
  r.known_keys(j, "", {"name", "scene", "lamp_sets", "beam", "variants", "stops", "sun", "frame", "reach_max_m"});
  r.string(j, "name", "name", s.name, true);
  std::string scene;
  if (r.string(j, "scene", "scene", scene, true) && r.err.empty()) {
    s.scene_path = resolve(path, scene);
    auto sc = load_scene_file(s.scene_path);
    if (!sc) r.fail("scene", sc.message());
    else s.scene = *sc;
  }
  if (!j.contains("lamp_sets") || !j["lamp_sets"].is_object() || j["lamp_sets"].empty()) {
    r.fail("lamp_sets", "expected an object of tag -> lamp set file, e.g. {\"A\": \"a.json\", \"B\": \"b.json\"}");
  } else if (j["lamp_sets"].size() > kMaxSessionSets) {
    r.fail("lamp_sets", fmt::format("{} sets (at most {})", j["lamp_sets"].size(), kMaxSessionSets));
  } else {
    for (const auto& [tag, v] : j["lamp_sets"].items()) {
      if (!v.is_string()) r.fail("lamp_sets." + tag, "expected a file name");
      else s.lamp_sets.emplace_back(tag, resolve(path, v.get<std::string>()));
    }
  }
  std::string beam = "low";
  r.string(j, "beam", "beam", beam, false);
  if (beam == "low") s.beam = hl::BeamRole::kLow;
  else if (beam == "high") s.beam = hl::BeamRole::kHigh;
  else r.fail("beam", "\"" + beam + "\": expected \"low\" or \"high\"");

  if (!j.contains("variants") || !j["variants"].is_array() || j["variants"].empty() || j["variants"].size() > kMaxSessionVariants) {
    r.fail("variants", fmt::format("expected an array of 1 to {} weather variants", kMaxSessionVariants));
  } else {
    std::set<std::string> names;
    for (size_t i = 0; i < j["variants"].size(); ++i) {
      const json& v = j["variants"][i];
      const std::string p = fmt::format("variants[{}]", i);
      if (!v.is_object()) {
        r.fail(p, "expected an object");
        continue;
      }
      r.known_keys(v, p, {"name", "road_surface", "water_film_mm", "rain_mm_per_h", "fog_visibility_m"});
      SessionVariant sv;
      r.string(v, "name", p + ".name", sv.name, true);
      if (!names.insert(sv.name).second) r.fail(p + ".name", "\"" + sv.name + "\" is used twice");
      std::string surface = "dry";
      r.string(v, "road_surface", p + ".road_surface", surface, false);
      if (surface != "dry" && surface != "wet") r.fail(p + ".road_surface", "expected \"dry\" or \"wet\"");
      sv.wet = surface == "wet";
      double film_mm = 0, rain = 0, fog = 0;
      r.number(v, "water_film_mm", p + ".water_film_mm", 0, 10, film_mm, false);
      sv.water_film_m = film_mm / 1000.0;
      r.number(v, "rain_mm_per_h", p + ".rain_mm_per_h", 0, 500, rain, false);
      sv.rain_mm_per_h = rain;
      if (v.contains("fog_visibility_m")) {
        r.number(v, "fog_visibility_m", p + ".fog_visibility_m", 1, 1e6, fog, true);
        sv.fog_visibility_m = fog;
      }
      s.variants.push_back(sv);
    }
  }
  if (!j.contains("stops") || !j["stops"].is_array() || j["stops"].empty() || j["stops"].size() > kMaxSessionStops) {
    r.fail("stops", fmt::format("expected an array of 1 to {} stops", kMaxSessionStops));
  } else {
    for (size_t i = 0; i < j["stops"].size(); ++i) {
      const json& v = j["stops"][i];
      const std::string p = fmt::format("stops[{}]", i);
      if (!v.is_object()) {
        r.fail(p, "expected an object {\"s_m\": ..., \"oncoming_m\": ...}");
        continue;
      }
      r.known_keys(v, p, {"s_m", "oncoming_m"});
      SessionStop st;
      const double len = s.scene.road_length_m();
      r.number(v, "s_m", p + ".s_m", 0, std::max(0.0, len), st.s_m, true);
      if (v.contains("oncoming_m")) {
        double d = 0;
        if (r.number(v, "oncoming_m", p + ".oncoming_m", 5, 1000, d, true)) st.oncoming_m = d;
      }
      s.stops.push_back(st);
    }
  }
  if (j.contains("sun")) {
    const json& v = j["sun"];
    if (!v.is_object()) {
      r.fail("sun", "expected {\"azimuth_deg\": ..., \"elevation_deg\": ...}");
    } else {
      r.known_keys(v, "sun", {"azimuth_deg", "elevation_deg"});
      double az = 0, el = -20;
      r.number(v, "azimuth_deg", "sun.azimuth_deg", -720, 720, az, false);
      r.number(v, "elevation_deg", "sun.elevation_deg", -90, 90, el, false);
      s.sun_azimuth_rad = std::fmod(az * kDeg + 4 * kPi, 2 * kPi);
      s.sun_elevation_rad = el * kDeg;
    }
  }
  if (j.contains("frame")) {
    const json& v = j["frame"];
    if (!v.is_object()) {
      r.fail("frame", "expected {\"width\": ..., \"height\": ...}");
    } else {
      r.known_keys(v, "frame", {"width", "height"});
      double w = s.width, h = s.height;
      r.number(v, "width", "frame.width", 16, 4096, w, false);
      r.number(v, "height", "frame.height", 16, 4096, h, false);
      s.width = static_cast<int>(w);
      s.height = static_cast<int>(h);
    }
  }
  r.number(j, "reach_max_m", "reach_max_m", 10, 1000, s.reach_max_m, false);
  if (!r.err.empty()) return make_error(r.err);
  return s;
}

Result<std::string> run_session(const Session& ses, const std::string& report_dir,
                                const std::function<void(const SessionProgress&)>& progress) {
  const fs::path dir(report_dir);
  std::error_code ec;
  fs::create_directories(dir / "frames", ec);
  fs::create_directories(dir / "road", ec);
  if (ec) return make_error(fmt::format("cannot create {}: {}", report_dir, ec.message()));

  // The sets, and the traffic set the scene names for the oncoming vehicle.
  std::vector<hl::LampSet> sets;
  for (const auto& [tag, file] : ses.lamp_sets) {
    auto s = hl::load_lamp_set(file);
    if (!s) return make_error(fmt::format("{}: lamp_sets.{}: {}", ses.source, tag, s.message()));
    if (std::none_of(s->lamps.begin(), s->lamps.end(), [&](const hl::MountedLamp& l) { return l.role == ses.beam; }))
      return make_error(fmt::format("{}: lamp_sets.{}: {} has no lamp with beam \"{}\"", ses.source, tag, file, hl::role_name(ses.beam)));
    sets.push_back(std::move(*s));
  }
  auto scene_lamps = vs::VehicleLamps::for_scene(ses.scene);
  if (!scene_lamps) return make_error(fmt::format("{}: scene: {}", ses.source, scene_lamps.message()));
  const size_t total = sets.size() * (1 + ses.variants.size() * ses.stops.size());
  SessionProgress prog{0, total, ""};
  const auto step = [&](std::string what) {
    prog.what = std::move(what);
    if (progress) progress(prog);
    ++prog.done;
  };

  json report = {{"session", ses.name},
                 {"scene", ses.scene.name},
                 {"beam", hl::role_name(ses.beam)},
                 {"sun", {{"azimuth_deg", ses.sun_azimuth_rad / kDeg}, {"elevation_deg", ses.sun_elevation_rad / kDeg}}},
                 {"observer", {{"age_years", ses.scene.observer_age_years}, {"eye_pigmentation", ses.scene.eye_pigmentation}}},
                 {"definitions",
                  {{"reach_m", fmt::format("farthest arc length ahead of the ego (rear axle) along each road edge where the "
                                           "illuminance {} m above the edge, on a sensor facing back along the road, is at least "
                                           "the threshold; fog attenuates each lamp's light (Koschmieder, sigma = 3.0/V)",
                                           ses.edge_height_m)},
                   {"oncoming_eye_lx", fmt::format("illuminance from the ego's lamps at the oncoming driver's eye ({} m high, "
                                                   "centre of the oncoming lane), on a plane facing the ego's lamps, after fog",
                                                   ses.eye_height_m)},
                   {"oncoming_veil_cd_m2", "CIE 146:2002 general disability glare veil of the oncoming driver, looking along "
                                           "their lane: sum over lamps of E_i (10/t^3 + (5/t^2 + 0.1 p/t)(1 + (A/62.5)^4) + "
                                           "0.0025 p), t the angle (deg) between the line of sight and the lamp"},
                   {"ego_veil_cd_m2", "the veil the oncoming vehicle's lamps cause at the centre of the ego driver's view, "
                                      "from the rendered frame (sources occluded in the depth buffer excluded)"},
                   {"road_lx", "road illuminance of each set, rendered top-down by the server's renderer (white "
                               "Lambertian road, E = pi L), against the photometric model on the same grid"}}}};
  json set_info = json::object();
  for (size_t k = 0; k < sets.size(); ++k)
    set_info[ses.lamp_sets[k].first] = {{"name", sets[k].name}, {"file", fs::path(ses.lamp_sets[k].second).filename().string()}};
  report["lamp_sets"] = set_info;

  // 1. The road illuminance of each set, rendered (each render makes its own GL context).
  json road = json::object();
  std::vector<std::string> road_png;
  for (size_t k = 0; k < sets.size(); ++k) {
    const std::string tag = ses.lamp_sets[k].first;
    step("road illuminance " + tag);
    const hl::IsoluxGrid cpu = hl::isolux_grid(sets[k], ses.beam, 0.0, 120.0, -15.0, 15.0, 241, 61);
    const std::string exr = "road/" + slug(tag) + "_lx.exr";
    auto rendered = vs::render_isolux(sets[k], ses.beam, cpu, (dir / exr).string());
    if (!rendered) return make_error("rendering the road illuminance of " + tag + ": " + rendered.message());
    const hl::IsoluxComparison cmp = hl::compare_isolux(*rendered, cpu, 1.0);
    auto png = isolux_png(*rendered, 3);
    if (!png) return png.error();
    const std::string png_name = "road/" + slug(tag) + "_lx.png";
    if (auto w = write_text(dir / png_name, *png); !w) return w.error();
    road_png.push_back(*png);
    road[tag] = {{"exr", exr},
                 {"png", png_name},
                 {"grid", {{"x_m", {0.0, 120.0}}, {"y_m", {-15.0, 15.0}}, {"step_m", 0.5}}},
                 {"rendered_vs_model", {{"nodes_at_least_1_lx", cmp.nodes}, {"rel_diff_p95", cmp.rel_diff_p95}, {"max_abs_diff_lx", cmp.max_abs_diff_lx}}}};
  }
  report["road_lx"] = road;

  // 2. The driver's view at every stop, variant and set, and the numbers.
  auto gl = vs::create_headless_context(ses.width, ses.height);
  if (!gl) return make_error("no OpenGL context for the frames: " + gl.message());
  auto made = vs::Renderer::create(ses.width, ses.height, ses.scene);
  if (!made) return made.error();
  vs::Renderer& renderer = **made;
  std::vector<vs::VehicleLamps> vehicle_lamps;
  for (const hl::LampSet& s : sets) {
    auto vl = vs::VehicleLamps::from_sets(s, scene_lamps->traffic());
    if (!vl) return vl.error();
    vehicle_lamps.push_back(std::move(*vl));
  }
  json results = json::array();
  std::vector<std::vector<std::string>> frame_png;  // [row][set]
  for (const SessionVariant& var : ses.variants) {
    for (const SessionStop& stop : ses.stops) {
      json row = {{"variant", var.name}, {"stop_s_m", stop.s_m}};
      if (stop.oncoming_m) row["oncoming_m"] = *stop.oncoming_m;
      json per = json::object();
      frame_png.emplace_back();
      for (size_t k = 0; k < sets.size(); ++k) {
        const std::string tag = ses.lamp_sets[k].first;
        step(fmt::format("{} {} at {:g} m", tag, var.name, stop.s_m));
        // The frame state a simulator would send for this stop.
        v1::FrameState st;
        const Place ego = ego_place(ses.scene, stop.s_m);
        protocol::set_pose(ego.position, {ego.heading, 0.0, 0.0}, st.mutable_ego_pose());
        st.mutable_sun()->mutable_direction()->set_azimuth_rad(ses.sun_azimuth_rad);
        st.mutable_sun()->mutable_direction()->set_elevation_rad(ses.sun_elevation_rad);
        auto* w = st.mutable_weather();
        w->set_road_surface(var.wet ? v1::ROAD_SURFACE_WET : v1::ROAD_SURFACE_DRY);
        w->set_water_film_depth_m(var.wet ? var.water_film_m : 0.0);
        if (var.rain_mm_per_h > 0) {
          w->set_precipitation(v1::PRECIPITATION_RAIN);
          w->set_precipitation_rate_mm_per_h(var.rain_mm_per_h);
        }
        if (var.fog_visibility_m) w->set_fog_visibility_m(*var.fog_visibility_m);
        for (uint32_t unit : vehicle_lamps[k].ego_units()) {
          auto* h = st.add_headlamps();
          h->set_id(unit);
          h->set_on(true);
          h->set_beam(ses.beam == hl::BeamRole::kHigh ? v1::BEAM_HIGH : v1::BEAM_LOW);
        }
        if (stop.oncoming_m) {
          const Place onc = oncoming_place(ses.scene, stop);
          auto* t = st.add_traffic();
          t->set_id(1);
          t->set_lamps_on(true);
          protocol::set_pose(onc.position, {onc.heading + kPi, 0.0, 0.0}, t->mutable_pose());
        }
        renderer.set_lamps(vehicle_lamps[k]);
        const vs::FrameInputs in = vs::frame_inputs_from_state(st, ses.scene, vehicle_lamps[k], ses.width, ses.height);
        if (auto done = renderer.render(in, true); !done) return make_error("rendering a frame: " + done.message());
        const std::string base = fmt::format("frames/{}_{}_s{:g}", slug(tag), slug(var.name), stop.s_m);
        auto exr = vs::encode_exr_rgb(renderer.read_linear_rgb(), ses.width, ses.height);
        if (!exr) return exr.error();
        if (auto wr = write_text(dir / (base + ".exr"), *exr); !wr) return wr.error();
        auto png = vs::encode_png_rgba8(renderer.read_display_rgba8(), ses.width, ses.height);
        if (!png) return png.error();
        if (auto wr = write_text(dir / (base + ".png"), *png); !wr) return wr.error();
        frame_png.back().push_back(*png);
        const json glare = json::parse(renderer.glare_report_json());

        const StopMetrics m = measure_stop(ses, sets[k], var, stop);
        json out = {{"reach_m", {{"5_lx", {{"right_edge", m.reach5_right_m}, {"left_edge", m.reach5_left_m}}},
                                 {"1_lx", {{"right_edge", m.reach1_right_m}, {"left_edge", m.reach1_left_m}}}}},
                    {"frame_exr", base + ".exr"},
                    {"frame_png", base + ".png"},
                    {"exposure", glare.value("exposure", 0.0)}};
        if (m.oncoming_eye_lx) {
          out["oncoming_eye_lx"] = *m.oncoming_eye_lx;
          out["oncoming_veil_cd_m2"] = *m.oncoming_veil_cd_m2;
          out["ego_veil_cd_m2"] = glare.value("veil_at_centre_cd_m2", 0.0);
        }
        per[tag] = out;
      }
      // Each set against the first.
      if (sets.size() > 1) {
        const std::string a = ses.lamp_sets[0].first;
        json diff = json::object();
        for (size_t k = 1; k < sets.size(); ++k) {
          const std::string b = ses.lamp_sets[k].first;
          json d = {{"reach_5_lx_right_edge_m", per[b]["reach_m"]["5_lx"]["right_edge"].get<double>() - per[a]["reach_m"]["5_lx"]["right_edge"].get<double>()},
                    {"reach_5_lx_left_edge_m", per[b]["reach_m"]["5_lx"]["left_edge"].get<double>() - per[a]["reach_m"]["5_lx"]["left_edge"].get<double>()},
                    {"reach_1_lx_right_edge_m", per[b]["reach_m"]["1_lx"]["right_edge"].get<double>() - per[a]["reach_m"]["1_lx"]["right_edge"].get<double>()},
                    {"reach_1_lx_left_edge_m", per[b]["reach_m"]["1_lx"]["left_edge"].get<double>() - per[a]["reach_m"]["1_lx"]["left_edge"].get<double>()}};
          if (per[a].contains("oncoming_eye_lx")) {
            d["oncoming_eye_lx"] = per[b]["oncoming_eye_lx"].get<double>() - per[a]["oncoming_eye_lx"].get<double>();
            d["oncoming_veil_cd_m2"] = per[b]["oncoming_veil_cd_m2"].get<double>() - per[a]["oncoming_veil_cd_m2"].get<double>();
          }
          diff[b + "-" + a] = d;
        }
        row["difference"] = diff;
      }
      row["sets"] = per;
      results.push_back(row);
    }
  }
  report["results"] = results;
  const std::string report_json = report.dump(2) + "\n";
  if (auto w = write_text(dir / "report.json", report_json); !w) return w.error();

  // report.md: the tables.
  std::vector<std::string> tags;
  for (const auto& [t, f] : ses.lamp_sets) tags.push_back(t);
  std::string md = fmt::format("# Headlight session: {}\n\nScene {}, {} beam, sun {:.1f} deg up. Sets: ", ses.name, ses.scene.name,
                               hl::role_name(ses.beam), ses.sun_elevation_rad / kDeg);
  for (size_t k = 0; k < sets.size(); ++k) md += fmt::format("{}{} = {} ({})", k ? ", " : "", tags[k], sets[k].name, set_info[tags[k]]["file"].get<std::string>());
  md += ".\n\n## Reach, eye illuminance and veil\n\n";
  md += "| variant | stop (m) | set | 5 lx right (m) | 5 lx left (m) | 1 lx right (m) | 1 lx left (m) | oncoming eye (lx) | oncoming veil (cd/m²) | ego veil (cd/m²) |\n";
  md += "|---|---|---|---|---|---|---|---|---|---|\n";
  for (const json& row : results) {
    for (const std::string& t : tags) {
      const json& s = row["sets"][t];
      const auto opt = [&](const char* key, const char* f) {
        return s.contains(key) ? fmt::format(fmt::runtime(f), s[key].get<double>()) : std::string("–");
      };
      md += fmt::format("| {} | {:g} | {} | {:.1f} | {:.1f} | {:.1f} | {:.1f} | {} | {} | {} |\n", row["variant"].get<std::string>(),
                        row["stop_s_m"].get<double>(), t, s["reach_m"]["5_lx"]["right_edge"].get<double>(),
                        s["reach_m"]["5_lx"]["left_edge"].get<double>(), s["reach_m"]["1_lx"]["right_edge"].get<double>(),
                        s["reach_m"]["1_lx"]["left_edge"].get<double>(), opt("oncoming_eye_lx", "{:.3f}"),
                        opt("oncoming_veil_cd_m2", "{:.4f}"), opt("ego_veil_cd_m2", "{:.4f}"));
    }
  }
  md += "\n## Rendered road illuminance against the photometric model\n\n| set | nodes ≥ 1 lx | p95 relative difference | max difference (lx) |\n|---|---|---|---|\n";
  for (const std::string& t : tags) {
    const json& c = road[t]["rendered_vs_model"];
    md += fmt::format("| {} | {} | {:.4f} | {:.3f} |\n", t, c["nodes_at_least_1_lx"].get<size_t>(), c["rel_diff_p95"].get<double>(),
                      c["max_abs_diff_lx"].get<double>());
  }
  md += "\n## Definitions\n\n";
  for (const auto& [k, v] : report["definitions"].items()) md += fmt::format("- **{}**: {}\n", k, v.get<std::string>());
  md += "\nFrames: `frames/` (EXR in cd/m², PNG tone-mapped); road illuminance: `road/` (EXR in lx). Everything in "
        "report.json.\n";
  if (auto w = write_text(dir / "report.md", md); !w) return w.error();

  // report.html: one file with everything in it.
  std::vector<std::string> groups;
  std::vector<std::vector<double>> reach5, reach1, eye;
  bool any_eye = false;
  for (const json& row : results) {
    groups.push_back(fmt::format("{} @ {:g} m", row["variant"].get<std::string>(), row["stop_s_m"].get<double>()));
    reach5.emplace_back();
    reach1.emplace_back();
    eye.emplace_back();
    for (const std::string& t : tags) {
      const json& s = row["sets"][t];
      reach5.back().push_back(std::min(s["reach_m"]["5_lx"]["right_edge"].get<double>(), s["reach_m"]["5_lx"]["left_edge"].get<double>()));
      reach1.back().push_back(std::min(s["reach_m"]["1_lx"]["right_edge"].get<double>(), s["reach_m"]["1_lx"]["left_edge"].get<double>()));
      eye.back().push_back(s.value("oncoming_eye_lx", 0.0));
      any_eye = any_eye || s.contains("oncoming_eye_lx");
    }
  }
  std::string html = "<!DOCTYPE html><html><head><meta charset='utf-8'><title>" + html_escape(ses.name) +
                     "</title><style>body{font-family:sans-serif;max-width:1400px;margin:1em auto;padding:0 1em}"
                     "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}"
                     "th{background:#eee}figure{display:inline-block;margin:4px;text-align:center}img{max-width:100%}"
                     ".row{display:flex;gap:8px;flex-wrap:wrap}</style></head><body>";
  html += "<h1>Headlight session: " + html_escape(ses.name) + "</h1><p>Scene " + html_escape(ses.scene.name) + ", " +
          hl::role_name(ses.beam) + " beam. ";
  for (size_t k = 0; k < sets.size(); ++k) html += html_escape(fmt::format("{}{} = {}", k ? ", " : "Sets: ", tags[k], sets[k].name));
  html += ".</p>";
  html += "<h2>Reach and glare</h2>" + bar_chart("Reach at 5 lx (shorter of the two edges)", "m", groups, tags, reach5) +
          bar_chart("Reach at 1 lx (shorter of the two edges)", "m", groups, tags, reach1);
  if (any_eye) html += bar_chart("Illuminance at the oncoming driver's eye", "lx", groups, tags, eye);
  // The markdown table again, as HTML.
  html += "<table><tr><th>variant</th><th>stop (m)</th><th>set</th><th>5 lx right (m)</th><th>5 lx left (m)</th><th>1 lx right (m)</th>"
          "<th>1 lx left (m)</th><th>oncoming eye (lx)</th><th>oncoming veil (cd/m²)</th><th>ego veil (cd/m²)</th></tr>";
  for (const json& row : results)
    for (const std::string& t : tags) {
      const json& s = row["sets"][t];
      const auto opt = [&](const char* key, int prec) {
        return s.contains(key) ? fmt::format("{:.{}f}", s[key].get<double>(), prec) : std::string("–");
      };
      html += fmt::format("<tr><td>{}</td><td>{:g}</td><td>{}</td><td>{:.1f}</td><td>{:.1f}</td><td>{:.1f}</td><td>{:.1f}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                          html_escape(row["variant"].get<std::string>()), row["stop_s_m"].get<double>(), html_escape(t),
                          s["reach_m"]["5_lx"]["right_edge"].get<double>(), s["reach_m"]["5_lx"]["left_edge"].get<double>(),
                          s["reach_m"]["1_lx"]["right_edge"].get<double>(), s["reach_m"]["1_lx"]["left_edge"].get<double>(),
                          opt("oncoming_eye_lx", 3), opt("oncoming_veil_cd_m2", 4), opt("ego_veil_cd_m2", 4));
    }
  html += "</table><h2>Driver's view</h2>";
  for (size_t g = 0; g < results.size(); ++g) {
    html += "<h3>" + html_escape(groups[g]) + "</h3><div class='row'>";
    for (size_t k = 0; k < tags.size(); ++k)
      html += "<figure><img src='data:image/png;base64," + base64(frame_png[g][k]) + "'><figcaption>" + html_escape(tags[k]) +
              "</figcaption></figure>";
    html += "</div>";
  }
  html += "<h2>Road illuminance, rendered (0–120 m ahead, ±15 m; colour: log scale 0.1 lx black … 100 lx white)</h2><div class='row'>";
  for (size_t k = 0; k < tags.size(); ++k) {
    const json& c = road[tags[k]]["rendered_vs_model"];
    html += "<figure><img src='data:image/png;base64," + base64(road_png[k]) + "'><figcaption>" +
            html_escape(fmt::format("{}: against the model p95 {:.2f} %, max {:.2f} lx", tags[k], 100 * c["rel_diff_p95"].get<double>(),
                                    c["max_abs_diff_lx"].get<double>())) +
            "</figcaption></figure>";
  }
  html += "</div><h2>Definitions</h2><ul>";
  for (const auto& [k, v] : report["definitions"].items()) html += "<li><b>" + html_escape(k) + "</b>: " + html_escape(v.get<std::string>()) + "</li>";
  html += "</ul></body></html>\n";
  if (auto w = write_text(dir / "report.html", html); !w) return w.error();
  step("done");
  return report_json;
}

}  // namespace roadlux::scenarios
