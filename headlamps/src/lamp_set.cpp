#include "roadlux/support/read_file.hpp"
#include "roadlux/headlamps/lamp_set.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <sstream>

#include <fmt/format.h>
#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>

#include "roadlux/headlamps/photometry_io.hpp"
#include "roadlux/headlamps/point_source.hpp"

namespace roadlux::headlamps {
namespace {
constexpr double kDeg = std::numbers::pi / 180.0;
struct Failure {
  std::string message;
};
}  // namespace

const char* role_name(BeamRole r) {
  switch (r) {
    case BeamRole::kLow: return "low";
    case BeamRole::kHigh: return "high";
    case BeamRole::kFog: return "fog";
  }
  return "?";
}

glm::dmat3 MountedLamp::vehicle_from_lamp(double levelling_pitch_deg) const {
  // z-y' rotations as the vehicle's own (see protocol/pose.hpp): yaw about z, then pitch about
  // the turned y (positive = photometric axis down).
  const double y = yaw_deg * kDeg, p = (pitch_deg + levelling_pitch_deg) * kDeg;
  const glm::dmat3 rz(std::cos(y), std::sin(y), 0, -std::sin(y), std::cos(y), 0, 0, 0, 1);
  const glm::dmat3 ry(std::cos(p), 0, -std::sin(p), 0, 1, 0, std::sin(p), 0, std::cos(p));
  return rz * ry;
}

double LampSet::intensity_towards(const MountedLamp& lamp, const glm::dvec3& point) const {
  const glm::dvec3 d_vehicle = point - lamp.position_m;
  const glm::dvec3 d_lamp = glm::transpose(lamp.vehicle_from_lamp(levelling_pitch_deg)) * d_vehicle;
  return lamp.photometry->intensity(d_lamp) * lamp.dimming;
}

double surface_illuminance_from(const LampSet& set, const MountedLamp& lamp, const glm::dvec3& point, const glm::dvec3& normal) {
  return surface_illuminance_lx(set.intensity_towards(lamp, point), lamp.position_m, point, normal);
}

double LampSet::illuminance_lx(BeamRole role, const glm::dvec3& point, const glm::dvec3& normal) const {
  return illuminance_lx_if([role](const MountedLamp& l) { return l.role == role; }, point, normal);
}

Result<LampSet> load_lamp_set(const std::string& path) {
  try {
    auto text = support::read_regular_file(path, 1u << 20, "lamp set file");  // a set is a few KB
    if (!text) throw Failure{text.message()};
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(*text);
    } catch (const nlohmann::json::exception& e) {  // parse_error, and out_of_range for numbers like 1e999
      throw Failure{fmt::format("{}: not valid JSON: {}", path, e.what())};
    }
    auto fail = [&](const std::string& key, const std::string& what) -> Failure {
      return Failure{fmt::format("{}: {}: {}", path, key, what)};
    };
    auto number = [&](const nlohmann::json& o, const std::string& key, const std::string& full, double def, double lo,
                      double hi) {
      if (!o.contains(key)) return def;
      if (!o[key].is_number()) throw fail(full, fmt::format("expected a number, got {}", o[key].dump()));
      const double v = o[key].get<double>();
      if (v < lo || v > hi) throw fail(full, fmt::format("expected a number in [{}, {}], got {}", lo, hi, v));
      return v;
    };
    if (!j.is_object()) throw Failure{path + ": expected a JSON object"};
    for (const auto& [k, v] : j.items())
      if (k != "name" && k != "lamps" && k != "levelling_pitch_deg" && k != "road")
        throw fail(k, "unknown key (expected name, lamps, levelling_pitch_deg, road)");
    LampSet set;
    set.source = path;
    set.name = j.value("name", std::filesystem::path(path).stem().string());
    set.levelling_pitch_deg = number(j, "levelling_pitch_deg", "levelling_pitch_deg", 0.0, -10.0, 10.0);
    if (j.contains("road")) {
      const auto& r = j["road"];
      set.road.lane_width_m = number(r, "lane_width_m", "road.lane_width_m", 3.5, 2.0, 6.0);
      set.road.lanes = static_cast<int>(number(r, "lanes", "road.lanes", 2, 1, 8));
    }
    if (!j.contains("lamps") || !j["lamps"].is_array() || j["lamps"].empty())
      throw fail("lamps", "is required: a non-empty list of lamps");
    // Every frame looks the state's units up among the lamps: their number is bounded.
    if (j["lamps"].size() > kMaxLampsPerSet)
      throw fail("lamps", fmt::format("{} lamps; a set holds at most {}", j["lamps"].size(), kMaxLampsPerSet));
    const std::filesystem::path dir = std::filesystem::path(path).parent_path();
    std::map<std::string, std::shared_ptr<const Photometry>> cache;
    for (size_t i = 0; i < j["lamps"].size(); ++i) {
      const auto& o = j["lamps"][i];
      const std::string key = fmt::format("lamps[{}]", i);
      if (!o.is_object()) throw fail(key, "expected an object");
      for (const auto& [k, v] : o.items())
        if (k != "id" && k != "name" && k != "beam" && k != "file" && k != "position_m" && k != "yaw_deg" &&
            k != "pitch_deg" && k != "dimming" && k != "unit")
          throw fail(key + "." + k, "unknown key (expected id, name, beam, file, position_m, yaw_deg, pitch_deg, dimming, unit)");
      MountedLamp lamp;
      lamp.id = static_cast<int>(number(o, "id", key + ".id", static_cast<double>(i), 0, 1000));
      lamp.name = o.value("name", fmt::format("lamp {}", lamp.id));
      const std::string beam = o.value("beam", "low");
      if (beam == "low") lamp.role = BeamRole::kLow;
      else if (beam == "high") lamp.role = BeamRole::kHigh;
      else if (beam == "fog") lamp.role = BeamRole::kFog;
      else throw fail(key + ".beam", fmt::format("expected \"low\", \"high\" or \"fog\", got \"{}\"", beam));
      if (!o.contains("file") || !o["file"].is_string()) throw fail(key + ".file", "is required (an .ies or .ldt file)");
      lamp.file = o["file"].get<std::string>();
      if (!o.contains("position_m") || !o["position_m"].is_array() || o["position_m"].size() != 3)
        throw fail(key + ".position_m", "is required: [x, y, z] in the vehicle frame, metres");
      for (int c = 0; c < 3; ++c) {
        if (!o["position_m"][c].is_number()) throw fail(fmt::format("{}.position_m[{}]", key, c), "expected a number");
        lamp.position_m[c] = o["position_m"][c].get<double>();
      }
      lamp.yaw_deg = number(o, "yaw_deg", key + ".yaw_deg", 0.0, -90.0, 90.0);
      lamp.pitch_deg = number(o, "pitch_deg", key + ".pitch_deg", 0.0, -30.0, 30.0);
      lamp.dimming = number(o, "dimming", key + ".dimming", 1.0, 0.0, 1.0);
      const double unit = number(o, "unit", key + ".unit", lamp.position_m.y >= 0 ? 0.0 : 1.0, 0.0, 63.0);
      if (unit != std::floor(unit)) throw fail(key + ".unit", fmt::format("expected a whole number, got {}", unit));
      lamp.unit = static_cast<int>(unit);
      const std::string full = (dir / lamp.file).string();
      auto& cached = cache[full];
      if (!cached) {
        auto ph = load_photometry(full);
        if (!ph) throw Failure{fmt::format("{}: {}.file: {}", path, key, ph.message())};
        cached = std::make_shared<const Photometry>(std::move(*ph));
      }
      lamp.photometry = cached;
      set.lamps.push_back(std::move(lamp));
    }
    return set;
  } catch (const Failure& f) {
    return make_error(f.message);
  } catch (const nlohmann::json::exception& e) {  // no JSON error may cross the module
    return make_error(fmt::format("{}: {}", path, e.what()));
  }
}

}  // namespace roadlux::headlamps
