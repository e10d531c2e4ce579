// The AHRS's complementary filter (sensors/ahrs.hpp) at analytic points: a constant gyro bias removed with no steady
// error along the linear loop s^2 + k_a s + k_i, the magnetometer correcting the heading only, a steady rotation
// tracked, invalid readings left out; GPS-velocity aiding: a constant acceleration tilts the gravity-referenced
// estimate by the analytic atan(a/g) and the aided one by nothing (to the GPS noise), a coordinated turn and a
// sinusoidal acceleration are followed, and a lost GPS falls back to gravity.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>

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
  c.estimator = AhrsEstimator::kMahony;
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
  c.estimator = AhrsEstimator::kMahony;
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
  c.estimator = AhrsEstimator::kMahony;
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

/// One flight for the aiding: the truth's Euler angles, body rates, specific force in NED and velocity at time t;
/// ideal gyro, accelerometer (dated t) and magnetometer at 100 Hz, a GPS velocity fix every 0.1 s with a 50 ms latency
/// and gps_sigma white noise (seeded). `gps_lost_s`: no valid fix after it; `misdated`: the fixes dated at their output
/// time (the latency ignored). Returns the largest tilt error (roll, pitch) over [from_s, to_s].
struct Motion {
  std::function<Eigen::Vector3d(double)> euler, rates, f_ned, v_ned;
};
double tilt_error(const AhrsFilterConfig& c, AhrsFilterState& s, const Motion& m, double to_s, double from_s,
                  double gps_sigma, double gps_lost_s = INFINITY, bool misdated = false, Eigen::Vector3d* worst_axes = nullptr) {
  std::mt19937_64 rng(15);
  std::normal_distribution<double> n(0.0, 1.0);
  reset(s, m.euler(0.0));
  const double dt = 0.01, latency = 0.05;
  Eigen::Vector3d fix = m.v_ned(-latency);
  double fix_time = -latency, worst = 0.0;
  Eigen::Vector3d axes = Eigen::Vector3d::Zero();
  const int steps = static_cast<int>(std::lround(to_s / dt));
  for (int k = 1; k <= steps; ++k) {
    const double t = k * dt;
    AhrsAidingInput in;
    in.accel_time_s = t;
    in.accel_fresh = true;
    in.gps_fresh = k % 10 == 5;  // the fix of t - 50 ms reaches the output at t
    if (in.gps_fresh) {
      fix_time = t - latency;
      fix = m.v_ned(fix_time) + gps_sigma * Eigen::Vector3d(n(rng), n(rng), n(rng));
    }
    in.gps_velocity_ned_m_s = fix;
    in.gps_sample_time_s = misdated ? (in.gps_fresh ? t : fix_time + latency) : fix_time;
    in.gps_valid = t < gps_lost_s;
    const Eigen::Vector3d e = m.euler(t);
    const Eigen::Vector3d est = update(c, s, m.rates(t), true, body_from_ned(e) * m.f_ned(t), true, field_body(e), true,
                                       kField.normalized(), &in, dt);
    if (t >= from_s) {
      const Eigen::Vector3d d(std::abs(est[0] - e[0]), std::abs(est[1] - e[1]), 0.0);
      axes = axes.cwiseMax(d);
      worst = std::max(worst, std::max(d[0], d[1]));
    }
  }
  if (worst_axes) *worst_axes = axes;
  return worst;
}

/// Level, heading 0.3 rad, accelerating along the heading at a (a kinematic truth: attitude held, no rotation), so
/// the tilt is about the body's y axis: a pitch error.
Motion constant_acceleration(double a) {
  const Eigen::Vector3d e(0.0, 0.0, 0.3), along(std::cos(0.3), std::sin(0.3), 0.0);
  return {[e](double) { return e; }, [](double) { return Eigen::Vector3d::Zero(); },
          [a, along](double) { return Eigen::Vector3d(a * along + Eigen::Vector3d(0, 0, -kG)); },
          [a, along](double t) { return Eigen::Vector3d((5.0 + a * t) * along); }};
}

