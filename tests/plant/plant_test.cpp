// The plant (libs/plant): each part it composes checked at an analytic point of the whole vehicle -- a pure delay
// seen at the rotor to the step, a servo lag's exponential, the yaw damper's increment, hover in a steady wind equal
// to forward flight in still air (Galilean invariance), Cheeseman-Bennett's ratio over the terrain and over the
// analytic flat ground, the gyros' deterministic response -- and its faults counted and replaced by their documented
// safe values.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <utility>

#include "helisim/flight_model/ground_effect.hpp"
#include "helisim/plant/plant.hpp"
#include "helisim/terrain/mesh.hpp"
#include "helisim/terrain/terrain.hpp"
#include "helisim/flight_model/constants.hpp"

namespace helisim::plant {
namespace {

VehicleConfig r50() { return *preset_vehicle("r50"); }

/// A servo that only delays: no lag, no rate limit, limits at +-1 rad.
void ideal_servos(VehicleConfig& c) {
  c.sections.actuators.enabled = true;
  for (auto& s : c.sections.actuators.servo) {
    s.order = actuators::LagOrder::kNone;
    s.delay_s = 0.0;
    s.rate_limit_rad_s = 0.0;
    s.min_rad = -1.0;
    s.max_rad = 1.0;
  }
}

struct Flight {
  PlantModel model;
  PlantTrim trimmed;
  PlantState state;
};

Flight hover(const VehicleConfig& c, double altitude_m = 10.0, const terrain::Terrain* ground = nullptr) {
  Flight f;
  f.model = build_plant(c, 0.01, ground);
  TrimTarget target;
  target.altitude_m = altitude_m;
  f.trimmed = trim(f.model, target);
  EXPECT_TRUE(f.trimmed.trim.converged) << f.trimmed.trim.message;
  reset(f.model, f.state, f.trimmed.trim.state, f.trimmed.trim.controls, 7);
  return f;
}

TEST(Plant, BareIsTheAirframeStepByStep) {
  // The bare plant adds nothing to the flight model's RK4 step: the same state to the last bit over 2 s.
  VehicleConfig c = r50();
  c.sections.actuators.enabled = true;             // all switched off by bare
  c.sections.wind.steady.speed_20ft_m_s = 5.0;
  PlantModel m = build_plant(c, 0.01, nullptr, true);
  const TrimResult t = helisim::trim(m.airframe, m.still_air, TrimTarget{});
  ASSERT_TRUE(t.converged);
  PlantState s;
  reset(m, s, t.state, t.controls, 1);
  StateVector x = t.state;
  for (int k = 0; k < 200; ++k) {
    ControlVector u = t.controls;
    u[cx::b1] += k >= 50 && k < 100 ? 0.01 : 0.0;
    step(m, s, u);
    step_rk4(m.airframe, u, m.still_air, 0.01, 1, x);
  }
  EXPECT_EQ((s.x - x).cwiseAbs().maxCoeff(), 0.0);
}

TEST(Plant, ADelayReachesTheRotorExactlyThatLate) {
  // delay_s = 0.2 on b1: a step of the command at t = 1 s is at the rotor from t = 1.2 s, not a step before.
  VehicleConfig c = r50();
  ideal_servos(c);
  c.sections.actuators.servo[cx::b1].delay_s = 0.2;
  Flight f = hover(c);
  const double trim_b1 = f.trimmed.trim.controls[cx::b1];
  for (int k = 0; k < 150; ++k) {
    ControlVector u = f.trimmed.trim.controls;
    if (k >= 100) u[cx::b1] += 0.01;
    step(f.model, f.state, u);
    // s.rotor is what flew over [t_k, t_k+1): the command of step k - 20.
    EXPECT_DOUBLE_EQ(f.state.rotor[cx::b1], trim_b1 + (k >= 120 ? 0.01 : 0.0)) << "step " << k;
    EXPECT_DOUBLE_EQ(f.state.rotor[cx::a1], f.trimmed.trim.controls[cx::a1]);
  }
}

TEST(Plant, TheLinkageRotatesAndScalesTheCommands) {
  // control_phase_deg = 30 and input_scale: the rotor gets b1' = s_b1 (b1 cos 30 - a1 sin 30),
  // a1' = s_a1 (b1 sin 30 + a1 cos 30), coll' = s coll, with or without the servos; the trim command is the rotor's
  // trim through the inverse, so the airframe trims where it did.
  for (const bool servos : {false, true}) {
    VehicleConfig c = r50();
    if (servos) ideal_servos(c);
    c.sections.actuators.control_phase_deg = 30.0;
    c.sections.actuators.input_scale = {{1.1, 0.8, 1.2, 0.9}};
    const Flight f = hover(c), plain = hover(r50());
    for (int i = 0; i < kControlCount; ++i) {
      EXPECT_NEAR(f.trimmed.rotor_controls[i], plain.trimmed.trim.controls[i], 1e-12) << i;
      EXPECT_NEAR(f.state.rotor[i], plain.trimmed.trim.controls[i], 1e-12) << i;
    }
    Flight g = f;
    ControlVector u = g.trimmed.trim.controls;
    u[cx::b1] += 0.01;
    step(g.model, g.state, u);
    const double c30 = std::cos(30.0 * kPi / 180.0), s30 = std::sin(30.0 * kPi / 180.0);
    EXPECT_NEAR(g.state.rotor[cx::b1] - f.trimmed.rotor_controls[cx::b1], 0.8 * 0.01 * c30, 1e-12);
    EXPECT_NEAR(g.state.rotor[cx::a1] - f.trimmed.rotor_controls[cx::a1], 1.2 * 0.01 * s30, 1e-12);
    EXPECT_NEAR(g.state.rotor[cx::coll_mr], f.trimmed.rotor_controls[cx::coll_mr], 1e-12);
    // The linear model's G per rad of command is the airframe's through the linkage.
    const LinearModel lf = linearize(f.model, f.trimmed), lp = linearize(plain.model, plain.trimmed);
    const int n = lp.states.count;
    for (int r = 0; r < n; ++r) {
      EXPECT_NEAR(lf.G(r, cx::b1), 0.8 * c30 * lp.G(r, cx::b1) + 1.2 * s30 * lp.G(r, cx::a1),
                  1e-6 * (1.0 + std::abs(lp.G(r, cx::b1)) + std::abs(lp.G(r, cx::a1)))) << r;
      EXPECT_NEAR(lf.G(r, cx::coll_tr), 0.9 * lp.G(r, cx::coll_tr), 1e-6 * (1.0 + std::abs(lp.G(r, cx::coll_tr))));
    }
  }
}

TEST(Plant, AFirstOrderServoIsItsExponential) {
  // tau = 0.08 s on coll_mr: a held step c reaches c (1 - exp(-k dt / tau)) at step k (exact zero-order hold).
  VehicleConfig c = r50();
  ideal_servos(c);
  c.sections.actuators.servo[cx::coll_mr].order = actuators::LagOrder::kFirst;
  c.sections.actuators.servo[cx::coll_mr].time_constant_s = 0.08;
  Flight f = hover(c);
  const double u0 = f.trimmed.trim.controls[cx::coll_mr];
  for (int k = 1; k <= 50; ++k) {
    ControlVector u = f.trimmed.trim.controls;
    u[cx::coll_mr] += 0.01;
    step(f.model, f.state, u);
    EXPECT_NEAR(f.state.rotor[cx::coll_mr] - u0, 0.01 * (1.0 - std::exp(-k * 0.01 / 0.08)), 1e-15) << k;
  }
}

TEST(Plant, TheYawDamperOpposesTheYawRate) {
  // coll_TR at the rotor = command - K r (the R-50's N_coll_TR > 0), within the authority.
  VehicleConfig c = r50();
  c.sections.actuators.yaw_damper.enabled = true;
  c.sections.actuators.yaw_damper.gain_rad_per_rad_s = 0.05;
  Flight f = hover(c);
  EXPECT_EQ(f.model.yaw_rate_feedback_sign, 1.0);
  f.state.x[sx::r] = 0.3;
  step(f.model, f.state, f.trimmed.trim.controls);
  EXPECT_DOUBLE_EQ(f.state.rotor[cx::coll_tr], f.trimmed.trim.controls[cx::coll_tr] - 0.05 * 0.3);
  // It damps: the yaw rate decays faster than the airframe's own (Appendix D: N_r = -1.464 1/s).
  Flight bare = hover(r50());
  bare.state.x[sx::r] = 0.3;
  f.state = PlantState();
  reset(f.model, f.state, f.trimmed.trim.state, f.trimmed.trim.controls, 7);
  f.state.x[sx::r] = 0.3;
  for (int k = 0; k < 50; ++k) {
    step(f.model, f.state, f.trimmed.trim.controls);
    step(bare.model, bare.state, bare.trimmed.trim.controls);
  }
  EXPECT_LT(std::abs(f.state.x[sx::r]), 0.8 * std::abs(bare.state.x[sx::r]));
}

TEST(Plant, HoverInASteadyWindIsForwardFlightInStillAir) {
  // Galilean invariance: holding position in a 6 m/s wind from the north (no shear) needs the controls and attitude
  // of 6 m/s forward flight (heading north) in still air. An independent path: the airframe's own trim at 6 m/s.
  VehicleConfig c = r50();
  c.sections.wind.steady.speed_20ft_m_s = 6.0;
  c.sections.wind.steady.shear = false;
  c.sections.ground_effect.enabled = false;
  const PlantModel m = build_plant(c, 0.01);
  const PlantTrim in_wind = trim(m, TrimTarget{});
  ASSERT_TRUE(in_wind.trim.converged);
  EXPECT_NEAR(in_wind.env.wind_ned_m_s.x(), -6.0, 1e-12);  // from the north: blowing south
  TrimTarget forward;
  forward.forward_m_s = 6.0;
  const TrimResult still = helisim::trim(m.airframe, m.still_air, forward);
  ASSERT_TRUE(still.converged);
  EXPECT_NEAR((in_wind.trim.controls - still.controls).cwiseAbs().maxCoeff(), 0.0, 1e-8);
  EXPECT_NEAR(in_wind.trim.state[sx::theta], still.state[sx::theta], 1e-8);
  EXPECT_NEAR(in_wind.trim.state[sx::u], 0.0, 1e-9);  // still over the ground
  // And the plant holds it: the trim is an equilibrium of the plant's step (1 s, < 1 mm).
  PlantState s;
  reset(m, s, in_wind.trim.state, in_wind.trim.controls, 1);
  for (int k = 0; k < 100; ++k) step(m, s, in_wind.trim.controls);
  EXPECT_LT((s.x.segment<3>(sx::north) - in_wind.trim.state.segment<3>(sx::north)).norm(), 1e-3);
}

TEST(Plant, GroundEffectIsCheesemanBennettOverTerrainAndOverFlatGround) {
  // Over builtin:flat (Embree) and over the analytic flat ground the hover trim at 1 m sees the same ratio,
  // 1 / (1 - (R / 4z)^2) with the washout of the trim's air speed (zero in hover), z the hub's height.
  terrain::BuiltinTerrain b;
  ASSERT_EQ(terrain::parse_builtin("builtin:flat:extent_m=20", b), "");
  const auto flat = terrain::make_embree_terrain(terrain::builtin_mesh(b));
  const Flight analytic = hover(r50(), 1.0);
  const Flight embree = hover(r50(), 1.0, flat.get());
  const double radius = analytic.model.airframe.main_rotor.radius_m;
  const double z = analytic.trimmed.ground.hub_height_agl_m;
  EXPECT_NEAR(z, 1.0 + analytic.model.airframe.hub.above_m, 0.01 * analytic.model.airframe.hub.above_m);
  const double image = radius / (4.0 * z);
  EXPECT_NEAR(analytic.trimmed.ground.ratio, 1.0 / (1.0 - image * image), 1e-6);  // hover: washout 1 - O(u^2)
  // Embree intersects in single precision: the hub's height to ~1e-7 m, the ratio to ~1e-8.
  EXPECT_NEAR(embree.trimmed.ground.ratio, analytic.trimmed.ground.ratio, 1e-7);
  EXPECT_NEAR((embree.trimmed.trim.controls - analytic.trimmed.trim.controls).cwiseAbs().maxCoeff(), 0.0, 1e-7);
  // The trim holds only in ground effect: without it the 6 % thrust deficit sinks the hover by > 0.1 m in 1 s.
  for (bool on : {true, false}) {
    VehicleConfig c = r50();
    c.sections.ground_effect.enabled = on;
    const PlantModel m = build_plant(c, 0.01, flat.get());
    PlantState s;
    reset(m, s, embree.trimmed.trim.state, embree.trimmed.trim.controls, 1);
    for (int k = 0; k < 100; ++k) step(m, s, embree.trimmed.trim.controls);
    const double sink_m = s.x[sx::down] - embree.trimmed.trim.state[sx::down];
    if (on) EXPECT_LT(std::abs(sink_m), 0.01);
    else EXPECT_GT(sink_m, 0.1);
  }
  // The image gain scales the image term: k = 2 doubles (R/4z)^2.
  VehicleConfig strong = r50();
  strong.sections.ground_effect.image_gain = 2.0;
  const PlantModel ms = build_plant(strong, 0.01);
  const GroundReading g = ground_effect(ms, analytic.trimmed.trim.state, analytic.trimmed.env, 0.0);
  EXPECT_NEAR(g.ratio, 1.0 / (1.0 - 2.0 * image * image), 1e-9);
}

TEST(Plant, TrimCollectiveFallsWithHeightAboveGround) {
  // Over builtin:flat, CG heights with the hub at z/R from ~0.6 to ~6: the collective rises with height, stays below
  // the free-air one, and the rotor's thrust (the ratio times the rotor's own) equals the free-air trim's within the
  // fuselage download's change (< 1 %, the download uses v_i).
  terrain::BuiltinTerrain b;
  ASSERT_EQ(terrain::parse_builtin("builtin:flat:extent_m=20", b), "");
  const auto flat = terrain::make_embree_terrain(terrain::builtin_mesh(b));
  VehicleConfig free_air = r50();
  free_air.sections.ground_effect.enabled = false;
  const Flight oge = hover(free_air, 10.0);
  double previous = -1.0;
  for (double h_agl : {0.5, 0.8, 1.0, 1.5, 2.0, 3.0, 5.0, 9.0}) {
    const Flight f = hover(r50(), h_agl, flat.get());
    const double z = f.trimmed.ground.hub_height_agl_m, r = f.model.airframe.main_rotor.radius_m;
    EXPECT_NEAR(z, h_agl + f.model.airframe.hub.above_m, 0.01 * f.model.airframe.hub.above_m) << h_agl;
    EXPECT_NEAR(f.trimmed.ground.ratio, ground_effect_thrust_ratio(z, r, f.trimmed.ground.airspeed_m_s,
                                                                  f.trimmed.trim.outputs.inflow_mr_m_s), 1e-9);
    const double coll = f.trimmed.trim.controls[cx::coll_mr];
    EXPECT_GT(coll, previous) << "collective must rise with height, at " << h_agl << " m";
    EXPECT_LT(coll, oge.trimmed.trim.controls[cx::coll_mr]);
    EXPECT_NEAR(f.trimmed.trim.outputs.thrust_mr_n, oge.trimmed.trim.outputs.thrust_mr_n,
                0.01 * oge.trimmed.trim.outputs.thrust_mr_n);
    previous = coll;
  }
}

TEST(Plant, AMeasuredHeightReplacesTheTerrain) {
  // A record's height channel (validate's replays): z = that height plus the hub above the CG.
  const Flight f = hover(r50(), 10.0);
  StateVector x = f.trimmed.trim.state;
  const GroundReading g = ground_effect(f.model, x, f.trimmed.env, 0.0, 1.0);
  const double z = 1.0 + x[sx::down] - hub_position_ned(f.model.airframe, x).z();
  EXPECT_NEAR(g.hub_height_agl_m, z, 1e-12);
  EXPECT_NEAR(g.ratio, ground_effect_thrust_ratio(z, f.model.airframe.main_rotor.radius_m, g.airspeed_m_s,
                                                  g.induced_velocity_m_s), 1e-15);
}

TEST(Plant, TheGyrosDeterministicResponseIsBiasAndFirstOrderLowPass) {
  // [sensors.gyro] bias b and lowpass_cutoff_hz f_c: a rate step p0 reads b + p0 (1 - exp(-2 pi f_c t)) exactly.
  VehicleConfig c = r50();
  c.sections.sensors.gyro.bias = sensors::Vec3(0.01, -0.02, 0.03);
  c.sections.sensors.gyro.lowpass_cutoff_hz = 4.0;
  const PlantModel m = build_plant(c, 0.01, nullptr, true);
  sensors::ResponseState s;
  sensors::reset_response(m.config.sections.sensors.gyro, s, sensors::Vec3::Zero());
  const double a = std::exp(-2.0 * kPi * 4.0 * 0.01);
  for (int k = 1; k <= 30; ++k) {
    const sensors::Vec3 y = sensors::response(m.config.sections.sensors.gyro, s, sensors::Vec3(0.2, 0.0, 0.0), 0.01);
    EXPECT_NEAR(y[0], 0.01 + 0.2 * (1.0 - std::pow(a, k)), 1e-15);
    EXPECT_NEAR(y[1], -0.02, 1e-15);
  }
}

TEST(Plant, FaultsAreCountedAndReplaced) {
  Flight f = hover(r50());
  ControlVector bad = f.trimmed.trim.controls;
  bad[cx::a1] = std::nan("");
  step(f.model, f.state, f.trimmed.trim.controls);
  step(f.model, f.state, bad);
  EXPECT_EQ(f.state.faults.rejected_commands, 1u);
  EXPECT_EQ(f.state.command, f.trimmed.trim.controls);  // the last valid command flew
  bad[cx::a1] = 1.5;                                    // beyond +-1 rad
  step(f.model, f.state, bad);
  EXPECT_EQ(f.state.faults.rejected_commands, 2u);
  EXPECT_TRUE(f.state.rotor.allFinite());
  step(f.model, f.state, f.trimmed.trim.controls, std::numeric_limits<double>::infinity());
  EXPECT_EQ(f.state.faults.invalid_heights, 1u);
  // A state driven non-finite keeps its last finite value and says so.
  f.state.x[sx::u] = std::numeric_limits<double>::infinity();
  f.state.prepared = false;
  const StateVector before = f.state.x;
  step(f.model, f.state, f.trimmed.trim.controls);
  EXPECT_TRUE(f.state.diverged);
  EXPECT_EQ(f.state.faults.nonfinite_states, 1u);
  EXPECT_TRUE(f.state.x[sx::u] == before[sx::u]);
}

TEST(Plant, TurbulenceIsSeeded) {
  VehicleConfig c = r50();
  c.sections.wind.turbulence.enabled = true;
  Flight a = hover(c), b = hover(c), other = hover(c);
  reset(other.model, other.state, other.trimmed.trim.state, other.trimmed.trim.controls, 8);
  for (int k = 0; k < 200; ++k) {
    step(a.model, a.state, a.trimmed.trim.controls);
    step(b.model, b.state, b.trimmed.trim.controls);
    step(other.model, other.state, other.trimmed.trim.controls);
  }
  EXPECT_EQ((a.state.x - b.state.x).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_GT((a.state.x - other.state.x).cwiseAbs().maxCoeff(), 1e-4);
}

TEST(Plant, TrimBeyondAServoLimitFails) {
  VehicleConfig c = r50();
  c.sections.actuators.enabled = true;
  c.sections.actuators.servo[cx::coll_mr].max_rad = 0.01;  // below the hover collective
  const PlantModel m = build_plant(c, 0.01);
  const PlantTrim t = trim(m, TrimTarget{});
  EXPECT_FALSE(t.trim.converged);
  EXPECT_NE(t.trim.message.find("coll_mr"), std::string::npos) << t.trim.message;
}

int position(const LinearModel& lin, const std::string& name) {
  for (int i = 0; i < lin.states.count; ++i)
    if (name == lin.states.name[i]) return i;
  return -1;
}

/// The bare plant flown from its trim with the commands of `command(k)`; the state at every step (t = 0 first).
template <class Command>
std::vector<StateVector> fly_bare(const Flight& f, int steps, Command command) {
  PlantState s;
  reset(f.model, s, f.trimmed.trim.state, f.trimmed.trim.controls, 1);
  std::vector<StateVector> out{s.x};
  for (int k = 0; k < steps; ++k) {
    step(f.model, s, command(k));
    out.push_back(s.x);
  }
  return out;
}

Flight bare_hover() {
  Flight f;
  f.model = build_plant(r50(), 0.01, nullptr, true);
  f.trimmed = trim(f.model, TrimTarget{});
  EXPECT_TRUE(f.trimmed.trim.converged);
  return f;
}

class DoubletMatchesLinearModel : public ::testing::TestWithParam<std::pair<int, int>> {};

TEST_P(DoubletMatchesLinearModel, WithinFivePercentOverTheFirstSecond) {
  // A small doublet (0.25 s each way): the nonlinear bare plant and its linear model about the same trim agree within
  // 5 % of the response's peak over the first second, in the axis the input drives. "Small": a thrust change of a
  // few percent; the tail rotor gives 25 % of its hover thrust per 0.01 rad, so it gets 0.002 rad.
  const auto [channel, state] = GetParam();
  const double amplitude = channel == cx::coll_tr ? 0.002 : channel == cx::coll_mr ? 0.005 : 0.01;
  const Flight f = bare_hover();
  auto deviation = [&](int k) { return k >= 10 && k < 35 ? amplitude : k >= 35 && k < 60 ? -amplitude : 0.0; };
  const auto nonlinear = fly_bare(f, 100, [&](int k) {
    ControlVector u = f.trimmed.trim.controls;
    u[channel] += deviation(k);
    return u;
  });
  const LinearModel lin = linearize(f.model, f.trimmed);
  int row = -1;
  for (int i = 0; i < lin.states.count; ++i)
    if (lin.states.index[i] == state) row = i;
  ASSERT_GE(row, 0);
  Eigen::VectorXd dx = Eigen::VectorXd::Zero(lin.states.count);
  double peak = 0.0, worst = 0.0;
  for (int k = 0; k < 100; ++k) {
    ControlVector du = ControlVector::Zero();
    du[channel] = deviation(k);
    auto rhs = [&](const Eigen::VectorXd& z) -> Eigen::VectorXd { return lin.F * z + lin.G * du; };
    const double h = 0.01;
    const Eigen::VectorXd k1 = rhs(dx), k2 = rhs(dx + 0.5 * h * k1), k3 = rhs(dx + 0.5 * h * k2), k4 = rhs(dx + h * k3);
    dx += h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4);
    const double a = nonlinear[k + 1][state] - f.trimmed.trim.state[state];
    peak = std::max(peak, std::abs(dx[row]));
    worst = std::max(worst, std::abs(a - dx[row]));
  }
  EXPECT_GT(peak, 1e-3);  // the doublet excites the axis
  EXPECT_LT(worst, 0.05 * peak) << "peak " << peak << " worst difference " << worst;
}

INSTANTIATE_TEST_SUITE_P(Axes, DoubletMatchesLinearModel,
                         ::testing::Values(std::make_pair(int(cx::b1), int(sx::q)), std::make_pair(int(cx::a1), int(sx::p)),
                                           std::make_pair(int(cx::coll_tr), int(sx::r)),
                                           std::make_pair(int(cx::coll_mr), int(sx::w))));

TEST(Plant, ControlSignsAreThePilotsConventions) {
  const Flight f = bare_hover();
  auto response = [&](int channel, int state) {
    const auto x = fly_bare(f, 30, [&](int) {
      ControlVector u = f.trimmed.trim.controls;
      u[channel] += 0.01;
      return u;
    });
    return x.back()[state] - f.trimmed.trim.state[state];
  };
  EXPECT_LT(response(cx::b1, sx::q), 0.0);       // forward cyclic pitches the nose down
  EXPECT_GT(response(cx::a1, sx::p), 0.0);       // right cyclic rolls right
  EXPECT_LT(response(cx::coll_mr, sx::w), 0.0);  // up collective climbs (w up is negative)
  EXPECT_GT(response(cx::coll_tr, sx::r), 0.0);  // more tail-rotor pitch (pushes the tail left) yaws right
}

TEST(PlantLinear, GroundEffectIsAHeightSpring) {
  // Hover with the hub at z = R: d(w')/d(down) = -g T_IGE/T_OGE R^2 / (8 z^3) from d/dz of 1/(1 - R^2/(16 z^2)) at
  // constant rotor thrust per ratio (Cheeseman-Bennett), the hover level (cos of the attitude ~ 1).
  const PlantModel m0 = build_plant(r50(), 0.01);
  const double radius = m0.airframe.main_rotor.radius_m, hub_above = m0.airframe.hub.above_m;
  const Flight f = hover(r50(), radius - hub_above);
  const LinearModel lin = linearize(f.model, f.trimmed);
  const int w = position(lin, "w"), down = position(lin, "down");
  ASSERT_GE(down, 0) << "the height is a state in ground effect";
  const double z = f.trimmed.ground.hub_height_agl_m, g = f.model.airframe.gravity_m_s2;
  const double expected = -g * f.trimmed.ground.ratio * radius * radius / (8.0 * z * z * z);
  // 3 %: the fuselage download and the attitude's cosine also change with the inflow at the new thrust.
  EXPECT_NEAR(lin.F(w, down), expected, 0.03 * std::abs(expected)) << "expected " << expected;
  // Out of ground effect (10 m) there is no height state: the thesis's 10 states.
  EXPECT_EQ(linearize(hover(r50()).model, hover(r50()).trimmed).states.count, 10);
}

TEST(PlantLinear, TheActuatorsExactResponseIsTheAirframesTimesTheirs) {
  // A delay T and a servo lag tau on a1: p/a1 = (p/a1 of the bare airframe) e^{-jwT} / (1 + jw tau), exactly.
  VehicleConfig c = r50();
  ideal_servos(c);
  c.sections.actuators.servo[cx::a1].delay_s = 0.1;
  c.sections.actuators.servo[cx::a1].order = actuators::LagOrder::kFirst;
  c.sections.actuators.servo[cx::a1].time_constant_s = 0.05;
  const Flight with = hover(c), bare = hover(r50());
  const int p = position(linearize(bare.model, bare.trimmed), "p");
  const std::vector<double> w = log_frequencies(0.5, 50.0, 20);
  const FrequencyResponse a = frequency_response(with.model, with.trimmed, cx::a1, p, w);
  const FrequencyResponse b = frequency_response(bare.model, bare.trimmed, cx::a1, p, w);
  for (std::size_t k = 0; k < w.size(); ++k) {
    const double lag_db = -10.0 * std::log10(1.0 + std::pow(w[k] * 0.05, 2));
    const double lag_deg = -std::atan(w[k] * 0.05) * 180.0 / kPi, delay_deg = -w[k] * 0.1 * 180.0 / kPi;
    EXPECT_NEAR(a.gain_db[k], b.gain_db[k] + lag_db, 1e-6) << w[k];
    // The unwrapped phases differ by the delay and the lag (to a multiple of 360 deg).
    const double diff = a.phase_deg[k] - b.phase_deg[k] - lag_deg - delay_deg;
    EXPECT_NEAR(std::remainder(diff, 360.0), 0.0, 1e-6) << w[k];
  }
}

TEST(PlantLinear, TheLinearModelFollowsTheNonlinearPlant) {
  // A small a1 doublet through a 0.02 s delay and a 0.05 s servo, with the yaw damper on: the linear model (Pade
  // delay, servo and washout states) and the nonlinear plant agree on p to 3 % of its peak over 2 s. At 1 kHz, so
  // that the plant's sampling (the servo's output held over a step, the delay line's steps) shifts the response by
  // under a millisecond: at 100 Hz the half-step shift alone is 8 % of this doublet's peak.
  VehicleConfig c = r50();
  ideal_servos(c);
  for (auto& s : c.sections.actuators.servo) {
    s.delay_s = 0.02;
    s.order = actuators::LagOrder::kFirst;
    s.time_constant_s = 0.05;
  }
  c.sections.actuators.yaw_damper.enabled = true;
  c.sections.actuators.yaw_damper.gain_rad_per_rad_s = 0.02;
  c.sections.actuators.yaw_damper.washout_time_constant_s = 1.0;
  constexpr double kDt = 0.001;
  PlantModel m = build_plant(c, kDt);
  TrimTarget target;
  target.altitude_m = 10.0;
  const PlantTrim t = trim(m, target);
  ASSERT_TRUE(t.trim.converged);
  PlantState state;
  reset(m, state, t.trim.state, t.trim.controls, 7);
  const LinearModel lin = linearize(m, t);
  EXPECT_EQ(lin.states.count, 10 + 4 + 4 + 1);  // airframe, delays, servos, washout
  const int p = position(lin, "p");
  Eigen::VectorXd dx = Eigen::VectorXd::Zero(lin.states.count);
  double peak = 0.0, worst = 0.0;
  for (int k = 0; k < 2000; ++k) {
    const double du = k >= 100 && k < 300 ? 0.005 : k >= 300 && k < 500 ? -0.005 : 0.0;
    ControlVector u = t.trim.controls, dc = ControlVector::Zero();
    u[cx::a1] += du;
    dc[cx::a1] = du;
    step(m, state, u);
    auto rhs = [&](const Eigen::VectorXd& z) -> Eigen::VectorXd { return lin.F * z + lin.G * dc; };
    const Eigen::VectorXd k1 = rhs(dx), k2 = rhs(dx + 0.5 * kDt * k1), k3 = rhs(dx + 0.5 * kDt * k2),
                          k4 = rhs(dx + kDt * k3);
    dx += kDt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4);
    const double nonlinear = state.x[sx::p] - t.trim.state[sx::p];
    peak = std::max(peak, std::abs(nonlinear));
    worst = std::max(worst, std::abs(nonlinear - dx[p]));
  }
  EXPECT_GT(peak, 1e-3);
  EXPECT_LT(worst, 0.03 * peak) << "peak " << peak;
}

TEST(PlantLinear, TheYawDamperShiftsTheYawPole) {
  // r' = N_r r + N_c coll_TR with coll_TR = -K r: the yaw pole moves by -K N_c (Appendix D: N_c = +156.2 1/s^2).
  VehicleConfig c = r50();
  c.sections.actuators.yaw_damper.enabled = true;
  c.sections.actuators.yaw_damper.gain_rad_per_rad_s = 0.002;
  const Flight damped = hover(c), bare = hover(r50());
  const LinearModel a = linearize(damped.model, damped.trimmed), b = linearize(bare.model, bare.trimmed);
  const int r = position(b, "r");
  EXPECT_NEAR(a.F(r, r), b.F(r, r) - 0.002 * b.G(r, cx::coll_tr), 1e-9);
}

// ---- Rotor speed as a state ([rotor_speed], libs/powertrain) ----

VehicleConfig with_rotor_speed() {
  VehicleConfig c = r50();
  c.sections.rotor_speed.enabled = true;
  c.sections.ground_effect.enabled = false;  // at 10 m: a still-air, out-of-ground-effect airframe plus the drive
  return c;
}

TEST(PlantRotorSpeed, AtTheGovernorsEquilibriumTheFlightIsTheConstantSpeedOne) {
  // Trimmed, the engine torque carries the rotors' load and the governor holds Omega_0: the airframe sees n = 1 and
  // reacts Q_e - P_TR / Omega = P_MR / Omega, the constant-speed yaw moment, to rounding. Hover is unstable (the
  // slow modes double in ~2 s), so rounding grows; 1e-9 over 3 s.
  VehicleConfig a = with_rotor_speed(), b = a;
  b.sections.rotor_speed.enabled = false;
  Flight on = hover(a), off = hover(b);
  EXPECT_EQ(on.trimmed.trim.controls, off.trimmed.trim.controls);  // the trim does not see the drive at all
  for (int k = 0; k < 300; ++k) {
    step(on.model, on.state, on.trimmed.trim.controls);
    step(off.model, off.state, off.trimmed.trim.controls);
  }
  EXPECT_LT((on.state.x - off.state.x).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_NEAR(on.state.rotor_speed.omega_rad_s, on.model.airframe.main_rotor.omega_rad_s, 1e-9);
}

TEST(PlantRotorSpeed, AtTheStepTheFuselageReactsTheEngineTorqueNotTheRotors) {
  // At t_0+ of a collective step the engine torque has not moved: the yaw acceleration differs from the rigid drive's
  // by exactly -lambda dQ_MR I_x / (I_x I_z - I_xz^2) (Appendix B), dQ_MR the rotor's torque increment.
  const Flight f = hover(with_rotor_speed());
  const Model& m = f.model.airframe;
  ControlVector u = f.trimmed.trim.controls;
  Environment env = f.trimmed.env;
  ModelOutputs before, after;
  StateVector rigid, flown;
  derivatives(m, f.trimmed.trim.state, u, env, rigid, &before);
  u[cx::coll_mr] += 0.02;
  derivatives(m, f.trimmed.trim.state, u, env, rigid, &after);
  env.engine_torque_n_m = before.shaft_load_torque_n_m;
  derivatives(m, f.trimmed.trim.state, u, env, flown);
  const double det = m.ix * m.iz - m.ixz * m.ixz;
  // dQ at the main shaft from the tail rotor is zero here (same tail-rotor state): only the main rotor's changed.
  const double expected = -m.direction * (after.torque_mr_n_m - before.torque_mr_n_m) * m.ix / det;
  EXPECT_GT(std::abs(expected), 0.1);  // rad/s^2: a torque step the yaw feels
  EXPECT_NEAR(flown[sx::r] - rigid[sx::r], expected, 1e-9 * std::abs(expected));
  // The other axes do not see the drive.
  for (int i : {sx::u, sx::v, sx::w, sx::p, sx::q}) EXPECT_EQ(flown[i], rigid[i]) << i;
}

TEST(PlantRotorSpeed, ACollectiveStepDroopsTheRpmAsTheLinearisedDriveAndAirframeSay) {
  // The reference: the airframe's Jacobian about the hover trim by central differences of derivatives() (at the
  // trim's engine torque), with the rotor speed ratio n and the engine torque Q_e as inputs, closed with the
  // linearised drive (rotor_speed.hpp):
  //   I_R dOmega' = dQ_e - dQ_L,  dQ_L = dQ_L/dx dx + dQ_L/dn dn + dQ_L/du du   (the rotors' load at the shaft)
  //   tau_e dQ_e' = (P_max / Omega_0) dth - (Q_0 / Omega_0) dOmega - dQ_e,   dth = -k_p dOmega + k_i z,   z' = -dOmega
  // integrated by RK4 at 0.1 ms. The plant at 1 kHz (the split of drive and airframe, Omega held over a step, then
  // shifts the response by < 1 ms); a 0.002 rad step, where the load's curvature is ~1 % of the increment. Omega
  // agrees to 3 % of its peak over 3 s, and the yaw rate r over 1.5 s (2.6 yaw time constants 1/|N_r|): later the
  // hover's unstable slow modes have tilted the body and the linear model drifts from the nonlinear one in r.
  constexpr double kDt = 0.001, kStep = 0.002;
  VehicleConfig c = with_rotor_speed();
  PlantModel m = build_plant(c, kDt);
  const PlantTrim t = trim(m, TrimTarget{0, 0, 0, 0, 10.0});
  ASSERT_TRUE(t.trim.converged);
  PlantState state;
  reset(m, state, t.trim.state, t.trim.controls, 7);
  const auto& rs = m.config.sections.rotor_speed;
  const double omega0 = rs.nominal_rad_s, q0 = state.rotor_speed.engine_torque_n_m;
  // Linear model: z = [x (16), dOmega, dQ_e, integral].
  constexpr int kN = kStateCount + 3, kW = kStateCount, kQ = kStateCount + 1, kZ = kStateCount + 2;
  Eigen::Matrix<double, kN, kN> a = Eigen::Matrix<double, kN, kN>::Zero();
  Eigen::Matrix<double, kN, 1> b = Eigen::Matrix<double, kN, 1>::Zero();
  Environment env = t.env;
  env.engine_torque_n_m = q0;
  auto eval = [&](const StateVector& x, const ControlVector& u, const Environment& e, StateVector& xd) {
    ModelOutputs o;
    derivatives(m.airframe, x, u, e, xd, &o);
    return o.shaft_load_torque_n_m;
  };
  auto column = [&](auto perturb, double h, int col, bool input) {
    StateVector xp = t.trim.state, xm = t.trim.state, dp, dm;
    ControlVector up = t.trim.controls, um = t.trim.controls;
    Environment ep = env, em = env;
    perturb(xp, up, ep, h);
    perturb(xm, um, em, -h);
    const double qp = eval(xp, up, ep, dp), qm = eval(xm, um, em, dm);
    const StateVector dx = (dp - dm) / (2 * h);
    const double dq = (qp - qm) / (2 * h);
    for (int i = 0; i < kStateCount; ++i) (input ? b[i] : a(i, col)) = dx[i];
    (input ? b[kW] : a(kW, col)) = -dq / rs.inertia_kg_m2;
  };
  for (int j = 0; j < kStateCount; ++j)
    column([j](StateVector& x, ControlVector&, Environment&, double h) { x[j] += h; }, 1e-6, j, false);
  column([omega0](StateVector&, ControlVector&, Environment& e, double h) { e.rotor_speed_ratio += h / omega0; },
         1e-4, kW, false);
  column([](StateVector&, ControlVector&, Environment& e, double h) { e.engine_torque_n_m += h; }, 1e-3, kQ, false);
  column([](StateVector&, ControlVector& u, Environment&, double h) { u[cx::coll_mr] += h; }, 1e-6, 0, true);
  a(kW, kQ) += 1.0 / rs.inertia_kg_m2;
  const double p_over_w = rs.engine_max_power_w / omega0, te = rs.engine_time_constant_s;
  a(kQ, kW) = (-p_over_w * rs.governor_kp_per_rad_s - q0 / omega0) / te;
  a(kQ, kQ) = -1.0 / te;
  a(kQ, kZ) = p_over_w * rs.governor_ki_per_rad / te;
  a(kZ, kW) = -1.0;
  Eigen::Matrix<double, kN, 1> z = Eigen::Matrix<double, kN, 1>::Zero();
  const double h = 1e-4;
  double peak_w = 0, worst_w = 0, peak_r = 0, worst_r = 0;
  for (int k = 0; k < 3000; ++k) {
    ControlVector u = t.trim.controls;
    u[cx::coll_mr] += kStep;
    step(m, state, u);
    for (int j = 0; j < 10; ++j) {
      auto f = [&](const Eigen::Matrix<double, kN, 1>& y) -> Eigen::Matrix<double, kN, 1> { return a * y + b * kStep; };
      const auto k1 = f(z), k2 = f(z + 0.5 * h * k1), k3 = f(z + 0.5 * h * k2), k4 = f(z + h * k3);
      z += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
    }
    const double dw = state.rotor_speed.omega_rad_s - omega0, dr = state.x[sx::r] - t.trim.state[sx::r];
    peak_w = std::max(peak_w, std::abs(dw));
    worst_w = std::max(worst_w, std::abs(dw - z[kW]));
    if (k >= 1500) continue;
    peak_r = std::max(peak_r, std::abs(dr));
    worst_r = std::max(worst_r, std::abs(dr - z[sx::r]));
  }
  EXPECT_GT(peak_w, 0.01);  // rad/s: it droops
  EXPECT_LT(worst_w, 0.03 * peak_w) << "peak droop " << peak_w;
  EXPECT_LT(worst_r, 0.03 * peak_r) << "peak yaw rate " << peak_r;
  std::printf("0.002 rad collective step: peak droop %.4f rad/s (linear model within %.5f), peak r %.4f rad/s "
              "(within %.5f)\n", peak_w, worst_w, peak_r, worst_r);
}

TEST(PlantRotorSpeed, TheGovernorRecoversTheSpeedAndASwitchedOffOneDoesNot) {
  // 0.02 rad of collective at 100 Hz: the PI governor brings Omega back to Omega_0 (no steady error); with the
  // governor switched off at the step (scenario event), the held throttle settles where P_max th / Omega = Q_L(Omega),
  // below Omega_0. The body held by nothing: the test runs 4 s, before the hover's slow modes matter.
  auto fly = [](double off_s) {
    VehicleConfig c = with_rotor_speed();
    c.sections.rotor_speed.governor_off_s = off_s;
    Flight f = hover(c);
    double lowest = f.state.rotor_speed.omega_rad_s;
    for (int k = 0; k < 400; ++k) {
      ControlVector u = f.trimmed.trim.controls;
      u[cx::coll_mr] += 0.02;
      step(f.model, f.state, u);
      lowest = std::min(lowest, f.state.rotor_speed.omega_rad_s);
    }
    return std::make_pair(lowest, f.state.rotor_speed.omega_rad_s);
  };
  const double omega0 = 870.0 * kPi / 30.0;
  const auto [governed_low, governed_end] = fly(std::numeric_limits<double>::infinity());
  const auto [held_low, held_end] = fly(0.0);
  EXPECT_LT(governed_low, omega0 - 0.1);
  EXPECT_LT(std::abs(governed_end - omega0), 0.2 * (omega0 - governed_low));  // recovering
  EXPECT_LT(held_end, governed_end - (omega0 - governed_low));                 // no governor: it keeps drooping
  std::printf("0.02 rad collective step at 100 Hz: governor on: lowest %.3f rad/s (droop %.3f rad/s, %.2f %%), at 4 s "
              "%.3f; governor off: %.3f at 4 s\n", governed_low, omega0 - governed_low,
              100 * (omega0 - governed_low) / omega0, governed_end, held_end);
}

}  // namespace
}  // namespace helisim::plant
