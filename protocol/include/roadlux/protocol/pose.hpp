#pragma once
// Frame conventions shared by the sender and the server.
//
// world: ENU (x east, y north, z up). vehicle: ISO 8855 (x forward, y left, z up).
// An orientation worldFromVehicle is built from yaw, pitch, roll as intrinsic rotations
// z-y'-x'' (ISO 8855 / Tait-Bryan):
//   yaw   about the world z axis, counter-clockwise seen from above, 0 = vehicle x towards east,
//         +90 deg = towards north;
//   pitch about the vehicle y axis (left), positive = nose down (right-handed about y-left);
//   roll  about the vehicle x axis, positive = right side down (left side up).

#include <glm/gtc/quaternion.hpp>
#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

#include "roadlux/v1/types.pb.h"

namespace roadlux::protocol {

struct YawPitchRoll {
  double yaw_rad = 0, pitch_rad = 0, roll_rad = 0;
};

glm::dquat quat_from_ypr(const YawPitchRoll& ypr);
YawPitchRoll ypr_from_quat(const glm::dquat& q);

glm::dvec3 to_glm(const v1::Vec3& v);
glm::dquat to_glm(const v1::Quaternion& q);
void to_proto(const glm::dvec3& v, v1::Vec3* out);
void to_proto(const glm::dquat& q, v1::Quaternion* out);

// The 4x4 rigid transform parentFromChild of a pose (column vectors, p_parent = M * p_child).
glm::dmat4 matrix_from_pose(const v1::Pose& pose);
void set_pose(const glm::dvec3& position_m, const YawPitchRoll& ypr, v1::Pose* out);

double deg_to_rad(double deg);
double rad_to_deg(double rad);

}  // namespace roadlux::protocol
