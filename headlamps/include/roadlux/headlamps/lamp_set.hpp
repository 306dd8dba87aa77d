#pragma once
// Lamps on a vehicle: each lamp's photometry, mounting position and aim in the vehicle frame
// (ISO 8855: x forward, y left, z up; metres), a levelling pitch for the whole set, dimming.

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>

#include "roadlux/headlamps/photometry.hpp"
#include "roadlux/support/error.hpp"

namespace roadlux::headlamps {

enum class BeamRole { kLow, kHigh, kFog };
const char* role_name(BeamRole r);

struct MountedLamp {
  int id = 0;
  std::string name;
  BeamRole role = BeamRole::kLow;
  std::string file;                          // as given, relative to the lamp set file
  std::shared_ptr<const Photometry> photometry;
  glm::dvec3 position_m{3.7, 0.65, 0.65};   // vehicle frame
  double yaw_deg = 0;                        // aim, positive = towards the left
  double pitch_deg = 0;                      // aim, positive = down
  double dimming = 1.0;                      // [0, 1]
  // The headlamp unit the lamp belongs to, as a frame state names it (Headlamp.id): by default
  // 0 for a lamp on the left (y >= 0), 1 on the right; the set's "unit" key overrides it.
  int unit = 0;

  // vehicleFromLamp rotation with the set's levelling pitch added (positive = down).
  glm::dmat3 vehicle_from_lamp(double levelling_pitch_deg) const;
};

struct RoadLayout {
  double lane_width_m = 3.5;
  int lanes = 2;  // the vehicle drives in the rightmost, centred on y = 0 (right-hand traffic)
  double right_edge_y() const { return -0.5 * lane_width_m; }
  double left_edge_y() const { return (lanes - 0.5) * lane_width_m; }
  double oncoming_lane_y() const { return lanes >= 2 ? lane_width_m : 0.0; }
};

struct LampSet {
  std::string name;
  std::string source;
  std::vector<MountedLamp> lamps;
  double levelling_pitch_deg = 0;  // positive = beams down
  RoadLayout road;

  // Intensity, cd, of one lamp towards a point in the vehicle frame (dimming applied).
  double intensity_towards(const MountedLamp& lamp, const glm::dvec3& point_vehicle) const;
  // Illuminance, lx, at a point of a surface with unit normal, from every lamp of a role.
  double illuminance_lx(BeamRole role, const glm::dvec3& point, const glm::dvec3& normal) const;
  // The same from the lamps `use` selects (tests: one lamp alone).
  template <class Pred>
  double illuminance_lx_if(Pred use, const glm::dvec3& point, const glm::dvec3& normal) const;
};

double surface_illuminance_from(const LampSet& set, const MountedLamp& lamp, const glm::dvec3& point, const glm::dvec3& normal);

template <class Pred>
double LampSet::illuminance_lx_if(Pred use, const glm::dvec3& point, const glm::dvec3& normal) const {
  double e = 0;
  for (const auto& lamp : lamps)
    if (use(lamp)) e += surface_illuminance_from(*this, lamp, point, normal);
  return e;
}

// Lamps a set may hold (a vehicle has a dozen at most).
inline constexpr size_t kMaxLampsPerSet = 64;

// Errors name the file and the key: "lampset.json: lamps[1].position_m: expected 3 numbers".
Result<LampSet> load_lamp_set(const std::string& path);

}  // namespace roadlux::headlamps
