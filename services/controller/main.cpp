// helisim-controller: answers every sensor sample with an actuator command (libs/cores ControllerCore): the LQR hover
// / position-hold controller of libs/hover_control (built on the linearized model), the NN-augmented inversion
// (libs/nn_control), or open loop (the plant's own hover trim, libs/plant, as the dynamics trims it), plus scripted
// inputs (step, doublet, sine, chirp) on top. Sensor data only, never the truth.
#include "helisim/cores/cores.hpp"
#include "service.hpp"

int main(int argc, char** argv) {
  using namespace helisim::runtime;
  CLI::App app{"helisim-controller: hover and position hold on sensor data, with scripted inputs"};
  ServiceOptions o;
  add_service_options(app, o);
  helisim::cores::ControllerConfig c;
  c.heading_tolerance_rad = helisim::WaypointConfig{}.heading_tolerance_rad;
  app.add_option("--params", c.params, "parameter file or preset (the controller's model)");
  app.add_option("--set", c.overrides, "NAME=VALUE overrides of the controller's model");
  app.add_option("--altitude", c.altitude_m, "hover height to hold [m]")->check(CLI::Range(0.0, 5000.0));
  app.add_option("--dt", c.dt_s, "frame period [s]")->check(CLI::Range(1e-4, 0.1));
  app.add_option("--law", c.law, "hover (LQR position hold) or open-loop (the plant's hover trim)")
      ->check(CLI::IsMember({"hover", "open-loop"}));
  // Open loop flies the plant's trim: the controller trims the plant the dynamics flies (terrain, scenario wind).
  app.add_option("--terrain", c.terrain, "open-loop: the terrain the plant is trimmed over");
  app.add_option("--terrain-backend", c.terrain_backend, "open-loop: embree or octomap")
      ->check(CLI::IsMember({"embree", "octomap"}));
  app.add_option("--wind-from", c.wind_from, "open-loop: a scenario file whose [wind] table replaces the parameter file's")
      ->check(CLI::ExistingFile);
  app.add_option("--descend-to", c.descend_to_m, "after --descent-start, descend at --descent-rate to this height [m]")
      ->check(CLI::Range(0.0, 5000.0));
  app.add_option("--descent-rate", c.descent_rate_m_s, "descent rate [m/s]")->check(CLI::Range(0.01, 10.0));
  app.add_option("--descent-start", c.descent_start_s, "descent start [s]")->check(CLI::Range(0.0, 1e6));
  // The NN-augmented model inversion of libs/nn_control (thesis Ch. 8); "inversion" is the same with the NN off.
  std::string controller;
  app.add_option("--controller", controller,
                 "hover (LQR), nn (inversion + NN, Ch. 8), inversion (NN off) or open-loop (the plant's trim); "
                 "overrides --law")
      ->check(CLI::IsMember({"hover", "nn", "inversion", "open-loop"}));
  app.add_option("--inversion-error", c.inversion_error, "none, or fig8.3 (diagonal only, x5) for nn/inversion")
      ->check(CLI::IsMember({"none", "fig8.3"}));
  app.add_option("--output-filter", c.output_filter_s,
                 "nn/inversion: roll-off of the moment commands [s]; default 0.05 with ideal actuators, 0 with servos")
      ->check(CLI::Range(-1.0, 1.0));
  app.add_option("--pch-delay", c.pch_delay_s,
                 "nn/inversion: pure delay of the hedge's actuator model [s]; default the [actuators] servo delay "
                 "plus the gyro's latency and filter group delay")
      ->check(CLI::Range(-1.0, 0.3));
  app.add_option("--pch-lag", c.pch_lag_s, "nn/inversion: lag of the hedge's actuator model [s]; default the servo's")
      ->check(CLI::Range(-1.0, 1.0));
  app.add_flag("--pitch-doublets", c.pitch_doublets, "nn/inversion: the Figure 8.3 pitch-rate doublets as the command");
  app.add_option("--waypoints", c.waypoints,
                 "nn/inversion: fly through 'north,east,altitude,heading;...' [m, m, m, rad] (position mode)");
  app.add_option("--waypoint-radius", c.waypoint_radius_m, "acceptance radius [m]")->check(CLI::Range(1e-3, 100.0));
  app.add_option("--waypoint-hold", c.waypoint_hold_s, "time to stay inside it [s]")->check(CLI::Range(0.0, 600.0));
  app.add_option("--heading-tolerance", c.heading_tolerance_rad, "heading tolerance of a waypoint [rad]")
      ->check(CLI::Range(1e-3, 3.2));
  app.add_option("--input", c.inputs, "scripted input on top: step|doublet:CH:AMP:START:WIDTH, sine:..., chirp:...");
  return service_main("helisim-controller", app, argc, argv, [&]() -> int {
    if (!controller.empty()) c.law = controller;
    helisim::cores::ControllerCore core(c);
    const helisim::dds::Participant p(o.domain);
    const Topics t(p);
    const helisim::dds::Reader<helisim_msg_SensorSample> sensors(p, t.sensors, t.qos.stream);
    const helisim::dds::Writer<helisim_msg_ActuatorCommand> out(p, t.actuators, t.qos.stream);
    auto stats = react(o, helisim_msg_SERVICE_CONTROLLER, p, t, sensors, out,
                       [&](const helisim_msg_SensorSample& s, helisim_msg_ActuatorCommand& cmd) {
                         cmd = core.step(s, o.run_id);
                         return true;
                       });
    stats["service"] = "controller";
    core.summary(stats);
    write_summary(o.summary_path, stats);
    return stats["completed"].get<bool>() ? 0 : 4;
  });
}
