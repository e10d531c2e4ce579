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
///
/// GPS-velocity aiding (`gps_aiding`): the accelerometer's reference becomes the specific force the GPS velocity
/// implies, f_ned = dv_gps/dt - g, in place of -g, as in the GPS- or airspeed-aided complementary filters (M. Euston,
/// P. Coote, R. Mahony, J. Kim, T. Hamel, "A complementary filter for attitude estimation of a fixed-wing UAV",
/// IEEE/RSJ IROS 2008, Eq. 11-12, there with the centripetal term from the airspeed):
///
///     e_a = a_m x normalize(C_bn(q) f_ned)
///
/// dv_gps/dt is the difference of two GPS velocity fixes at least `gps_window_s` apart, the mean acceleration over
/// [t_a, t_b] (the fixes' sample times, so the GPS latency is accounted for). It is compared with the mean over the
/// same interval of the accelerometer resolved in NED with the estimate, C_nb(q) f_m, each reading dated at its
/// sample time less its filter's group delay (`AhrsAidingInput::accel_time_s`): with both means over one interval,
/// e_n = normalize(mean C_nb f_m) x normalize(f_ned) is the error of the estimate then, applied now as C_bn(q) e_n and
/// held until the next interval. A 128-sample ring (1.28 s at 100 Hz) keeps the accelerometer's running integral.
/// No fix, an invalid one, an interval not (or no longer) covered by the ring, or a last interval that ended more than
/// 5 interval lengths ago: the plain gravity reference.

#include <array>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "helisim/sensors/ahrs_ekf.hpp"

namespace helisim::sensors {

/// Which estimator makes the AHRS's attitude (`[sensors.ahrs] estimator`).
enum class AhrsEstimator {
  kOff,     ///< "off": the AHRS channel reads the true Euler angles through its chain
  kMahony,  ///< "mahony": the complementary filter below
  kEkf,     ///< "ekf": the extended Kalman filter of ahrs_ekf.hpp
};

struct AhrsFilterConfig {
  AhrsEstimator estimator = AhrsEstimator::kOff;
  bool enabled() const { return estimator != AhrsEstimator::kOff; }
  double accel_gain_rad_s = 0.5; ///< k_a [rad/s]: the tilt loop's bandwidth (time constant 1 / k_a)
  double mag_gain_rad_s = 0.5;   ///< k_m [rad/s]: the heading loop's
  double bias_gain_rad_s2 = 0.02;  ///< k_i [1/s^2]: the gyro-bias integrator (loop s^2 + k_a s + k_i)
  bool gps_aiding = true;          ///< the accelerometer's reference from the GPS velocity (above; the EKF fuses it); false: gravity
  double gps_window_s = 0.1;       ///< shortest interval between the two GPS fixes differenced [s]
  AhrsEkfConfig ekf;               ///< the EKF's noise parameters (estimator kEkf)
};

/// The accelerometer's running integral in NED: capacity of its ring.
inline constexpr int kAhrsAidingCapacity = 128;

struct AhrsFilterState {
  Eigen::Quaterniond body_to_ned = Eigen::Quaterniond::Identity();
  Eigen::Vector3d gyro_bias_rad_s = Eigen::Vector3d::Zero();
  // Aiding: the ring of (time, integral of C_nb f_m dt), the older fix, the interval waiting for the ring, the error.
  std::array<double, kAhrsAidingCapacity> ring_time_s{};
  std::array<Eigen::Vector3d, kAhrsAidingCapacity> ring_integral{};
  int ring_head = 0, ring_count = 0;
  Eigen::Vector3d last_f_ned = Eigen::Vector3d::Zero();
  bool has_fix = false;
  double fix_time_s = 0.0;
  Eigen::Vector3d fix_velocity_m_s = Eigen::Vector3d::Zero();
  bool pending = false;
  double pending_start_s = 0.0, pending_end_s = 0.0;
  Eigen::Vector3d pending_f_ned = Eigen::Vector3d::Zero();  ///< dv/dt - g over the pending interval
  bool aided = false;
  double aided_end_s = 0.0, aided_length_s = 0.0;
  Eigen::Vector3d aided_error_ned = Eigen::Vector3d::Zero();
  unsigned long long aided_intervals = 0;  ///< intervals that made an aided error
};

/// The GPS velocity and the accelerometer's timing the aiding needs.
struct AhrsAidingInput {
  Eigen::Vector3d gps_velocity_ned_m_s = Eigen::Vector3d::Zero();
  bool gps_valid = false;
  bool gps_fresh = false;         ///< a new fix reached the output at this step
  double gps_sample_time_s = 0.0; ///< when the fix was true (its output time less the latency) [s]
  double accel_time_s = 0.0;      ///< when the accelerometer's reading was true (sample time less filter delay) [s]
  bool accel_fresh = false;       ///< a new accelerometer sample at this step
};

/// Aligned at rest at the true attitude (3-2-1 Euler angles), with no bias estimate.
void reset(AhrsFilterState& s, const Eigen::Vector3d& euler_rad);

/// One step of dt_s; returns the estimated Euler angles (phi, theta, psi), psi in (-pi, pi].
Eigen::Vector3d update(const AhrsFilterConfig& c, AhrsFilterState& s, const Eigen::Vector3d& gyro_rad_s, bool gyro_valid,
                       const Eigen::Vector3d& specific_force_m_s2, bool accel_valid, const Eigen::Vector3d& mag_unit,
                       bool mag_valid, const Eigen::Vector3d& field_ned_unit, double dt_s);

/// The same step with GPS-velocity aiding (used when `c.gps_aiding`; nullptr: gravity).
Eigen::Vector3d update(const AhrsFilterConfig& c, AhrsFilterState& s, const Eigen::Vector3d& gyro_rad_s, bool gyro_valid,
                       const Eigen::Vector3d& specific_force_m_s2, bool accel_valid, const Eigen::Vector3d& mag_unit,
                       bool mag_valid, const Eigen::Vector3d& field_ned_unit, const AhrsAidingInput* aiding,
                       double dt_s);

/// The estimate's Euler angles.
Eigen::Vector3d euler(const AhrsFilterState& s);

}  // namespace helisim::sensors
