#pragma once
/// @file ahrs_ekf.hpp
/// The AHRS's extended Kalman filter: a 12-state error-state (multiplicative) EKF, an inertial navigator in velocity
/// only, fed by the simulated gyro, accelerometer, magnetometer and GPS velocity (J. Sola, "Quaternion kinematics for
/// the error-state Kalman filter", arXiv:1711.02508, 2017, Sec. 7 with global angular errors; P. Groves, "Principles
/// of GNSS, Inertial, and Multisensor Integrated Navigation Systems", 2nd ed., 2013, Sec. 14.2).
///
/// Nominal state: the attitude C_nb (quaternion, body to NED), the NED velocity v, the gyro bias b_g, the
/// accelerometer bias b_a. Error state dx = (phi, dv, db_g, db_a), phi the NED rotation from the estimate to the
/// truth (C = (I + [phi x]) C_hat), dv = v - v_hat, db = b - b_hat. With the readings w_m = w + b_g + n_g and
/// f_m = f + b_a + n_a:
///
///     C_hat' = C_hat [(w_m - b_g) x],   v_hat' = C_hat (f_m - b_a) + g_n                  (prediction, every step)
///     phi'   = -C_hat db_g - C_hat n_g
///     dv'    = -[(C_hat (f_m - b_a)) x] phi - C_hat db_a - C_hat n_a
///     db_g'  = n_bg,   db_a' = n_ba                                                       (random walks)
///
/// discretised as Phi = I + F dt, Q = diag(N_g^2, N_a^2, K_g^2, K_a^2) dt (N the white-noise densities, K the bias
/// random walks, the sensor model of sensor.hpp). Measurements (Joseph-form update, then the error folded into the
/// nominal state, C_hat <- exp([phi x]) C_hat):
///
///     GPS velocity:   z = v_gps,  h = v_hat(t_gps),  H = [0 I 0 0],                  R = sigma_v^2 I
///     magnetometer:   z = m_m / |m_m|,  h = C_hat^T m_n,  H = [C_hat^T [m_n x] 0 0 0],  R = sigma_m^2 I
///     gravity (no GPS velocity fused within the last second, or `gps_aiding` off):
///                     z = f_m,  h = -C_hat^T g_n + b_a,  H = [-C_hat^T [g_n x] 0 0 I],  R = sigma_f^2 I
///
/// v_hat(t_gps) is the estimate when the fix was true, from a 128-step ring of the velocity estimate dated at the
/// accelerometer's sample time less its filter delay (AhrsAidingInput), so the GPS latency and the IMU's delay are
/// accounted for; every velocity correction shifts the ring too. The first fix, or one after more than a second
/// without, sets v_hat and its variance (sigma_v^2) and clears its correlations. Observability: in a steady hover
/// the horizontal accelerometer bias and the tilt enter the velocity the same way (-[f x] phi vs -C db_a); the
/// magnetometer's vector separates one of the two axes, a heading change or a manoeuvre the other; until then the
/// initial covariance divides the two. No allocation (fixed-size Eigen).

#include <array>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace helisim::sensors {

struct AhrsAidingInput;

/// Noise parameters (their defaults are the R-50 sensors' of r50_sensor_defaults(), docs/sensors.md).
struct AhrsEkfConfig {
  double gyro_noise_density = 8.7266462599716e-4;   ///< N_g [rad/s/sqrt(Hz)] (0.05 deg/s/sqrt(Hz))
  double gyro_bias_walk = 3.4906585039887e-5;       ///< K_g [rad/s^2/sqrt(Hz)] (0.002 deg/s^2/sqrt(Hz))
  double gyro_bias_sigma_rad_s = 1.7453292519943e-3; ///< initial 1-sigma of b_g [rad/s] (0.1 deg/s turn-on)
  double accel_noise_density = 2.4516625e-3;        ///< N_a [m/s^2/sqrt(Hz)] (250 ug/sqrt(Hz))
  double accel_bias_walk = 9.80665e-5;              ///< K_a [m/s^3/sqrt(Hz)] (1e-5 g/s/sqrt(Hz))
  double accel_bias_sigma_m_s2 = 0.04903325;        ///< initial 1-sigma of b_a [m/s^2] (5 mg turn-on)
  double attitude_sigma_rad = 1.7453292519943e-3;   ///< initial 1-sigma of each attitude error axis [rad] (0.1 deg)
  double mag_noise = 0.005;                         ///< sigma_m per reading [- (unit field)]
  double gps_velocity_noise_m_s = 0.02;             ///< sigma_v per fix [m/s]
  double gravity_noise_m_s2 = 0.5;                  ///< sigma_f of the gravity reference [m/s^2] (manoeuvres)
};

/// Velocity estimates kept to meet a delayed GPS fix: capacity of the ring (1.28 s at 100 Hz).
inline constexpr int kAhrsEkfRingCapacity = 128;

struct AhrsEkfState {
  using Matrix12 = Eigen::Matrix<double, 12, 12>;
  Eigen::Quaterniond body_to_ned = Eigen::Quaterniond::Identity();
  Eigen::Vector3d velocity_ned_m_s = Eigen::Vector3d::Zero();
  Eigen::Vector3d gyro_bias_rad_s = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel_bias_m_s2 = Eigen::Vector3d::Zero();
  Matrix12 covariance = Matrix12::Identity();  ///< of (phi, dv, db_g, db_a)
  Eigen::Vector3d last_specific_force = Eigen::Vector3d(0, 0, -9.80665);  ///< last usable accelerometer reading
  std::array<double, kAhrsEkfRingCapacity> ring_time_s{};
  std::array<Eigen::Vector3d, kAhrsEkfRingCapacity> ring_velocity{};
  int ring_head = 0, ring_count = 0;
  double time_s = 0.0;            ///< the estimate's time (the accelerometer's, AhrsAidingInput::accel_time_s)
  bool velocity_set = false;      ///< a GPS fix has set the velocity
  double last_gps_update_s = -1e300;
  unsigned long long gps_updates = 0, mag_updates = 0, gravity_updates = 0, skipped_inputs = 0;
};

/// Aligned at the true attitude (3-2-1 Euler angles) with the configured initial covariance; zero bias estimates.
void reset(const AhrsEkfConfig& c, AhrsEkfState& s, const Eigen::Vector3d& euler_rad);

/// One step of dt_s: prediction with the gyro and accelerometer, then the fresh measurements. `aiding` nullptr or
/// `gps_aiding` false: no GPS velocity (gravity reference). Returns the Euler angles (phi, theta, psi).
Eigen::Vector3d update(const AhrsEkfConfig& c, AhrsEkfState& s, bool gps_aiding, const Eigen::Vector3d& gyro_rad_s,
                       bool gyro_valid, const Eigen::Vector3d& specific_force_m_s2, bool accel_valid,
                       const Eigen::Vector3d& mag_unit, bool mag_valid, bool mag_fresh,
                       const Eigen::Vector3d& field_ned_unit, const AhrsAidingInput* aiding, double dt_s);

/// The estimate's Euler angles.
Eigen::Vector3d euler(const AhrsEkfState& s);

/// Empty if usable, else "key: reason".
const char* validate(const AhrsEkfConfig& c);

}  // namespace helisim::sensors
