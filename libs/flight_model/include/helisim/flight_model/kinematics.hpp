#pragma once
/// @file kinematics.hpp
/// The direction-cosine matrix of the 3-2-1 Euler angles, shared by the dynamics, the sensors and the wind models.

#include <Eigen/Core>
#include <cmath>

namespace helisim {

/// Body from NED for Euler angles (phi, theta, psi), 3-2-1 (thesis Eq. 7.1): v_body = body_from_ned(e) * v_ned.
inline Eigen::Matrix3d body_from_ned(const Eigen::Vector3d& euler_rad) {
  const double cf = std::cos(euler_rad[0]), sf = std::sin(euler_rad[0]);
  const double ct = std::cos(euler_rad[1]), st = std::sin(euler_rad[1]);
  const double cp = std::cos(euler_rad[2]), sp = std::sin(euler_rad[2]);
  Eigen::Matrix3d c;
  c << ct * cp, ct * sp, -st,                                   //
      sf * st * cp - cf * sp, sf * st * sp + cf * cp, sf * ct,  //
      cf * st * cp + sf * sp, cf * st * sp - sf * cp, cf * ct;
  return c;
}

}  // namespace helisim
