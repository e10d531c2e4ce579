#include "helisim/sensors/frames.hpp"

#include <Eigen/Geometry>
#include <cmath>

#include "helisim/flight_model/kinematics.hpp"

namespace helisim::sensors {

Eigen::Vector3d body_velocity_from_ned(const Eigen::Vector3d& e, const Eigen::Vector3d& v, const Eigen::Vector3d& b) {
  return body_from_ned(e) * v + b;
}

Eigen::Vector3d lever_arm_specific_force(const Eigen::Vector3d& f, const Eigen::Vector3d& w,
                                         const Eigen::Vector3d& wdot, const Eigen::Vector3d& r) {
  return f + wdot.cross(r) + w.cross(w.cross(r));
}

Eigen::Vector3d lever_arm_position_ned(const Eigen::Vector3d& p, const Eigen::Vector3d& e, const Eigen::Vector3d& r) {
  return p + body_from_ned(e).transpose() * r;
}

Eigen::Vector3d lever_arm_velocity_ned(const Eigen::Vector3d& v, const Eigen::Vector3d& e, const Eigen::Vector3d& w,
                                       const Eigen::Vector3d& r) {
  return v + body_from_ned(e).transpose() * w.cross(r);
}

}  // namespace helisim::sensors
