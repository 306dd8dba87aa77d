#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "roadlux/protocol/pose.hpp"
#include "roadlux/scenarios/route_drive.hpp"

using namespace roadlux::scenarios;

TEST(RouteDriveTest, FollowsTheRightLaneAtConstantSpeed) {
  Route north;
  north.length_m = 100;
  north.at = [](double s) { return RoutePoint{0.0, s, 0.0, std::numbers::pi / 2}; };
  DriveProfile p;
  p.speed_mps = 10;
  p.dt_s = 1;
  p.count = 50;
  p.lateral_offset_m = -1.75;
  const auto states = drive(north, p);
  ASSERT_EQ(states.size(), 11u);  // 0..100 m, then the route ends
  for (size_t i = 0; i < states.size(); ++i) {
    const auto& pos = states[i].state.ego_pose().position();
    EXPECT_NEAR(pos.y(), 10.0 * i, 1e-9);
    EXPECT_NEAR(pos.x(), 1.75, 1e-9);  // heading north, right is east
    const auto ypr = roadlux::protocol::ypr_from_quat(roadlux::protocol::to_glm(states[i].state.ego_pose().orientation()));
    EXPECT_NEAR(ypr.yaw_rad, std::numbers::pi / 2, 1e-12);
  }
}
