// The AHRS's EKF (sensors/ahrs_ekf.hpp) against attitudes and biases this file makes itself: its own seeded sensor
// generator (truth + injected bias + white noise of the configured densities, no latency), an analytic constant-rate
// attitude and an analytic coning motion. Tolerances from the noise's steady-state covariance: a bias the filter
// models as a random walk of density K, seen through the rate it biases (white, density N), settles at the variance
// P = K N (the scalar Riccati equation 0 = K^2 - P^2 / N^2; better measurements of the attitude cannot beat it, and
// the generator's constant bias only does better than the walk assumed).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include <Eigen/Geometry>

#include "helisim/random/normal.hpp"
#include "helisim/sensors/ahrs.hpp"
#include "helisim/sensors/ahrs_ekf.hpp"

namespace helisim::sensors {
namespace {

constexpr double kG = 9.80665;
constexpr double kDt = 0.01;

struct Truth {
  Eigen::Matrix3d c_nb;  ///< body to NED
  Eigen::Vector3d rate;  ///< body rate at the middle of the step that ends here [rad/s]
};

/// The field the generator and the filter use: inclination 60 deg, declination 0.
Eigen::Vector3d field() { return Eigen::Vector3d(std::cos(1.05), 0.0, std::sin(1.05)); }

/// The rotation angle between two attitudes [rad].
double angle_between(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle();
}

Eigen::Vector3d euler_of(const Eigen::Matrix3d& c_nb) {
  const Eigen::Matrix3d c = c_nb.transpose();
  return Eigen::Vector3d(std::atan2(c(1, 2), c(2, 2)), -std::asin(c(0, 2)), std::atan2(c(0, 1), c(0, 0)));
}

struct RunResult {
  AhrsEkfState s;
  double final_error_rad = 0, max_error_rad = 0;
};

/// Flies the EKF over a hovering (stationary) truth, the sensors the generator's: gyro and accelerometer every 10 ms,
/// magnetometer at 20 Hz, GPS velocity (zero) at 10 Hz.
template <class TruthFn>
RunResult fly(const AhrsEkfConfig& c, TruthFn truth, double duration_s, const Eigen::Vector3d& b_g,
              const Eigen::Vector3d& b_a, double gyro_n, double accel_n, double mag_sigma, double gps_sigma,
              std::uint64_t seed) {
  random::NormalRng rng;
  rng.seed(seed);
  const auto n3 = [&] {
    const double a = rng.normal(), b = rng.normal(), d = rng.normal();
    return Eigen::Vector3d(a, b, d);
  };
  RunResult r;
  reset(c, r.s, euler_of(truth(0.0).c_nb));
  const int steps = static_cast<int>(std::lround(duration_s / kDt));
  for (int k = 1; k <= steps; ++k) {
    const double t = k * kDt;
    const Truth x = truth(t);
    const Eigen::Vector3d gyro = x.rate + b_g + gyro_n / std::sqrt(kDt) * n3();
    const Eigen::Vector3d accel = x.c_nb.transpose() * Eigen::Vector3d(0, 0, -kG) + b_a + accel_n / std::sqrt(kDt) * n3();
    const bool mag_fresh = k % 5 == 0, gps_fresh = k % 10 == 0;
    const Eigen::Vector3d mag = x.c_nb.transpose() * field() + mag_sigma * n3();
    AhrsAidingInput in;
    in.gps_velocity_ned_m_s = gps_sigma * n3();
    in.gps_valid = true;
    in.gps_fresh = gps_fresh;
    in.gps_sample_time_s = t;
    in.accel_time_s = t;
    in.accel_fresh = true;
    update(c, r.s, true, gyro, true, accel, true, mag, true, mag_fresh, field(), &in, kDt);
    const double e = angle_between(r.s.body_to_ned.toRotationMatrix(), x.c_nb);
    r.max_error_rad = std::max(r.max_error_rad, t > 10.0 ? e : 0.0);
    r.final_error_rad = e;
  }
  return r;
}

/// Level at a heading, turning at a constant yaw rate: psi(t) = psi0 + r t, exact.
auto constant_rate(double psi0, double r) {
  return [=](double t) {
    return Truth{Eigen::AngleAxisd(psi0 + r * t, Eigen::Vector3d::UnitZ()).toRotationMatrix(), Eigen::Vector3d(0, 0, r)};
  };
}

const Eigen::Vector3d kGyroBias(0.005, -0.004, 0.003);  // rad/s, 0.17-0.29 deg/s: 2-3 of the R-50 gyro's turn-on sigma
const Eigen::Vector3d kAccelBias(0.10, -0.08, 0.12);    // m/s^2, 8-12 mg: 2-2.5 of the R-50 accelerometer's

/// 4 sigma of the steady state K N of a bias (above).
double bias_tolerance(double n, double k) { return 4.0 * std::sqrt(n * k); }

TEST(AhrsEkf, StaticBiasesConverge) {
  const AhrsEkfConfig c;  // the R-50's noise parameters, the generator's too
  const double T = 120.0;
  const RunResult r = fly(c, constant_rate(0.3, 0.0), T, kGyroBias, kAccelBias, c.gyro_noise_density,
                          c.accel_noise_density, c.mag_noise, c.gps_velocity_noise_m_s, 11);
  // At rest every gyro-bias axis is observable (the tilt's drift from the GPS velocity, the heading's from the
  // magnetometer): within 4 sqrt(K_g N_g) = 7.0e-4 rad/s. The vertical accelerometer bias integrates into the
  // vertical velocity the GPS sees: within 4 sqrt(K_a N_a) = 2.0e-3 m/s^2.
  const double tol_g = bias_tolerance(c.gyro_noise_density, c.gyro_bias_walk);
  const double tol_z = bias_tolerance(c.accel_noise_density, c.accel_bias_walk);
  std::printf("static: gyro bias error %.2e %.2e %.2e rad/s (tol %.2e); accel z error %.2e m/s^2 (tol %.2e)\n",
              r.s.gyro_bias_rad_s[0] - kGyroBias[0], r.s.gyro_bias_rad_s[1] - kGyroBias[1],
              r.s.gyro_bias_rad_s[2] - kGyroBias[2], tol_g, r.s.accel_bias_m_s2[2] - kAccelBias[2], tol_z);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(r.s.gyro_bias_rad_s[i], kGyroBias[i], tol_g) << i;
  EXPECT_NEAR(r.s.accel_bias_m_s2[2], kAccelBias[2], tol_z);
  // The horizontal ones and the tilt enter the velocity alike at rest: what is observable is their sum, the
  // accelerometer's "up", b_a,h = g x tilt error; the tilt error stays inside the initial covariance's share of it.
  EXPECT_LT(r.final_error_rad, kAccelBias.head<2>().norm() / kG + 3.0 * c.attitude_sigma_rad);
  EXPECT_GT(r.s.gps_updates, 1000u);
  EXPECT_GT(r.s.mag_updates, 2000u);
}

TEST(AhrsEkf, ConstantYawRateMakesEveryBiasObservable) {
  const AhrsEkfConfig c;
  const double T = 180.0, r_yaw = 0.5;
  const RunResult r = fly(c, constant_rate(0.3, r_yaw), T, kGyroBias, kAccelBias, c.gyro_noise_density,
                          c.accel_noise_density, c.mag_noise, c.gps_velocity_noise_m_s, 12);
  // Turning, the body-fixed accelerometer bias turns in NED at r while the tilt error does not: the two separate.
  // The limit is the tilt's own wander at r (the gyro's walk, g N_g / r) or the accelerometer's noise, whichever is
  // larger, estimated as the two components of a phasor over T: sigma = max(g N_g / r, N_a) sqrt(2 / T), 1.8e-3 m/s^2
  // (or the walk's steady state, if larger).
  const double tol_h = std::max(bias_tolerance(c.accel_noise_density, c.accel_bias_walk),
                                4.0 * std::max(kG * c.gyro_noise_density / r_yaw, c.accel_noise_density) * std::sqrt(2.0 / T));
  const double tol_g = bias_tolerance(c.gyro_noise_density, c.gyro_bias_walk);
  const double tol_z = bias_tolerance(c.accel_noise_density, c.accel_bias_walk);
  const Eigen::Vector3d eg = r.s.gyro_bias_rad_s - kGyroBias, ea = r.s.accel_bias_m_s2 - kAccelBias;
  std::printf("turning: gyro bias error %.2e %.2e %.2e rad/s (tol %.2e); accel %.2e %.2e (tol %.2e) %.2e (tol %.2e) "
              "m/s^2; attitude error final %.2e, max after 10 s %.2e rad\n",
              eg[0], eg[1], eg[2], tol_g, ea[0], ea[1], tol_h, ea[2], tol_z, r.final_error_rad, r.max_error_rad);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(r.s.gyro_bias_rad_s[i], kGyroBias[i], tol_g) << i;
  for (int i = 0; i < 2; ++i) EXPECT_NEAR(r.s.accel_bias_m_s2[i], kAccelBias[i], tol_h) << i;
  EXPECT_NEAR(r.s.accel_bias_m_s2[2], kAccelBias[2], tol_z);
  // Attitude: the accelerometer bias known to tol_h, the tilt to tol_h / g; the heading from the magnetometer.
  EXPECT_LT(r.final_error_rad, tol_h / kG + 4.0 * c.mag_noise);
}

TEST(AhrsEkf, WithoutTheBiasStatesTheTiltKeepsTheAccelerometersError) {
  // The check above can fail: with the accelerometer-bias states pinned (no initial variance, no walk) the estimate
  // takes the biased "up", the tilt error b_a,h / g = 1.3e-2 rad, even while turning.
  AhrsEkfConfig c;
  c.accel_bias_sigma_m_s2 = 0.0;
  c.accel_bias_walk = 0.0;
  const RunResult r = fly(c, constant_rate(0.3, 0.5), 120.0, Eigen::Vector3d::Zero(), kAccelBias,
                          c.gyro_noise_density, c.accel_noise_density, c.mag_noise, c.gps_velocity_noise_m_s, 13);
  const AhrsEkfConfig with;
  const RunResult w = fly(with, constant_rate(0.3, 0.5), 120.0, Eigen::Vector3d::Zero(), kAccelBias,
                          with.gyro_noise_density, with.accel_noise_density, with.mag_noise,
                          with.gps_velocity_noise_m_s, 13);
  std::printf("pinned accel bias: attitude error %.2e rad; estimated: %.2e rad\n", r.final_error_rad, w.final_error_rad);
  EXPECT_GT(r.final_error_rad, 3.0 * w.final_error_rad);
}

TEST(AhrsEkf, ConingMotionFollowsTheAnalyticAttitude) {
  // C(t) = A(t) B A(t)^T, A = Rz(W t), B = Rx(beta): the body's z axis cones at W with half-angle beta. Its body rate,
  // from C^T C' = [w x]: w(t) = W A(t) (B^T e_z - e_z). Noise-free sensors, no biases.
  const double w_cone = 2.0 * M_PI * 1.0, beta = 0.1;
  const auto coning = [=](double t) {
    const auto a = [&](double tt) { return Eigen::AngleAxisd(w_cone * tt, Eigen::Vector3d::UnitZ()).toRotationMatrix(); };
    const Eigen::Matrix3d b = Eigen::AngleAxisd(beta, Eigen::Vector3d::UnitX()).toRotationMatrix();
    const double tm = t - 0.5 * kDt;  // the rate held over the step: the one at its middle
    const Eigen::Vector3d ez = Eigen::Vector3d::UnitZ();
    return Truth{a(t) * b * a(t).transpose(), w_cone * a(tm) * (b.transpose() * ez - ez)};
  };
  AhrsEkfConfig c;
  const RunResult r = fly(c, coning, 60.0, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), 0.0, 0.0, 1e-9, 1e-9, 14);
  // Holding the mid-step rate over each step leaves a coning drift of about W beta^2 (W dt)^2 / 12 = 2.0e-5 rad/s
  // (Savage, Strapdown Analytics, Sec. 7.1.1.1); left uncorrected for the 60 s: 1.2e-3 rad. The filter must do
  // better than that, its measurements holding the attitude.
  const double drift = w_cone * beta * beta * std::pow(w_cone * kDt, 2) / 12.0;
  std::printf("coning: max error after 10 s %.2e rad, final %.2e rad (open-loop drift bound %.2e rad)\n",
              r.max_error_rad, r.final_error_rad, drift * 60.0);
  EXPECT_LT(r.max_error_rad, drift * 60.0);
}

TEST(AhrsEkf, NoAidingFallsBackOnGravity) {
  // No GPS at all: the accelerometer is the tilt's reference; at rest with no bias the tilt stays at the noise's.
  AhrsEkfConfig c;
  AhrsEkfState s;
  reset(c, s, Eigen::Vector3d(0.05, -0.03, 0.2));
  const Eigen::Matrix3d truth = (Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitZ()) *
                                 Eigen::AngleAxisd(-0.03, Eigen::Vector3d::UnitY()) *
                                 Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitX())).toRotationMatrix();
  for (int k = 0; k < 3000; ++k)
    update(c, s, false, Eigen::Vector3d::Zero(), true, truth.transpose() * Eigen::Vector3d(0, 0, -kG), true,
           truth.transpose() * field(), true, k % 5 == 0, field(), nullptr, kDt);
  EXPECT_GT(s.gravity_updates, 2900u);
  EXPECT_EQ(s.gps_updates, 0u);
  EXPECT_LT(angle_between(s.body_to_ned.toRotationMatrix(), truth), 1e-6);
  EXPECT_TRUE(s.covariance.allFinite());
}

TEST(AhrsEkf, ValidateNamesTheKey) {
  AhrsEkfConfig c;
  EXPECT_EQ(validate(c), nullptr);
  c.mag_noise = 0.0;
  ASSERT_NE(validate(c), nullptr);
  EXPECT_EQ(std::string(validate(c)).rfind("ekf_mag_noise", 0), 0u);
}

}  // namespace
}  // namespace helisim::sensors
