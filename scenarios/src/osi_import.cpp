// ASAM OSI traces to frame states. The messages are parsed by the classes protoc generates
// from OSI's own descriptors (scenarios/osi/); only the trace framing (a 4-byte little-endian
// length before each message) is read here.

#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <numbers>
#include <string>
#include <unordered_map>
#include <vector>

#include <fmt/format.h>
#include <glm/gtc/quaternion.hpp>

#include "osi3/osi_groundtruth.pb.h"
#include "osi3/osi_sensorview.pb.h"
#include "osi3/osi_version.pb.h"
#include "roadlux/protocol/pose.hpp"
#include "roadlux/protocol/validate.hpp"
#include "roadlux/scenarios/import.hpp"
#include "roadlux/support/read_file.hpp"

namespace roadlux::scenarios {
namespace {

namespace pr = roadlux::protocol;
using LightState = osi3::MovingObject_VehicleClassification_LightState;

// The rear axle of a vehicle whose trace gives no bbcenter_to_rear: a passenger car's rear
// overhang is about a fifth of its length and its wheelbase three fifths, so the axle sits
// 0.3 lengths behind the box centre.
constexpr double kDefaultRearAxleFraction = 0.3;

struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};

std::string version_text(const osi3::InterfaceVersion& v) {
  return fmt::format("{}.{}.{}", v.version_major(), v.version_minor(), v.version_patch());
}

bool light_on(int state) {
  return state == LightState::GENERIC_LIGHT_STATE_ON;
}

// What carries over from message to message: OSI sends static data (version, host id, lanes)
// possibly only in the first one.
struct Carry {
  bool have_version = false;
  osi3::InterfaceVersion version;
  std::optional<uint64_t> host_id;
  // Water film (mm) of each lane with a road condition, and which lane is the host's.
  std::unordered_map<uint64_t, double> lane_water_mm;
  std::optional<uint64_t> host_lane;
  double previous_time_s = -std::numeric_limits<double>::infinity();
};

// The vehicle frame's point (the ground under the rear axle) of an OSI moving object, whose
// position is the centre of its bounding box.
Result<glm::dvec3> reference_point(const osi3::MovingObject& o, ImportSummary& summary, const char* who) {
  const auto& b = o.base();
  if (!b.has_position() || !b.has_orientation()) {
    return make_error(fmt::format("{} (id {}) has no position or orientation", who, o.id().value()));
  }
  const pr::YawPitchRoll ypr{b.orientation().yaw(), b.orientation().pitch(), b.orientation().roll()};
  const glm::dquat q = pr::quat_from_ypr(ypr);
  const glm::dvec3 centre(b.position().x(), b.position().y(), b.position().z());
  const double height = b.dimension().height();
  glm::dvec3 to_ref(0.0, 0.0, -0.5 * height);
  if (o.vehicle_attributes().has_bbcenter_to_rear()) {
    to_ref.x = o.vehicle_attributes().bbcenter_to_rear().x();
    to_ref.y = o.vehicle_attributes().bbcenter_to_rear().y();
  } else {
    to_ref.x = -kDefaultRearAxleFraction * b.dimension().length();
    ++summary.notes[fmt::format("{}: no vehicle_attributes.bbcenter_to_rear; the rear axle taken {} lengths behind the box centre",
                                who, kDefaultRearAxleFraction)];
  }
  if (!b.dimension().has_height()) ++summary.notes[fmt::format("{}: no dimension.height; the box centre taken as on the road", who)];
  return centre + q * to_ref;
}

void set_pose_from(const osi3::MovingObject& o, const glm::dvec3& ref, const ImportOptions& options, v1::Pose* out) {
  const auto& r = o.base().orientation();
  pr::set_pose(ref - options.offset_m, {r.yaw(), r.pitch(), r.roll()}, out);
}

void apply_environment(const osi3::EnvironmentalConditions& env, const Carry& carry, v1::FrameState& s,
                       ImportSummary& summary) {
  // Sun: a direction when OSI gives one, else the time (the server places the sun from the
  // scene's geo-reference), else the template's.
  if (env.has_sun() && env.sun().has_azimuth() && env.sun().has_elevation()) {
    auto* d = s.mutable_sun()->mutable_direction();
    d->set_azimuth_rad(osi_azimuth_to_roadlux(env.sun().azimuth()));
    d->set_elevation_rad(env.sun().elevation());
  } else if (env.has_unix_timestamp()) {
    s.mutable_sun()->set_utc_unix_s(static_cast<double>(env.unix_timestamp()));
  } else if (env.has_time_of_day()) {
    ++summary.notes["time_of_day without unix_timestamp or sun: no date to place the sun; the template's sun kept"];
  }
  if (env.has_atmospheric_pressure() && s.sun().source_case() == v1::Sun::kUtcUnixS) {
    s.mutable_sun()->set_pressure_hpa(env.atmospheric_pressure() / 100.0);  // Pa -> hPa
  }
  if (env.has_temperature() && s.sun().source_case() == v1::Sun::kUtcUnixS) {
    s.mutable_sun()->set_temperature_c(env.temperature() - 273.15);  // K -> deg C
  }

  auto* w = s.mutable_weather();
  if (env.has_fog()) {
    if (auto v = osi_fog_visibility_m(env.fog())) {
      w->set_fog_visibility_m(*v);
    } else if (env.fog() == osi3::EnvironmentalConditions::FOG_EXCELLENT_VISIBILITY) {
      w->clear_fog_visibility_m();
    } else {
      ++summary.notes["fog class unknown or other: the template's visibility kept"];
    }
  }
  if (env.has_precipitation()) {
    if (env.precipitation() == osi3::EnvironmentalConditions::PRECIPITATION_NONE) {
      w->set_precipitation(v1::PRECIPITATION_NONE);
      w->set_precipitation_rate_mm_per_h(0);
    } else if (auto rate = osi_precipitation_mm_per_h(env.precipitation())) {
      // OSI does not say rain or snow; below freezing it is taken as snow.
      const bool snow = env.has_temperature() && env.temperature() < 273.15;
      w->set_precipitation(snow ? v1::PRECIPITATION_SNOW : v1::PRECIPITATION_RAIN);
      w->set_precipitation_rate_mm_per_h(*rate);
    } else {
      ++summary.notes["precipitation class unknown or other: the template's kept"];
    }
  }

  // Wetness: the water film of the host's lane (or the deepest film of any lane when the host
  // lane is not known); rain without any road condition makes the road wet without a film.
  std::optional<double> film_mm;
  if (carry.host_lane) {
    auto it = carry.lane_water_mm.find(*carry.host_lane);
    if (it != carry.lane_water_mm.end()) film_mm = it->second;
  }
  if (!film_mm && !carry.lane_water_mm.empty()) {
    double deepest = 0;
    for (const auto& [id, mm] : carry.lane_water_mm) deepest = std::max(deepest, mm);
    film_mm = deepest;
  }
  if (film_mm) {
    if (*film_mm > 0) {
      w->set_road_surface(v1::ROAD_SURFACE_WET);
      double m = *film_mm / 1000.0;
      if (m > 0.01) {
        ++summary.notes["water film deeper than 10 mm (the protocol's limit): taken as 10 mm"];
        m = 0.01;
      }
      w->set_water_film_depth_m(m);
    } else {
      w->set_road_surface(v1::ROAD_SURFACE_DRY);
      w->set_water_film_depth_m(0);
    }
  } else if (w->precipitation() == v1::PRECIPITATION_RAIN && w->precipitation_rate_mm_per_h() > 0) {
    w->set_road_surface(v1::ROAD_SURFACE_WET);
  }
}

class OsiImporter {
 public:
  OsiImporter(const ImportOptions& options, OsiMessageType type, ImportSummary& summary)
      : options_(options), type_(type), summary_(summary) {}

