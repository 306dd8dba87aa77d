#include "roadlux/scenarios/route_drive.hpp"

#include <cmath>

#include "roadlux/protocol/pose.hpp"

namespace roadlux::scenarios {

std::vector<TimedState> drive(const Route& route, const DriveProfile& p) {
  std::vector<TimedState> out;
  for (int i = 0; i < p.count; ++i) {
    const double t = i * p.dt_s;
    const double s = p.start_s_m + p.speed_mps * t;
    if (s > route.length_m) break;
    const RoutePoint c = route.at(s);
    // Offset to the left of the heading is along (-sin h, cos h).
    const double x = c.x_m - std::sin(c.heading_rad) * p.lateral_offset_m;
    const double y = c.y_m + std::cos(c.heading_rad) * p.lateral_offset_m;
    TimedState ts;
    ts.sim_time_s = t;
    protocol::set_pose({x, y, c.z_m}, {c.heading_rad, 0.0, 0.0}, ts.state.mutable_ego_pose());
    out.push_back(std::move(ts));
  }
  return out;
}

}  // namespace roadlux::scenarios
