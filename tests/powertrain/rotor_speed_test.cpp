// Rotor speed with engine and governor: analytic points (free-wheel deceleration, fixed-throttle equilibrium),
// the governor's zero steady-state error after a load step, its small-signal response against the linearized
// closed loop integrated independently, anti-windup, no allocation.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "allocation_counter.hpp"
#include "helisim/powertrain/rotor_speed.hpp"

namespace helisim::powertrain {
namespace {

TEST(RotorSpeed, FreeWheelDeceleratesAtLoadOverInertia) {
  RotorSpeedConfig c;
  c.governor_enabled = false;
  RotorSpeedState s;
  reset(c, s, 0.0);  // engine torque 0, throttle 0
  const double q = 50.0, dt = 0.01;
  for (int k = 1; k <= 100; ++k) {
    const double w = step(c, s, q, dt);
    // dOmega/dt = -Q / I exactly (no engine torque): rounding only.
    EXPECT_NEAR(w, c.nominal_rad_s - q / c.inertia_kg_m2 * k * dt, 1e-10);
  }
}

TEST(RotorSpeed, FixedThrottleSettlesWherePowerBalances) {
  RotorSpeedConfig c;
  c.governor_failure_s = 0.0;
  c.failure_throttle = 0.6;
  RotorSpeedState s;
  reset(c, s, 60.0);
  apply_events(c, s, 0.0);
  for (int k = 0; k < 20000; ++k) step(c, s, 60.0, 0.01);
  // throttle P_max / Omega = Q  ->  Omega* = 0.6 * 9000 / 60 = 90 rad/s.
  EXPECT_NEAR(s.omega_rad_s, c.failure_throttle * c.engine_max_power_w / 60.0, 1e-6);
}

TEST(RotorSpeed, GovernorRecoversTheNominalSpeedAfterALoadStep) {
  RotorSpeedConfig c;
  RotorSpeedState s;
  reset(c, s, 50.0);
  double lowest = s.omega_rad_s;
  for (int k = 0; k < 3000; ++k) lowest = std::min(lowest, step(c, s, 60.0, 0.01));  // +10 N m at t = 0, 30 s
  EXPECT_NEAR(s.omega_rad_s, c.nominal_rad_s, 1e-6);                                // PI: no steady error
  EXPECT_NEAR(s.throttle, 60.0 * c.nominal_rad_s / c.engine_max_power_w, 1e-6);    // power balance
  EXPECT_LT(lowest, c.nominal_rad_s - 0.1);                                          // it did droop
  std::printf("load step 50 -> 60 N m: droop to %.3f rad/s (nominal %.3f), recovered %.6f\n", lowest, c.nominal_rad_s,
              s.omega_rad_s);
}

TEST(RotorSpeed, SmallLoadStepFollowsTheLinearizedClosedLoop) {
  // Linearized about Omega_0, Q_0, states dw, dq, z = int e (e = -dw), load step dQ_L:
  //   I dw' = dq - dQ_L,   tau_e dq' = dQ_cmd - dq,   dQ_cmd = (P / W0) dth - (Q0 / W0) dw,   dth = -kp dw + ki z,
  //   z' = -dw;  integrated here with RK4 at 0.1 ms, independently of the library.
  RotorSpeedConfig c;
  const double q0 = 50.0, dql = 0.5, W0 = c.nominal_rad_s, P = c.engine_max_power_w, I = c.inertia_kg_m2,
               te = c.engine_time_constant_s;
  RotorSpeedState s;
  reset(c, s, q0);
  double dw = 0, dq = 0, z = 0, worst = 0, peak = 0;
  const double h = 1e-4;  // RK4 at 0.1 ms for the reference
  auto f = [&](double w, double q, double zz, double& fw, double& fq, double& fz) {
    const double dth = -c.governor_kp_per_rad_s * w + c.governor_ki_per_rad * zz;
    fw = (q - dql) / I;
    fq = ((P / W0) * dth - (q0 / W0) * w - q) / te;
    fz = -w;
  };
  for (int k = 0; k < 1000; ++k) {  // 10 s
    step(c, s, q0 + dql, 0.01);
    for (int j = 0; j < 100; ++j) {
      double a1, b1, c1, a2, b2, c2, a3, b3, c3, a4, b4, c4;
      f(dw, dq, z, a1, b1, c1);
      f(dw + h / 2 * a1, dq + h / 2 * b1, z + h / 2 * c1, a2, b2, c2);
      f(dw + h / 2 * a2, dq + h / 2 * b2, z + h / 2 * c2, a3, b3, c3);
      f(dw + h * a3, dq + h * b3, z + h * c3, a4, b4, c4);
      dw += h / 6 * (a1 + 2 * a2 + 2 * a3 + a4);
      dq += h / 6 * (b1 + 2 * b2 + 2 * b3 + b4);
      z += h / 6 * (c1 + 2 * c2 + 2 * c3 + c4);
    }
    worst = std::max(worst, std::abs((s.omega_rad_s - W0) - dw));
    peak = std::max(peak, std::abs(dw));
  }
  // 1% load step: nonlinearity O(dw / W0) of the droop, and the governor's sampling at 100 Hz (a ZOH of a loop
  // with ~4 rad/s crossover: phase lag 0.02 rad): 5% of the peak droop.
  EXPECT_LT(worst, 0.05 * peak);
  std::printf("0.5 N m step: peak droop %.5f rad/s, largest difference to the linear closed loop %.6f rad/s\n", peak,
              worst);
}

TEST(RotorSpeed, SwitchedOffTheGovernorHoldsTheThrottle) {
  RotorSpeedConfig c;
  c.governor_off_s = 1.0;
  RotorSpeedState s;
  reset(c, s, 50.0);
  const double trim_throttle = s.throttle;
  apply_events(c, s, 0.5);
  for (int k = 0; k < 100; ++k) step(c, s, 50.0, 0.01);
  EXPECT_TRUE(s.governor_active);
  apply_events(c, s, 1.0);
  EXPECT_FALSE(s.governor_active);
  for (int k = 0; k < 20000; ++k) step(c, s, 55.0, 0.01);
  EXPECT_DOUBLE_EQ(s.throttle, trim_throttle);
  // Held throttle, constant load: Omega* = throttle P_max / Q.
  EXPECT_NEAR(s.omega_rad_s, trim_throttle * c.engine_max_power_w / 55.0, 1e-6);
}

TEST(RotorSpeed, ThrottleSaturatesWithoutWindup) {
  RotorSpeedConfig c;
  RotorSpeedState s;
  reset(c, s, 50.0);
  for (int k = 0; k < 500; ++k) step(c, s, 200.0, 0.01);  // beyond P_max / Omega_0 = 98.8 N m: the rotor slows
  EXPECT_DOUBLE_EQ(s.throttle, 1.0);
  const double integral = s.error_integral_rad;
  for (int k = 0; k < 500; ++k) step(c, s, 200.0, 0.01);
  EXPECT_DOUBLE_EQ(s.error_integral_rad, integral);  // frozen while saturated
  for (int k = 0; k < 6000; ++k) step(c, s, 50.0, 0.01);
  EXPECT_NEAR(s.omega_rad_s, c.nominal_rad_s, 1e-3);  // and recovers once the load is back
}

TEST(RotorSpeed, StepAllocatesNothing) {
  RotorSpeedConfig c;
  RotorSpeedState s;
  reset(c, s, 50.0);
  const long before = helisim::test::allocations();
  for (int k = 0; k < 10000; ++k) step(c, s, 50.0 + std::sin(0.01 * k), 0.01);
  EXPECT_EQ(helisim::test::allocations() - before, 0);
  EXPECT_TRUE(validate(c).empty());
}

}  // namespace
}  // namespace helisim::powertrain
