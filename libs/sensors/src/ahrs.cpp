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

constexpr double kGravity_m_s2 = 9.80665;
/// The aided error is dropped when its interval ended more than this many interval lengths ago.
constexpr double kAidingMaxAgeIntervals = 5.0;

/// The ring's integral of C_nb f_m at time t, linear between samples; false outside the ring.
bool integral_at(const AhrsFilterState& s, double t, Eigen::Vector3d& out) {
  if (s.ring_count == 0) return false;
  const int newest = (s.ring_head + kAhrsAidingCapacity - 1) % kAhrsAidingCapacity;
  if (t > s.ring_time_s[newest]) return false;
  for (int k = 0; k + 1 < s.ring_count; ++k) {
    const int hi = (newest - k + kAhrsAidingCapacity) % kAhrsAidingCapacity;
    const int lo = (hi + kAhrsAidingCapacity - 1) % kAhrsAidingCapacity;
    if (t >= s.ring_time_s[lo]) {
      const double span = s.ring_time_s[hi] - s.ring_time_s[lo];
      const double w = span > 0.0 ? (t - s.ring_time_s[lo]) / span : 1.0;
      out = s.ring_integral[lo] + w * (s.ring_integral[hi] - s.ring_integral[lo]);
      return true;
    }
  }
  if (s.ring_count == 1 && t == s.ring_time_s[newest]) {
    out = s.ring_integral[newest];
    return true;
  }
  return false;
}

/// Adds the accelerometer's reading (resolved in NED) to the ring, takes a new GPS fix, and turns an interval the ring
/// now covers into the aided error.
void aid(const AhrsFilterConfig& c, AhrsFilterState& s, const Eigen::Matrix3d& c_nb, const Eigen::Vector3d& f,
         bool accel_ok, const AhrsAidingInput& in) {
  if (!accel_ok) {
    s.ring_count = 0;  // no integral across a gap
  } else if (in.accel_fresh || s.ring_count == 0) {
    const Eigen::Vector3d f_ned = c_nb * f;
    const int newest = (s.ring_head + kAhrsAidingCapacity - 1) % kAhrsAidingCapacity;
    if (s.ring_count == 0 || in.accel_time_s > s.ring_time_s[newest]) {
      const Eigen::Vector3d integral =
          s.ring_count == 0 ? Eigen::Vector3d::Zero()
                            : Eigen::Vector3d(s.ring_integral[newest] +
                                              0.5 * (s.last_f_ned + f_ned) * (in.accel_time_s - s.ring_time_s[newest]));
      s.ring_time_s[s.ring_head] = in.accel_time_s;
      s.ring_integral[s.ring_head] = integral;
      s.ring_head = (s.ring_head + 1) % kAhrsAidingCapacity;
      s.ring_count = std::min(s.ring_count + 1, kAhrsAidingCapacity);
      s.last_f_ned = f_ned;
    }
  }
  if (in.gps_fresh && in.gps_valid && in.gps_velocity_ned_m_s.allFinite() && std::isfinite(in.gps_sample_time_s)) {
    const double length = in.gps_sample_time_s - s.fix_time_s;
    if (!s.has_fix || length < 0.0) {
      s.has_fix = true;
      s.fix_time_s = in.gps_sample_time_s;
      s.fix_velocity_m_s = in.gps_velocity_ned_m_s;
    } else if (length > 0.0 && length >= c.gps_window_s * (1.0 - 1e-9)) {
      s.pending = true;
      s.pending_start_s = s.fix_time_s;
      s.pending_end_s = in.gps_sample_time_s;
      s.pending_f_ned = (in.gps_velocity_ned_m_s - s.fix_velocity_m_s) / length - Eigen::Vector3d(0, 0, kGravity_m_s2);
      s.fix_time_s = in.gps_sample_time_s;
      s.fix_velocity_m_s = in.gps_velocity_ned_m_s;
    }
  }
  if (s.pending) {
    Eigen::Vector3d a, b;
    const bool end_in = integral_at(s, s.pending_end_s, b);
    if (end_in || s.ring_count == 0 || in.accel_time_s > s.pending_end_s) {
      s.pending = false;
      const double length = s.pending_end_s - s.pending_start_s;
      if (end_in && integral_at(s, s.pending_start_s, a)) {
        const Eigen::Vector3d measured = (b - a) / length;
        if (measured.norm() > 1.0 && s.pending_f_ned.norm() > 1.0) {  // not near free fall
          s.aided = true;
          s.aided_end_s = s.pending_end_s;
          s.aided_length_s = length;
          s.aided_error_ned = measured.normalized().cross(s.pending_f_ned.normalized());
          ++s.aided_intervals;
        }
      }
    }
  }
  if (s.aided && in.accel_time_s - s.aided_end_s > kAidingMaxAgeIntervals * s.aided_length_s) s.aided = false;
}

}  // namespace

