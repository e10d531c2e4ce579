#include "helisim/sensors/ahrs_ekf.hpp"

#include <algorithm>
#include <cmath>

#include "helisim/sensors/ahrs.hpp"

namespace helisim::sensors {

namespace {

using Matrix12 = AhrsEkfState::Matrix12;
using Matrix3 = Eigen::Matrix3d;
using Vector3 = Eigen::Vector3d;
using H3 = Eigen::Matrix<double, 3, 12>;

constexpr double kGravity_m_s2 = 9.80665;
/// Without a GPS velocity fused for this long, the velocity is re-set from the next fix and gravity is the reference.
constexpr double kGpsTimeout_s = 1.0;

Matrix3 skew(const Vector3& v) {
  Matrix3 m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

bool usable(bool valid, const Vector3& v) { return valid && v.allFinite() && v.squaredNorm() > 1e-12; }

void push(AhrsEkfState& s, double t, const Vector3& v) {
  s.ring_time_s[s.ring_head] = t;
  s.ring_velocity[s.ring_head] = v;
  s.ring_head = (s.ring_head + 1) % kAhrsEkfRingCapacity;
  s.ring_count = std::min(s.ring_count + 1, kAhrsEkfRingCapacity);
}

/// The velocity estimate at time t, linear between ring entries; the newest after it, false before the ring.
bool velocity_at(const AhrsEkfState& s, double t, Vector3& out) {
  if (s.ring_count == 0) return false;
  const int newest = (s.ring_head + kAhrsEkfRingCapacity - 1) % kAhrsEkfRingCapacity;
  if (t >= s.ring_time_s[newest]) {
    out = s.ring_velocity[newest];
    return true;
  }
  for (int k = 0; k + 1 < s.ring_count; ++k) {
    const int hi = (newest - k + kAhrsEkfRingCapacity) % kAhrsEkfRingCapacity;
    const int lo = (hi + kAhrsEkfRingCapacity - 1) % kAhrsEkfRingCapacity;
    if (t >= s.ring_time_s[lo]) {
      const double span = s.ring_time_s[hi] - s.ring_time_s[lo];
      const double w = span > 0.0 ? (t - s.ring_time_s[lo]) / span : 1.0;
      out = s.ring_velocity[lo] + w * (s.ring_velocity[hi] - s.ring_velocity[lo]);
      return true;
    }
  }
  return false;
}

/// Folds the error estimate into the nominal state.
void inject(AhrsEkfState& s, const Eigen::Matrix<double, 12, 1>& dx) {
  const Vector3 phi = dx.segment<3>(0);
  const double a = phi.norm();
  if (a > 0.0) s.body_to_ned = Eigen::Quaterniond(Eigen::AngleAxisd(a, phi / a)) * s.body_to_ned;
  s.body_to_ned.normalize();
  const Vector3 dv = dx.segment<3>(3);
  s.velocity_ned_m_s += dv;
  for (int k = 0; k < s.ring_count; ++k) s.ring_velocity[(s.ring_head + kAhrsEkfRingCapacity - 1 - k) % kAhrsEkfRingCapacity] += dv;
  s.gyro_bias_rad_s += dx.segment<3>(6);
  s.accel_bias_m_s2 += dx.segment<3>(9);
}

/// Joseph-form update with a 3-vector innovation y = z - h, Jacobian H, R = r2 I.
void correct(AhrsEkfState& s, const H3& h, const Vector3& y, double r2) {
  const Eigen::Matrix<double, 12, 3> pht = s.covariance * h.transpose();
  const Matrix3 innovation_cov = h * pht + r2 * Matrix3::Identity();
  const Eigen::Matrix<double, 12, 3> k = pht * innovation_cov.inverse();
  const Matrix12 ikh = Matrix12::Identity() - k * h;
  s.covariance = ikh * s.covariance * ikh.transpose() + r2 * k * k.transpose();
  s.covariance = 0.5 * (s.covariance + s.covariance.transpose()).eval();
  inject(s, k * y);
}

}  // namespace

const char* validate(const AhrsEkfConfig& c) {
  const auto positive = [](double v) { return v > 0.0 && std::isfinite(v); };
  const auto non_negative = [](double v) { return v >= 0.0 && std::isfinite(v); };
  if (!non_negative(c.gyro_noise_density)) return "ekf_gyro_noise_density: must be a finite number >= 0";
  if (!non_negative(c.gyro_bias_walk)) return "ekf_gyro_bias_walk: must be a finite number >= 0";
  if (!non_negative(c.gyro_bias_sigma_rad_s)) return "ekf_gyro_bias_sigma_rad_s: must be a finite number >= 0";
  if (!non_negative(c.accel_noise_density)) return "ekf_accel_noise_density: must be a finite number >= 0";
  if (!non_negative(c.accel_bias_walk)) return "ekf_accel_bias_walk: must be a finite number >= 0";
  if (!non_negative(c.accel_bias_sigma_m_s2)) return "ekf_accel_bias_sigma_m_s2: must be a finite number >= 0";
  if (!non_negative(c.attitude_sigma_rad)) return "ekf_attitude_sigma_rad: must be a finite number >= 0";
  if (!positive(c.mag_noise)) return "ekf_mag_noise: must be a finite number > 0";
  if (!positive(c.gps_velocity_noise_m_s)) return "ekf_gps_velocity_noise_m_s: must be a finite number > 0";
  if (!positive(c.gravity_noise_m_s2)) return "ekf_gravity_noise_m_s2: must be a finite number > 0";
  return nullptr;
}

void reset(const AhrsEkfConfig& c, AhrsEkfState& s, const Vector3& e) {
  s.body_to_ned = Eigen::AngleAxisd(e[2], Vector3::UnitZ()) * Eigen::AngleAxisd(e[1], Vector3::UnitY()) *
                  Eigen::AngleAxisd(e[0], Vector3::UnitX());
  s.velocity_ned_m_s.setZero();
  s.gyro_bias_rad_s.setZero();
  s.accel_bias_m_s2.setZero();
  s.covariance.setZero();
  s.covariance.block<3, 3>(0, 0).diagonal().setConstant(c.attitude_sigma_rad * c.attitude_sigma_rad);
  s.covariance.block<3, 3>(3, 3).diagonal().setConstant(100.0);  // until the first fix sets it
  s.covariance.block<3, 3>(6, 6).diagonal().setConstant(c.gyro_bias_sigma_rad_s * c.gyro_bias_sigma_rad_s);
  s.covariance.block<3, 3>(9, 9).diagonal().setConstant(c.accel_bias_sigma_m_s2 * c.accel_bias_sigma_m_s2);
  s.last_specific_force = s.body_to_ned.conjugate() * Vector3(0, 0, -kGravity_m_s2);
  s.ring_head = s.ring_count = 0;
  s.time_s = 0.0;
  s.velocity_set = false;
  s.last_gps_update_s = -1e300;
  s.gps_updates = s.mag_updates = s.gravity_updates = s.skipped_inputs = 0;
}

Vector3 euler(const AhrsEkfState& s) {
  const Matrix3 c_bn = s.body_to_ned.toRotationMatrix().transpose();
  return Vector3(std::atan2(c_bn(1, 2), c_bn(2, 2)), -std::asin(std::clamp(c_bn(0, 2), -1.0, 1.0)),
                 std::atan2(c_bn(0, 1), c_bn(0, 0)));
}

Vector3 update(const AhrsEkfConfig& c, AhrsEkfState& s, bool gps_aiding, const Vector3& gyro, bool gyro_valid,
               const Vector3& f_m, bool accel_valid, const Vector3& mag, bool mag_valid, bool mag_fresh,
               const Vector3& field_ned, const AhrsAidingInput* aiding, double dt) {
  if (!(gyro_valid && gyro.allFinite()) || !(dt > 0.0)) {
    ++s.skipped_inputs;
    return euler(s);
  }
  const bool accel_ok = usable(accel_valid, f_m);
  if (accel_ok) s.last_specific_force = f_m;
  const Vector3 g_n(0, 0, kGravity_m_s2);

  // Prediction over dt.
  const Matrix3 c_nb = s.body_to_ned.toRotationMatrix();
  const Vector3 force_ned = c_nb * (s.last_specific_force - s.accel_bias_m_s2);
  const Vector3 turn = (gyro - s.gyro_bias_rad_s) * dt;
  const double a = turn.norm();
  if (a > 0.0) s.body_to_ned = s.body_to_ned * Eigen::Quaterniond(Eigen::AngleAxisd(a, turn / a));
  s.body_to_ned.normalize();
  const Matrix3 c_nb1 = s.body_to_ned.toRotationMatrix();
  s.velocity_ned_m_s += (0.5 * (force_ned + c_nb1 * (s.last_specific_force - s.accel_bias_m_s2)) + g_n) * dt;
  Matrix12 phi_m = Matrix12::Identity();
  phi_m.block<3, 3>(0, 6) = -c_nb * dt;
  phi_m.block<3, 3>(3, 0) = -skew(force_ned) * dt;
  phi_m.block<3, 3>(3, 9) = -c_nb * dt;
  s.covariance = phi_m * s.covariance * phi_m.transpose();
  const double q[4] = {c.gyro_noise_density * c.gyro_noise_density, c.accel_noise_density * c.accel_noise_density,
                       c.gyro_bias_walk * c.gyro_bias_walk, c.accel_bias_walk * c.accel_bias_walk};
  for (int b = 0; b < 4; ++b)
    for (int i = 0; i < 3; ++i) s.covariance(3 * b + i, 3 * b + i) += q[b] * dt;

  const bool timed = aiding != nullptr;
  s.time_s = timed ? aiding->accel_time_s : s.time_s + dt;
  push(s, s.time_s, s.velocity_ned_m_s);

  // GPS velocity at the fix's time.
  if (gps_aiding && timed && aiding->gps_fresh && aiding->gps_valid && aiding->gps_velocity_ned_m_s.allFinite() &&
      std::isfinite(aiding->gps_sample_time_s)) {
    const Vector3& v_gps = aiding->gps_velocity_ned_m_s;
    const double r2 = c.gps_velocity_noise_m_s * c.gps_velocity_noise_m_s;
    Vector3 v_then;
    if (!s.velocity_set || s.time_s - s.last_gps_update_s > kGpsTimeout_s || !velocity_at(s, aiding->gps_sample_time_s, v_then)) {
      Eigen::Matrix<double, 12, 1> dx = Eigen::Matrix<double, 12, 1>::Zero();
      dx.segment<3>(3) = v_gps - (velocity_at(s, aiding->gps_sample_time_s, v_then) ? v_then : s.velocity_ned_m_s);
      inject(s, dx);
      s.covariance.block<3, 12>(3, 0).setZero();
      s.covariance.block<12, 3>(0, 3).setZero();
      s.covariance.block<3, 3>(3, 3) = r2 * Matrix3::Identity();
      s.velocity_set = true;
    } else {
      H3 h = H3::Zero();
      h.block<3, 3>(0, 3).setIdentity();
      correct(s, h, v_gps - v_then, r2);
      ++s.gps_updates;
    }
    s.last_gps_update_s = s.time_s;
  }

  // Magnetometer: the field's vector.
  if (mag_fresh && usable(mag_valid, mag)) {
    const Matrix3 c_bn = s.body_to_ned.toRotationMatrix().transpose();
    const Vector3 m_n = field_ned.normalized();
    H3 h = H3::Zero();
    h.block<3, 3>(0, 0) = c_bn * skew(m_n);
    correct(s, h, mag.normalized() - c_bn * m_n, c.mag_noise * c.mag_noise);
    ++s.mag_updates;
  }

  // Gravity, when the GPS velocity does not hold the velocity (and so the tilt); the velocity then unobserved, its
  // error decoupled and its variance held (re-set by the next fix).
  const bool gps_holds = gps_aiding && timed && s.time_s - s.last_gps_update_s <= kGpsTimeout_s;
  if (!gps_holds) {
    s.covariance.block<3, 12>(3, 0).setZero();
    s.covariance.block<12, 3>(0, 3).setZero();
    s.covariance.block<3, 3>(3, 3) = 100.0 * Matrix3::Identity();
  }
  if (!gps_holds && accel_ok && (!timed || aiding->accel_fresh)) {
    const Matrix3 c_bn = s.body_to_ned.toRotationMatrix().transpose();
    H3 h = H3::Zero();
    h.block<3, 3>(0, 0) = -c_bn * skew(g_n);
    h.block<3, 3>(0, 9).setIdentity();
    correct(s, h, f_m - (-c_bn * g_n + s.accel_bias_m_s2), c.gravity_noise_m_s2 * c.gravity_noise_m_s2);
    ++s.gravity_updates;
  }
  return euler(s);
}

}  // namespace helisim::sensors
