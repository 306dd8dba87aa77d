#include "roadlux/protocol/validate.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <string_view>
#include <numbers>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "roadlux/protocol/codec.hpp"

namespace roadlux::protocol {
namespace {

// Checks values against their ranges. Field paths are assembled only when a check fails: the
// prefix ("state.traffic[3].") lives in one reused buffer and a check names only its leaf, so a
// valid message costs no string work (the server validates every message of a 1 kHz stream).
class Checker {
 public:
  Checker(std::vector<Problem>& out, std::string prefix) : out_(out), prefix_(std::move(prefix)) {}

  // Sets the prefix to base + name + "[index]." for the fields of one array element.
  void enter(size_t base_len, const char* name, int index) {
    prefix_.resize(base_len);
    prefix_ += name;
    prefix_ += '[';
    char buf[16];
    const auto r = std::to_chars(buf, buf + sizeof buf, index);
    prefix_.append(buf, r.ptr);
    prefix_ += "].";
  }
  size_t mark() const { return prefix_.size(); }
  void leave(size_t base_len) { prefix_.resize(base_len); }

  void fail(std::string_view field, std::string message) {
    std::string path = prefix_;
    path += field;
    if (!path.empty() && path.back() == '.') path.pop_back();
    out_.push_back({std::move(path), std::move(message)});
  }

  // True if v is finite; records a problem otherwise.
  bool finite(std::string_view field, double v) {
    if (std::isfinite(v)) [[likely]] return true;
    fail(field, fmt::format("must be a finite number, got {}", v));
    return false;
  }

  void range(std::string_view field, double v, double lo, double hi, const char* unit) {
    if (!finite(field, v)) return;
    if (v < lo || v > hi) fail(field, fmt::format("must be in [{}, {}] {}, got {}", lo, hi, unit, v));
  }

  void vec3(std::string_view field, const v1::Vec3& v, double max_abs) {
    if (std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z())) [[likely]] {
      if (std::abs(v.x()) > max_abs || std::abs(v.y()) > max_abs || std::abs(v.z()) > max_abs)
        fail(field, fmt::format("each coordinate must be within +-{} m, got ({}, {}, {})", max_abs, v.x(), v.y(), v.z()));
      return;
    }
    const std::string f(field);
    finite(f + ".x", v.x());
    finite(f + ".y", v.y());
    finite(f + ".z", v.z());
  }

  void quaternion(std::string_view field, const v1::Quaternion& q, double tol) {
    if (!(std::isfinite(q.w()) && std::isfinite(q.x()) && std::isfinite(q.y()) && std::isfinite(q.z()))) {
      const std::string f(field);
      finite(f + ".w", q.w());
      finite(f + ".x", q.x());
      finite(f + ".y", q.y());
      finite(f + ".z", q.z());
      return;
    }
    const double n = std::sqrt(q.w() * q.w() + q.x() * q.x() + q.y() * q.y() + q.z() * q.z());
    if (std::abs(n - 1.0) > tol)
      fail(field, fmt::format("must be a unit quaternion (|q| = 1 within {}), got |q| = {:.6g}", tol, n));
  }

  // A pose whose fields are named "<field>.position" and "<field>.orientation".
  void pose(std::string_view field, const v1::Pose& p, const ValidationContext& ctx, bool required) {
    const size_t base = mark();
    prefix_ += field;
    prefix_ += '.';
    if (required && !p.has_position()) fail("position", "is required");
    if (required && !p.has_orientation()) fail("orientation", "is required");
    if (p.has_position()) vec3("position", p.position(), ctx.max_abs_position_m);
    if (p.has_orientation()) quaternion("orientation", p.orientation(), ctx.quaternion_tolerance);
    leave(base);
  }

 private:
  std::vector<Problem>& out_;
  std::string prefix_;
};

}  // namespace

