#include "roadlux/protocol/validate.hpp"

#include <cmath>
#include <numbers>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "roadlux/protocol/codec.hpp"

namespace roadlux::protocol {
namespace {

class Checker {
 public:
  explicit Checker(std::vector<Problem>& out) : out_(out) {}

  void fail(const std::string& field, std::string message) { out_.push_back({field, std::move(message)}); }

  // True if v is finite; records a problem otherwise.
  bool finite(const std::string& field, double v) {
    if (std::isfinite(v)) return true;
    fail(field, fmt::format("must be a finite number, got {}", v));
    return false;
  }

  void range(const std::string& field, double v, double lo, double hi, const char* unit) {
    if (!finite(field, v)) return;
    if (v < lo || v > hi) fail(field, fmt::format("must be in [{}, {}] {}, got {}", lo, hi, unit, v));
  }

  void vec3(const std::string& field, const v1::Vec3& v, double max_abs) {
    const bool ok = finite(field + ".x", v.x()) & finite(field + ".y", v.y()) & finite(field + ".z", v.z());
    if (!ok) return;
    if (std::abs(v.x()) > max_abs || std::abs(v.y()) > max_abs || std::abs(v.z()) > max_abs)
      fail(field, fmt::format("each coordinate must be within +-{} m, got ({}, {}, {})", max_abs, v.x(), v.y(), v.z()));
  }

  void quaternion(const std::string& field, const v1::Quaternion& q, double tol) {
    const bool ok = finite(field + ".w", q.w()) & finite(field + ".x", q.x()) & finite(field + ".y", q.y()) &
                    finite(field + ".z", q.z());
    if (!ok) return;
    const double n = std::sqrt(q.w() * q.w() + q.x() * q.x() + q.y() * q.y() + q.z() * q.z());
    if (std::abs(n - 1.0) > tol)
      fail(field, fmt::format("must be a unit quaternion (|q| = 1 within {}), got |q| = {:.6g}", tol, n));
  }

  void pose(const std::string& field, const v1::Pose& p, const ValidationContext& ctx, bool required) {
    if (required && !p.has_position()) fail(field + ".position", "is required");
    if (required && !p.has_orientation()) fail(field + ".orientation", "is required");
    if (p.has_position()) vec3(field + ".position", p.position(), ctx.max_abs_position_m);
    if (p.has_orientation()) quaternion(field + ".orientation", p.orientation(), ctx.quaternion_tolerance);
  }

