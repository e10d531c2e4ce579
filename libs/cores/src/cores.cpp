#include "helisim/cores/cores.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "helisim/config_io/config_io.hpp"
#include "helisim/cores/plant_messages.hpp"
#include "helisim/flight_model/kinematics.hpp"
#include "helisim/nn_control/pch_loop_model.hpp"
#include "helisim/terrain_io/terrain_io.hpp"

namespace helisim::cores {

namespace ht = helisim::terrain;

SensorsCore::SensorsCore(const SensorsConfig& c)
    : plant_(plant::build_plant(config_io::load_vehicle({c.params, "", c.overrides, c.dt_s}), c.dt_s)), seed_(c.seed) {}

helisim_msg_SensorSample SensorsCore::step(const helisim_msg_VehicleTruth& s, unsigned long long run_id) {
  const sensors::SensorReadings m = plant::measure(plant_, state_, runtime::sensor_input(s), s.stamp.sim_time_s, seed_);
  const helisim_msg_SensorSample r = runtime::sensor_message(m, s.stamp, run_id);
  if (r.gps_valid) ++gps_fixes_;
  return r;
}

void SensorsCore::summary(nlohmann::json& stats) const {
  stats["seed"] = seed_;
  stats["gps_fixes"] = gps_fixes_;
  stats["nonfinite_truth"] = state_.nonfinite_truth;
  const auto& suite = state_.suite;
  stats["dropped_samples"] = {{"gyro", suite.gyro.dropped_samples},
                              {"accel", suite.accel.dropped_samples},
                              {"ahrs", suite.ahrs.dropped_samples},
                              {"mag", suite.mag.dropped_samples},
                              {"gps_position", suite.gps_position.dropped_samples},
                              {"gps_velocity", suite.gps_velocity.dropped_samples}};
}

namespace {
ht::RangingConfig ranging_config(const TerrainConfig& c) {
  ht::RangingConfig config = ht::default_ranging_config();
  config.update_rate_hz = c.rate_hz;
  config.seed = c.seed;
  for (auto& ch : config.channels) {
    ch.rays = c.rays;
    if (c.noiseless) ch.noise_sigma_m = ch.noise_sigma_per_m = ch.dropout_probability = ch.false_echo_probability = 0.0;
  }
  return config;
}
}  // namespace

TerrainCore::TerrainCore(const TerrainConfig& c)
    : config_(c),
      terrain_(ht::load_terrain(c.spec, ht::parse_backend(c.backend), c.resolution_m)),
      model_(ht::build_ranging_model(ranging_config(c))),
      state_(ht::make_ranging_state(model_)) {}

helisim_msg_Ranging TerrainCore::step(const helisim_msg_VehicleTruth& s, unsigned long long run_id) {
  helisim_msg_Ranging r{};
  r.stamp = s.stamp;
  r.stamp.frame_id = helisim_msg_FRAME_BODY;
  r.run_id = run_id;
  const Eigen::Vector3d cg(s.position_ned_m[0], s.position_ned_m[1], s.position_ned_m[2]);
  const Eigen::Quaterniond q(s.quaternion_wxyz[0], s.quaternion_wxyz[1], s.quaternion_wxyz[2],
                             s.quaternion_wxyz[3]);  // body from NED
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  if (!cg.allFinite() || !q.coeffs().allFinite() || q.norm() < 0.5) {
    ++bad_truth_;  // a broken truth sample: counted, answered with invalid readings, survived
    r.height_agl_m = kNaN;
    for (int i = 0; i < 8; ++i) r.valid[i] = false, r.range_m[i] = kNaN;
    return r;
  }
  const Eigen::Matrix3d ned_from_body = q.normalized().conjugate().toRotationMatrix();
  ht::ranging_step(model_, *terrain_, cg, ned_from_body, s.stamp.sim_time_s, state_);
  const ht::RangingReading& m = state_.reading;
  if (!m.height.valid) ++invalid_height_;
  r.height_agl_m = m.height.valid ? m.height.height_m : kNaN;
  for (int i = 0; i < 8; ++i) {
    r.valid[i] = m.channels[i].valid;
    r.range_m[i] = m.channels[i].valid ? m.channels[i].range_m : kNaN;
  }
  return r;
}

void TerrainCore::summary(nlohmann::json& stats) const {
  stats["terrain"] = config_.spec;
  stats["backend"] = terrain_->backend();
  stats["rays_per_channel"] = config_.rays;
  stats["ranging_updates"] = state_.reading.updates;
  stats["invalid_height_frames"] = invalid_height_;
  stats["bad_truth_frames"] = bad_truth_;
}

namespace {

/// The controller's measurement from a sensor sample: body velocity from the GPS velocity rotated by the AHRS
/// attitude, rates from the gyros, position from the GPS.
HoverMeasurement measurement(const helisim_msg_SensorSample& s) {
  const double phi = s.euler_rad[0], theta = s.euler_rad[1], psi = s.euler_rad[2];
  const Eigen::Matrix3d c_bn = body_from_ned(Eigen::Vector3d(phi, theta, psi));
  const Eigen::Vector3d v_body =
      c_bn * Eigen::Vector3d(s.gps_velocity_ned_m_s[0], s.gps_velocity_ned_m_s[1], s.gps_velocity_ned_m_s[2]);
  HoverMeasurement m;
  m.u = v_body.x(), m.v = v_body.y(), m.w = v_body.z();
  m.p = s.gyro_rad_s[0], m.q = s.gyro_rad_s[1], m.r = s.gyro_rad_s[2];
  m.phi = phi, m.theta = theta, m.psi = psi;
  m.north = s.gps_position_ned_m[0], m.east = s.gps_position_ned_m[1], m.down = s.gps_position_ned_m[2];
  return m;
}

}  // namespace

int parse_waypoints(const std::string& text, WaypointConfig& config) {
  std::stringstream list(text);
  std::string item;
  int n = 0;
  while (std::getline(list, item, ';')) {
    if (n >= kMaxWaypoints) throw std::invalid_argument("--waypoints: more than 32");
    std::stringstream fields(item);
    std::string f;
    double v[4];
    int k = 0;
    while (std::getline(fields, f, ',')) {
      char* end = nullptr;
      if (k >= 4 || (v[k] = std::strtod(f.c_str(), &end), end == f.c_str() || *end != '\0') || !std::isfinite(v[k]))
        throw std::invalid_argument("--waypoints: waypoint " + std::to_string(n) + " '" + item +
                                    "': expected north,east,altitude,heading");
      ++k;
    }
    if (k != 4)
      throw std::invalid_argument("--waypoints: waypoint " + std::to_string(n) + " '" + item + "': 4 numbers needed");
    config.waypoints[n].position_ned_m = Eigen::Vector3d(v[0], v[1], -v[2]);
    config.waypoints[n].heading_rad = v[3];
    ++n;
  }
  return n;
}

struct ControllerCore::State {
  ControllerConfig c;
  std::vector<InputSignal> signals;
  WaypointConfig waypoints;
  ControlVector open_loop_controls;
  std::optional<HoverControllerDesign> design;
  HoverControllerState hover;
  bool nn_law = false;
  NnControllerConfig nn_config;
  NnControllerState nn_state;
  NnSetpoint nn_setpoint;
  WaypointState waypoint_state;
  double max_w_norm = 0.0, max_v_norm = 0.0;
  long non_finite_weights = 0;
  NnExperimentOptions doublets;  // the Figure 8.3 command schedule
  // Tracking of the controller's own filtered command by the measured rate (sensor data), from the first doublet.
  Eigen::Vector3d track_sum2 = Eigen::Vector3d::Zero(), rate_sum2 = Eigen::Vector3d::Zero();
  long track_count = 0;
  HoverSetpoint setpoint;
  double held_down_m = std::numeric_limits<double>::quiet_NaN();  ///< hold_at's height (NED down); NaN: none
  Eigen::Vector3d pilot_rate_rad_s = Eigen::Vector3d::Zero();  ///< pilot_rate_command's, for the next step only
  double pilot_climb_m_s = 0.0, pilot_weight = 0.0;