TEST(AhrsAiding, AConstantAccelerationTiltsTheGravityEstimateByAtanAOverGAndTheAidedOneByNothing) {
  // Gravity-referenced, the filter settles where its "up" lies along the specific force (a, 0, -g): a pitch error of
  // exactly atan(a/g) (e = 0 there, so no bias is learned). Tolerance 1e-3 rad: the accelerometer is ideal here, the
  // loop's slow mode (pole k_i / k_a = 0.04 1/s) has decayed to e^-8 of the 0.2 rad step by 200 s.
  const double a = 2.0, analytic = std::atan(a / kG);
  AhrsFilterConfig c;
  c.estimator = AhrsEstimator::kMahony;
  c.gps_aiding = false;
  AhrsFilterState s;
  Eigen::Vector3d axes;
  tilt_error(c, s, constant_acceleration(a), 300.0, 200.0, 0.02, INFINITY, false, &axes);
  EXPECT_NEAR(axes[1], analytic, 1e-3) << "unaided pitch error";
  // Aided: the reference is the GPS velocity's derivative minus g, so the error is the GPS noise's only. 2 cm/s per
  // fix differenced over 0.1 s and low-passed by the k_a loop: the differences telescope, leaving about
  // k_a sigma_v / g = 1.0e-3 rad 1-sigma, new at each fix: over the last 100 s (2 axes x 1000 fixes, whose largest
  // is ~3.5 sigma) 5e-3 rad (5 sigma, 2.5 % of atan(a/g)).
  c.gps_aiding = true;
  const double aided = tilt_error(c, s, constant_acceleration(a), 300.0, 200.0, 0.02);
  std::printf("constant acceleration %.1f m/s^2: unaided pitch error %.5f rad (atan(a/g) = %.5f), aided max tilt "
              "error %.2e rad\n", a, axes[1], analytic, aided);
  EXPECT_LT(aided, 5e-3);
  EXPECT_GT(s.aided_intervals, 2900u);  // every 0.1 s interval but the first
  // The GPS lost at 300 s: after 5 interval lengths the aiding is stale, gravity is the reference again and the
  // error returns to atan(a/g) (same tolerance as above, 200 s after the loss).
  c.gps_aiding = true;
  tilt_error(c, s, constant_acceleration(a), 500.0, 450.0, 0.02, 300.0, false, &axes);
  EXPECT_NEAR(axes[1], analytic, 1e-3) << "after the GPS loss";
  EXPECT_FALSE(s.aided);
}

TEST(AhrsAiding, ACoordinatedTurnIsFollowedAided) {
  // 10 m/s, turning right at 0.2 rad/s: a = V w = 2 m/s^2 towards the centre, bank phi = atan(a/g), the specific force
  // along the body's -z, body rates (0, w sin phi, w cos phi). The aided reference's mean over each interval equals
  // the accelerometer's resolved mean exactly (both are dv/dt - g), so only the 2 cm/s GPS noise is left: the 5e-3 rad
  // of the test above. Gravity-referenced, the turn's acceleration tilts the estimate by tenths of a radian.
  const double v = 10.0, w = 0.2, a = v * w, phi = std::atan(a / kG);
  const Motion turn{[=](double t) { return Eigen::Vector3d(phi, 0.0, std::remainder(w * t, 2 * M_PI)); },
                    [=](double) { return Eigen::Vector3d(0.0, w * std::sin(phi), w * std::cos(phi)); },
                    [=](double t) { return Eigen::Vector3d(-a * std::sin(w * t), a * std::cos(w * t), -kG); },
                    [=](double t) { return Eigen::Vector3d(v * std::cos(w * t), v * std::sin(w * t), 0.0); }};
  AhrsFilterConfig c;
  c.estimator = AhrsEstimator::kMahony;
  AhrsFilterState s;
  const double aided = tilt_error(c, s, turn, 200.0, 100.0, 0.02);
  EXPECT_LT(aided, 5e-3);
  c.gps_aiding = false;
  const double unaided = tilt_error(c, s, turn, 200.0, 100.0, 0.02);
  std::printf("coordinated turn, phi = %.4f rad: max tilt error aided %.2e rad, unaided %.4f rad\n", phi, aided, unaided);
  EXPECT_GT(unaided, 0.25 * phi);
}

TEST(AhrsAiding, TheFixesLatencyIsAccountedFor) {
  // Level, accelerating north as 3 sin(2 t) m/s^2; noise-free GPS. Dated at their sample times the fixes' differences
  // match the accelerometer's interval means exactly: the error is the step's rounding (1e-4 rad). Dated 50 ms late
  // the reference leads by 0.1 rad of phase: a reference error of (3/g) 0.1 = 0.03 rad at 2 rad/s, passed by the
  // k_a = 0.5 rad/s loop as about k_a/w = 1/4 of it, 7.6e-3 rad: more than 3e-3.
  const double amp = 3.0, w = 2.0;
  const Motion sine{[](double) { return Eigen::Vector3d::Zero(); }, [](double) { return Eigen::Vector3d::Zero(); },
                    [=](double t) { return Eigen::Vector3d(amp * std::sin(w * t), 0.0, -kG); },
                    [=](double t) { return Eigen::Vector3d(-amp / w * std::cos(w * t), 0.0, 0.0); }};
  AhrsFilterConfig c;
  c.estimator = AhrsEstimator::kMahony;
  AhrsFilterState s;
  const double dated = tilt_error(c, s, sine, 60.0, 30.0, 0.0);
  ASSERT_GT(s.aided_intervals, 590u);
  const double misdated = tilt_error(c, s, sine, 60.0, 30.0, 0.0, INFINITY, true);
  std::printf("sinusoidal acceleration: max tilt error %.2e rad dated, %.2e rad misdated by the latency\n", dated, misdated);
  EXPECT_LT(dated, 1e-4);
  EXPECT_GT(misdated, 3e-3);
}

}  // namespace
}  // namespace helisim::sensors
