#include "helisim/sensors/ahrs.hpp"

#include <algorithm>
#include <cmath>

namespace helisim::sensors {

namespace {

bool usable(bool valid, const Eigen::Vector3d& v) { return valid && v.allFinite() && v.squaredNorm() > 1e-12; }

/// q <- q (x) exp(angle / 2): the body turned by the rotation vector `angle` (body axes), exact, then normalised.
void rotate(Eigen::Quaterniond& q, const Eigen::Vector3d& angle) {
  const double a = angle.norm();
  if (a > 0.0) q = q * Eigen::Quaterniond(Eigen::AngleAxisd(a, angle / a));
  q.normalize();
}

}  // namespace

void reset(AhrsFilterState& s, const Eigen::Vector3d& e) {
  // C_nb = Rz(psi) Ry(theta) Rx(phi) for the 3-2-1 sequence.
  s.body_to_ned = Eigen::AngleAxisd(e[2], Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(e[1], Eigen::Vector3d::UnitY()) *
                  Eigen::AngleAxisd(e[0], Eigen::Vector3d::UnitX());
  s.gyro_bias_rad_s.setZero();
}

Eigen::Vector3d euler(const AhrsFilterState& s) {
  const Eigen::Matrix3d c_bn = s.body_to_ned.toRotationMatrix().transpose();
  return Eigen::Vector3d(std::atan2(c_bn(1, 2), c_bn(2, 2)), -std::asin(std::clamp(c_bn(0, 2), -1.0, 1.0)),
                         std::atan2(c_bn(0, 1), c_bn(0, 0)));
}

Eigen::Vector3d update(const AhrsFilterConfig& c, AhrsFilterState& s, const Eigen::Vector3d& gyro, bool gyro_valid,
                       const Eigen::Vector3d& f, bool accel_valid, const Eigen::Vector3d& mag, bool mag_valid,
                       const Eigen::Vector3d& field_ned, double dt) {
  if (!(gyro_valid && gyro.allFinite())) return euler(s);
  // Predict to the readings' time with the bias-corrected gyro, then correct with the readings at that time.
  rotate(s.body_to_ned, (gyro - s.gyro_bias_rad_s) * dt);
  const Eigen::Matrix3d c_bn = s.body_to_ned.toRotationMatrix().transpose();
  const Eigen::Vector3d up_hat = -c_bn.col(2);
  Eigen::Vector3d tilt_error = Eigen::Vector3d::Zero(), heading_error = Eigen::Vector3d::Zero();
  if (usable(accel_valid, f)) tilt_error = f.normalized().cross(up_hat);
  // For a heading error d the projected cross product is sin(d) h^2, h the field's horizontal share: divided by h^2
  // the heading loop has the gain k_m at any inclination (none within ~6 deg of a magnetic pole).
  const Eigen::Vector3d field = field_ned.normalized();
  const double horizontal2 = 1.0 - field.z() * field.z();
  if (usable(mag_valid, mag) && horizontal2 > 0.01)
    heading_error = mag.normalized().cross(c_bn * field).dot(up_hat) / horizontal2 * up_hat;
  s.gyro_bias_rad_s -= c.bias_gain_rad_s2 * (tilt_error + heading_error) * dt;
  rotate(s.body_to_ned, (c.accel_gain_rad_s * tilt_error + c.mag_gain_rad_s * heading_error) * dt);
  return euler(s);
}

}  // namespace helisim::sensors
