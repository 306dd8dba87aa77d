#pragma once
// Validation of received messages before use. Lists every problem, not just the first.

#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "roadlux/v1/envelope.pb.h"

namespace roadlux::protocol {

struct Problem {
  std::string field;    // dotted path, e.g. "state.ego_pose.orientation"
  std::string message;  // what is wrong and what was expected
};

// Bounds on one state, checked before any element is looked at, so that validation costs at
// most a few milliseconds (a 1 MiB state can hold 260 000 empty vehicles).
inline constexpr int kMaxTrafficVehicles = 4096;  // the renderer draws the nearest 1024
inline constexpr int kMaxHeadlampUnits = 64;      // a lamp set holds at most 64 lamps

struct ValidationContext {
  std::set<uint32_t> known_lamp_ids{0, 1};  // ids of the loaded lamp set
  // The scene's alternative ego sets (FrameState.ego_lamp_set) and the unit ids of each.
  std::map<std::string, std::set<uint32_t>> ego_lamp_sets;
  double max_abs_position_m = 1.0e7;        // beyond this float rendering breaks down anyway
  double quaternion_tolerance = 1.0e-3;     // | |q| - 1 | allowed
};

std::vector<Problem> validate_state(const v1::FrameState& state, const ValidationContext& ctx,
                                    const std::string& prefix = "state");
std::vector<Problem> validate_request(const v1::ControlRequest& request, const ValidationContext& ctx,
                                      const std::string& prefix = "request");
// Envelope-level checks (version, finite sim time) plus those of its body.
std::vector<Problem> validate_envelope(const v1::Envelope& envelope, const ValidationContext& ctx);

// "field: message; field: message" for logs and replies: the first kMaxProblemsShown, then
// "and N more problems" (a crafted state with 180 000 bad vehicles made an 18 MB reply).
inline constexpr size_t kMaxProblemsShown = 20;
std::string format_problems(const std::vector<Problem>& problems);

}  // namespace roadlux::protocol
