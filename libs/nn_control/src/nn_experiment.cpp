#include "helisim/nn_control/nn_experiment.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "helisim/flight_model/constants.hpp"

namespace helisim {

double nn_experiment_pitch_command(const NnExperimentOptions& o, double t_s) {
  if (t_s < o.doublet_start_s) return 0.0;
  const double phase = std::fmod(t_s - o.doublet_start_s, o.doublet_period_s);
  if (phase < o.doublet_half_width_s) return o.doublet_amplitude_rad_s;
  if (phase < 2.0 * o.doublet_half_width_s) return -o.doublet_amplitude_rad_s;
  return 0.0;
}

NnNominalHover nn_nominal_hover(const VehicleConfig& vehicle, double altitude_m, double dt_s) {
  const plant::PlantModel bare = plant::build_plant(vehicle, dt_s, nullptr, true);
  TrimTarget target;
  target.altitude_m = altitude_m;
  const plant::PlantTrim t = plant::trim(bare, target);
  if (!t.trim.converged) throw InputError("NN experiment: no hover trim of the nominal airframe: " + t.trim.message);
  NnNominalHover h;
  h.trim = t.trim;
  h.linear = plant::linearize(bare, t);
  h.config = make_nn_controller_config(h.trim, h.linear);
  return h;
}

VehicleConfig nn_experiment_vehicle(const VehicleConfig& nominal, const NnExperimentOptions& o, double altitude_m) {
  VehicleConfig v = nominal;
  SimulationSections& s = v.sections;

  // The sensors the controller reads, each sampled every step: white noise per sample and a fixed bias.
  s.sensors = sensors::SensorSuiteConfig{};
  s.sensors.accel.enabled = false;
  s.sensors.mag.enabled = false;
  for (sensors::TriadConfig* c : {&s.sensors.gyro, &s.sensors.ahrs, &s.sensors.gps_position, &s.sensors.gps_velocity})
    c->sample_rate_hz = 1.0 / o.dt_s;
  s.sensors.gyro.sample_noise_sigma.setConstant(o.gyro_noise_rad_s);
  s.sensors.gyro.bias = o.gyro_bias_rad_s;
  s.sensors.ahrs.sample_noise_sigma.setConstant(o.attitude_noise_rad);
  s.sensors.ahrs.bias = o.attitude_bias_rad;
  s.sensors.gps_velocity.sample_noise_sigma.setConstant(o.velocity_noise_m_s);
  s.sensors.gps_position.sample_noise_sigma.setConstant(o.position_noise_m);
  if (!o.gyro_bias_jump_rad_s.isZero())
    s.sensors.gyro.failures[0] = {sensors::FailureKind::kBiasJump, o.gyro_bias_jump_s,
                                  std::numeric_limits<double>::infinity(), o.gyro_bias_jump_rad_s, 0.0};
  if (o.ahrs_estimator != sensors::AhrsEstimator::kOff) {
    const sensors::SensorSuiteConfig r50 = sensors::r50_sensor_defaults();
    s.sensors.accel = r50.accel;
    s.sensors.mag = r50.mag;
    s.sensors.accel.sample_rate_hz = s.sensors.mag.sample_rate_hz = 1.0 / o.dt_s;
    s.sensors.ahrs_filter = r50.ahrs_filter;
    s.sensors.ahrs_filter.estimator = o.ahrs_estimator;
    if (o.ahrs_estimator == sensors::AhrsEstimator::kEkf) s.sensors.ahrs_filter.ekf.gps_velocity_noise_m_s = o.velocity_noise_m_s;
    s.sensors.ahrs_filter.gps_aiding = o.ahrs_gps_aiding;
    s.sensors.ahrs.sample_noise_sigma.setZero();
    s.sensors.ahrs.bias.setZero();
  }

  // Servos: the experiment's lag and delay on every channel, the R-50 servo's limits (servo.hpp defaults).
  s.actuators = actuators::ActuatorSuiteConfig{};
  s.actuators.enabled = o.actuator_time_constant_s > 0.0 || o.actuator_delay_s > 0.0;
  for (actuators::ServoConfig& servo : s.actuators.servo) {
    servo.order = o.actuator_time_constant_s > 0.0 ? actuators::LagOrder::kFirst : actuators::LagOrder::kNone;
    servo.time_constant_s = o.actuator_time_constant_s > 0.0 ? o.actuator_time_constant_s : servo.time_constant_s;
    servo.delay_s = o.actuator_delay_s;
  }

  // Turbulence: MIL-F-8785C's intensities are proportional to W20, so W20 follows from their mean variance at W20 = 1.
  s.wind = disturbances::WindConfig{};
  if (o.turbulence_rms_m_s > 0.0) {
    const double hub_height_m = altitude_m + build_model(v.airframe, s.model).hub.above_m;
    const disturbances::DrydenScales unit = disturbances::dryden_scales(hub_height_m, 1.0);
    const double unit_rms = std::sqrt((unit.sigma_u_m_s * unit.sigma_u_m_s + unit.sigma_v_m_s * unit.sigma_v_m_s +
                                       unit.sigma_w_m_s * unit.sigma_w_m_s) / 3.0);
    s.wind.turbulence.enabled = true;
    s.wind.turbulence.w20_m_s = o.turbulence_rms_m_s / unit_rms;
  }

  // Payload at the CG, distributed as the airframe's mass is.
  for (Param p : {Param::WT, Param::IX, Param::IY, Param::IZ, Param::IXZ}) v.airframe[p] *= o.payload_mass_ratio;
  return v;
}

NnPlantLoop::NnPlantLoop(const VehicleConfig& vehicle, const TrimTarget& target, double dt_s, std::uint64_t seed_in,
                         bool bare)
    : model(plant::build_plant(vehicle, dt_s, nullptr, bare)), trim(plant::trim(model, target)), seed(seed_in) {
  if (!trim.trim.converged) throw InputError("NN experiment: no hover trim of the plant: " + trim.trim.message);
  reset(trim.trim.state, trim.trim.controls);
}

void NnPlantLoop::reset(const StateVector& x0, const ControlVector& u0) {
  plant::reset(model, state, x0, u0, seed);
  sensors = plant::SensorOutputState();
}

NnMeasurement NnPlantLoop::measure(bool perfect) {
  plant::prepare(model, state);
  plant::truth(model, state, truth);
  if (perfect) return nn_measurement_from_state(truth.x);
  return nn_measurement_from_readings(plant::measure(model, sensors, plant::sensor_input(truth), truth.time_s, seed));
}

void NnPlantLoop::step(const ControlVector& u) { plant::step(model, state, u); }

NnExperimentResult run_nn_experiment(const VehicleConfig& vehicle, const NnNominalHover& nominal,
                                     const NnControllerConfig& config, const NnExperimentOptions& o,
                                     const std::function<void(double, const StateVector&, const NnControllerState&)>&
                                         trace) {
  NnControllerConfig c = config;
  c.model = inversion_model_from_linear(nominal.linear, o.diagonal_only, o.model_scale, o.quasi_steady_rotor);
  c.actuator_time_constant_s = o.pch ? o.actuator_time_constant_s * o.pch_model_error : 0.0;
  c.actuator_delay_s = o.pch ? o.actuator_delay_s * o.pch_model_error : 0.0;
  NnControllerState s = initial_nn_controller_state(c);
  nn_set_enabled(s, o.nn_enabled);

  // The flown aircraft, started in its own trim at the nominal hover's height and heading.
  TrimTarget target;
  target.altitude_m = -nominal.trim.state[sx::down];
  target.heading_rad = nominal.trim.state[sx::psi];
  NnPlantLoop loop(nn_experiment_vehicle(vehicle, o, target.altitude_m), target, o.dt_s, o.seed);
  const StateVector& trimmed = loop.trim.trim.state;
  const auto& servos = loop.model.config.sections.actuators;
  NnSetpoint sp;
  sp.mode = NnMode::kRate;
  sp.position_ned_m = trimmed.segment<3>(sx::north);

  NnExperimentResult r;
  const long steps = std::lround(o.duration_s / o.dt_s);
  const long last_minute = std::max(0L, steps - std::lround(60.0 / o.dt_s));
  long counted = 0, counted_last = 0;
  Eigen::Vector3d sum2 = Eigen::Vector3d::Zero(), sum2_rate = Eigen::Vector3d::Zero(),
                  sum2_last = Eigen::Vector3d::Zero(), sum2_gust = Eigen::Vector3d::Zero(),
                  sum2_attitude = Eigen::Vector3d::Zero();
  long k = 0;
  for (; k < steps; ++k) {
    const double t = k * o.dt_s;
    const NnMeasurement m = loop.measure();
    const StateVector& x = loop.truth.x;
    sp.rate_rad_s = Eigen::Vector3d(0.0, nn_experiment_pitch_command(o, t), 0.0);
    const ControlVector u = nn_control_update(c, s, m, sp, o.dt_s);

    if (trace) trace(t, x, s);
    // Tracking against the truth: the controller's filtered (hedged) command of this sample vs the true rate.
    const Eigen::Vector3d omega(x[sx::p], x[sx::q], x[sx::r]);
    const Eigen::Vector3d err = s.rate_ref_rad_s - omega;
    if (t >= o.doublet_start_s) {
      sum2 += err.cwiseAbs2();
      sum2_rate += omega.cwiseAbs2();
      ++counted;
      r.peak_error_rad_s = r.peak_error_rad_s.cwiseMax(err.cwiseAbs());
      if (k >= last_minute) sum2_last += err.cwiseAbs2(), ++counted_last;
    }
    sum2_gust += loop.state.air.gust_body_m_s.cwiseAbs2();
    Eigen::Vector3d attitude_error = m.euler_rad - x.segment<3>(sx::phi);
    attitude_error[2] = std::remainder(attitude_error[2], 2.0 * kPi);
    sum2_attitude += attitude_error.cwiseAbs2();
    r.attitude_error_max_rad = r.attitude_error_max_rad.cwiseMax(attitude_error.cwiseAbs());
    r.max_w_norm = std::max(r.max_w_norm, s.w.norm());
    r.max_v_norm = std::max(r.max_v_norm, s.v.norm());
    r.max_roll_deviation_rad = std::max(r.max_roll_deviation_rad, std::abs(x[sx::phi] - trimmed[sx::phi]));
    r.max_height_deviation_m = std::max(r.max_height_deviation_m, std::abs(x[sx::down] - trimmed[sx::down]));

    loop.step(u);
    if (servos.enabled)
      for (int i = 0; i < actuators::kChannels; ++i)
        if (servos.servo[i].rate_limit_rad_s > 0.0 &&
            std::abs(loop.state.actuators.servo[i].rate_rad_s) >= servos.servo[i].rate_limit_rad_s * (1.0 - 1e-9)) {
          ++r.servo_rate_limited_steps;
          break;
        }
    const StateVector& next = loop.state.x;
    if (loop.state.diverged || std::abs(next[sx::phi]) > 1.2 || std::abs(next[sx::theta]) > 1.2 ||
        !s.w.allFinite() || !s.v.allFinite()) {
      r.finite = false;
      r.diverged_at_s = t;
      ++k;
      break;
    }
  }
  if (counted > 0) {
    r.tracking_rms_rad_s = (sum2 / counted).cwiseSqrt();
    r.rate_rms_rad_s = (sum2_rate / counted).cwiseSqrt();
  }
  if (counted_last > 0) r.last_minute_tracking_rms_rad_s = (sum2_last / counted_last).cwiseSqrt();
  if (k > 0) r.turbulence_rms_m_s = (sum2_gust / static_cast<double>(k)).cwiseSqrt();
  if (k > 0) r.attitude_error_rms_rad = (sum2_attitude / static_cast<double>(k)).cwiseSqrt();
  r.final_w_norm = s.w.norm();
  r.final_v_norm = s.v.norm();
  r.saturated_steps = s.saturated_steps;
  r.weight_clamps = s.weight_clamps;
  r.rejected = s.rejected_measurements;
  r.plant_rejected_commands = loop.state.faults.rejected_commands;
  return r;
}

}  // namespace helisim
