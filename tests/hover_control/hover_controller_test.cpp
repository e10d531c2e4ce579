// The hover controller: a stable discrete loop, position hold on the thesis's airframe (the bare plant, libs/plant),
// rejected measurements, and an update that allocates nothing. Every operator new in this binary is counted, as in
// no_allocation_test.cpp.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <new>

#include "helisim/hover_control/hover_controller.hpp"
#include "helisim/plant/plant.hpp"

#include "allocation_counter.hpp"
#include "helisim/flight_model/constants.hpp"

using helisim::test::g_allocations;

namespace helisim {
namespace {


/// The thesis's airframe of a preset (the bare plant: no actuators, still air, no ground effect).
plant::PlantModel bare_plant(const char* preset_name, const ModelOptions& options = {}) {
  VehicleConfig v = *preset_vehicle(preset_name);
  v.sections.model = options;
  return plant::build_plant(v, 0.01, nullptr, true);
}

TrimResult plant_trim(const plant::PlantModel& p, const TrimTarget& target = {0.0, 0.0, 0.0, 0.0, 10.0}) {
  return plant::trim(p, target).trim;
}

struct Aircraft {
  explicit Aircraft(const char* preset_name, TrimTarget target = {0.0, 0.0, 0.0, 0.0, 10.0},
                    const HoverControllerConfig& config = {})
      : plant(bare_plant(preset_name)), hover(plant_trim(plant, target)) {
    design = design_hover_controller(plant.airframe, plant.still_air, hover, config, &error);
  }
  plant::PlantModel plant;
  TrimResult hover;
  std::string error;
  std::optional<HoverControllerDesign> design;
};

HoverSetpoint setpoint_at_trim(const TrimResult& t) {
  return {t.state[sx::north], t.state[sx::east], t.state[sx::down], t.state[sx::psi]};
}

struct Flight {
  double position_error_m = 0.0;  ///< at the end, |NED position - setpoint|
  double heading_error_rad = 0.0;
  double max_control_excursion_rad = 0.0;  ///< max over the run and the channels of |u - u_trim|
  double settling_s = 0.0;                 ///< last time the error was above 0.1 m or 0.02 rad
  double rotor_estimate_error_rad = 0.0;   ///< at the end
  bool finite = true;
  HoverControllerState state;
};

/// The plant (100 Hz) with the controller in the loop and perfect measurements (the plant's state).
Flight fly(const plant::PlantModel& p, const HoverControllerDesign& design, const StateVector& x0,
           const HoverSetpoint& sp, double duration_s) {
  Flight run;
  run.state = initial_hover_controller_state(design);
  plant::PlantState s;
  plant::reset(p, s, x0, design.trim_controls, 1);
  const int steps = static_cast<int>(std::lround(duration_s / design.config.dt_s));
  auto errors = [&](const StateVector& x, double& pos, double& head) {
    pos = Eigen::Vector3d(x[sx::north] - sp.north_m, x[sx::east] - sp.east_m, x[sx::down] - sp.down_m).norm();
    head = std::abs(std::remainder(x[sx::psi] - sp.psi_rad, 2.0 * kPi));
  };
  for (int k = 0; k < steps; ++k) {
    double pos, head;
    errors(s.x, pos, head);
    if (pos > 0.1 || head > 0.02) run.settling_s = k * design.config.dt_s;
    const ControlVector u = hover_control_update(design, run.state, measurement_from_state(s.x), sp);
    run.max_control_excursion_rad =
        std::max(run.max_control_excursion_rad, (u - design.trim_controls).cwiseAbs().maxCoeff());
    plant::step(p, s, u);
    if (s.diverged) {
      run.finite = false;
      return run;
    }
  }
  errors(s.x, run.position_error_m, run.heading_error_rad);
  for (int i = 0; i < design.rotor_count; ++i)
    run.rotor_estimate_error_rad =
        std::max(run.rotor_estimate_error_rad, std::abs(run.state.rotor_estimate[i] - s.x[design.rotor_index[i]]));
  return run;
}

TEST(HoverController, ClosedLoopEigenvaluesAreInsideTheUnitCircle) {
  for (const char* name : {"r50", "r50-avionics"}) {
    const Aircraft a(name);
    ASSERT_TRUE(a.hover.converged) << name << ": " << a.hover.message;
    ASSERT_TRUE(a.design) << name << ": " << a.error;
    const HoverControllerDesign& d = *a.design;
    // 10 analysis states, north, east, down, psi, and four integrators.
    ASSERT_EQ(d.state_count, 18);
    ASSERT_EQ(d.A.rows(), 18);
    const Eigen::MatrixXd K = d.K;
    // The Riccati fixed point: P = Q + A'PA - A'PB K, relative to the size of P (iteration tolerance 1e-11).
    const Eigen::MatrixXd residual = d.Q + d.A.transpose() * d.P * (d.A - d.B * K) - d.P;
    EXPECT_LT(residual.cwiseAbs().maxCoeff(), 1e-8 * d.P.cwiseAbs().maxCoeff()) << name;
    const Eigen::VectorXcd z = Eigen::EigenSolver<Eigen::MatrixXd>(d.A - d.B * K, false).eigenvalues();
    double radius = 0.0;
    for (int i = 0; i < z.size(); ++i) radius = std::max(radius, std::abs(z[i]));
    // Strictly inside: the slowest pole must also be slow enough to be a real mode, not a numerical 1 - eps.
    EXPECT_LT(radius, 1.0) << name;
    EXPECT_LT(std::log(radius) / d.config.dt_s, -0.1) << name << ": slowest pole in 1/s";
    EXPECT_NEAR(std::abs(d.closed_loop_eigenvalues[0]), radius, 1e-12) << name;
    // The open-loop rotor estimate converges at the control-rotor pole, -2.16 1/s (docs/model.md).
    ASSERT_EQ(d.rotor_count, 2);
    const Eigen::VectorXcd rotor = Eigen::EigenSolver<Eigen::MatrixXd>(Eigen::MatrixXd(d.Phi), false).eigenvalues();
    for (int i = 0; i < rotor.size(); ++i) EXPECT_NEAR(std::log(std::abs(rotor[i])) / d.config.dt_s, -2.162, 0.01);
  }
}

TEST(HoverController, HoldsPositionAndHeadingOnTheNonlinearModel) {
  for (const char* name : {"r50", "r50-avionics"}) {
    const Aircraft a(name);
    ASSERT_TRUE(a.design) << name << ": " << a.error;
    StateVector x = a.hover.state;
    x[sx::north] += 1.0;
    x[sx::east] += 1.0;
    x[sx::down] += 0.5;
    x[sx::psi] += 0.1;
    x[sx::phi] += 0.05;
    const Flight run = fly(a.plant, *a.design, x, setpoint_at_trim(a.hover), 20.0);
    ASSERT_TRUE(run.finite) << name;
    // The linear loop settles into the 0.1 m / 0.02 rad band in about 9 s and its slowest pole is -0.35 1/s, so by
    // 20 s the linear prediction is a few millimetres: the bounds leave the nonlinearity (the 0.05 rad roll, the
    // 0.1 rad heading) and the open-loop rotor estimate a margin of more than ten.
    EXPECT_LT(run.position_error_m, 0.1) << name;
    EXPECT_LT(run.heading_error_rad, 0.02) << name;
    EXPECT_LT(run.settling_s, 15.0) << name;
    // Bounded controls: the largest excursion is 0.13 rad of lateral cyclic in the first sample (1.4 m and 0.05 rad of
    // roll at once); 0.25 rad keeps clear of the 0.5 rad clamp, which must never act.
    EXPECT_LT(run.max_control_excursion_rad, 0.25) << name;
    EXPECT_EQ(run.state.saturated_steps, 0) << name;
    EXPECT_EQ(run.state.rejected_measurements, 0) << name;
    // Exact initial estimate and a model error that decays at 2.16 1/s: the estimate tracks the true flybar.
    EXPECT_LT(run.rotor_estimate_error_rad, 1e-4) << name;
  }
}

TEST(HoverController, MovesToASetpointAtAnyHeadingAndAltitude) {
  // Trimmed at 2.5 rad and 50 m, commanded 2 m north, 1 m west, 1 m up and 0.3 rad to the right: the loop rotates
  // its errors into the trim-heading frame, so the same gains hold while the heading changes.
  const Aircraft a("r50", TrimTarget{0.0, 0.0, 0.0, 2.5, 50.0});
  ASSERT_TRUE(a.design) << a.error;
  HoverSetpoint sp = setpoint_at_trim(a.hover);
  sp.north_m += 2.0;
  sp.east_m -= 1.0;
  sp.down_m -= 1.0;
  sp.psi_rad += 0.3;
  const Flight run = fly(a.plant, *a.design, a.hover.state, sp, 30.0);
  ASSERT_TRUE(run.finite);
  EXPECT_LT(run.position_error_m, 0.1);
  EXPECT_LT(run.heading_error_rad, 0.02);
  // The errors the loop sees are clamped to 2 m and 0.2 rad: the first sample's 0.2 rad of tail-rotor pitch is the
  // heading gain (0.9 rad/rad) at that clamp, and the 2.4 m step asks for 0.18 rad of cyclic.
  EXPECT_LT(run.max_control_excursion_rad, 0.3);
  EXPECT_EQ(run.state.saturated_steps, 0);
}

TEST(HoverController, IntegralActionRemovesTheOffsetOfAModelError) {
  // Designed on r50, flown on r50-avionics (CG 3 in aft and 7 in down, Finding 5): the trim differs, and only the
  // integrators can find the new one. Without them the aircraft settles well away from the setpoint.
  const Aircraft design_aircraft("r50");
  ASSERT_TRUE(design_aircraft.design) << design_aircraft.error;
  const plant::PlantModel flown = bare_plant("r50-avionics");
  const HoverSetpoint sp = setpoint_at_trim(design_aircraft.hover);
  const Flight with = fly(flown, *design_aircraft.design, design_aircraft.hover.state, sp, 40.0);
  ASSERT_TRUE(with.finite);
  EXPECT_LT(with.position_error_m, 0.1);
  EXPECT_LT(with.heading_error_rad, 0.02);

  HoverControllerConfig proportional;
  proportional.integral_action = false;
  const Aircraft p("r50", TrimTarget{0.0, 0.0, 0.0, 0.0, 10.0}, proportional);
  ASSERT_TRUE(p.design) << p.error;
  EXPECT_EQ(p.design->state_count, 14);
  const Flight without = fly(flown, *p.design, p.hover.state, sp, 40.0);
  ASSERT_TRUE(without.finite);
  EXPECT_GT(without.position_error_m, 0.3);  // about 0.7 m
}

TEST(HoverController, RejectsNonFiniteMeasurementsAndHoldsTheLastCommand) {
  const Aircraft a("r50");
  ASSERT_TRUE(a.design) << a.error;
  const HoverControllerDesign& d = *a.design;
  HoverControllerState s = initial_hover_controller_state(d);
  const HoverSetpoint sp = setpoint_at_trim(a.hover);
  HoverMeasurement m = measurement_from_state(a.hover.state);
  m.north += 0.5;
  const ControlVector first = hover_control_update(d, s, m, sp);
  ASSERT_TRUE(first.allFinite());
  const Eigen::Vector4d integral = s.integral;

  HoverMeasurement bad = m;
  bad.q = std::numeric_limits<double>::quiet_NaN();
  const ControlVector held = hover_control_update(d, s, bad, sp);
  EXPECT_TRUE(held.allFinite());
  EXPECT_EQ(held, first);
  EXPECT_EQ(s.rejected_measurements, 1);
  EXPECT_EQ(s.integral, integral);
  EXPECT_TRUE(s.rotor_estimate.allFinite());

  bad = m;
  bad.down = std::numeric_limits<double>::infinity();
  EXPECT_EQ(hover_control_update(d, s, bad, sp), first);
  HoverSetpoint bad_sp = sp;
  bad_sp.psi_rad = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(hover_control_update(d, s, m, bad_sp), first);
  EXPECT_EQ(s.rejected_measurements, 3);
  EXPECT_EQ(s.steps, 4);

  const ControlVector next = hover_control_update(d, s, m, sp);  // and it recovers on the next good sample
  EXPECT_TRUE(next.allFinite());
  EXPECT_EQ(s.rejected_measurements, 3);
}

TEST(HoverController, ClampsTheCommandAboutTrim) {
  const Aircraft a("r50");
  ASSERT_TRUE(a.design) << a.error;
  HoverControllerState s = initial_hover_controller_state(*a.design);
  HoverMeasurement m = measurement_from_state(a.hover.state);
  m.phi += 1.0;  // far outside the linear region
  m.p = 5.0;
  const ControlVector u = hover_control_update(*a.design, s, m, setpoint_at_trim(a.hover));
  const double authority = a.design->config.control_authority_rad;
  EXPECT_LE((u - a.hover.controls).cwiseAbs().maxCoeff(), authority + 1e-15);
  EXPECT_EQ(s.saturated_steps, 1);
  EXPECT_EQ(s.integral, Eigen::Vector4d::Zero());  // no integration while clamped
}

TEST(HoverController, UpdateAllocatesNothing) {
  void* probe = ::operator new(16);  // a call, not a new-expression: it cannot be elided
  ::operator delete(probe);
  ASSERT_GT(g_allocations.load(), 0);  // the counter sees allocations, so zero below means zero

  for (bool first_order : {false, true}) {
    ModelOptions options;
    if (first_order) options.flapping = FlappingModel::kFirstOrder;
    const plant::PlantModel p = bare_plant("r50", options);
    const TrimResult hover = plant_trim(p);
    std::string error;
    const auto design = design_hover_controller(p.airframe, p.still_air, hover, {}, &error);
    ASSERT_TRUE(design) << error;
    HoverControllerState s = initial_hover_controller_state(*design);
    HoverMeasurement m = measurement_from_state(hover.state);
    const HoverSetpoint sp = setpoint_at_trim(hover);
    ControlVector u;
    const long before = g_allocations;
    for (int k = 0; k < 1000; ++k) {
      m.north = 0.001 * k;
      m.p = k == 500 ? std::numeric_limits<double>::quiet_NaN() : 0.01;
      u = hover_control_update(*design, s, m, sp);
    }
    EXPECT_EQ(g_allocations - before, 0) << "first-order flapping " << first_order;
    EXPECT_TRUE(u.allFinite());
    EXPECT_EQ(s.rejected_measurements, 1);
  }
}

TEST(HoverController, DesignReportsWhyItFails) {
  const plant::PlantModel p = bare_plant("r50");
  const Model& model = p.airframe;
  const Environment& env = p.still_air;
  const TrimResult hover = plant_trim(p);
  std::string error;

  TrimResult not_converged = hover;
  not_converged.converged = false;
  EXPECT_FALSE(design_hover_controller(model, env, not_converged, {}, &error));
  EXPECT_NE(error.find("trim did not converge"), std::string::npos) << error;

  const TrimResult cruise = plant_trim(p, TrimTarget{5.0, 0.0, 0.0, 0.0, 10.0});
  ASSERT_TRUE(cruise.converged);
  EXPECT_FALSE(design_hover_controller(model, env, cruise, {}, &error));
  EXPECT_NE(error.find("not a hover trim"), std::string::npos) << error;

  HoverControllerConfig bad;
  bad.dt_s = 0.0;
  EXPECT_FALSE(design_hover_controller(model, env, hover, bad, &error));
  EXPECT_NE(error.find("dt_s"), std::string::npos) << error;

  bad = {};
  bad.max_cyclic_rad = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(design_hover_controller(model, env, hover, bad, &error));

  HoverControllerConfig few;
  few.max_riccati_iterations = 10;
  EXPECT_FALSE(design_hover_controller(model, env, hover, few, &error));
  EXPECT_NE(error.find("Riccati"), std::string::npos) << error;

  EXPECT_TRUE(design_hover_controller(model, env, hover, {}, &error));
  EXPECT_TRUE(error.empty()) << error;
}

TEST(HoverController, WorksWithoutTheControlRotor) {
  // Section 5.7's bare rotor: no unmeasured states, nothing to estimate.
  const plant::PlantModel p = bare_plant("r50", ModelOptions{false});
  const TrimResult hover = plant_trim(p);
  std::string error;
  const auto design = design_hover_controller(p.airframe, p.still_air, hover, {}, &error);
  ASSERT_TRUE(design) << error;
  EXPECT_EQ(design->rotor_count, 0);
  StateVector x = hover.state;
  x[sx::north] += 1.0;
  x[sx::psi] += 0.1;
  const Flight run = fly(p, *design, x, setpoint_at_trim(hover), 20.0);
  ASSERT_TRUE(run.finite);
  EXPECT_LT(run.position_error_m, 0.1);
  EXPECT_LT(run.heading_error_rad, 0.02);
}

}  // namespace
}  // namespace helisim
