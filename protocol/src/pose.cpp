#include "roadlux/protocol/pose.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <glm/gtc/matrix_transform.hpp>

namespace roadlux::protocol {

double deg_to_rad(double deg) { return deg * std::numbers::pi / 180.0; }
double rad_to_deg(double rad) { return rad * 180.0 / std::numbers::pi; }

glm::dquat quat_from_ypr(const YawPitchRoll& ypr) {
  // Intrinsic z-y'-x'': q = qz(yaw) * qy(pitch) * qx(roll).
  const glm::dquat qz = glm::angleAxis(ypr.yaw_rad, glm::dvec3(0, 0, 1));
  const glm::dquat qy = glm::angleAxis(ypr.pitch_rad, glm::dvec3(0, 1, 0));
  const glm::dquat qx = glm::angleAxis(ypr.roll_rad, glm::dvec3(1, 0, 0));
  return qz * qy * qx;
}

YawPitchRoll ypr_from_quat(const glm::dquat& q) {
  // Inverse of the z-y-x product above; pitch is clamped at +-90 deg (gimbal lock).
  const double w = q.w, x = q.x, y = q.y, z = q.z;
  YawPitchRoll out;
  out.yaw_rad = std::atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z));
  const double s = std::clamp(2.0 * (w * y - z * x), -1.0, 1.0);
  out.pitch_rad = std::asin(s);
  out.roll_rad = std::atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y));
  return out;
}

glm::dvec3 to_glm(const v1::Vec3& v) { return {v.x(), v.y(), v.z()}; }
glm::dquat to_glm(const v1::Quaternion& q) { return glm::dquat(q.w(), q.x(), q.y(), q.z()); }

void to_proto(const glm::dvec3& v, v1::Vec3* out) {
  out->set_x(v.x);
  out->set_y(v.y);
  out->set_z(v.z);
}

void to_proto(const glm::dquat& q, v1::Quaternion* out) {
  out->set_w(q.w);
  out->set_x(q.x);
  out->set_y(q.y);
  out->set_z(q.z);
}

glm::dmat4 matrix_from_pose(const v1::Pose& pose) {
  glm::dquat q = pose.has_orientation() ? to_glm(pose.orientation()) : glm::dquat(1, 0, 0, 0);
  q = glm::normalize(q);
  glm::dmat4 m = glm::mat4_cast(q);
  m[3] = glm::dvec4(to_glm(pose.position()), 1.0);
  return m;
}

void set_pose(const glm::dvec3& position_m, const YawPitchRoll& ypr, v1::Pose* out) {
  to_proto(position_m, out->mutable_position());
  to_proto(quat_from_ypr(ypr), out->mutable_orientation());
}

}  // namespace roadlux::protocol
