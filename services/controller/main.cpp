// helisim-controller: answers every sensor sample with an actuator command: the LQR hover / position-hold
// controller of libs/hover_control (built on the linearized model), the NN-augmented inversion (libs/nn_control), or
// open loop (the plant's own hover trim, libs/plant, as the dynamics trims it), plus scripted inputs (step,
// doublet, sine, chirp) on top. Sensor data only, never the truth.
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "helisim/hover_control/hover_controller.hpp"
#include "helisim/nn_control/nn_experiment.hpp"
#include "helisim/nn_control/pch_loop_model.hpp"
#include "helisim/nn_control/waypoints.hpp"
#include "helisim/config_io/config_io.hpp"
#include "helisim/flight_model/kinematics.hpp"
#include "helisim/plant/plant.hpp"
#include "helisim/terrain_io/terrain_io.hpp"
#include "service.hpp"

namespace {


/// The controller's measurement from a sensor sample: body velocity from the GPS velocity rotated by the AHRS
/// attitude, rates from the gyros, position from the GPS.
helisim::HoverMeasurement measurement(const helisim_msg_SensorSample& s) {
  const double phi = s.euler_rad[0], theta = s.euler_rad[1], psi = s.euler_rad[2];
  const Eigen::Matrix3d c_bn = helisim::body_from_ned(Eigen::Vector3d(phi, theta, psi));
  const Eigen::Vector3d v_body =
      c_bn * Eigen::Vector3d(s.gps_velocity_ned_m_s[0], s.gps_velocity_ned_m_s[1], s.gps_velocity_ned_m_s[2]);
  helisim::HoverMeasurement m;
  m.u = v_body.x(), m.v = v_body.y(), m.w = v_body.z();
  m.p = s.gyro_rad_s[0], m.q = s.gyro_rad_s[1], m.r = s.gyro_rad_s[2];
  m.phi = phi, m.theta = theta, m.psi = psi;
  m.north = s.gps_position_ned_m[0], m.east = s.gps_position_ned_m[1], m.down = s.gps_position_ned_m[2];
  return m;
}

/// "north,east,altitude,heading;..." [m, m, m above ground, rad] into config.waypoints; returns the count. Throws
/// std::invalid_argument naming the waypoint and why.
int parse_waypoints(const std::string& text, helisim::WaypointConfig& config) {
  std::stringstream list(text);
  std::string item;
  int n = 0;
  while (std::getline(list, item, ';')) {
    if (n >= helisim::kMaxWaypoints) throw std::invalid_argument("--waypoints: more than 32");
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

}  // namespace

int main(int argc, char** argv) {
  using namespace helisim::runtime;
  CLI::App app{"helisim-controller: hover and position hold on sensor data, with scripted inputs"};
  ServiceOptions o;
  add_service_options(app, o);
  std::string params = "r50", law = "hover";
  std::vector<std::string> overrides, inputs;
  double altitude_m = 10.0, dt_s = 0.01;
  app.add_option("--params", params, "parameter file or preset (the controller's model)");
  app.add_option("--set", overrides, "NAME=VALUE overrides of the controller's model");
  app.add_option("--altitude", altitude_m, "hover height to hold [m]")->check(CLI::Range(0.0, 5000.0));
  app.add_option("--dt", dt_s, "frame period [s]")->check(CLI::Range(1e-4, 0.1));
  app.add_option("--law", law, "hover (LQR position hold) or open-loop (the plant's hover trim)")
      ->check(CLI::IsMember({"hover", "open-loop"}));
  // Open loop flies the plant's trim: the controller trims the plant the dynamics flies (terrain, scenario wind).
  std::string terrain_spec = "builtin:flat", terrain_backend = "embree", wind_from;
  app.add_option("--terrain", terrain_spec, "open-loop: the terrain the plant is trimmed over");
  app.add_option("--terrain-backend", terrain_backend, "open-loop: embree or octomap")
      ->check(CLI::IsMember({"embree", "octomap"}));
  app.add_option("--wind-from", wind_from, "open-loop: a scenario file whose [wind] table replaces the parameter file's")
      ->check(CLI::ExistingFile);
  double descend_to_m = -1.0, descent_rate_m_s = 0.5, descent_start_s = 2.0;
  app.add_option("--descend-to", descend_to_m, "after --descent-start, descend at --descent-rate to this height [m]")
      ->check(CLI::Range(0.0, 5000.0));
  app.add_option("--descent-rate", descent_rate_m_s, "descent rate [m/s]")->check(CLI::Range(0.01, 10.0));
  app.add_option("--descent-start", descent_start_s, "descent start [s]")->check(CLI::Range(0.0, 1e6));
  // The NN-augmented model inversion of libs/nn_control (thesis Ch. 8); "inversion" is the same with the NN off.
  std::string controller, inversion_error = "none";
  bool pitch_doublets = false;
  app.add_option("--controller", controller,
                 "hover (LQR), nn (inversion + NN, Ch. 8), inversion (NN off) or open-loop (the plant's trim); "
                 "overrides --law")
      ->check(CLI::IsMember({"hover", "nn", "inversion", "open-loop"}));
  app.add_option("--inversion-error", inversion_error, "none, or fig8.3 (diagonal only, x5) for nn/inversion")
      ->check(CLI::IsMember({"none", "fig8.3"}));
  double output_filter_s = -1.0, pch_delay_s = -1.0, pch_lag_s = -1.0;
  app.add_option("--output-filter", output_filter_s,
                 "nn/inversion: roll-off of the moment commands [s]; default 0.05 with ideal actuators, 0 with servos")
      ->check(CLI::Range(-1.0, 1.0));
  app.add_option("--pch-delay", pch_delay_s,
                 "nn/inversion: pure delay of the hedge's actuator model [s]; default the [actuators] servo delay "
                 "plus the gyro's latency and filter group delay")
      ->check(CLI::Range(-1.0, 0.3));
  app.add_option("--pch-lag", pch_lag_s, "nn/inversion: lag of the hedge's actuator model [s]; default the servo's")
      ->check(CLI::Range(-1.0, 1.0));
  app.add_flag("--pitch-doublets", pitch_doublets, "nn/inversion: the Figure 8.3 pitch-rate doublets as the command");
  std::string waypoints_text;
  helisim::WaypointConfig waypoints;
  app.add_option("--waypoints", waypoints_text,
                 "nn/inversion: fly through 'north,east,altitude,heading;...' [m, m, m, rad] (position mode)");
  app.add_option("--waypoint-radius", waypoints.acceptance_radius_m, "acceptance radius [m]")->check(CLI::Range(1e-3, 100.0));
  app.add_option("--waypoint-hold", waypoints.hold_s, "time to stay inside it [s]")->check(CLI::Range(0.0, 600.0));
  app.add_option("--heading-tolerance", waypoints.heading_tolerance_rad, "heading tolerance of a waypoint [rad]")
      ->check(CLI::Range(1e-3, 3.2));
  app.add_option("--input", inputs, "scripted input on top: step|doublet:CH:AMP:START:WIDTH, sine:..., chirp:...");
  return service_main("helisim-controller", app, argc, argv, [&]() -> int {
    std::vector<helisim::InputSignal> signals;
    for (const auto& spec : inputs) {
      helisim::InputSignal s;
      const std::string why = helisim::parse_input_signal(spec, s);
      if (!why.empty()) throw std::invalid_argument("--input: " + why);
      signals.push_back(s);
    }
    if (!waypoints_text.empty()) {
      waypoints.count = parse_waypoints(waypoints_text, waypoints);
      const std::string why = helisim::check_waypoint_config(waypoints);
      if (!why.empty()) throw std::invalid_argument("--waypoints: " + why);
    }
    if (!controller.empty()) law = controller;
    const helisim::VehicleConfig vehicle = helisim::config_io::load_vehicle({params, wind_from, overrides, dt_s});
    const helisim::Model model = helisim::build_model(vehicle.airframe, vehicle.sections.model);
    const helisim::Environment env = helisim::default_environment(model);
    helisim::TrimTarget target;
    target.altitude_m = altitude_m;
    const helisim::TrimResult trim = helisim::trim(model, env, target);
    if (!trim.converged) throw helisim::InputError("no hover trim: " + trim.message);
    // Open loop: the controls that hold the plant's hover (steady wind, ground effect), the dynamics' own trim.
    helisim::ControlVector open_loop_controls = trim.controls;
    if (law == "open-loop") {
      std::unique_ptr<helisim::terrain::Terrain> ground;
      try {
        ground = helisim::terrain::load_terrain(terrain_spec, helisim::terrain::parse_backend(terrain_backend));
      } catch (const helisim::terrain::TerrainInputError& e) {
        throw helisim::InputError(std::string("--terrain: ") + e.what());
      }
      const helisim::plant::PlantTrim hover =
          helisim::plant::trim(helisim::plant::build_plant(vehicle, dt_s, ground.get()), target);
      if (!hover.trim.converged) throw helisim::InputError("no hover trim of the plant: " + hover.trim.message);
      open_loop_controls = hover.trim.controls;
    }
    helisim::HoverControllerConfig config;
    config.dt_s = dt_s;
    std::string error;
    const auto design = helisim::design_hover_controller(model, env, trim, config, &error);
    if (!design) throw std::runtime_error("hover controller design failed: " + error);
    helisim::HoverControllerState state = helisim::initial_hover_controller_state(*design);
    const bool nn_law = law == "nn" || law == "inversion";
    if (waypoints.count > 0 && !nn_law) throw std::invalid_argument("--waypoints: need --controller nn or inversion");
    // Linearized only for the NN laws: the hover law's start-up is unchanged.
    const helisim::LinearModel hover_linear =
        nn_law ? helisim::linearize(model, env, trim.state, trim.controls) : helisim::LinearModel{};
    helisim::NnControllerConfig nn_config;
    if (nn_law) nn_config = helisim::make_nn_controller_config(trim, hover_linear);
    if (nn_law && inversion_error == "fig8.3") nn_config.model = helisim::inversion_model_from_linear(hover_linear, true, 5.0);
    // The hedge's model of the loop (PCH, Johnson & Calise 2000) from the same parameter file the dynamics and the
    // sensors fly: servo delay and lag of the cyclic channel, and the gyro's latency and Bessel group delay, since
    // the rate the controller sees lags the rate the actuators produced by that much.
    const helisim::PchLoopModel loop = helisim::pch_loop_model(vehicle.sections.actuators, vehicle.sections.sensors);
    nn_config.output_filter_s = output_filter_s >= 0.0 ? output_filter_s : loop.output_filter_s;
    nn_config.actuator_delay_s = pch_delay_s >= 0.0 ? pch_delay_s : loop.delay_s;
    nn_config.actuator_time_constant_s = pch_lag_s >= 0.0 ? pch_lag_s : loop.time_constant_s;
    // Waypoint flight with roll adaptation rings: over DDS (GPS 10 Hz, 50 ms latency) the position loop and the NN's
    // roll output settle into a 12 s lateral limit cycle of +-0.3 rad (docs/nn_control.md); roll adapts only in the
    // rate mode.
    if (waypoints.count > 0) nn_config.axis_learning_rate[0] = 0.0;
    helisim::NnControllerState nn_state = helisim::initial_nn_controller_state(nn_config);
    helisim::nn_set_enabled(nn_state, law == "nn");
    helisim::NnSetpoint nn_setpoint;
    nn_setpoint.position_ned_m = Eigen::Vector3d(0.0, 0.0, -altitude_m);
    helisim::WaypointState waypoint_state = helisim::initial_waypoint_state(waypoints);
    double max_w_norm = 0.0, max_v_norm = 0.0;
    long non_finite_weights = 0;
    const helisim::NnExperimentOptions doublets;  // the Figure 8.3 command schedule
    // Tracking of the controller's own filtered command by the measured rate (sensor data), from the first doublet.
    Eigen::Vector3d track_sum2 = Eigen::Vector3d::Zero(), rate_sum2 = Eigen::Vector3d::Zero();
    long track_count = 0;
    helisim::HoverSetpoint setpoint{0.0, 0.0, -altitude_m, 0.0};
    // The height to hold at time t: the start height, then a ramp at the descent rate to --descend-to.
    auto height_setpoint_m = [&](double t) {
      if (descend_to_m < 0.0 || t <= descent_start_s) return altitude_m;
      const double travelled = descent_rate_m_s * (t - descent_start_s);
      return altitude_m > descend_to_m ? std::max(descend_to_m, altitude_m - travelled)
                                       : std::min(descend_to_m, altitude_m + travelled);
    };

    const helisim::dds::Participant p(o.domain);
    const Topics t(p);
    const helisim::dds::Reader<helisim_msg_SensorSample> sensors(p, t.sensors, t.qos.stream);
    const helisim::dds::Writer<helisim_msg_ActuatorCommand> out(p, t.actuators, t.qos.stream);
    auto stats = react(o, helisim_msg_SERVICE_CONTROLLER, p, t, sensors, out,
                       [&](const helisim_msg_SensorSample& s, helisim_msg_ActuatorCommand& c) {
                         setpoint.down_m = -height_setpoint_m(s.stamp.sim_time_s);
                         helisim::ControlVector u;
                         if (nn_law) {
                           const helisim::HoverMeasurement hm = measurement(s);
                           helisim::NnMeasurement m;
                           m.velocity_body_m_s = Eigen::Vector3d(hm.u, hm.v, hm.w);
                           m.rate_rad_s = Eigen::Vector3d(hm.p, hm.q, hm.r);
                           m.euler_rad = Eigen::Vector3d(hm.phi, hm.theta, hm.psi);
                           m.position_ned_m = Eigen::Vector3d(hm.north, hm.east, hm.down);
                           const double t_s = s.stamp.sim_time_s;
                           nn_setpoint.rate_rad_s[1] =
                               pitch_doublets ? helisim::nn_experiment_pitch_command(doublets, t_s) : 0.0;
                           if (waypoints.count > 0)
                             nn_setpoint = helisim::waypoint_step(waypoints, waypoint_state, m.position_ned_m,
                                                                  m.euler_rad[2], t_s);
                           u = helisim::nn_control_update(nn_config, nn_state, m, nn_setpoint, dt_s);
                           const double nw = nn_state.w.norm(), nv = nn_state.v.norm();
                           if (!std::isfinite(nw) || !std::isfinite(nv)) ++non_finite_weights;
                           max_w_norm = std::max(max_w_norm, nw), max_v_norm = std::max(max_v_norm, nv);
                           if (t_s >= doublets.doublet_start_s && m.rate_rad_s.allFinite()) {
                             track_sum2 += (nn_state.rate_ref_rad_s - m.rate_rad_s).cwiseAbs2();
                             rate_sum2 += m.rate_rad_s.cwiseAbs2();
                             ++track_count;
                           }
                         } else {
                           u = law == "hover"
                                                        ? helisim::hover_control_update(*design, state, measurement(s),
                                                                                        setpoint)
                                                        : open_loop_controls;
                         }
                         for (const auto& signal : signals) u[signal.channel] += signal.value(s.stamp.sim_time_s);
                         c.stamp = s.stamp;
                         c.stamp.frame_id = helisim_msg_FRAME_NONE;
                         c.coll_mr_rad = u[helisim::cx::coll_mr];
                         c.b1_rad = u[helisim::cx::b1];
                         c.a1_rad = u[helisim::cx::a1];
                         c.coll_tr_rad = u[helisim::cx::coll_tr];
                         c.source = helisim_msg_SOURCE_CONTROLLER;
                         return true;
                       });
    stats["service"] = "controller";
    stats["rejected_measurements"] = state.rejected_measurements;
    stats["saturated_steps"] = state.saturated_steps;
    if (nn_law) {
      stats["controller"] = law;
      stats["inversion_error"] = inversion_error;
      stats["rejected_measurements"] = nn_state.rejected_measurements;
      stats["saturated_steps"] = nn_state.saturated_steps;
      const double n = static_cast<double>(std::max(1L, track_count));
      stats["tracking"] = {{"p_rms", std::sqrt(track_sum2[0] / n)}, {"q_rms", std::sqrt(track_sum2[1] / n)},
                           {"r_rms", std::sqrt(track_sum2[2] / n)}, {"samples", track_count},
                           {"note", "measured rate vs the controller's filtered command, rad/s"}};
      stats["off_axis"] = {{"p_rms", std::sqrt(rate_sum2[0] / n)}, {"r_rms", std::sqrt(rate_sum2[2] / n)}};
      stats["nn"] = {{"w_norm", nn_state.w.norm()}, {"v_norm", nn_state.v.norm()}, {"max_w_norm", max_w_norm},
                     {"max_v_norm", max_v_norm}, {"weight_clamps", nn_state.weight_clamps},
                     {"non_finite_weights", non_finite_weights},
                     {"rejected_measurements", nn_state.rejected_measurements},
                     {"pch_delay_s", nn_config.actuator_delay_s}, {"pch_lag_s", nn_config.actuator_time_constant_s},
                     {"output_filter_s", nn_config.output_filter_s}};
      if (waypoints.count > 0) {
        nlohmann::json list = nlohmann::json::array();
        for (int i = 0; i < waypoints.count; ++i)
          list.push_back({{"first_inside_s", waypoint_state.first_inside_s[i]},
                          {"reached_at_s", waypoint_state.reached_at_s[i]},
                          {"max_hold_error_m", waypoint_state.max_hold_error_m[i]}});
        stats["waypoints"] = {{"reached", waypoint_state.active}, {"count", waypoints.count},
                              {"radius_m", waypoints.acceptance_radius_m}, {"hold_s", waypoints.hold_s},
                              {"list", list}};
      }
    }
    write_summary(o.summary_path, stats);
    return stats["completed"].get<bool>() ? 0 : 4;
  });
}