  /// The height to hold at time t: the start height, then a ramp at the descent rate to descend_to_m.
  double height_setpoint_m(double t) const {
    if (c.descend_to_m < 0.0 || t <= c.descent_start_s) return c.altitude_m;
    const double travelled = c.descent_rate_m_s * (t - c.descent_start_s);
    return c.altitude_m > c.descend_to_m ? std::max(c.descend_to_m, c.altitude_m - travelled)
                                         : std::min(c.descend_to_m, c.altitude_m + travelled);
  }
};

ControllerCore::ControllerCore(const ControllerConfig& config) : s_(std::make_unique<State>()) {
  State& s = *s_;
  s.c = config;
  const ControllerConfig& c = s.c;
  // An option that only one law reads is refused with any other law: it would be accepted and never flown.
  const bool nn_family = c.law == "nn" || c.law == "inversion";
  if (!nn_family) {
    const char* nn_only = c.inversion_error != "none" ? "--inversion-error"
                          : c.pitch_doublets          ? "--pitch-doublets"
                          : c.output_filter_s >= 0.0  ? "--output-filter"
                          : c.pch_delay_s >= 0.0      ? "--pch-delay"
                          : c.pch_lag_s >= 0.0        ? "--pch-lag"
                                                      : nullptr;
    if (nn_only) throw std::invalid_argument(std::string(nn_only) + ": needs --controller nn or inversion, not '" +
                                             c.law + "'");
  }
  if (c.law != "open-loop") {
    const ControllerConfig defaults;
    const char* open_loop_only = !c.wind_from.empty()                         ? "--wind-from"
                                 : c.terrain != defaults.terrain               ? "--terrain"
                                 : c.terrain_backend != defaults.terrain_backend ? "--terrain-backend"
                                                                                 : nullptr;
    if (open_loop_only)
      throw std::invalid_argument(std::string(open_loop_only) +
                                  ": the open-loop law trims the plant over it; the '" + c.law +
                                  "' law does not read it");
  }
  for (const auto& spec : c.inputs) {
    InputSignal sig;
    const std::string why = parse_input_signal(spec, sig);
    if (!why.empty()) throw std::invalid_argument("--input: " + why);
    s.signals.push_back(sig);
  }
  s.waypoints.acceptance_radius_m = c.waypoint_radius_m;
  s.waypoints.hold_s = c.waypoint_hold_s;
  if (c.heading_tolerance_rad > 0.0) s.waypoints.heading_tolerance_rad = c.heading_tolerance_rad;
  if (!c.waypoints.empty()) {
    s.waypoints.count = parse_waypoints(c.waypoints, s.waypoints);
    const std::string why = check_waypoint_config(s.waypoints);
    if (!why.empty()) throw std::invalid_argument("--waypoints: " + why);
  }
  const VehicleConfig vehicle = config_io::load_vehicle({c.params, c.wind_from, c.overrides, c.dt_s});
  const Model model = build_model(vehicle.airframe, vehicle.sections.model);
  const Environment env = default_environment(model);
  TrimTarget target;
  target.altitude_m = c.altitude_m;
  const TrimResult trim = helisim::trim(model, env, target);
  if (!trim.converged) throw InputError("no hover trim: " + trim.message);
  // Open loop: the controls that hold the plant's hover (steady wind, ground effect), the dynamics' own trim.
  s.open_loop_controls = trim.controls;
  if (c.law == "open-loop") {
    std::unique_ptr<ht::Terrain> ground;
    try {
      ground = ht::load_terrain(c.terrain, ht::parse_backend(c.terrain_backend));
    } catch (const ht::TerrainInputError& e) {
      throw InputError(std::string("--terrain: ") + e.what());
    }
    const plant::PlantTrim hover = plant::trim(plant::build_plant(vehicle, c.dt_s, ground.get()), target);
    if (!hover.trim.converged) throw InputError("no hover trim of the plant: " + hover.trim.message);
    s.open_loop_controls = hover.trim.controls;
  }
  HoverControllerConfig hover_config;
  hover_config.dt_s = c.dt_s;
  std::string error;
  s.design = design_hover_controller(model, env, trim, hover_config, &error);
  if (!s.design) throw std::runtime_error("hover controller design failed: " + error);
  s.hover = initial_hover_controller_state(*s.design);
  s.nn_law = c.law == "nn" || c.law == "inversion";
  if (s.waypoints.count > 0 && !s.nn_law) throw std::invalid_argument("--waypoints: need --controller nn or inversion");
  // Linearized only for the NN laws: the hover law's start-up is unchanged.
  const LinearModel hover_linear = s.nn_law ? linearize(model, env, trim.state, trim.controls) : LinearModel{};
  if (s.nn_law) s.nn_config = make_nn_controller_config(trim, hover_linear);
  if (s.nn_law && c.inversion_error == "fig8.3") s.nn_config.model = inversion_model_from_linear(hover_linear, true, 5.0);
  // The hedge's model of the loop (PCH, Johnson & Calise 2000) from the same parameter file the dynamics and the
  // sensors fly: servo delay and lag of the cyclic channel, and the gyro's latency and Bessel group delay, since
  // the rate the controller sees lags the rate the actuators produced by that much.
  const PchLoopModel loop = pch_loop_model(vehicle.sections.actuators, vehicle.sections.sensors);
  s.nn_config.output_filter_s = c.output_filter_s >= 0.0 ? c.output_filter_s : loop.output_filter_s;
  s.nn_config.actuator_delay_s = c.pch_delay_s >= 0.0 ? c.pch_delay_s : loop.delay_s;
  s.nn_config.actuator_time_constant_s = c.pch_lag_s >= 0.0 ? c.pch_lag_s : loop.time_constant_s;
  // Waypoint flight with roll adaptation rings: over DDS (GPS 10 Hz, 50 ms latency) the position loop and the NN's
  // roll output settle into a 12 s lateral limit cycle of +-0.3 rad (docs/nn_control.md); roll adapts only in the
  // rate mode.
  if (s.waypoints.count > 0) s.nn_config.axis_learning_rate[0] = 0.0;
  s.nn_state = initial_nn_controller_state(s.nn_config);
  nn_set_enabled(s.nn_state, c.law == "nn");
  s.nn_setpoint.position_ned_m = Eigen::Vector3d(0.0, 0.0, -c.altitude_m);
  s.waypoint_state = initial_waypoint_state(s.waypoints);
  s.setpoint = HoverSetpoint{0.0, 0.0, -c.altitude_m, 0.0};
}

ControllerCore::~ControllerCore() = default;

helisim_msg_ActuatorCommand ControllerCore::step(const helisim_msg_SensorSample& sample, unsigned long long run_id) {
  State& s = *s_;
  s.setpoint.down_m = std::isnan(s.held_down_m) ? -s.height_setpoint_m(sample.stamp.sim_time_s) : s.held_down_m;
  ControlVector u;
  if (s.nn_law) {
    const HoverMeasurement hm = measurement(sample);
    NnMeasurement m;
    m.velocity_body_m_s = Eigen::Vector3d(hm.u, hm.v, hm.w);
    m.rate_rad_s = Eigen::Vector3d(hm.p, hm.q, hm.r);
    m.euler_rad = Eigen::Vector3d(hm.phi, hm.theta, hm.psi);
    m.position_ned_m = Eigen::Vector3d(hm.north, hm.east, hm.down);
    const double t_s = sample.stamp.sim_time_s;
    s.nn_setpoint.rate_rad_s[1] = s.c.pitch_doublets ? nn_experiment_pitch_command(s.doublets, t_s) : 0.0;
    if (s.pilot_weight > 0.0) {
      const double w = s.pilot_weight;
      s.nn_setpoint.rate_rad_s = (1.0 - w) * s.nn_setpoint.rate_rad_s + w * s.pilot_rate_rad_s;
      s.nn_setpoint.position_ned_m[2] -= w * s.pilot_climb_m_s * s.c.dt_s;
    }
    s.pilot_weight = 0.0;
    if (s.waypoints.count > 0)
      s.nn_setpoint = waypoint_step(s.waypoints, s.waypoint_state, m.position_ned_m, m.euler_rad[2], t_s);
    u = nn_control_update(s.nn_config, s.nn_state, m, s.nn_setpoint, s.c.dt_s);
    const double nw = s.nn_state.w.norm(), nv = s.nn_state.v.norm();
    if (!std::isfinite(nw) || !std::isfinite(nv)) ++s.non_finite_weights;
    s.max_w_norm = std::max(s.max_w_norm, nw), s.max_v_norm = std::max(s.max_v_norm, nv);
    if (t_s >= s.doublets.doublet_start_s && m.rate_rad_s.allFinite()) {
      s.track_sum2 += (s.nn_state.rate_ref_rad_s - m.rate_rad_s).cwiseAbs2();
      s.rate_sum2 += m.rate_rad_s.cwiseAbs2();
      ++s.track_count;
    }
  } else {
    u = s.c.law == "hover" ? hover_control_update(*s.design, s.hover, measurement(sample), s.setpoint)
                           : s.open_loop_controls;
  }
  for (const auto& signal : s.signals) u[signal.channel] += signal.value(sample.stamp.sim_time_s);
  helisim_msg_ActuatorCommand cmd{};
  cmd.stamp = sample.stamp;
  cmd.stamp.frame_id = helisim_msg_FRAME_NONE;
  cmd.coll_mr_rad = u[cx::coll_mr];
  cmd.b1_rad = u[cx::b1];
  cmd.a1_rad = u[cx::a1];
  cmd.coll_tr_rad = u[cx::coll_tr];
  cmd.source = helisim_msg_SOURCE_CONTROLLER;
  cmd.run_id = run_id;
  return cmd;
}

ControlVector ControllerCore::hover_trim() const { return s_->open_loop_controls; }

void ControllerCore::hold_at(const helisim_msg_SensorSample& sample) {
  State& s = *s_;
  const HoverMeasurement m = measurement(sample);
  if (!std::isfinite(m.north) || !std::isfinite(m.east) || !std::isfinite(m.down) || !std::isfinite(m.psi)) return;
  s.setpoint.north_m = m.north, s.setpoint.east_m = m.east, s.setpoint.psi_rad = m.psi;
  s.held_down_m = m.down;
  s.hover.integral.setZero();
  s.nn_setpoint.position_ned_m = Eigen::Vector3d(m.north, m.east, m.down);
  s.nn_setpoint.heading_rad = m.psi;
}

bool ControllerCore::rate_mode() const { return s_->nn_law && s_->waypoints.count == 0; }

void ControllerCore::pilot_rate_command(const Eigen::Vector3d& rate_rad_s, double climb_m_s, double weight) {
  if (!rate_mode()) throw std::logic_error("pilot_rate_command: the law flies no rate commands");
  State& s = *s_;
  if (!rate_rad_s.allFinite() || !std::isfinite(climb_m_s) || !std::isfinite(weight)) return;  // the law's own
  s.pilot_rate_rad_s = rate_rad_s, s.pilot_climb_m_s = climb_m_s, s.pilot_weight = std::clamp(weight, 0.0, 1.0);
}

void ControllerCore::summary(nlohmann::json& stats) const {
  const State& s = *s_;
  stats["rejected_measurements"] = s.hover.rejected_measurements;
  stats["saturated_steps"] = s.hover.saturated_steps;
  if (!s.nn_law) return;
  stats["controller"] = s.c.law;
  stats["inversion_error"] = s.c.inversion_error;
  stats["rejected_measurements"] = s.nn_state.rejected_measurements;
  stats["saturated_steps"] = s.nn_state.saturated_steps;
  const double n = static_cast<double>(std::max(1L, s.track_count));
  stats["tracking"] = {{"p_rms", std::sqrt(s.track_sum2[0] / n)}, {"q_rms", std::sqrt(s.track_sum2[1] / n)},
                       {"r_rms", std::sqrt(s.track_sum2[2] / n)}, {"samples", s.track_count},
                       {"note", "measured rate vs the controller's filtered command, rad/s"}};
  stats["off_axis"] = {{"p_rms", std::sqrt(s.rate_sum2[0] / n)}, {"r_rms", std::sqrt(s.rate_sum2[2] / n)}};
  stats["nn"] = {{"w_norm", s.nn_state.w.norm()}, {"v_norm", s.nn_state.v.norm()}, {"max_w_norm", s.max_w_norm},
                 {"max_v_norm", s.max_v_norm}, {"weight_clamps", s.nn_state.weight_clamps},
                 {"non_finite_weights", s.non_finite_weights},
                 {"rejected_measurements", s.nn_state.rejected_measurements},
                 {"pch_delay_s", s.nn_config.actuator_delay_s}, {"pch_lag_s", s.nn_config.actuator_time_constant_s},
                 {"output_filter_s", s.nn_config.output_filter_s}};
  if (s.waypoints.count > 0) {
    nlohmann::json list = nlohmann::json::array();
    for (int i = 0; i < s.waypoints.count; ++i)
      list.push_back({{"first_inside_s", s.waypoint_state.first_inside_s[i]},
                      {"reached_at_s", s.waypoint_state.reached_at_s[i]},
                      {"max_hold_error_m", s.waypoint_state.max_hold_error_m[i]}});
    stats["waypoints"] = {{"reached", s.waypoint_state.active}, {"count", s.waypoints.count},
                          {"radius_m", s.waypoints.acceptance_radius_m}, {"hold_s", s.waypoints.hold_s},
                          {"list", list}};
  }
}

namespace {
std::unique_ptr<ht::Terrain> load_ground(const DynamicsConfig& c) {
  try {
    return ht::load_terrain(c.terrain, ht::parse_backend(c.terrain_backend));
  } catch (const ht::TerrainInputError& e) {
    throw InputError(std::string("--terrain: ") + e.what());
  }
}
}  // namespace

DynamicsCore::DynamicsCore(const DynamicsConfig& c)
    : dt_s_(c.dt_s),
      terrain_(load_ground(c)),
      plant_(plant::build_plant(config_io::load_vehicle({c.params, c.wind_from, c.overrides, c.dt_s}), c.dt_s,
                                terrain_.get())) {
  // The hover trim at the start, in the plant's steady air and in ground effect over the terrain.
  TrimTarget target;
  target.altitude_m = c.altitude_m;
  const plant::PlantTrim trimmed = plant::trim(plant_, target);
  if (!trimmed.trim.converged) throw InputError("no hover trim: " + trimmed.trim.message);
  safe_ = trimmed.trim.controls;
  plant::reset(plant_, state_, trimmed.trim.state, trimmed.trim.controls, c.seed);
}

helisim_msg_VehicleTruth DynamicsCore::truth(unsigned long long k, unsigned long long command_frame,
                                             unsigned long long run_id) {
  plant::prepare(plant_, state_);
  plant::truth(plant_, state_, truth_);
  return runtime::truth_message(truth_, k, dt_s_, command_frame, run_id);
}

helisim_msg_EnvironmentSample DynamicsCore::environment(unsigned long long k, unsigned long long run_id) const {
  return runtime::environment_message(state_.env, k, dt_s_, run_id);
}

bool DynamicsCore::advance(const ControlVector& applied) {
  plant::advance(plant_, state_, applied);
  return !state_.diverged;
}

realtime::Refusal command_refusal(const helisim_msg_ActuatorCommand& c, double dt_s) {
  ControlVector u;
  u << c.coll_mr_rad, c.b1_rad, c.a1_rad, c.coll_tr_rad;
  if (!check_controls(u).empty()) return u.allFinite() ? realtime::Refusal::out_of_range : realtime::Refusal::not_finite;
  if (c.stamp.frame_id != helisim_msg_FRAME_NONE || !realtime::stamp_time_matches(c.stamp.frame, c.stamp.sim_time_s, dt_s))
    return realtime::Refusal::bad_stamp;
  return realtime::Refusal::none;
}

}  // namespace helisim::cores