  // One message's bytes (index n, at offset in the file) into a state; returns its time.
  Result<double> take(const std::string& bytes, uint64_t n, uint64_t offset, v1::FrameState& s) {
    const osi3::GroundTruth* gt = nullptr;
    std::optional<uint64_t> sv_host;
    const osi3::InterfaceVersion* version = nullptr;
    const osi3::Timestamp* stamp = nullptr;
    if (type_ == OsiMessageType::kSensorView) {
      if (!sv_.ParseFromString(bytes)) return bad(n, offset, "does not parse as an osi3.SensorView");
      gt = &sv_.global_ground_truth();
      if (sv_.has_host_vehicle_id()) sv_host = sv_.host_vehicle_id().value();
      if (sv_.has_version()) version = &sv_.version();
      if (sv_.has_timestamp()) stamp = &sv_.timestamp();
    } else {
      if (!gt_.ParseFromString(bytes)) return bad(n, offset, "does not parse as an osi3.GroundTruth");
      gt = &gt_;
    }
    if (!version && gt->has_version()) version = &gt->version();
    if (!stamp && gt->has_timestamp()) stamp = &gt->timestamp();

    if (version) {
      if (version->version_major() != 3) {
        return bad(n, offset, fmt::format("is OSI {}; roadlux imports OSI 3.x", version_text(*version)));
      }
      if (!carry_.have_version) {
        carry_.have_version = true;
        carry_.version = *version;
        if (version->version_minor() > 8) {
          ++summary_.notes[fmt::format("OSI {} is newer than the 3.8 definitions used: fields added since are ignored",
                                       version_text(*version))];
        }
      }
    } else if (!carry_.have_version && n == 0) {
      ++summary_.notes["no InterfaceVersion in the first message: taken as OSI 3.x"];
    }
    if (!stamp) return bad(n, offset, "has no timestamp");
    if (stamp->nanos() >= 1000000000u) return bad(n, offset, fmt::format("has timestamp nanos {} (at most 999999999)", stamp->nanos()));
    const double t = static_cast<double>(stamp->seconds()) + 1e-9 * stamp->nanos();
    if (t < carry_.previous_time_s) {
      return bad(n, offset, fmt::format("goes back in time ({} s after {} s)", t, carry_.previous_time_s));
    }
    carry_.previous_time_s = t;

    if (sv_host) carry_.host_id = sv_host;
    else if (gt->has_host_vehicle_id()) carry_.host_id = gt->host_vehicle_id().value();
    if (!carry_.host_id) return bad(n, offset, "names no host vehicle (host_vehicle_id), nor did any message before it");

    if (gt->lane_size() > 0) {
      carry_.lane_water_mm.clear();
      carry_.host_lane.reset();
      for (const auto& lane : gt->lane()) {
        const auto& c = lane.classification();
        if (c.is_host_vehicle_lane()) carry_.host_lane = lane.id().value();
        if (c.has_road_condition() && c.road_condition().has_surface_water_film()) {
          const double mm = c.road_condition().surface_water_film();
          if (std::isfinite(mm) && mm >= 0) carry_.lane_water_mm[lane.id().value()] = mm;
        }
      }
    }

    s = options_.base;
    s.clear_traffic();
    const osi3::MovingObject* host = nullptr;
    if (gt->moving_object_size() > pr::kMaxTrafficVehicles + 1 + kMaxOtherObjects) {
      return bad(n, offset, fmt::format("holds {} moving objects (at most {} vehicles are rendered)", gt->moving_object_size(),
                                        pr::kMaxTrafficVehicles));
    }
    for (const auto& o : gt->moving_object()) {
      if (o.id().value() == *carry_.host_id) {
        host = &o;
        continue;
      }
      if (o.type() != osi3::MovingObject::TYPE_VEHICLE) {
        ++summary_.notes["moving objects that are not vehicles (pedestrians, animals, ...) left out"];
        continue;
      }
      if (o.id().value() > std::numeric_limits<uint32_t>::max()) {
        return bad(n, offset, fmt::format("has vehicle id {} (roadlux ids are 32-bit)", o.id().value()));
      }
      if (s.traffic_size() >= pr::kMaxTrafficVehicles) {
        return bad(n, offset, fmt::format("holds more than {} vehicles", pr::kMaxTrafficVehicles));
      }
      auto ref = reference_point(o, summary_, "traffic");
      if (!ref) return bad(n, offset, ref.message());
      auto* v = s.add_traffic();
      v->set_id(static_cast<uint32_t>(o.id().value()));
      set_pose_from(o, *ref, options_, v->mutable_pose());
      const auto& ls = o.vehicle_classification().light_state();
      v->set_lamps_on(light_on(ls.head_light()) || light_on(ls.high_beam()));
    }
    if (!host) return bad(n, offset, fmt::format("has no moving object with the host vehicle's id {}", *carry_.host_id));
    for (const auto& lane_id : host->assigned_lane_id()) {
      if (carry_.lane_water_mm.count(lane_id.value())) carry_.host_lane = lane_id.value();
    }
    auto ref = reference_point(*host, summary_, "host vehicle");
    if (!ref) return bad(n, offset, ref.message());
    set_pose_from(*host, *ref, options_, s.mutable_ego_pose());

    // The host's lamps, when the trace says: units 0 and 1 (the lamp set's left and right).
    const auto& ls = host->vehicle_classification().light_state();
    if (ls.has_head_light() || ls.has_high_beam()) {
      const bool high = light_on(ls.high_beam());
      const bool on = high || light_on(ls.head_light());
      s.clear_headlamps();
      for (uint32_t unit = 0; unit < 2; ++unit) {
        auto* h = s.add_headlamps();
        h->set_id(unit);
        h->set_on(on);
        h->set_beam(high ? v1::BEAM_HIGH : v1::BEAM_LOW);
      }
    }
    if (gt->has_environmental_conditions()) apply_environment(gt->environmental_conditions(), carry_, s, summary_);

    pr::ValidationContext ctx;
    ctx.known_lamp_ids.clear();
    for (uint32_t i = 0; i < static_cast<uint32_t>(pr::kMaxHeadlampUnits); ++i) ctx.known_lamp_ids.insert(i);
    auto problems = pr::validate_state(s, ctx);
    if (!problems.empty()) return bad(n, offset, "gives a state roadlux refuses: " + pr::format_problems(problems));

    if (summary_.states == 0) summary_.first_time_s = t;
    summary_.last_time_s = t;
    ++summary_.states;
    return t;
  }

