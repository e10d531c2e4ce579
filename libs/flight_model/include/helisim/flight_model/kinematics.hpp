#pragma once
/// @file kinematics.hpp
/// The direction-cosine matrix of the 3-2-1 Euler angles, the one definition every library and service uses (the
/// flight model, the plant, the sensors, the wind, the terrain's ranging, trim, the controllers).

#include <Eigen/Core>
#include <cmath>

namespace helisim {

/// Body from NED from the cosines and sines of (phi, theta, psi), 3-2-1 (thesis Eq. 7.1, transposed):
/// v_body = C v_ned.
inline Eigen::Matrix3d body_from_ned(double cf, double sf, double ct, double st, double cp, double sp) {
  Eigen::Matrix3d c;
  c << ct * cp, ct * sp, -st,                                   //
      sf * st * cp - cf * sp, sf * st * sp + cf * cp, sf * ct,  //
      cf * st * cp + sf * sp, cf * st * sp - sf * cp, cf * ct;
  return c;
}

/// Body from NED for Euler angles (phi, theta, psi), 3-2-1 (thesis Eq. 7.1): v_body = body_from_ned(e) * v_ned.
inline Eigen::Matrix3d body_from_ned(const Eigen::Vector3d& euler_rad) {
  return body_from_ned(std::cos(euler_rad[0]), std::sin(euler_rad[0]), std::cos(euler_rad[1]), std::sin(euler_rad[1]),
                       std::cos(euler_rad[2]), std::sin(euler_rad[2]));
}

/// NED from body: v_ned = ned_from_body(e) * v_body.
inline Eigen::Matrix3d ned_from_body(const Eigen::Vector3d& euler_rad) { return body_from_ned(euler_rad).transpose(); }

}  // namespace helisim