std::vector<Problem> validate_state(const v1::FrameState& s, const ValidationContext& ctx,
                                    const std::string& prefix) {
  std::vector<Problem> out;
  Checker c(out, prefix + ".");
  if (!s.has_ego_pose()) c.fail("ego_pose", "is required");
  else c.pose("ego_pose", s.ego_pose(), ctx, true);

  if (s.has_eye_point()) c.vec3("eye_point", s.eye_point(), 10.0);

  if (s.has_sun()) {
    const auto& sun = s.sun();
    if (sun.has_direction()) {
      c.finite("sun.direction.azimuth_rad", sun.direction().azimuth_rad());  // wrapped into [0, 2 pi) on use
      c.range("sun.direction.elevation_rad", sun.direction().elevation_rad(), -std::numbers::pi / 2,
              std::numbers::pi / 2, "rad");
    } else if (sun.source_case() == v1::Sun::kUtcUnixS) {
      // 1900 to 2200: the range the solar position formulas are good for.
      c.range("sun.utc_unix_s", sun.utc_unix_s(), -2208988800.0, 7258118400.0, "s");
    }
    if (sun.has_clearness()) c.range("sun.clearness", sun.clearness(), 0.0, 1.0, "");
    if (sun.has_pressure_hpa()) c.range("sun.pressure_hpa", sun.pressure_hpa(), 300.0, 1100.0, "hPa");
    if (sun.has_temperature_c()) c.range("sun.temperature_c", sun.temperature_c(), -60.0, 60.0, "deg C");
  }

  if (s.has_weather()) {
    const auto& w = s.weather();
    if (!v1::RoadSurface_IsValid(w.road_surface()))
      c.fail("weather.road_surface", fmt::format("unknown value {}", static_cast<int>(w.road_surface())));
    c.range("weather.water_film_depth_m", w.water_film_depth_m(), 0.0, 0.01, "m");
    if (w.has_fog_visibility_m())
      c.range("weather.fog_visibility_m", w.fog_visibility_m(), 1.0, 1.0e6, "m (omit the field for unlimited)");
    if (!v1::Precipitation_IsValid(w.precipitation()))
      c.fail("weather.precipitation", fmt::format("unknown value {}", static_cast<int>(w.precipitation())));
    c.range("weather.precipitation_rate_mm_per_h", w.precipitation_rate_mm_per_h(), 0.0, 500.0, "mm/h");
  }

  // Too many elements: one problem, and none of them is looked at.
  if (s.headlamps_size() > kMaxHeadlampUnits || s.traffic_size() > kMaxTrafficVehicles) {
    if (s.headlamps_size() > kMaxHeadlampUnits)
      c.fail("headlamps", fmt::format("{} units, at most {}", s.headlamps_size(), kMaxHeadlampUnits));
    if (s.traffic_size() > kMaxTrafficVehicles)
      c.fail("traffic", fmt::format("{} vehicles, at most {} (the renderer draws the nearest 1024)", s.traffic_size(),
                                    kMaxTrafficVehicles));
    return out;
  }
  const std::set<uint32_t>* units = &ctx.known_lamp_ids;
  if (!s.ego_lamp_set().empty()) {
    auto it = ctx.ego_lamp_sets.find(s.ego_lamp_set());
    if (it == ctx.ego_lamp_sets.end()) {
      std::string known;
      for (const auto& [tag, u] : ctx.ego_lamp_sets) known += fmt::format("{}\"{}\"", known.empty() ? "" : ", ", tag);
      c.fail("ego_lamp_set", fmt::format("\"{}\" is not one of the scene's lamps.ego_sets ({})", s.ego_lamp_set().substr(0, 64),
                                         known.empty() ? "it names none" : known));
    } else {
      units = &it->second;
    }
  }
  const size_t base = c.mark();
  uint64_t seen_lamps = 0;  // ids below 64 as bits; larger ids through the set
  std::set<uint32_t> big_lamp_ids;
  for (int i = 0; i < s.headlamps_size(); ++i) {
    const auto& lamp = s.headlamps(i);
    c.enter(base, "headlamps", i);
    if (!units->contains(lamp.id()))
      c.fail("id", fmt::format("unknown lamp id {} (the lamp set in use has {})", lamp.id(), fmt::join(*units, ", ")));
    const bool repeated = lamp.id() < 64 ? (seen_lamps & (1ull << lamp.id())) != 0 : !big_lamp_ids.insert(lamp.id()).second;
    if (lamp.id() < 64) seen_lamps |= 1ull << lamp.id();
    if (repeated) c.fail("id", fmt::format("lamp id {} appears twice", lamp.id()));
    if (!v1::Beam_IsValid(lamp.beam())) c.fail("beam", fmt::format("unknown value {}", static_cast<int>(lamp.beam())));
    if (lamp.has_dimming()) c.range("dimming", lamp.dimming(), 0.0, 1.0, "");
    if (lamp.has_levelling_deg()) c.range("levelling_deg", lamp.levelling_deg(), -10.0, 10.0, "deg");
  }

  // Duplicate ids in O(n log n): the ids sorted with their index (a state of 1 MiB holds up to
  // about 180 000 vehicles; a linear search per vehicle took 8.8 s there).
  std::vector<std::pair<uint32_t, int>> ids;
  ids.reserve(static_cast<size_t>(s.traffic_size()));
  for (int i = 0; i < s.traffic_size(); ++i) ids.emplace_back(s.traffic(i).id(), i);
  std::sort(ids.begin(), ids.end());
  std::vector<bool> repeated_vehicle(static_cast<size_t>(s.traffic_size()), false);
  for (size_t k = 1; k < ids.size(); ++k)
    if (ids[k].first == ids[k - 1].first) repeated_vehicle[static_cast<size_t>(ids[k].second)] = true;
  for (int i = 0; i < s.traffic_size(); ++i) {
    const auto& v = s.traffic(i);
    c.enter(base, "traffic", i);
    if (repeated_vehicle[static_cast<size_t>(i)]) c.fail("id", fmt::format("vehicle id {} appears twice", v.id()));
    c.pose("pose", v.pose(), ctx, true);
  }
  c.leave(base);
  return out;
}