  std::string source_name() const {
    const char* kind = type_ == OsiMessageType::kSensorView ? "SensorView" : "GroundTruth";
    return carry_.have_version ? fmt::format("OSI {} {}", version_text(carry_.version), kind) : fmt::format("OSI 3.x {}", kind);
  }

 private:
  static constexpr int kMaxOtherObjects = 4096;  // pedestrians and animals beside the vehicles

  static Error bad(uint64_t n, uint64_t offset, const std::string& why) {
    return make_error(fmt::format("message {} at offset {} {}", n, offset, why));
  }

  const ImportOptions& options_;
  OsiMessageType type_;
  ImportSummary& summary_;
  Carry carry_;
  osi3::SensorView sv_;  // reused: parsing into the same message keeps its allocations
  osi3::GroundTruth gt_;
};

}  // namespace

double osi_azimuth_to_roadlux(double osi_azimuth_rad) {
  constexpr double two_pi = 2.0 * std::numbers::pi;
  double a = std::fmod(-osi_azimuth_rad, two_pi);
  if (a < 0) a += two_pi;
  if (a >= two_pi) a = 0;  // -0 and rounding at the top end
  return a;
}

std::optional<double> osi_fog_visibility_m(int fog) {
  // The geometric mean of each class's bounds (OSI: osi_environment.proto, after Shepard 1996);
  // the open-ended dense class [0, 50) m its middle.
  switch (fog) {
    case osi3::EnvironmentalConditions::FOG_GOOD_VISIBILITY: return std::sqrt(10000.0 * 40000.0);
    case osi3::EnvironmentalConditions::FOG_MODERATE_VISIBILITY: return std::sqrt(4000.0 * 10000.0);
    case osi3::EnvironmentalConditions::FOG_POOR_VISIBILITY: return std::sqrt(2000.0 * 4000.0);
    case osi3::EnvironmentalConditions::FOG_MIST: return std::sqrt(1000.0 * 2000.0);
    case osi3::EnvironmentalConditions::FOG_LIGHT: return std::sqrt(200.0 * 1000.0);
    case osi3::EnvironmentalConditions::FOG_THICK: return std::sqrt(50.0 * 200.0);
    case osi3::EnvironmentalConditions::FOG_DENSE: return 25.0;
    default: return std::nullopt;  // excellent (>= 40 km: no fog pass), unknown, other
  }
}

