#pragma once
/// @file ahrs.hpp
/// The AHRS's attitude estimator: Mahony's explicit complementary filter on SO(3) (R. Mahony, T. Hamel, J.-M. Pflimlin,
/// "Nonlinear complementary filters on the special orthogonal group", IEEE Trans. Automatic Control 53(5), 2008,
/// Eq. 32), fed by the simulated gyro, accelerometer and magnetometer readings:
///
///     e_a = a_m x a_hat,   e_m = ((m_m x m_hat) . a_hat) a_hat / h^2   (h^2 = 1 - (m_NED . down)^2)
///     q'  = 1/2 q (x) (0, w_gyro - b_hat + k_a e_a + k_m e_m),     b_hat' = -k_i (e_a + e_m)
///
/// with a_m = f / |f| the measured "up" (the accelerometer's specific force, at rest -g resolved in body axes),
/// a_hat = C_bn(q) (0, 0, -1) its estimate, m_m the unit magnetometer reading and m_hat = C_bn(q) m_NED the field's
/// estimate. The magnetometer's error is projected onto the estimated vertical, so it corrects the heading only and
/// the field's inclination never tilts the roll and pitch estimate. Linearised about the truth, each axis's error and
/// bias-estimate error form the loop s^2 + k s + k_i (k = k_a for the tilt, k_m for the heading): a constant gyro
/// bias is removed with no steady error, after a peak error of about b / k. An accelerometer that senses manoeuvre accelerations as well as gravity tilts the
/// estimate; that is the filter's manoeuvre error (docs/sensors.md measures it).
///
/// Per step: q is turned by the bias-corrected gyro over the step (exactly for the rate held, q <- q (x)
/// exp(w dt / 2)) to the readings' time, then by the correction from those readings; then normalised. A reading that
/// is not valid (a dropout, the first sample) or not finite is left out of the correction; no gyro: the estimate holds.
/// No allocation.

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace helisim::sensors {

struct AhrsFilterConfig {
  bool enabled = false;          ///< false: the AHRS channel reads the true Euler angles through its chain
  double accel_gain_rad_s = 0.5; ///< k_a [rad/s]: the tilt loop's bandwidth (time constant 1 / k_a)
  double mag_gain_rad_s = 0.5;   ///< k_m [rad/s]: the heading loop's
  double bias_gain_rad_s2 = 0.02;  ///< k_i [1/s^2]: the gyro-bias integrator (loop s^2 + k_a s + k_i)
};

struct AhrsFilterState {
  Eigen::Quaterniond body_to_ned = Eigen::Quaterniond::Identity();
  Eigen::Vector3d gyro_bias_rad_s = Eigen::Vector3d::Zero();
};

/// Aligned at rest at the true attitude (3-2-1 Euler angles), with no bias estimate.
void reset(AhrsFilterState& s, const Eigen::Vector3d& euler_rad);

/// One step of dt_s; returns the estimated Euler angles (phi, theta, psi), psi in (-pi, pi].
Eigen::Vector3d update(const AhrsFilterConfig& c, AhrsFilterState& s, const Eigen::Vector3d& gyro_rad_s, bool gyro_valid,
                       const Eigen::Vector3d& specific_force_m_s2, bool accel_valid, const Eigen::Vector3d& mag_unit,
                       bool mag_valid, const Eigen::Vector3d& field_ned_unit, double dt_s);

/// The estimate's Euler angles.
Eigen::Vector3d euler(const AhrsFilterState& s);

}  // namespace helisim::sensors
