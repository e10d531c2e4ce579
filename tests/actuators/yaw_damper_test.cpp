// Yaw-damper gyro: sign, gain, switch, authority, washout; and the closed loop against the thesis's numbers.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "helisim/actuators/yaw_damper.hpp"
#include "reference_csv.hpp"

namespace helisim::actuators {
namespace {

TEST(YawDamper, OffByDefaultAndSwitchable) {
  YawDamperConfig c;
  YawDamperState s;
  EXPECT_EQ(step(c, s, 1.0, 0.01), 0.0);
  c.enabled = true;
  EXPECT_DOUBLE_EQ(step(c, s, 1.0, 0.01), -c.gain_rad_per_rad_s);  // opposes r (dr_dot/dcoll_TR > 0)
}

TEST(YawDamper, AuthorityClamps) {
  YawDamperConfig c;
  c.enabled = true;
  c.gain_rad_per_rad_s = 1.0;
  c.authority_rad = 0.05;
  YawDamperState s;
  EXPECT_DOUBLE_EQ(step(c, s, 3.0, 0.01), -0.05);
  EXPECT_DOUBLE_EQ(step(c, s, -3.0, 0.01), 0.05);
}

TEST(YawDamper, WashoutForgetsASteadyRate) {
  YawDamperConfig c;
  c.enabled = true;
  c.washout_time_constant_s = 1.0;
  YawDamperState s;
  double u = 0.0;
  for (int k = 1; k <= 300; ++k) {
    u = step(c, s, 0.5, 0.01);
    // High-pass of a step: -K r exp(-t / tau) exactly at the samples (ZOH low-pass); rounding only.
    EXPECT_NEAR(u, -c.gain_rad_per_rad_s * 0.5 * std::exp(-k * 0.01 / c.washout_time_constant_s), 1e-15);
  }
}

TEST(YawDamper, DefaultGainGivesTheFlightIdentifiedYawDamping) {
  // Appendix D (simulated, hover, control rotor, avionics): r_dot = F_rr r + G_r,collTR coll_TR;
  // Table 7.2 (flight, damper on): r_dot = -a r + b coll_TR(t - Td).
  const auto F = helisim::test::read_reference("appendix_d_F_hover_cr_avionics.csv");
  const auto G = helisim::test::read_reference("appendix_d_G_hover_cr_avionics.csv");
  const auto T = helisim::test::read_reference("table_7_2_identified_first_order.csv");
  const double f_rr = F.number("r", "r"), g_r = G.number("r", "coll_TR"), flight = T.number("r", "minus_a");
  YawDamperConfig c;
  c.enabled = true;
  YawDamperState s;
  // Closed loop with the damper, Euler-free: exact exponential of r_dot = (F_rr - G K) r is the target; simulate
  // with a 1 ms step and read the decay rate after 1 s.
  double r = 0.1;
  const double dt = 0.001;
  for (int k = 0; k < 1000; ++k) r += dt * (f_rr * r + g_r * step(c, s, r, dt));
  const double rate = std::log(r / 0.1) / 1.0;
  // Forward Euler at 1 ms: relative error ~ lambda dt / 2 = 0.1%; the default gain is rounded to 2 digits (1%).
  EXPECT_NEAR(rate, flight, 0.015 * std::abs(flight));
  std::printf("yaw damping with the damper: %.4f 1/s (Table 7.2: %.4f; without: %.4f)\n", rate, flight, f_rr);
}

}  // namespace
}  // namespace helisim::actuators