std::optional<double> osi_precipitation_mm_per_h(int p) {
  // Geometric means of the classes of Paulat et al. 2008 that OSI uses; extreme (>= 149 mm/h)
  // its lower bound.
  switch (p) {
    case osi3::EnvironmentalConditions::PRECIPITATION_VERY_LIGHT: return std::sqrt(0.1 * 0.5);
    case osi3::EnvironmentalConditions::PRECIPITATION_LIGHT: return std::sqrt(0.5 * 1.9);
    case osi3::EnvironmentalConditions::PRECIPITATION_MODERATE: return std::sqrt(1.9 * 8.1);
    case osi3::EnvironmentalConditions::PRECIPITATION_HEAVY: return std::sqrt(8.1 * 34.0);
    case osi3::EnvironmentalConditions::PRECIPITATION_VERY_HEAVY: return std::sqrt(34.0 * 149.0);
    case osi3::EnvironmentalConditions::PRECIPITATION_EXTREME: return 149.0;
    default: return std::nullopt;  // none, unknown, other
  }
}

Result<OsiMessageType> osi_type_from_name(const std::string& path) {
  // OSI's trace naming: <timestamp>_<type>_<osi version>_<protobuf version>_<frames>_<name>.osi
  const size_t slash = path.find_last_of('/');
  const std::string name = path.substr(slash == std::string::npos ? 0 : slash + 1);
  static const std::array<std::pair<const char*, const char*>, 8> kOthers{{{"svc", "SensorViewConfiguration"},
                                                                           {"hvd", "HostVehicleData"},
                                                                           {"sd", "SensorData"},
                                                                           {"tc", "TrafficCommand"},
                                                                           {"tcu", "TrafficCommandUpdate"},
                                                                           {"tu", "TrafficUpdate"},
                                                                           {"mr", "MotionRequest"},
                                                                           {"su", "StreamingUpdate"}}};
  std::vector<std::string> parts;
  size_t start = 0;
  for (size_t i = 0; i <= name.size(); ++i) {
    if (i == name.size() || name[i] == '_' || name[i] == '.') {
      parts.push_back(name.substr(start, i - start));
      start = i + 1;
    }
  }
  for (const auto& p : parts) {
    if (p == "sv") return OsiMessageType::kSensorView;
    if (p == "gt") return OsiMessageType::kGroundTruth;
    for (const auto& [abbrev, type] : kOthers) {
      if (p == abbrev) {
        return make_error(fmt::format("{}: the name says it holds {} messages (_{}_); roadlux imports SensorView (_sv_) or "
                                      "GroundTruth (_gt_) traces",
                                      path, type, abbrev));
      }
    }
  }
  return make_error(fmt::format("{}: cannot tell SensorView from GroundTruth: OSI trace names carry the type "
                                "(..._sv_... or ..._gt_...); pass --osi-type sv or gt",
                                path));
}