 private:
  std::vector<Problem>& out_;
};

constexpr double kTwoPi = 2.0 * std::numbers::pi;

}  // namespace

std::vector<Problem> validate_state(const v1::FrameState& s, const ValidationContext& ctx,
                                    const std::string& prefix) {
  std::vector<Problem> out;
  Checker c(out);
  const std::string p = prefix + ".";
  if (!s.has_ego_pose()) c.fail(p + "ego_pose", "is required");
  else c.pose(p + "ego_pose", s.ego_pose(), ctx, true);

  if (s.has_eye_point()) c.vec3(p + "eye_point", s.eye_point(), 10.0);

  if (s.has_sun()) {
    const auto& sun = s.sun();
    if (sun.has_direction()) {
      c.range(p + "sun.direction.azimuth_rad", sun.direction().azimuth_rad(), 0.0, kTwoPi, "rad");
      c.range(p + "sun.direction.elevation_rad", sun.direction().elevation_rad(), -std::numbers::pi / 2,
              std::numbers::pi / 2, "rad");
    } else if (sun.source_case() == v1::Sun::kUtcUnixS) {
      // 1900 to 2200: the range the solar position formulas are good for.
      c.range(p + "sun.utc_unix_s", sun.utc_unix_s(), -2208988800.0, 7258118400.0, "s");
    }
    c.range(p + "sun.clearness", sun.clearness(), 0.0, 1.0, "");
  }

  if (s.has_weather()) {
    const auto& w = s.weather();
    if (!v1::RoadSurface_IsValid(w.road_surface()))
      c.fail(p + "weather.road_surface", fmt::format("unknown value {}", static_cast<int>(w.road_surface())));
    c.range(p + "weather.water_film_depth_m", w.water_film_depth_m(), 0.0, 0.01, "m");
    if (w.has_fog_visibility_m())
      c.range(p + "weather.fog_visibility_m", w.fog_visibility_m(), 1.0, 1.0e6, "m (omit the field for unlimited)");
    if (!v1::Precipitation_IsValid(w.precipitation()))
      c.fail(p + "weather.precipitation", fmt::format("unknown value {}", static_cast<int>(w.precipitation())));
    c.range(p + "weather.precipitation_rate_mm_per_h", w.precipitation_rate_mm_per_h(), 0.0, 500.0, "mm/h");
  }

  std::set<uint32_t> lamp_ids;
  for (int i = 0; i < s.headlamps_size(); ++i) {
    const auto& lamp = s.headlamps(i);
    const std::string f = fmt::format("{}headlamps[{}]", p, i);
    if (!ctx.known_lamp_ids.contains(lamp.id()))
      c.fail(f + ".id", fmt::format("unknown lamp id {} (the loaded lamp set has {})", lamp.id(),
                                    fmt::join(ctx.known_lamp_ids, ", ")));
    if (!lamp_ids.insert(lamp.id()).second) c.fail(f + ".id", fmt::format("lamp id {} appears twice", lamp.id()));
    if (!v1::Beam_IsValid(lamp.beam())) c.fail(f + ".beam", fmt::format("unknown value {}", static_cast<int>(lamp.beam())));
    c.range(f + ".dimming", lamp.dimming(), 0.0, 1.0, "");
  }

  std::set<uint32_t> vehicle_ids;
  for (int i = 0; i < s.traffic_size(); ++i) {
    const auto& v = s.traffic(i);
    const std::string f = fmt::format("{}traffic[{}]", p, i);
    if (!vehicle_ids.insert(v.id()).second) c.fail(f + ".id", fmt::format("vehicle id {} appears twice", v.id()));
    c.pose(f + ".pose", v.pose(), ctx, true);
  }
  return out;
}

std::vector<Problem> validate_request(const v1::ControlRequest& r, const ValidationContext& ctx,
                                      const std::string& prefix) {
  std::vector<Problem> out;
  Checker c(out);
  const std::string p = prefix + ".";
  switch (r.request_case()) {
    case v1::ControlRequest::REQUEST_NOT_SET:
      c.fail(prefix, "no request set (expected ping, stats, set_state, capture, load_scene, upload_photometry or shutdown)");
      break;
    case v1::ControlRequest::kSetState: {
      if (!r.set_state().has_state()) c.fail(p + "set_state.state", "is required");
      auto more = validate_state(r.set_state().state(), ctx, p + "set_state.state");
      out.insert(out.end(), more.begin(), more.end());
      break;
    }
    case v1::ControlRequest::kCapture: {
      const auto& cap = r.capture();
      if (cap.timeout_s() != 0.0) c.range(p + "capture.timeout_s", cap.timeout_s(), 1e-3, 600.0, "s");
      if (!v1::ImageFormat_IsValid(cap.format()))
        c.fail(p + "capture.format", fmt::format("unknown value {}", static_cast<int>(cap.format())));
      break;
    }
    case v1::ControlRequest::kLoadScene:
      if (r.load_scene().path().empty()) c.fail(p + "load_scene.path", "is required");
      break;
    case v1::ControlRequest::kUploadPhotometry: {
      const auto& up = r.upload_photometry();
      if (!ctx.known_lamp_ids.contains(up.lamp_id()))
        c.fail(p + "upload_photometry.lamp_id", fmt::format("unknown lamp id {}", up.lamp_id()));
      if (up.format() == v1::PHOTOMETRY_FORMAT_UNSPECIFIED || !v1::PhotometryFormat_IsValid(up.format()))
        c.fail(p + "upload_photometry.format", "must be IES or EULUMDAT");
      if (up.data().empty()) c.fail(p + "upload_photometry.data", "is empty");
      if (up.data().size() > (16u << 20)) c.fail(p + "upload_photometry.data", "exceeds 16 MiB");
      c.pose(p + "upload_photometry.vehicle_from_lamp", up.vehicle_from_lamp(), ctx, true);
      break;
    }
    default:
      break;
  }
  return out;
}

std::vector<Problem> validate_envelope(const v1::Envelope& e, const ValidationContext& ctx) {
  std::vector<Problem> out;
  Checker c(out);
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
  for (const auto& pr : problems) {
    if (!s.empty()) s += "; ";
    s += pr.field + ": " + pr.message;
  }
  return s;
}

}  // namespace roadlux::protocol
