// Servo channel: exact step responses against the analytic solutions, rate-limit slope, free-play dead band, pure
// delay by cross-correlation, position limits, no allocation.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "allocation_counter.hpp"
#include "helisim/actuators/servo.hpp"
#include "helisim/random/normal.hpp"

namespace helisim::actuators {
namespace {

ServoConfig plain() {
  ServoConfig c;
  c.delay_s = 0.0;
  c.rate_limit_rad_s = 0.0;
  c.free_play_rad = 0.0;
  return c;
}

TEST(Servo, FirstOrderStepIsTheAnalyticResponse) {
  ServoConfig c = plain();
  c.time_constant_s = 0.07;
  ServoState s;
  reset(c, s, 0.0);
  const double dt = 0.01, step = 0.2;
  for (int k = 1; k <= 100; ++k) {
    const double y = actuators::step(c, s, step, dt);
    // Held input: the ZOH step is the exact solution, so only rounding separates them.
    EXPECT_NEAR(y, step * (1.0 - std::exp(-k * dt / c.time_constant_s)), 1e-14) << k;
  }
}

double analytic_second_order(double wn, double z, double t) {
  if (z < 1.0) {
    const double wd = wn * std::sqrt(1.0 - z * z);
    return 1.0 - std::exp(-z * wn * t) * (std::cos(wd * t) + z / std::sqrt(1.0 - z * z) * std::sin(wd * t));
  }
  if (z == 1.0) return 1.0 - std::exp(-wn * t) * (1.0 + wn * t);
  const double r1 = -wn * (z - std::sqrt(z * z - 1.0)), r2 = -wn * (z + std::sqrt(z * z - 1.0));
  return 1.0 + (r2 * std::exp(r1 * t) - r1 * std::exp(r2 * t)) / (r1 - r2);
}

TEST(Servo, SecondOrderStepIsTheAnalyticResponse) {
  for (double zeta : {0.3, 0.7, 1.0, 2.0}) {
    ServoConfig c = plain();
    c.order = LagOrder::kSecond;
    c.natural_frequency_rad_s = 25.0;
    c.damping_ratio = zeta;
    ServoState s;
    reset(c, s, 0.0);
    const double dt = 0.01, step = 0.1;
    double peak = 0.0;
    for (int k = 1; k <= 200; ++k) {
      const double y = actuators::step(c, s, step, dt);
      peak = std::max(peak, y);
      // Exact discretization vs the textbook step response: rounding only (1e-12 of a 0.1 rad step).
      EXPECT_NEAR(y, step * analytic_second_order(c.natural_frequency_rad_s, zeta, k * dt), 1e-12) << zeta << " " << k;
    }
    if (zeta < 1.0) {  // overshoot exp(-pi zeta / sqrt(1 - zeta^2)), sampled at 100 Hz: within 2% of the step
      EXPECT_NEAR(peak / step - 1.0, std::exp(-M_PI * zeta / std::sqrt(1.0 - zeta * zeta)), 0.02);
    }
  }
}

TEST(Servo, RateLimitGivesTheConfiguredSlope) {
  for (auto order : {LagOrder::kFirst, LagOrder::kSecond}) {
    ServoConfig c = plain();
    c.order = order;
    c.time_constant_s = 0.01;
    c.natural_frequency_rad_s = 100.0;
    c.rate_limit_rad_s = 1.5;
    ServoState s;
    reset(c, s, 0.0);
    const double dt = 0.01;
    double previous = 0.0;
    // A 0.3 rad step: the fast lag alone would move 0.3 rad in a few steps, the limit allows 0.015 rad per step.
    for (int k = 1; k <= 15; ++k) {
      const double y = actuators::step(c, s, 0.3, dt);
      EXPECT_NEAR((y - previous) / dt, c.rate_limit_rad_s, 1e-9) << k;  // saturated: slope = limit exactly
      previous = y;
    }
  }
}

TEST(Servo, FreePlayIsADeadBandOfTheConfiguredWidth) {
  ServoConfig c = plain();
  c.order = LagOrder::kNone;
  c.free_play_rad = 0.02;
  ServoState s;
  reset(c, s, 0.0);
  const double dt = 0.01;
  // Up to 0.1 rad: the output lags the command by b/2 once the gap is taken up.
  for (int k = 0; k <= 100; ++k) actuators::step(c, s, 0.001 * k, dt);
  EXPECT_NEAR(s.output_rad, 0.1 - 0.5 * c.free_play_rad, 1e-12);
  // Reversal: the output does not move until the command has come back by the full width b.
  double reversal_travel = -1.0;
  for (int k = 1; k <= 400; ++k) {
    const double command = 0.1 - 0.0001 * k;
    const double before = s.output_rad;
    const double y = actuators::step(c, s, command, dt);
    if (y < before - 1e-12 && reversal_travel < 0.0) reversal_travel = 0.1 - command;
  }
  // Measured dead band within one command increment (1e-4 rad) of b.
  EXPECT_NEAR(reversal_travel, c.free_play_rad, 1e-4 + 1e-12);
}

TEST(Servo, PureDelayMeasuredByCrossCorrelation) {
  ServoConfig c = plain();
  c.order = LagOrder::kNone;
  c.min_rad = -10.0;
  c.max_rad = 10.0;
  for (double delay : {0.03, 0.05, 0.1}) {
    c.delay_s = delay;
    ServoState s;
    reset(c, s, 0.0);
    helisim::random::NormalRng rng(42);
    const double dt = 0.01;
    std::vector<double> in(4000), out(4000);
    for (std::size_t k = 0; k < in.size(); ++k) {
      in[k] = rng.normal();
      out[k] = actuators::step(c, s, in[k], dt);
    }
    int best = -1;
    double best_corr = -1e300;
    for (int lag = 0; lag < 30; ++lag) {
      double corr = 0.0;
      for (std::size_t k = lag; k < in.size(); ++k) corr += in[k - lag] * out[k];
      if (corr > best_corr) best_corr = corr, best = lag;
    }
    // White input: the cross-correlation peaks at the delay, an integer number of 10 ms steps here.
    EXPECT_EQ(best, static_cast<int>(std::lround(delay / dt))) << delay;
  }
}

TEST(Servo, FractionalDelayInterpolates) {
  ServoConfig c = plain();
  c.order = LagOrder::kNone;
  c.delay_s = 0.035;
  ServoState s;
  reset(c, s, 0.0);
  const double dt = 0.01;
  // A unit step at k = 0: with linear interpolation the output is 0 for 3 steps, 0.5 at the 4th, then 1
  // (half-step delay of 0.5 of a sample), i.e. its 50% crossing is at 3.5 steps = 35 ms.
  std::vector<double> y;
  for (int k = 0; k < 8; ++k) y.push_back(actuators::step(c, s, 0.1, dt));
  EXPECT_DOUBLE_EQ(y[2], 0.0);
  EXPECT_NEAR(y[3], 0.05, 1e-15);  // (1 - 0.5) * 0.1 + 0.5 * 0: rounding of 0.035 / 0.01 only
  EXPECT_DOUBLE_EQ(y[4], 0.1);
}

TEST(Servo, PositionLimitsHold) {
  ServoConfig c = plain();
  c.min_rad = -0.1;
  c.max_rad = 0.2;
  ServoState s;
  reset(c, s, 0.0);
  double y = 0.0;
  for (int k = 0; k < 500; ++k) y = actuators::step(c, s, 1.0, 0.01);
  EXPECT_DOUBLE_EQ(y, 0.2);
  for (int k = 0; k < 500; ++k) y = actuators::step(c, s, -1.0, 0.01);
  EXPECT_DOUBLE_EQ(y, -0.1);
}

TEST(Servo, NonFiniteCommandHoldsTheLast) {
  ServoConfig c = plain();
  c.order = LagOrder::kNone;
  ServoState s;
  reset(c, s, 0.0);
  actuators::step(c, s, 0.1, 0.01);
  EXPECT_DOUBLE_EQ(actuators::step(c, s, std::nan(""), 0.01), 0.1);
}

TEST(Servo, ValidateNamesTheKey) {
  ServoConfig c;
  c.delay_s = 10.0;
  EXPECT_EQ(validate(c, 0.01).rfind("delay_s", 0), 0u);
  c = ServoConfig{};
  c.min_rad = 1.0;
  EXPECT_EQ(validate(c, 0.01).rfind("min_rad", 0), 0u);
  EXPECT_TRUE(validate(ServoConfig{}, 0.01).empty());
}

TEST(Servo, StepAllocatesNothing) {
  ServoConfig c;
  c.order = LagOrder::kSecond;
  c.free_play_rad = 0.01;
  ServoState s;
  reset(c, s, 0.0);
  const long before = helisim::test::allocations();
  double sum = 0.0;
  for (int k = 0; k < 10000; ++k) sum += actuators::step(c, s, 0.1 * std::sin(0.01 * k), 0.01);
  EXPECT_EQ(helisim::test::allocations() - before, 0);
  EXPECT_TRUE(std::isfinite(sum));
}

}  // namespace
}  // namespace helisim::actuators
