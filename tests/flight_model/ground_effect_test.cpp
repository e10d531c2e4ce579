// Ground effect: the Cheeseman-Bennett ratio at analytic points, washout, image gain and clamping, and the flight
// model's use of it (the plant's trim in ground effect over terrain is tests/plant/plant_test.cpp's).
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "helisim/flight_model/ground_effect.hpp"
#include "helisim/flight_model/model.hpp"

namespace helisim {
namespace {

TEST(GroundEffect, CheesemanBennettAtAnalyticPoints) {
  const double r = 3.07 / 2.0;  // R-50 rotor radius [m]
  // z = R: 1 / (1 - 1/16) = 16/15 = 1.0667, the 1.067.
  EXPECT_NEAR(ground_effect_thrust_ratio(r, r), 16.0 / 15.0, 1e-14);
  EXPECT_NEAR(ground_effect_thrust_ratio(r, r), 1.067, 5e-4);  // 1.067 as quoted to 3 decimals
  EXPECT_NEAR(ground_effect_thrust_ratio(2 * r, r), 64.0 / 63.0, 1e-14);  // z = 2R: (R/4z)^2 = 1/64
  // Forward speed: V = v_i halves the image term; V = 3 v_i divides it by 10.
  EXPECT_NEAR(ground_effect_thrust_ratio(r, r, 5.0, 5.0), 1.0 / (1.0 - 1.0 / 32.0), 1e-14);
  EXPECT_NEAR(ground_effect_thrust_ratio(r, r, 15.0, 5.0), 1.0 / (1.0 - 1.0 / 160.0), 1e-14);
  // Clamped below z = 0.5 R at 1 / (1 - 1/4) = 4/3, never singular, on the ground or below it.
  for (double z : {0.5 * r, 0.3 * r, 0.25 * r, 0.0, -1.0}) EXPECT_NEAR(ground_effect_thrust_ratio(z, r), 4.0 / 3.0, 1e-14);
  // No terrain found, or no rotor: no ground effect.
  EXPECT_EQ(ground_effect_thrust_ratio(NAN, r), 1.0);
  EXPECT_EQ(ground_effect_thrust_ratio(INFINITY, r), 1.0);
  EXPECT_EQ(ground_effect_thrust_ratio(r, 0.0), 1.0);
  // Monotonic: more ground effect nearer the ground, fading to 1 far away.
  double last = 4.0 / 3.0 + 1e-12;
  for (double z = 0.5 * r; z < 20 * r; z += 0.05 * r) {
    const double k = ground_effect_thrust_ratio(z, r);
    EXPECT_LE(k, last);
    EXPECT_GE(k, 1.0);
    last = k;
  }
  EXPECT_LT(ground_effect_thrust_ratio(3 * r, r) - 1.0, 0.007);  // 1/(1 - 1/144) - 1 = 0.70 %
}

TEST(GroundEffect, TheImageGainScalesTheImageTermAndTheTableSwitchesItOff) {
  const double r = 1.535;
  GroundEffectConfig c;
  c.image_gain = 0.5;
  EXPECT_NEAR(ground_effect_thrust_ratio(r, r, 0.0, 0.0, c), 1.0 / (1.0 - 0.5 / 16.0), 1e-14);
  c.image_gain = 3.0;  // 3 (R/4z)^2 at the clamp 0.5 R is 0.75 < 0.9: not limited
  EXPECT_NEAR(ground_effect_thrust_ratio(0.5 * r, r, 0.0, 0.0, c), 1.0 / (1.0 - 0.75), 1e-14);
  c.clamp_height_ratio = 0.3;  // 3 (1/1.2)^2 = 2.08: held at 0.9, a ratio of 10
  EXPECT_NEAR(ground_effect_thrust_ratio(0.3 * r, r, 0.0, 0.0, c), 10.0, 1e-12);
  c = GroundEffectConfig{};
  c.forward_speed_washout = false;  // the hover ratio at any speed
  EXPECT_NEAR(ground_effect_thrust_ratio(r, r, 15.0, 5.0, c), 16.0 / 15.0, 1e-14);
  c.enabled = false;
  EXPECT_EQ(ground_effect_thrust_ratio(r, r, 0.0, 0.0, c), 1.0);
}

TEST(GroundEffect, SamePowerMoreThrustAsCheesemanBennettAssume) {
  // In hover (w_r = 0) the ratio must scale the thrust and leave the power: T_IGE v_i,IGE = T_OGE v_i,OGE.
  const Model model = build_model(*preset("r50"));
  Environment env = default_environment(model);
  StateVector x = StateVector::Zero(), xdot;
  ControlVector u;
  u << 0.1, 0.0, 0.0, 0.07;
  ModelOutputs oge, ige;
  derivatives(model, x, u, env, xdot, &oge);
  env.ground_effect_thrust_ratio = ground_effect_thrust_ratio(model.main_rotor.radius_m, model.main_rotor.radius_m);
  derivatives(model, x, u, env, xdot, &ige);
  EXPECT_NEAR(ige.thrust_mr_n / oge.thrust_mr_n, 16.0 / 15.0, 1e-12);  // z = R
  EXPECT_NEAR(ige.power_mr_w, oge.power_mr_w, 1e-9 * oge.power_mr_w);   // round-off only
}

TEST(GroundEffect, BadRatioInTheEnvironmentCountsAsNone) {
  const Model model = build_model(*preset("r50"));
  Environment env = default_environment(model);
  StateVector x = StateVector::Zero(), a, b;
  ControlVector u;
  u << 0.1, 0.0, 0.0, 0.07;
  derivatives(model, x, u, env, a);
  env.ground_effect_thrust_ratio = NAN;
  ModelOutputs out;
  derivatives(model, x, u, env, b, &out);
  EXPECT_TRUE(out.ground_effect_ratio_replaced);  // reported, not silent
  EXPECT_TRUE(b.allFinite());
  EXPECT_EQ((a - b).cwiseAbs().maxCoeff(), 0.0);
}

}  // namespace
}  // namespace helisim