Result<ImportSummary> import_osi_trace(const std::string& path, const ImportOptions& options, const StateSink& sink) {
  const auto ends_with = [&](const char* suffix) {
    const std::string s(suffix);
    return path.size() >= s.size() && path.compare(path.size() - s.size(), s.size(), s) == 0;
  };
  if (ends_with(".mcap")) {
    return make_error(path + ": an MCAP (multi-channel) trace; roadlux reads single-channel .osi traces: convert it with "
                             "osi-python's osi3trace");
  }
  if (ends_with(".xz") || ends_with(".lzma")) return make_error(path + ": a compressed trace; decompress it first (xz -dk)");
  if (ends_with(".txth")) return make_error(path + ": a text (.txth) trace; roadlux reads the binary .osi format");

  OsiMessageType type = options.osi_type;
  if (type == OsiMessageType::kUnknown) {
    auto t = osi_type_from_name(path);
    if (!t) return t.error();
    type = *t;
  }
  auto size = support::regular_file_size(path, "OSI trace");
  if (!size) return size.error();
  auto opened = support::open_regular_file(path, "OSI trace");
  if (!opened) return opened.error();
  std::unique_ptr<std::FILE, FileCloser> file(*opened);

  ImportSummary summary;
  OsiImporter importer(options, type, summary);
  uint64_t offset = 0;
  std::string bytes;
  v1::FrameState state;
  const auto torn = [&](std::string why) {
    summary.truncated = true;
    summary.fault_offset = offset;
    summary.fault = std::move(why);
  };
  while (offset < *size) {
    const uint64_t left = *size - offset;
    if (left < 4) {
      torn(fmt::format("{} bytes where a 4-byte length should be (a torn tail)", left));
      break;
    }
    unsigned char len_bytes[4];
    if (std::fread(len_bytes, 1, 4, file.get()) != 4) return make_error(fmt::format("{}: read error at offset {}", path, offset));
    const uint32_t len = uint32_t(len_bytes[0]) | uint32_t(len_bytes[1]) << 8 | uint32_t(len_bytes[2]) << 16 |
                         uint32_t(len_bytes[3]) << 24;
    if (len > kMaxOsiMessageBytes) {
      if (summary.messages == 0) {
        return make_error(fmt::format("{}: not an OSI trace: its first length field says {} bytes (at most {}); is it a "
                                      "single-channel binary .osi trace?",
                                      path, len, kMaxOsiMessageBytes));
      }
      torn(fmt::format("message {} says it has {} bytes (at most {})", summary.messages, len, kMaxOsiMessageBytes));
      break;
    }
    if (len > left - 4) {
      torn(fmt::format("message {} says it has {} bytes; {} are left (a torn tail)", summary.messages, len, left - 4));
      break;
    }
    bytes.resize(len);
    if (len > 0 && std::fread(bytes.data(), 1, len, file.get()) != len) {
      return make_error(fmt::format("{}: read error at offset {}", path, offset + 4));
    }
    auto t = importer.take(bytes, summary.messages, offset, state);
    if (!t) {
      if (summary.messages == 0) return make_error(fmt::format("{}: {}", path, t.message()));
      torn(t.message());
      break;
    }
    if (auto w = sink(*t, state); !w) return w.error();
    ++summary.messages;
    offset += 4 + uint64_t(len);
  }
  if (summary.messages == 0 && !summary.truncated) return make_error(path + ": an empty trace (no messages)");
  summary.source = importer.source_name();
  return summary;
}

}  // namespace roadlux::scenarios