std::vector<Problem> validate_request(const v1::ControlRequest& r, const ValidationContext& ctx,
                                      const std::string& prefix) {
  std::vector<Problem> out;
  Checker c(out, prefix + ".");
  switch (r.request_case()) {
    case v1::ControlRequest::REQUEST_NOT_SET:
      c.fail("", "no request set (expected ping, stats, set_state, capture, load_scene, upload_photometry, shutdown or reset_sequence)");
      break;
    case v1::ControlRequest::kSetState: {
      if (!r.set_state().has_state()) c.fail("set_state.state", "is required");
      auto more = validate_state(r.set_state().state(), ctx, prefix + ".set_state.state");
      out.insert(out.end(), more.begin(), more.end());
      break;
    }
    case v1::ControlRequest::kCapture: {
      const auto& cap = r.capture();
      if (cap.timeout_s() != 0.0) c.range("capture.timeout_s", cap.timeout_s(), 1e-3, 600.0, "s");
      if (!v1::ImageFormat_IsValid(cap.format()))
        c.fail("capture.format", fmt::format("unknown value {}", static_cast<int>(cap.format())));
      break;
    }
    case v1::ControlRequest::kLoadScene:
      if (r.load_scene().path().empty()) c.fail("load_scene.path", "is required");
      break;
    case v1::ControlRequest::kUploadPhotometry: {
      const auto& up = r.upload_photometry();
      // Traffic units are checked by the server against the traffic lamp set.
      if (!up.traffic() && !ctx.known_lamp_ids.contains(up.lamp_id()))
        c.fail("upload_photometry.lamp_id", fmt::format("unknown lamp id {}", up.lamp_id()));
      if (up.format() == v1::PHOTOMETRY_FORMAT_UNSPECIFIED || !v1::PhotometryFormat_IsValid(up.format()))
        c.fail("upload_photometry.format", "must be IES or EULUMDAT");
      if (up.data().empty()) c.fail("upload_photometry.data", "is empty");
      if (up.data().size() > (16u << 20)) c.fail("upload_photometry.data", "exceeds 16 MiB");
      if (up.has_vehicle_from_lamp()) c.pose("upload_photometry.vehicle_from_lamp", up.vehicle_from_lamp(), ctx, true);
      if (!v1::Beam_IsValid(up.beam()))
        c.fail("upload_photometry.beam", fmt::format("unknown value {}", static_cast<int>(up.beam())));
      break;
    }
    default:
      break;
  }
  return out;
}

std::vector<Problem> validate_envelope(const v1::Envelope& e, const ValidationContext& ctx) {
  std::vector<Problem> out;
  Checker c(out, "");
  if (e.protocol_version() != kProtocolVersion)
    c.fail("protocol_version", fmt::format("must be {}, got {}", kProtocolVersion, e.protocol_version()));
  c.finite("sim_time_s", e.sim_time_s());
  std::vector<Problem> more;
  switch (e.body_case()) {
    case v1::Envelope::kState: more = validate_state(e.state(), ctx); break;
    case v1::Envelope::kRequest: more = validate_request(e.request(), ctx); break;
    case v1::Envelope::kReply: break;
    case v1::Envelope::BODY_NOT_SET: c.fail("body", "is required (state, request or reply)"); break;
  }
  out.insert(out.end(), more.begin(), more.end());
  return out;
}

std::string format_problems(const std::vector<Problem>& problems) {
  std::string s;
  const size_t shown = std::min(problems.size(), kMaxProblemsShown);
  for (size_t i = 0; i < shown; ++i) {
    if (!s.empty()) s += "; ";
    s += problems[i].field + ": " + problems[i].message;
  }
  if (problems.size() > shown) s += fmt::format("; and {} more problems", problems.size() - shown);
  return s;
}

}  // namespace roadlux::protocol