void reset(AhrsFilterState& s, const Eigen::Vector3d& e) {
  // C_nb = Rz(psi) Ry(theta) Rx(phi) for the 3-2-1 sequence.
  s.body_to_ned = Eigen::AngleAxisd(e[2], Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(e[1], Eigen::Vector3d::UnitY()) *
                  Eigen::AngleAxisd(e[0], Eigen::Vector3d::UnitX());
  s.gyro_bias_rad_s.setZero();
  s.ring_count = s.ring_head = 0;
  s.has_fix = s.pending = s.aided = false;
  s.aided_intervals = 0;
}

Eigen::Vector3d euler(const AhrsFilterState& s) {
  const Eigen::Matrix3d c_bn = s.body_to_ned.toRotationMatrix().transpose();
  return Eigen::Vector3d(std::atan2(c_bn(1, 2), c_bn(2, 2)), -std::asin(std::clamp(c_bn(0, 2), -1.0, 1.0)),
                         std::atan2(c_bn(0, 1), c_bn(0, 0)));
}

Eigen::Vector3d update(const AhrsFilterConfig& c, AhrsFilterState& s, const Eigen::Vector3d& gyro, bool gyro_valid,
                       const Eigen::Vector3d& f, bool accel_valid, const Eigen::Vector3d& mag, bool mag_valid,
                       const Eigen::Vector3d& field_ned, double dt) {
  return update(c, s, gyro, gyro_valid, f, accel_valid, mag, mag_valid, field_ned, nullptr, dt);
}

Eigen::Vector3d update(const AhrsFilterConfig& c, AhrsFilterState& s, const Eigen::Vector3d& gyro, bool gyro_valid,
                       const Eigen::Vector3d& f, bool accel_valid, const Eigen::Vector3d& mag, bool mag_valid,
                       const Eigen::Vector3d& field_ned, const AhrsAidingInput* aiding, double dt) {
  if (!(gyro_valid && gyro.allFinite())) return euler(s);
  // Predict to the readings' time with the bias-corrected gyro, then correct with the readings at that time.
  rotate(s.body_to_ned, (gyro - s.gyro_bias_rad_s) * dt);
  const Eigen::Matrix3d c_nb = s.body_to_ned.toRotationMatrix();
  const Eigen::Matrix3d c_bn = c_nb.transpose();
  const Eigen::Vector3d up_hat = -c_bn.col(2);
  Eigen::Vector3d tilt_error = Eigen::Vector3d::Zero(), heading_error = Eigen::Vector3d::Zero();
  const bool accel_ok = usable(accel_valid, f);
  if (c.gps_aiding && aiding != nullptr) aid(c, s, c_nb, f, accel_ok, *aiding);
  if (c.gps_aiding && aiding != nullptr && s.aided)
    tilt_error = c_bn * s.aided_error_ned;
  else if (accel_ok)
    tilt_error = f.normalized().cross(up_hat);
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
