// The flight model at analytic points: momentum theory, Lock numbers and the control-rotor pole of the reference
// README, rotation-direction mirror symmetry, the first-order flapping's fixed point, bad inputs.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "helisim/flight_model/model.hpp"
#include "helisim/flight_model/units.hpp"
#include "helisim/flight_model/constants.hpp"

namespace helisim {
namespace {


TEST(Model, LockNumbersAndControlRotorPoleMatchTheReferenceFacts) {
  const Model m = build_model(*preset("r50"));
  const double rho = m.default_air_density_kg_m3;
  EXPECT_NEAR(rho * m.lock_number_per_density, 3.79, 0.006);  // gamma = rho a c R^4 / I_b; README rounds to 0.01
  EXPECT_NEAR(rho * m.cr.lock_number_per_density, 0.536, 0.001);
  EXPECT_NEAR(m.cr.limited_extension, 0.709, 0.0005);
  const double pole = rho * m.cr.lock_number_per_density * m.cr.limited_extension * m.main_rotor.omega_rad_s / 16.0;
  EXPECT_NEAR(pole, 2.1633, 0.002);  // Tables 5.4-5.7: -2.1633 (the tables' rounding of inputs: 0.1 %)
}

TEST(Model, HoverThrustAndInflowObeyMomentumTheory) {
  const Model m = build_model(*preset("r50"));
  const Environment env = default_environment(m);
  StateVector x = StateVector::Zero(), xdot;
  ControlVector u;
  u << 0.1, 0.0, 0.0, 0.07;
  ModelOutputs out;
  derivatives(m, x, u, env, xdot, &out);
  // At rest w_r = 0 and vhat = 0, so v_i = sqrt(T / (2 rho A)) exactly (Eq. 5.2) ...
  const double area = kPi * std::pow(m.main_rotor.radius_m, 2);
  EXPECT_NEAR(out.inflow_mr_m_s, std::sqrt(out.thrust_mr_n / (2.0 * env.air_density_kg_m3 * area)), 1e-9);
  // ... and T = rho Omega R^2 a B c / 4 (w_blade - v_i) with w_blade = 2/3 Omega R theta (Eq. 5.1, 5.3).
  const double w_blade = 2.0 / 3.0 * m.main_rotor.tip_speed_m_s * 0.1;
  EXPECT_NEAR(out.thrust_mr_n,
              env.air_density_kg_m3 * m.main_rotor.thrust_slope_per_density * (w_blade - out.inflow_mr_m_s), 1e-6);
  // Hover power of the reference README: ~2,600 ft lb/s at W = 97.85 lb (induced 1,570 + profile 1,030).
  ParameterSet p = *preset("r50");
  const double weight_n = p[Param::WT] * units::kPound;
  const double vi = std::sqrt(weight_n / (2.0 * env.air_density_kg_m3 * area));
  EXPECT_NEAR(weight_n * vi / (units::kPound * units::kFoot), 1570.0, 10.0);
}

/// Mirrors a state across the x-z plane (y -> -y).
StateVector mirror(const StateVector& x) {
  StateVector m = x;
  for (int i : {sx::v, sx::p, sx::r, sx::phi, sx::psi, sx::east, sx::beta_s_cr, sx::b1s}) m[i] = -x[i];
  return m;
}

TEST(Model, OppositeRotationIsTheMirrorImage) {
  // A counter-clockwise R-50 is the mirror image of the clockwise one (all components lie in the x-z plane), so
  // f(M x, M u; lambda = +1) = M f(x, u; lambda = -1) for any state: this checks every lambda in Eq. 5.14-5.39.
  ParameterSet cw = *preset("r50"), ccw = cw;
  ccw[Param::DIR] = 1.0;
  std::mt19937 rng(20261213);
  std::uniform_real_distribution<double> d(-1.0, 1.0);
  for (auto flapping : {FlappingModel::kQuasiSteady, FlappingModel::kFirstOrder}) {
    const ModelOptions options{true, flapping};
    const Model a = build_model(cw, options), b = build_model(ccw, options);
    const Environment env = default_environment(a);
    for (int trial = 0; trial < 20; ++trial) {
      StateVector x;
      for (int i = 0; i < kStateCount; ++i) x[i] = 0.05 * d(rng);
      x.segment<3>(sx::u) *= 100.0;  // up to 5 m/s
      ControlVector u;
      u << 0.1 + 0.02 * d(rng), 0.02 * d(rng), 0.02 * d(rng), 0.07 + 0.02 * d(rng);
      ControlVector um = u;
      um[cx::a1] = -u[cx::a1];
      StateVector fa, fb;
      derivatives(a, x, u, env, fa);
      derivatives(b, mirror(x), um, env, fb);
      const StateVector expected = mirror(fa);
      for (int i = 0; i < kStateCount; ++i)
        EXPECT_NEAR(fb[i], expected[i], 1e-9 * (1.0 + std::abs(expected[i]))) << "state " << i << " trial " << trial;
    }
  }
}

TEST(Model, FirstOrderFlappingRestsOnTheQuasiSteadySolution) {
  // Eq. 5.24: the quasi-steady TPP is the fixed point of the first-order dynamics 5.18-5.19.
  const Model qs = build_model(*preset("r50"), {true, FlappingModel::kQuasiSteady});
  const Model fo = build_model(*preset("r50"), {true, FlappingModel::kFirstOrder});
  const Environment env = default_environment(qs);
  StateVector x = StateVector::Zero(), f_qs, f_fo;
  x[sx::u] = 3.0, x[sx::v] = -1.0, x[sx::p] = 0.1, x[sx::q] = -0.05, x[sx::theta] = 0.02, x[sx::beta_c_cr] = 0.01;
  ControlVector u;
  u << 0.11, 0.01, -0.02, 0.07;
  ModelOutputs out;
  derivatives(qs, x, u, env, f_qs, &out);
  x[sx::a1s] = out.a1s_rad;
  x[sx::b1s] = out.b1s_rad;
  derivatives(fo, x, u, env, f_fo);
  EXPECT_NEAR(f_fo[sx::a1s], 0.0, 1e-8);
  EXPECT_NEAR(f_fo[sx::b1s], 0.0, 1e-8);
  for (int i = 0; i < sx::a1s; ++i) EXPECT_NEAR(f_fo[i], f_qs[i], 1e-6 * (1.0 + std::abs(f_qs[i]))) << i;
}

TEST(Model, RotorSpeedScalesTheRotorAsMomentumTheorySays) {
  // At rest with n = Omega / Omega_0 = 0.95: T = rho (n Omega R) R a B c / 4 (2/3 n Omega R theta - v_i) and
  // v_i = sqrt(T / (2 rho A)) (Eq. 5.1-5.3 at the flown speed); the torque is P / (n Omega_0).
  const Model m = build_model(*preset("r50"));
  Environment env = default_environment(m);
  env.rotor_speed_ratio = 0.95;
  StateVector x = StateVector::Zero(), xdot;
  ControlVector u;
  u << 0.1, 0.0, 0.0, 0.07;
  ModelOutputs out, nominal;
  derivatives(m, x, u, env, xdot, &out);
  derivatives(m, x, u, default_environment(m), xdot, &nominal);
  const double rho = env.air_density_kg_m3, area = kPi * std::pow(m.main_rotor.radius_m, 2);
  EXPECT_NEAR(out.inflow_mr_m_s, std::sqrt(out.thrust_mr_n / (2.0 * rho * area)), 1e-9);
  const double w_blade = 2.0 / 3.0 * 0.95 * m.main_rotor.tip_speed_m_s * 0.1;
  EXPECT_NEAR(out.thrust_mr_n, rho * 0.95 * m.main_rotor.thrust_slope_per_density * (w_blade - out.inflow_mr_m_s), 1e-6);
  EXPECT_LT(out.thrust_mr_n, 0.95 * nominal.thrust_mr_n);  // between n and n^2 of the nominal thrust
  EXPECT_GT(out.thrust_mr_n, 0.95 * 0.95 * nominal.thrust_mr_n);
  EXPECT_NEAR(out.torque_mr_n_m, out.power_mr_w / (0.95 * m.main_rotor.omega_rad_s), 1e-12 * out.torque_mr_n_m);
  EXPECT_NEAR(out.rotor_speed_rad_s, 0.95 * m.main_rotor.omega_rad_s, 1e-12);
  EXPECT_NEAR(out.shaft_load_torque_n_m, (out.power_mr_w + out.power_tr_w) / out.rotor_speed_rad_s, 1e-9);
}

TEST(Model, RotationalGustsEnterAsTheRateRelativeToTheAir) {
  // Forward flight at 10 m/s (the tail surfaces out of the wake, unstalled), 10-DOF so that the main rotor's flapping
  // is a state. Small rates (1e-3 rad/s): what follows is exact to O(1e-6) of the terms.
  ModelOptions o;
  o.flapping = FlappingModel::kFirstOrder;
  const Model m = build_model(*preset("r50"), o);
  const Environment still = default_environment(m);
  StateVector x = StateVector::Zero();
  x[sx::u] = 10.0;
  ControlVector u;
  u << 0.1, 0.02, 0.0, 0.05;
  const double h = 1e-3;
  auto f = [&](int axis, double rate, double gust) {
    StateVector y = x, xd;
    y[sx::p + axis] += rate;
    Environment e = still;
    e.gust_rates_body_rad_s[axis] = gust;
    derivatives(m, y, u, e, xd);
    return xd;
  };
  const StateVector rest = f(0, 0, 0);
  for (int axis = 0; axis < 3; ++axis) {
    // The aerodynamic terms see rate - gust, the rotors' gyroscopic flap terms the rate: additive, so the body
    // rotating with the air differs from the body at rest exactly as rotating through still air differs from the
    // air rotating the other way about the body at rest.
    const StateVector with_air = f(axis, h, h) - rest, through_still = f(axis, h, 0) - f(axis, 0, -h);
    const StateVector gust = f(axis, 0, h) - rest;
    EXPECT_LT((with_air - through_still).cwiseAbs().maxCoeff(), 1e-5 * gust.cwiseAbs().maxCoeff() / h) << axis;
    EXPECT_GT(std::abs(gust[sx::p + axis]), 1e-6) << "the gust moves the body about axis " << axis;
    // Heffley's flapping has no aerodynamic rate term: the main rotor's TPP does not see the gust.
    EXPECT_EQ(gust[sx::a1s], 0.0) << axis;
    EXPECT_EQ(gust[sx::b1s], 0.0) << axis;
  }
  // Yaw damping is all aerodynamic (tail rotor and fin): a gust r_g acts as -r, to the rounding of the differences.
  const double n_r = (f(2, h, 0)[sx::r] - f(2, -h, 0)[sx::r]) / (2 * h);
  const double n_rg = (f(2, 0, h)[sx::r] - f(2, 0, -h)[sx::r]) / (2 * h);
  EXPECT_NEAR(n_rg, -n_r, 1e-6 * std::abs(n_r));
  // The control rotor's aerodynamic cross terms lambda (c / Omega) p, -lambda (c / Omega) q (Tables 5.5-5.6:
  // c / Omega = 0.0237): a roll gust p_g drives beta_c by -lambda (c / Omega) p_g.
  const double c_over_omega = m.default_air_density_kg_m3 * m.cr.lock_number_per_density * m.cr.limited_extension / 16.0;
  EXPECT_NEAR((f(0, 0, h)[sx::beta_c_cr] - rest[sx::beta_c_cr]) / h, -m.direction * c_over_omega, 1e-9);
  EXPECT_NEAR((f(1, 0, h)[sx::beta_s_cr] - rest[sx::beta_s_cr]) / h, m.direction * c_over_omega, 1e-9);
  EXPECT_NEAR(c_over_omega, 0.0237, 0.0002);
}

TEST(Model, BadControlsAreNamed) {
  ControlVector u;
  u << 0.1, 0.0, 0.0, 0.07;
  EXPECT_EQ(check_controls(u), "");
  u[cx::a1] = std::nan("");
  EXPECT_NE(check_controls(u).find("a1"), std::string::npos);
  u[cx::a1] = 0.0;
  u[cx::coll_tr] = 3.0;
  EXPECT_NE(check_controls(u).find("coll_tr"), std::string::npos);
}

TEST(Model, StaysFiniteOverItsEnvelope) {
  const Model m = build_model(*preset("r50"));
  const Environment env = default_environment(m);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> d(-1.0, 1.0);
  for (int trial = 0; trial < 500; ++trial) {
    StateVector x = StateVector::Zero(), xdot;
    for (int i = 0; i < 3; ++i) x[i] = 40.0 * d(rng);
    for (int i = 3; i < 6; ++i) x[i] = 3.0 * d(rng);
    for (int i = 6; i < 9; ++i) x[i] = 1.2 * d(rng);
    x[sx::beta_c_cr] = 0.3 * d(rng);
    x[sx::beta_s_cr] = 0.3 * d(rng);
    ControlVector u;
    for (int i = 0; i < 4; ++i) u[i] = 0.4 * d(rng);
    derivatives(m, x, u, env, xdot);
    EXPECT_TRUE(xdot.allFinite()) << "trial " << trial;
  }
}

}  // namespace
}  // namespace helisim
