#pragma once
// Scripted drives (`roadlux scenario drive SPEC.json -o D.rlxr`): the ego along a scene's road
// at a steady speed, oncoming traffic, weather with an optional fog bank, and events that switch
// beam and lamp set at given times. The shipped scenarios (scenarios/drives/) are made this way;
// docs/formats.md#drive-json states the file.

#include <optional>
#include <string>
#include <vector>

#include "roadlux/scenarios/road_scene.hpp"
#include "roadlux/scenarios/route_drive.hpp"
#include "roadlux/support/error.hpp"
#include "roadlux/v1/state.pb.h"

namespace roadlux::scenarios {

struct DriveOncoming {
  double start_s_m = 0;   // where it is at t = 0 (arc length along the road)
  double speed_mps = 20;  // towards the ego, in the lane left of it
  bool lamps_on = true;
};

struct DriveEvent {
  double t_s = 0;
  std::optional<std::string> lamp_set;  // FrameState.ego_lamp_set from here on
  std::optional<std::string> beam;      // "low", "high" or "off"
};

struct FogBank {
  double from_s_m = 0, to_s_m = 0;  // where the ego meets the fog at its densest (arc length)
  double visibility_m = 100;
  double ramp_m = 50;               // log-linear from 2000 m to visibility_m over this length each side
};

struct DriveSpec {
  std::string name, source, scene_path;
  SceneDescription scene;
  double duration_s = 30, rate_hz = 20, speed_mps = 22, start_s_m = 0;
  v1::FrameState base;  // sun, weather, headlamps of every state (before events and the fog bank)
  std::vector<DriveOncoming> oncoming;
  std::vector<DriveEvent> events;  // in time order
  std::optional<FogBank> fog_bank;
};

inline constexpr double kMaxDriveStates = 1e6;  // duration x rate

// Errors name the file and the key.
Result<DriveSpec> load_drive_spec(const std::string& path);
// The states, in time order (the ego stops at the end of the road).
std::vector<TimedState> make_drive(const DriveSpec& spec);
// The fog bank's visibility where the ego is; nullopt outside it (clear air, or the base's).
std::optional<double> fog_bank_visibility(const FogBank& bank, double s_m);

}  // namespace roadlux::scenarios
