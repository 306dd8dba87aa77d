#include <gtest/gtest.h>

#include <numbers>

#include <glm/gtc/quaternion.hpp>

#include "roadlux/protocol/pose.hpp"

namespace pr = roadlux::protocol;
constexpr double kPi = std::numbers::pi;

namespace {
void expect_near(const glm::dvec3& a, const glm::dvec3& b, double tol = 1e-12) {
  EXPECT_NEAR(a.x, b.x, tol);
  EXPECT_NEAR(a.y, b.y, tol);
  EXPECT_NEAR(a.z, b.z, tol);
}
}  // namespace

TEST(PoseTest, YawNinetyPointsTheVehicleNorth) {
  const glm::dquat q = pr::quat_from_ypr({kPi / 2, 0, 0});
  expect_near(q * glm::dvec3(1, 0, 0), {0, 1, 0});   // forward -> north
  expect_near(q * glm::dvec3(0, 1, 0), {-1, 0, 0});  // left -> west
}

TEST(PoseTest, PositivePitchIsNoseDownAndPositiveRollIsRightSideDown) {
  const glm::dvec3 fwd = pr::quat_from_ypr({0, 0.1, 0}) * glm::dvec3(1, 0, 0);
  EXPECT_LT(fwd.z, 0.0);
  const glm::dvec3 left = pr::quat_from_ypr({0, 0, 0.1}) * glm::dvec3(0, 1, 0);
  EXPECT_GT(left.z, 0.0);  // left side up = right side down
}

TEST(PoseTest, YprRoundTripsAwayFromGimbalLock) {
  for (double y : {-3.0, -1.0, 0.0, 0.7, 3.1})
    for (double p : {-1.2, 0.0, 0.4})
      for (double r : {-0.5, 0.0, 0.9}) {
        const auto back = pr::ypr_from_quat(pr::quat_from_ypr({y, p, r}));
        EXPECT_NEAR(back.yaw_rad, y, 1e-9);
        EXPECT_NEAR(back.pitch_rad, p, 1e-9);
        EXPECT_NEAR(back.roll_rad, r, 1e-9);
      }
}

TEST(PoseTest, MatrixFromPoseIsParentFromChild) {
  roadlux::v1::Pose pose;
  pr::set_pose({10, 20, 1}, {kPi / 2, 0, 0}, &pose);
  const glm::dmat4 m = pr::matrix_from_pose(pose);
  // A point 2 m ahead of the vehicle lies 2 m north of it.
  expect_near(glm::dvec3(m * glm::dvec4(2, 0, 0, 1)), {10, 22, 1});
  // Composition reads right to left: worldFromEye = worldFromVehicle * vehicleFromEye.
  glm::dmat4 vehicle_from_eye(1.0);
  vehicle_from_eye[3] = {1.5, 0.4, 1.2, 1.0};
  expect_near(glm::dvec3((m * vehicle_from_eye)[3]), {10 - 0.4, 20 + 1.5, 2.2});
}

TEST(PoseTest, MissingOrientationIsIdentity) {
  roadlux::v1::Pose pose;
  pose.mutable_position()->set_x(3);
  const glm::dmat4 m = pr::matrix_from_pose(pose);
  expect_near(glm::dvec3(m * glm::dvec4(1, 0, 0, 1)), {4, 0, 0});
}
