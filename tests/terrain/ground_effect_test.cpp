// Ground effect: the Cheeseman-Bennett ratio at analytic points, washout and clamping, and trim in ground effect.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "helisim/flight_model/ground_effect.hpp"
#include "helisim/terrain/rotor_ground_effect.hpp"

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

TEST(GroundEffect, TrimCollectiveFallsWithHeightAboveGround) {
  const Model model = build_model(*preset("r50"));
  const Environment env = default_environment(model);
  terrain::BuiltinTerrain b;
  ASSERT_EQ(terrain::parse_builtin("builtin:flat:extent_m=20", b), "");
  const auto flat = terrain::make_embree_terrain(terrain::builtin_mesh(b));
  const double r = model.main_rotor.radius_m;
  const TrimResult oge = trim(model, env, TrimTarget{});
  ASSERT_TRUE(oge.converged);
  double previous = -1.0;
  // CG heights with the hub at z/R from ~0.6 to ~6.
  for (double h_agl : {0.5, 0.8, 1.0, 1.5, 2.0, 3.0, 5.0, 9.0}) {
    const terrain::GroundEffectTrim t = terrain::trim_in_ground_effect(model, env, TrimTarget{}, *flat, h_agl);
    ASSERT_TRUE(t.trim.converged) << t.trim.message;
    const double z = t.ground_effect.hub_height_agl_m;
    EXPECT_NEAR(z, h_agl + model.hub.above_m, 0.01 * model.hub.above_m) << h_agl;  // trim attitude < 0.1 rad
    EXPECT_NEAR(t.ground_effect.ratio, ground_effect_thrust_ratio(z, r, t.ground_effect.airspeed_m_s,
                                                                  t.trim.outputs.inflow_mr_m_s), 1e-9);
    const double coll = t.trim.controls[cx::coll_mr];
    EXPECT_GT(coll, previous) << "collective must rise with height, at " << h_agl << " m";
    EXPECT_LT(coll, oge.controls[cx::coll_mr]);
    // The rotor's own (out-of-ground-effect) thrust is the weight-balancing thrust divided by the ratio: the trimmed
    // total thrust equals the OGE trim's within the fuselage download change (< 1 %, the download uses v_i).
    EXPECT_NEAR(t.trim.outputs.thrust_mr_n, oge.outputs.thrust_mr_n, 0.01 * oge.outputs.thrust_mr_n);
    std::cout << "h_agl " << h_agl << " m, hub z/R " << z / r << ", ratio " << t.ground_effect.ratio
              << ", collective " << coll << " rad (OGE " << oge.controls[cx::coll_mr] << ")\n";
    previous = coll;
  }
}

TEST(GroundEffect, AOneMetreHoverHoldsOnlyInGroundEffect) {
  // The dynamics-service wiring, offline: each 10 ms step takes the ratio from the terrain under the hub.
  const Model model = build_model(*preset("r50"));
  Environment env = default_environment(model);
  terrain::BuiltinTerrain b;
  ASSERT_EQ(terrain::parse_builtin("builtin:flat:extent_m=20", b), "");
  const auto flat = terrain::make_embree_terrain(terrain::builtin_mesh(b));
  const terrain::GroundEffectTrim g = terrain::trim_in_ground_effect(model, env, TrimTarget{}, *flat, 1.0);
  ASSERT_TRUE(g.trim.converged);
  for (bool ground_effect : {true, false}) {
    StateVector x = g.trim.state, xdot;
    double vi = g.trim.outputs.inflow_mr_m_s;
    for (int k = 0; k < 100; ++k) {
      env.ground_effect_thrust_ratio =
          ground_effect ? terrain::terrain_ground_effect_ratio(model, env, *flat, x, vi).ratio : 1.0;
      step_rk4(model, g.trim.controls, env, 0.01, 1, x);
      ModelOutputs out;
      derivatives(model, x, g.trim.controls, env, xdot, &out);
      vi = out.inflow_mr_m_s;
    }
    const double sink_m = x[sx::down] - g.trim.state[sx::down];
    std::cout << (ground_effect ? "with" : "without") << " ground effect: sink after 1 s " << sink_m << " m\n";
    // In ground effect the trim holds (residual ~1e-9 m/s^2 -> < 1 mm in 1 s; the hover's slow attitude modes
    // move it little in 1 s). Without it, the thrust deficit 1 - 1/1.0645 = 6 % of g sinks it by ~ 0.5 * 0.6 m/s^2 *
    // (1 s)^2 = 0.3 m less the heave damping: more than 0.1 m.
    if (ground_effect) {
      EXPECT_LT(std::abs(sink_m), 0.01);
    } else {
      EXPECT_GT(sink_m, 0.1);
    }
  }
}

TEST(GroundEffect, NoTerrainBelowMeansNoGroundEffect) {
  const Model model = build_model(*preset("r50"));
  const Environment env = default_environment(model);
  terrain::BuiltinTerrain b;
  ASSERT_EQ(terrain::parse_builtin("builtin:flat:extent_m=5", b), "");
  const auto flat = terrain::make_embree_terrain(terrain::builtin_mesh(b));
  StateVector x = StateVector::Zero();
  x[sx::north] = 100.0;  // off the map
  x[sx::down] = -1.0;
  EXPECT_EQ(terrain::terrain_ground_effect_ratio(model, env, *flat, x, 0.0).ratio, 1.0);
  x[sx::north] = 0.0;
  x[sx::down] = -50.0;  // beyond 10 R: searched no further
  EXPECT_EQ(terrain::terrain_ground_effect_ratio(model, env, *flat, x, 0.0).ratio, 1.0);
  x[sx::down] = -1.0;
  EXPECT_GT(terrain::terrain_ground_effect_ratio(model, env, *flat, x, 0.0).ratio, 1.05);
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
  derivatives(model, x, u, env, b);
  EXPECT_TRUE(b.allFinite());
  EXPECT_EQ((a - b).cwiseAbs().maxCoeff(), 0.0);
}

}  // namespace
}  // namespace helisim
