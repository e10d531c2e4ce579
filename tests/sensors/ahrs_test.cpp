// The AHRS's complementary filter (sensors/ahrs.hpp) at analytic points: a constant gyro bias removed with no steady
// error along the linear loop s^2 + k_a s + k_i, the magnetometer correcting the heading only, a steady rotation
// tracked, invalid readings left out.
#include <gtest/gtest.h>

#include <cmath>

#include "helisim/flight_model/kinematics.hpp"
#include "helisim/sensors/ahrs.hpp"

namespace helisim::sensors {
namespace {

constexpr double kG = 9.80665;
const Eigen::Vector3d kField(0.5, 0.1, 0.86);  // a unit-ish field with inclination and declination

/// What an ideal accelerometer and magnetometer read at rest at these Euler angles.
Eigen::Vector3d at_rest_accel(const Eigen::Vector3d& e) { return body_from_ned(e) * Eigen::Vector3d(0, 0, -kG); }
Eigen::Vector3d field_body(const Eigen::Vector3d& e) { return body_from_ned(e) * kField.normalized(); }

TEST(Ahrs, AGyroBiasStepFollowsTheLinearLoopAndIsRemoved) {
  // e' = b - b_hat - k_a e, b_hat' = k_i e: e(t) = b (e^{r1 t} - e^{r2 t}) / (r1 - r2), r the roots of
  // s^2 + k_a s + k_i. At 100 Hz the filter's step (explicit in the correction) shifts it by O(k_a dt) = 0.5 %: 2 %.
  AhrsFilterConfig c;
  c.enabled = true;
  AhrsFilterState s;
  const Eigen::Vector3d truth(0.0, 0.0, 0.3);
  reset(s, truth);
  const double b = 0.01, dt = 0.01;
  const double disc = std::sqrt(c.accel_gain_rad_s * c.accel_gain_rad_s - 4 * c.bias_gain_rad_s2);
  const double r1 = 0.5 * (-c.accel_gain_rad_s + disc), r2 = 0.5 * (-c.accel_gain_rad_s - disc);
  double peak = 0.0, worst = 0.0;
  for (int k = 1; k <= 60000; ++k) {
    const Eigen::Vector3d est = update(c, s, Eigen::Vector3d(b, 0, 0), true, at_rest_accel(truth), true,
                                       field_body(truth), true, kField.normalized(), dt);
    const double t = k * dt, expected = b * (std::exp(r1 * t) - std::exp(r2 * t)) / (r1 - r2);
    peak = std::max(peak, std::abs(est[0]));
    worst = std::max(worst, std::abs(est[0] - expected));
  }
  EXPECT_LT(worst, 0.02 * peak) << "peak " << peak;
  EXPECT_NEAR(peak, b / c.accel_gain_rad_s, 0.2 * b / c.accel_gain_rad_s);  // ~ b / k_a for an overdamped loop
  // After 600 s (26 slow time constants of 23 s) the bias is learned and the error is gone.
  EXPECT_NEAR(s.gyro_bias_rad_s[0], b, 1e-8);
  EXPECT_NEAR(euler(s)[0], 0.0, 1e-8);
  EXPECT_NEAR(euler(s)[2], truth[2], 1e-8);
}

TEST(Ahrs, TheMagnetometerCorrectsTheHeadingOnly) {
  // A 0.05 rad heading error at the start: the correction turns the estimate about its vertical, so roll and pitch
  // stay where they are (to rounding). The heading error follows the loop s^2 + k_m s + k_i from e(0) = e0,
  // e'(0) = -k_m e0 (no bias estimate yet): e(t) = A e^{r1 t} + B e^{r2 t}, to 2 % of e0 (sin e = e to 0.04 %, and
  // the step's explicit correction, O(k_m dt) = 0.5 %).
  AhrsFilterConfig c;
  c.enabled = true;
  AhrsFilterState s;
  const Eigen::Vector3d truth(0.1, -0.05, 1.0);
  const double e0 = 0.05;
  reset(s, Eigen::Vector3d(0.1, -0.05, 1.0 + e0));
  const double disc = std::sqrt(c.mag_gain_rad_s * c.mag_gain_rad_s - 4 * c.bias_gain_rad_s2);
  const double r1 = 0.5 * (-c.mag_gain_rad_s + disc), r2 = 0.5 * (-c.mag_gain_rad_s - disc);
  const double a = e0 * (-c.mag_gain_rad_s - r2) / (r1 - r2), b = e0 - a;
  double tilt = 0.0, worst = 0.0;
  for (int k = 1; k <= 6000; ++k) {
    const Eigen::Vector3d est = update(c, s, Eigen::Vector3d::Zero(), true, at_rest_accel(truth), true,
                                       field_body(truth), true, kField.normalized(), 0.01);
    tilt = std::max(tilt, std::max(std::abs(est[0] - truth[0]), std::abs(est[1] - truth[1])));
    const double t = 0.01 * k;
    worst = std::max(worst, std::abs(est[2] - truth[2] - (a * std::exp(r1 * t) + b * std::exp(r2 * t))));
  }
  EXPECT_LT(tilt, 1e-9);
  EXPECT_LT(worst, 0.02 * e0);
}

TEST(Ahrs, ASteadyTurnIsTrackedAndInvalidReadingsAreLeftOut) {
  // Level, yawing at 0.5 rad/s: ideal sensors, the estimate follows the truth to rounding (the quaternion is
  // integrated exactly for a constant rate).
  AhrsFilterConfig c;
  c.enabled = true;
  AhrsFilterState s;
  reset(s, Eigen::Vector3d::Zero());
  double worst = 0.0;
  for (int k = 1; k <= 2000; ++k) {
    const Eigen::Vector3d truth(0, 0, std::remainder(0.5 * 0.01 * k, 2 * M_PI));
    const Eigen::Vector3d est = update(c, s, Eigen::Vector3d(0, 0, 0.5), true, at_rest_accel(truth), true,
                                       field_body(truth), true, kField.normalized(), 0.01);
    worst = std::max(worst, std::abs(std::remainder(est[2] - truth[2], 2 * M_PI)) + std::abs(est[0]) + std::abs(est[1]));
  }
  EXPECT_LT(worst, 1e-9);
  // A bad accelerometer (dropout, NaN) and magnetometer are left out: the gyro alone integrates.
  const Eigen::Vector3d before = euler(s);
  const Eigen::Vector3d nan = Eigen::Vector3d::Constant(std::nan(""));
  const Eigen::Vector3d est = update(c, s, Eigen::Vector3d(0.1, 0, 0), true, nan, true, Eigen::Vector3d(5, 5, 5),
                                     false, kField.normalized(), 0.01);
  EXPECT_NEAR(est[0] - before[0], 0.001, 1e-9);
  EXPECT_TRUE(s.gyro_bias_rad_s.isZero());
  // No valid gyro: the estimate holds.
  EXPECT_EQ(update(c, s, nan, true, at_rest_accel(Eigen::Vector3d::Zero()), true, field_body(Eigen::Vector3d::Zero()),
                   true, kField.normalized(), 0.01),
            est);
}

}  // namespace
}  // namespace helisim::sensors
