// The NN-augmented model-inversion controller (thesis Ch. 8): the inversion model taken from the linearization, the
// Figure 8.3 experiment on the plant (libs/plant; NN on vs off), bounded weights over 30 simulated minutes, outer loops,
// rejected input, run-time switching, and an update that allocates nothing (every operator new of this binary counted).
#include <gtest/gtest.h>

#include "hover_fixture.hpp"

#include <cmath>
#include <limits>

#include "helisim/nn_control/nn_experiment.hpp"
#include "helisim/nn_control/pch_loop_model.hpp"
#include "helisim/nn_control/waypoints.hpp"

#include "allocation_counter.hpp"

using helisim::test::g_allocations;

namespace helisim {
namespace {

using test::Hover;
using test::hover;

TEST(NnController, InversionModelIsTheRateRowsOfTheLinearization) {
  const Hover& h = hover();
  ASSERT_TRUE(h.trim_result.converged);
  EXPECT_EQ(check_nn_controller_config(h.config), "");
  // Analysis-state positions of p, q, r in the 8-DOF model: u w q theta beta_c v p phi r beta_s.
  const int p = 6, q = 2, r = 8;
  const InversionModel m = inversion_model_from_linear(h.linear);
  EXPECT_EQ(m.a2(1, 1), h.linear.F(q, q));
  EXPECT_EQ(m.a2(0, 2), h.linear.F(p, r));
  EXPECT_EQ(m.b(0, 0), h.linear.G(p, cx::a1));
  EXPECT_EQ(m.b(1, 1), h.linear.G(q, cx::b1));
  EXPECT_EQ(m.b(2, 2), h.linear.G(r, cx::coll_tr));
  EXPECT_EQ(m.b(1, 0), h.linear.G(q, cx::a1));
  // Physics signs: forward cyclic pitches the nose down, right cyclic rolls right, the rates are damped.
  EXPECT_LT(m.b(1, 1), 0.0);
  EXPECT_GT(m.b(0, 0), 0.0);
  EXPECT_LT(m.a2(0, 0), 0.0);
  EXPECT_LT(m.a2(1, 1), 0.0);
  // The Figure 8.3 model error: diagonal only, every element x 5.
  const InversionModel wrong = inversion_model_from_linear(h.linear, true, 5.0);
  EXPECT_EQ(wrong.b(1, 0), 0.0);
  EXPECT_EQ(wrong.a2(0, 2), 0.0);
  EXPECT_DOUBLE_EQ(wrong.b(1, 1), 5.0 * m.b(1, 1));
  EXPECT_DOUBLE_EQ(wrong.a2(2, 2), 5.0 * m.a2(2, 2));
}

TEST(NnController, ExactInversionOfTheLinearRateModel) {
  // With the true model and nothing else (NN off, at trim, zero reference), a rate error alone must ask for exactly
  // the acceleration Kp * error: B delta + A2 omega = U reproduces Eq. 8.4 to rounding.
  const Hover& h = hover();
  NnControllerState s = initial_nn_controller_state(h.config);
  nn_set_enabled(s, false);
  NnMeasurement m = nn_measurement_from_state(h.trim_result.state);
  m.rate_rad_s = Eigen::Vector3d(0.01, -0.02, 0.03);
  NnSetpoint sp;
  sp.position_ned_m = m.position_ned_m;
  const double dt = 0.01;
  const ControlVector u = nn_control_update(h.config, s, m, sp, dt);
  Eigen::Vector3d delta(u[cx::a1] - h.config.trim_controls[cx::a1], u[cx::b1] - h.config.trim_controls[cx::b1],
                        u[cx::coll_tr] - h.config.trim_controls[cx::coll_tr]);
  const Eigen::Vector3d achieved = h.config.model.b * delta + h.config.model.a2 * m.rate_rad_s;
  // U = ref_dot + Kp e + Ki dt e, with ref_dot = k_att (att_ref - att) / tau = 0 at the first sample.
  const Eigen::Vector3d e = -m.rate_rad_s;
  const Eigen::Vector3d expected =
      h.config.kp_1_s.cwiseProduct(e) + h.config.ki_1_s2.cwiseProduct(dt * e) - h.config.attitude_gain_1_s.cwiseProduct(
          Eigen::Vector3d::Zero());
  EXPECT_LT((achieved - expected).cwiseAbs().maxCoeff(), 1e-10);  // 3x3 inverse: rounding only
}

TEST(NnController, Figure83NnHalvesThePitchRateErrorOfAWrongInversionModel) {
  const Hover& h = hover();
  NnExperimentOptions o;  // diag x 5, noise, bias, lag 50 ms, delay 20 ms, 0.5 m/s rms turbulence, seed 1, 60 s
  const auto [off, on] = test::fly_off_and_on(h, h.config, o);
  ASSERT_TRUE(off.finite);
  ASSERT_TRUE(on.finite);
  std::printf("tracking RMS [rad/s] p q r: NN off %.4f %.4f %.4f, NN on %.4f %.4f %.4f\n", off.tracking_rms_rad_s[0],
              off.tracking_rms_rad_s[1], off.tracking_rms_rad_s[2], on.tracking_rms_rad_s[0],
              on.tracking_rms_rad_s[1], on.tracking_rms_rad_s[2]);
  std::printf("off-axis RMS [rad/s] p r: NN off %.4f %.4f, NN on %.4f %.4f; |W| %.2f |V| %.2f\n", off.rate_rms_rad_s[0],
              off.rate_rms_rad_s[2], on.rate_rms_rad_s[0], on.rate_rms_rad_s[2], on.max_w_norm, on.max_v_norm);
  // The requirement: the NN cuts the pitch-rate error at least in half (measured ratio 0.15 at seed 1; the
  // bound is the requirement itself, not a fit).
  EXPECT_LT(on.tracking_rms_rad_s[1], 0.5 * off.tracking_rms_rad_s[1]);
  // Off-axis: the commanded pitch-rate doublet has RMS 0.2 / sqrt(2) = 0.14 rad/s. With the NN the true roll and
  // yaw rates must stay below that (cross-coupling compensated rather than amplified), and no axis may track worse
  // with the NN. Yaw was 0.39 rad/s before the rate mode's longitudinal drift hold and the faster yaw reference model
  // (the doublets drove the R-50 into rearward flight, where it is directionally divergent; docs/nn_control.md).
  const double command_rms = o.doublet_amplitude_rad_s / std::sqrt(2.0);
  EXPECT_LT(on.rate_rms_rad_s[0], command_rms);
  EXPECT_LT(on.rate_rms_rad_s[2], command_rms);
  EXPECT_LT(on.rate_rms_rad_s[2], 0.5 * off.rate_rms_rad_s[2]);
  for (int i = 0; i < 3; ++i) EXPECT_LE(on.tracking_rms_rad_s[i], off.tracking_rms_rad_s[i]) << "axis " << i;
  // e-modification keeps the weights well inside the norm backstop, which must never act; neither the controller's
  // authority nor the servos' 3 rad/s rate limit shapes the result (they act only when the NN rings, as at x0.5).
  EXPECT_EQ(on.weight_clamps, 0);
  EXPECT_EQ(on.saturated_steps, 0);
  EXPECT_EQ(on.servo_rate_limited_steps, 0);
  EXPECT_EQ(on.plant_rejected_commands, 0u);
}

TEST(NnController, WithIdealActuatorsTheRollOffKeepsTheNnUseful) {
  // The DDS loop of this branch: perfect sensors, no turbulence, ideal actuators (the controller service's case).
  // Without any lag the NN's U-input loop rings (measured: q error 1.5 rad/s with the NN vs 0.26 without); the controller's
  // 0.05 s output roll-off, inside its PCH model, restores the Figure 8.3 result. Requirement as above: q halved.
  const Hover& h = hover();
  NnControllerConfig c = h.config;
  c.output_filter_s = 0.05;
  NnExperimentOptions o;
  o.gyro_noise_rad_s = 0.0, o.attitude_noise_rad = 0.0, o.velocity_noise_m_s = 0.0, o.position_noise_m = 0.0;
  o.gyro_bias_rad_s.setZero(), o.attitude_bias_rad.setZero();
  o.turbulence_rms_m_s = 0.0;
  o.actuator_time_constant_s = 0.0, o.actuator_delay_s = 0.0;
  const auto [off, on] = test::fly_off_and_on(h, c, o);
  ASSERT_TRUE(off.finite && on.finite);
  std::printf("ideal actuators, 0.05 s roll-off: q RMS NN off %.4f, on %.4f\n", off.tracking_rms_rad_s[1],
              on.tracking_rms_rad_s[1]);
  EXPECT_LT(on.tracking_rms_rad_s[1], 0.5 * off.tracking_rms_rad_s[1]);
}

TEST(NnController, WeightsAndErrorsStayBoundedOverThirtyMinutes) {
  const Hover& h = hover();
  NnExperimentOptions o;
  o.duration_s = 1800.0;  // 180 000 samples of doublets, noise, turbulence
  o.seed = 7;
  const NnExperimentResult r = run_nn_experiment(h.vehicle, h.nominal, h.config, o);
  ASSERT_TRUE(r.finite) << "diverged at " << r.diverged_at_s << " s";
  std::printf("30 min: tracking RMS p q r %.4f %.4f %.4f, last minute %.4f %.4f %.4f, max |W| %.2f |V| %.2f, "
              "peak error %.3f rad/s\n",
              r.tracking_rms_rad_s[0], r.tracking_rms_rad_s[1], r.tracking_rms_rad_s[2],
              r.last_minute_tracking_rms_rad_s[0], r.last_minute_tracking_rms_rad_s[1],
              r.last_minute_tracking_rms_rad_s[2], r.max_w_norm, r.max_v_norm, r.peak_error_rad_s.maxCoeff());
  // Bounded weights without the backstop: e-modification alone holds them (max_weight_norm = 50 never reached).
  EXPECT_EQ(r.weight_clamps, 0);
  EXPECT_LT(r.max_w_norm, h.config.max_weight_norm);
  EXPECT_LT(r.max_v_norm, h.config.max_weight_norm);
  // No drift of the learning: the last minute tracks the pitch doublets no worse than 1.5 x the 30-minute average
  // (parameter drift under noise would show as a growing error).
  EXPECT_LT(r.last_minute_tracking_rms_rad_s[1], 1.5 * r.tracking_rms_rad_s[1]);
  // Errors bounded: every rate error stays below 2 rad/s, ten times the doublet amplitude (the largest seen in
  // 30 minutes is 0.31 rad/s, 0.58 with the experiment's former 1 s Gauss-Markov gusts; a diverging loop would exceed
  // it within seconds).
  EXPECT_LT(r.peak_error_rad_s.maxCoeff(), 2.0);
}

TEST(NnController, PositionHoldReturnsToTheSetpoint) {
  // Outer loops on the thesis's airframe (the bare plant) with the true inversion model and perfect measurements
  // (the plant's state): 2 m north, 1 m east and 1 m high of the setpoint, heading 0.2 rad off.
  const Hover& h = hover();
  NnControllerState s = initial_nn_controller_state(h.config);
  TrimTarget target;
  target.altitude_m = 10.0;
  NnPlantLoop loop(h.vehicle, target, 0.01, 1, true);
  StateVector x = h.trim_result.state;
  x[sx::north] += 2.0, x[sx::east] += 1.0, x[sx::down] -= 1.0, x[sx::psi] += 0.2;
  loop.reset(x, h.trim_result.controls);
  NnSetpoint sp;
  sp.mode = NnMode::kPosition;
  sp.position_ned_m = h.trim_result.state.segment<3>(sx::north);
  sp.heading_rad = 0.0;
  for (int k = 0; k < 4000; ++k) {
    loop.step(nn_control_update(h.config, s, loop.measure(true), sp, 0.01));
    ASSERT_FALSE(loop.state.diverged);
  }
  x = loop.state.x;
  const double position_error = (x.segment<3>(sx::north) - sp.position_ned_m).norm();
  std::printf("position hold after 40 s: %.3f m, heading %.4f rad\n", position_error, x[sx::psi]);
  // Position gain 0.5 1/s behind the attitude (2 1/s) and rate loops: the 2.4 m offset settles in about 10 s; after
  // 40 s (four times that) the linear prediction is millimetres, 0.1 m leaves the nonlinearity a wide margin.
  EXPECT_LT(position_error, 0.1);
  EXPECT_LT(std::abs(x[sx::psi]), 0.02);  // one tenth of the initial heading error
}

TEST(NnController, RejectsNonFiniteInputAndHoldsTheLastCommand) {
  const Hover& h = hover();
  NnControllerState s = initial_nn_controller_state(h.config);
  NnMeasurement m = nn_measurement_from_state(h.trim_result.state);
  NnSetpoint sp;
  sp.position_ned_m = m.position_ned_m;
  m.rate_rad_s[1] = 0.1;
  const ControlVector first = nn_control_update(h.config, s, m, sp, 0.01);
  const NnOuterWeights w = s.w;
  NnMeasurement bad = m;
  bad.rate_rad_s[0] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(nn_control_update(h.config, s, bad, sp, 0.01), first);
  NnSetpoint bad_sp = sp;
  bad_sp.rate_rad_s[2] = std::numeric_limits<double>::infinity();
  EXPECT_EQ(nn_control_update(h.config, s, m, bad_sp, 0.01), first);
  EXPECT_EQ(s.rejected_measurements, 2);
  EXPECT_EQ(s.w, w);  // no adaptation on rejected samples
  EXPECT_TRUE(nn_control_update(h.config, s, m, sp, 0.01).allFinite());
}

TEST(NnController, NnCanBeSwitchedOffAndResetAtRunTime) {
  const Hover& h = hover();
  NnControllerState s = initial_nn_controller_state(h.config);
  NnMeasurement m = nn_measurement_from_state(h.trim_result.state);
  NnSetpoint sp;
  sp.position_ned_m = m.position_ned_m;
  m.rate_rad_s[1] = 0.1;  // a persistent error makes the weights move
  for (int k = 0; k < 50; ++k) nn_control_update(h.config, s, m, sp, 0.01);
  EXPECT_GT(s.w.norm(), 0.0);
  nn_set_enabled(s, false);
  const NnOuterWeights w = s.w;
  nn_control_update(h.config, s, m, sp, 0.01);
  EXPECT_EQ(s.w, w);                   // off: no adaptation
  EXPECT_EQ(s.u_ad, Eigen::Vector3d::Zero());  // off: no NN output
  nn_set_enabled(s, true);
  nn_reset_weights(h.config, s);
  EXPECT_EQ(s.w.norm(), 0.0);
  EXPECT_EQ(s.v, initial_nn_controller_state(h.config).v);
}

TEST(NnController, NnDoesNotHurtANearlyRightInversionModel) {
  // Issue 6: with the diagonal model x1 and x2 the NN used to multiply the pitch error by 8.8 and 1.9. The cause was
  // the adaptation gain, not the inversion: the NN's output reaches the plant through the true/assumed control power
  // g (about 4.4 at x1 for pitch, the flybar carrying most of it), so its effective learning rate is g Gamma_W, and
  // Gamma_W = 200 with U among the inputs rang at x1 (roll error 1.0 rad/s). Requirement: the NN must not make
  // tracking worse in pitch at x1, x2 (ratio <= 1; measured 0.48 and 0.30), and must still halve it at x5.
  const Hover& h = hover();
  for (double scale : {1.0, 2.0}) {
    NnExperimentOptions o;
    o.model_scale = scale;
    o.duration_s = 40.0;  // 35 s of doublets, about four periods
    const auto [off, on] = test::fly_off_and_on(h, h.config, o);
    ASSERT_TRUE(off.finite && on.finite) << "x" << scale;
    std::printf("diagonal x%.0f: q RMS NN off %.4f, on %.4f; p off %.4f on %.4f\n", scale, off.tracking_rms_rad_s[1],
                on.tracking_rms_rad_s[1], off.tracking_rms_rad_s[0], on.tracking_rms_rad_s[0]);
    EXPECT_LE(on.tracking_rms_rad_s[1], off.tracking_rms_rad_s[1]) << "x" << scale;
    // Roll: no ringing. The old gains rang at x1 with a roll error of 1.0 rad/s. What the NN costs roll at x1 now is
    // its own (the drift hold's, docs/nn_control.md): 0.10-0.13 rad/s at seeds 1-5, 0.12 with no turbulence at all,
    // while the NN-off roll error is the disturbance's (0.046 rad/s without turbulence), so a ratio of the two
    // measured the turbulence rather than the NN. Bound: below the RMS of the commanded pitch rate,
    // 0.2 / sqrt(2) = 0.14 rad/s, a seventh of the ringing.
    EXPECT_LT(on.tracking_rms_rad_s[0], o.doublet_amplitude_rad_s / std::sqrt(2.0)) << "x" << scale;
  }
}

TEST(NnController, PerAxisLearningRateZeroFreezesThatAxisOutput) {
  // axis_learning_rate scales zeta_i, the error signal of output i: 0 must leave column i of W at its start (zero),
  // so that output's U_ad stays zero, while the others learn.
  const Hover& h = hover();
  NnControllerConfig c = h.config;
  c.axis_learning_rate = Eigen::Vector3d(1.0, 0.0, 1.0);
  NnControllerState s = initial_nn_controller_state(c);
  NnMeasurement m = nn_measurement_from_state(h.trim_result.state);
  NnSetpoint sp;
  sp.position_ned_m = m.position_ned_m;
  m.rate_rad_s = Eigen::Vector3d(0.05, 0.1, -0.05);  // errors in every axis
  for (int k = 0; k < 50; ++k) nn_control_update(c, s, m, sp, 0.01);
  EXPECT_EQ(s.w.col(1).norm(), 0.0);
  EXPECT_GT(s.w.col(0).norm(), 0.0);
  EXPECT_GT(s.w.col(2).norm(), 0.0);
  // A dead zone wider than the error: no adaptation at all.
  c.axis_learning_rate.setOnes();
  c.adaptation_dead_zone_rad_s = 1.0;
  NnControllerState d = initial_nn_controller_state(c);
  for (int k = 0; k < 50; ++k) nn_control_update(c, d, m, sp, 0.01);
  EXPECT_EQ(d.w.norm(), 0.0);
}

TEST(NnController, PchLoopModelAddsServoAndGyroDelays) {
  // Defaults of the R-50's tables: gyro latency 10 ms behind a 10 Hz Bessel (group delay 1.36165 / (2 pi 10) =
  // 21.7 ms), servo delay 30 ms and lag 50 ms when the actuators are on (actuators/servo.hpp, sensors/sensor.cpp).
  actuators::ActuatorSuiteConfig a;
  sensors::SensorSuiteConfig z = sensors::r50_sensor_defaults();
  const double tau_g = 1.36165 / (2.0 * M_PI * z.gyro.filter_cutoff_hz);
  PchLoopModel ideal = pch_loop_model(a, z);
  EXPECT_NEAR(ideal.delay_s, z.gyro.latency_s + tau_g, 1e-12);  // sums of the inputs: rounding only
  EXPECT_EQ(ideal.time_constant_s, 0.0);
  EXPECT_EQ(ideal.output_filter_s, 0.05);
  a.enabled = true;
  const PchLoopModel servo = pch_loop_model(a, z);
  EXPECT_NEAR(servo.delay_s, a.servo[1].delay_s + z.gyro.latency_s + tau_g, 1e-12);
  EXPECT_EQ(servo.time_constant_s, a.servo[1].time_constant_s);
  EXPECT_EQ(servo.output_filter_s, 0.0);
  a.servo[1].order = actuators::LagOrder::kSecond;
  EXPECT_NEAR(pch_loop_model(a, z).time_constant_s, 2.0 * a.servo[1].damping_ratio / a.servo[1].natural_frequency_rad_s,
              1e-12);
}

TEST(NnController, YawOffAxisStaysSmallWithTheDdsLoopDelay) {
  // The DDS loop's hedge delay (30 ms servo + 10 ms gyro latency + 21.7 ms Bessel group delay = 62 ms, all known to
  // the hedge) at two seeds, 40 s. Measured true yaw-rate RMS with the NN: 0.058 and 0.051 rad/s; the pre-fix design
  // (no drift hold, yaw command filter 0.3 s) gives 0.36 and 0.40 here. The bound 0.25 rad/s separates the two with
  // margin on both sides (the target, <= ~0.15 rad/s, is for the 60 s DDS run, whose first 5 s are not
  // counted; docs/nn_control.md). The roll rate must stay below the pitch command's RMS, and pitch must be halved.
  const Hover& h = hover();
  for (unsigned seed : {2u, 5u}) {
    NnExperimentOptions o;
    o.actuator_delay_s = 0.062;
    o.duration_s = 40.0;
    o.seed = seed;
    const auto [off, on] = test::fly_off_and_on(h, h.config, o);
    ASSERT_TRUE(off.finite && on.finite) << "seed " << seed;
    std::printf("seed %u, 62 ms: true p, r RMS with the NN %.4f %.4f; q ratio %.3f\n", seed, on.rate_rms_rad_s[0],
                on.rate_rms_rad_s[2], on.tracking_rms_rad_s[1] / off.tracking_rms_rad_s[1]);
    const double command_rms = o.doublet_amplitude_rad_s / std::sqrt(2.0);
    EXPECT_LT(on.rate_rms_rad_s[2], 0.25) << "seed " << seed;
    EXPECT_LT(on.rate_rms_rad_s[0], command_rms) << "seed " << seed;
    EXPECT_LT(on.tracking_rms_rad_s[1], 0.5 * off.tracking_rms_rad_s[1]) << "seed " << seed;
  }
}

TEST(NnController, PchWithTheLoopDelayRestoresTheFigure83Result) {
  // The DDS loop's finding in-process: 30 ms of extra delay the hedge does not know about (the gyro's latency and
  // filter) erodes the NN's benefit; the same delay in the PCH model restores it. Requirement as above: q halved
  // with the delay hedged.
  const Hover& h = hover();
  NnExperimentOptions o;
  o.actuator_delay_s = 0.05;  // 20 ms servo + 30 ms sensor-side, all of it in the hedge (pch_model_error = 1)
  o.duration_s = 40.0;
  const auto [off, on] = test::fly_off_and_on(h, h.config, o);
  ASSERT_TRUE(off.finite && on.finite);
  std::printf("50 ms delay, hedged: q RMS NN off %.4f, on %.4f\n", off.tracking_rms_rad_s[1], on.tracking_rms_rad_s[1]);
  EXPECT_LT(on.tracking_rms_rad_s[1], 0.5 * off.tracking_rms_rad_s[1]);
}

TEST(NnController, ExperimentVehicleIsTheOptionsInThePlantsTables) {
  // Each option of the experiment lands in the plant's configuration, and the sensors the controller reads in the
  // loop return what the options say.
  const Hover& h = hover();
  NnExperimentOptions o;
  o.payload_mass_ratio = 1.2;
  const VehicleConfig v = nn_experiment_vehicle(h.vehicle, o, 10.0);
  for (Param p : {Param::WT, Param::IX, Param::IY, Param::IZ})
    EXPECT_DOUBLE_EQ(v.airframe[p], 1.2 * h.vehicle.airframe[p]) << parameter_table()[static_cast<int>(p)].name;
  EXPECT_TRUE(v.sections.actuators.enabled);
  for (const actuators::ServoConfig& servo : v.sections.actuators.servo) {
    EXPECT_EQ(servo.order, actuators::LagOrder::kFirst);
    EXPECT_EQ(servo.time_constant_s, o.actuator_time_constant_s);
    EXPECT_EQ(servo.delay_s, o.actuator_delay_s);
  }
  // Turbulence: the mean of the three Dryden variances at the hub (10 m plus the hub's height above the CG) is the
  // option's rms squared (rounding only: W20 is their common factor).
  ASSERT_TRUE(v.sections.wind.turbulence.enabled);
  const Model airframe = build_model(v.airframe, v.sections.model);
  const disturbances::DrydenScales d =
      disturbances::dryden_scales(10.0 + airframe.hub.above_m, v.sections.wind.turbulence.w20_m_s);
  const double mean_variance =
      (d.sigma_u_m_s * d.sigma_u_m_s + d.sigma_v_m_s * d.sigma_v_m_s + d.sigma_w_m_s * d.sigma_w_m_s) / 3.0;
  EXPECT_NEAR(mean_variance, o.turbulence_rms_m_s * o.turbulence_rms_m_s, 1e-12);
  NnExperimentOptions none = o;
  none.actuator_time_constant_s = 0.0, none.actuator_delay_s = 0.0, none.turbulence_rms_m_s = 0.0;
  const VehicleConfig ideal = nn_experiment_vehicle(h.vehicle, none, 10.0);
  EXPECT_FALSE(ideal.sections.actuators.enabled);  // ideal actuators: the plant passes the command through
  EXPECT_FALSE(ideal.sections.wind.turbulence.enabled);

  // In the loop: gyro and AHRS read truth + bias + white noise of the option's sigma per sample. 1000 samples:
  // the mean within 4 sigma / sqrt(n) of the bias, the standard deviation within 4 sigma / sqrt(2 n) of sigma.
  NnPlantLoop loop(v, TrimTarget{0.0, 0.0, 0.0, 0.0, 10.0}, o.dt_s, 3);
  const int n = 1000;
  Eigen::Vector3d gyro_sum = Eigen::Vector3d::Zero(), gyro_sum2 = Eigen::Vector3d::Zero();
  Eigen::Vector3d ahrs_sum = Eigen::Vector3d::Zero(), ahrs_sum2 = Eigen::Vector3d::Zero();
  for (int k = 0; k < n; ++k) {
    const NnMeasurement m = loop.measure();
    const Eigen::Vector3d g = m.rate_rad_s - loop.truth.x.segment<3>(sx::p) - o.gyro_bias_rad_s;
    const Eigen::Vector3d a = m.euler_rad - loop.truth.x.segment<3>(sx::phi) - o.attitude_bias_rad;
    gyro_sum += g, gyro_sum2 += g.cwiseAbs2(), ahrs_sum += a, ahrs_sum2 += a.cwiseAbs2();
    loop.step(loop.trim.trim.controls);
  }
  for (int i = 0; i < 3; ++i) {
    EXPECT_LT(std::abs(gyro_sum[i] / n), 4.0 * o.gyro_noise_rad_s / std::sqrt(n)) << "gyro " << i;
    EXPECT_NEAR(std::sqrt(gyro_sum2[i] / n), o.gyro_noise_rad_s, 4.0 * o.gyro_noise_rad_s / std::sqrt(2.0 * n));
    EXPECT_LT(std::abs(ahrs_sum[i] / n), 4.0 * o.attitude_noise_rad / std::sqrt(n)) << "ahrs " << i;
    EXPECT_NEAR(std::sqrt(ahrs_sum2[i] / n), o.attitude_noise_rad, 4.0 * o.attitude_noise_rad / std::sqrt(2.0 * n));
  }
}

TEST(NnController, UpdateAllocatesNothing) {
  const Hover& h = hover();
  NnControllerConfig c = h.config;
  c.actuator_delay_s = 0.05, c.actuator_time_constant_s = 0.05;
  NnControllerState s = initial_nn_controller_state(c);
  NnMeasurement m = nn_measurement_from_state(h.trim_result.state);
  NnSetpoint sp;
  sp.position_ned_m = m.position_ned_m;
  const long before = g_allocations;
  for (int k = 0; k < 300; ++k) {
    m.rate_rad_s[1] = 0.05 * std::sin(0.1 * k);
    sp.mode = k < 100 ? NnMode::kRate : (k < 200 ? NnMode::kVelocity : NnMode::kPosition);
    nn_control_update(c, s, m, sp, 0.01);
  }
  WaypointConfig wc;
  wc.count = 2;
  WaypointState ws = initial_waypoint_state(wc);
  for (int k = 0; k < 300; ++k) nn_control_update(c, s, m, waypoint_step(wc, ws, m.position_ned_m, 0.0, 0.01 * k), 0.01);
  EXPECT_EQ(g_allocations - before, 0);
  int* volatile probe = new int(1);  // the counter works in this binary
  delete probe;
  EXPECT_EQ(g_allocations - before, 1);
}

}  // namespace
}  // namespace helisim
