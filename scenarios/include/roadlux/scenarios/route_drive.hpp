#pragma once
// A drive along a route: frame states at a fixed time step, the vehicle following a lane.

#include <functional>
#include <vector>

#include "roadlux/v1/state.pb.h"

namespace roadlux::scenarios {

struct RoutePoint {
  double x_m = 0, y_m = 0, z_m = 0;  // world (ENU)
  double heading_rad = 0;            // direction of travel, counter-clockwise from east
};

// The route as a function of arc length (the caller's road model), and its length.
struct Route {
  std::function<RoutePoint(double s_m)> at;
  double length_m = 0;
};

struct DriveProfile {
  double speed_mps = 25.0;
  double lateral_offset_m = -1.75;  // from the centreline, positive left: -1.75 = right lane
  double start_s_m = 0.0;
  double dt_s = 1.0;                // time between states
  int count = 10;
};

struct TimedState {
  double sim_time_s;
  v1::FrameState state;
};

// States with ego_pose filled in (position and yaw from the route, pitch and roll zero);
// the caller adds sun, weather and lamps. Stops at the end of the route.
std::vector<TimedState> drive(const Route& route, const DriveProfile& profile);

}  // namespace roadlux::scenarios
