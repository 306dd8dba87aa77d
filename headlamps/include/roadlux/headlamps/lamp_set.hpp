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
};

// Errors name the file and the key: "lampset.json: lamps[1].position_m: expected 3 numbers".
Result<LampSet> load_lamp_set(const std::string& path);

}  // namespace roadlux::headlamps
