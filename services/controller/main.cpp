// helisim-controller: answers every sensor sample with an actuator command (libs/cores ControllerCore): the LQR hover
// / position-hold controller of libs/hover_control (built on the linearized model), the NN-augmented inversion
// (libs/nn_control), or open loop (the plant's own hover trim, libs/plant, as the dynamics trims it), plus scripted
// inputs (step, doublet, sine, chirp) on top. Sensor data only, never the truth.
//
// With --pilot-map, the pilot's sticks (helisim/pilot, from helisim-pilot) fly while the hand-over switch says pilot:
// the command is the hover trim plus the sticks' offsets (libs/pilot_input), optionally plus the rate damping of
// [sas]; the law keeps running beneath, and a linear blend over [handover] blend_s hands over either way. A pilot
// sample that says invalid (device lost, axis frozen) or none newer than kPilotStaleFrames hands back to the law.
// With [rate] (the rate-command augmentation of thesis Ch. 8) the sticks are the NN law's rate and climb command
// instead: the blend is on that command (w omega_pilot + (1 - w) omega_law), and the law flies it.
#include <fstream>
#include <sstream>

#include "helisim/cores/cores.hpp"
#include "helisim/pilot_input/pilot_input.hpp"
#include "service.hpp"

namespace {
/// A pilot sample older than this many frames is stale: the law's hold flies (counted).
constexpr long long kPilotStaleFrames = 10;

/// The pilot's part of the controller: the newest pilot sample, the hand-over, the counters.
struct PilotLink {
  helisim::pilot::PilotMap map;
  helisim::pilot::Handover handover{0.5};
  helisim_msg_PilotCommand newest{}, ahead{};
  bool have = false, have_ahead = false;
  unsigned long long pilot_frames = 0, blend_frames = 0, fallback_frames = 0, stale_frames = 0, to_pilot = 0,
                     to_controller = 0, samples = 0;
  unsigned long long lag_frames[3] = {0, 0, 0};  // the sample used was 0, 1, >= 2 frames older than sensors(k)
  double previous_w = 0.0;
  bool previous_selected = false, previous_valid = false;
  unsigned long long device_faults = 0, freeze_faults = 0, reconnects = 0;
};
}  // namespace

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
  std::string pilot_map;
  app.add_option("--pilot-map", pilot_map,
                 "fly helisim-pilot's sticks (helisim/pilot) with this mapping's hand-over and [sas] (docs/pilot.md)")
      ->check(CLI::ExistingFile);
  return service_main("helisim-controller", app, argc, argv, [&]() -> int {
    if (!controller.empty()) c.law = controller;
    PilotLink pilot;
    const bool with_pilot = !pilot_map.empty();
    if (with_pilot) {
      std::ifstream in(pilot_map);
      std::stringstream text;
      text << in.rdbuf();
      helisim::pilot::MapError error;
      if (!helisim::pilot::parse_pilot_map(text.str(), pilot_map, pilot.map, error)) throw InputError(error.message());
      pilot.handover = helisim::pilot::Handover(pilot.map.blend_s);
    }
    helisim::cores::ControllerCore core(c);
    if (with_pilot && pilot.map.rate && !core.rate_mode())
      throw InputError(pilot_map + ": rate: the sticks command the NN law's rates: needs --controller nn or "
                       "inversion without --waypoints, not '" + c.law + "'" + (c.waypoints.empty() ? "" : " with waypoints"));
    const helisim::ControlVector trim = core.hover_trim();
    const helisim::dds::Participant p(o.domain);
    const Topics t(p);
    const helisim::dds::Reader<helisim_msg_SensorSample> sensors(p, t.sensors, t.qos.stream);
    const helisim::dds::Writer<helisim_msg_ActuatorCommand> out(p, t.actuators, t.qos.stream);
    std::unique_ptr<helisim::dds::Reader<helisim_msg_PilotCommand>> pilot_in;
    if (with_pilot) pilot_in = std::make_unique<helisim::dds::Reader<helisim_msg_PilotCommand>>(p, t.pilot, t.qos.stream);
    auto stats = react(o, helisim_msg_SERVICE_CONTROLLER, p, t, sensors, out,
                       [&](const helisim_msg_SensorSample& s, helisim_msg_ActuatorCommand& cmd) {
                         if (!with_pilot) {
                           cmd = core.step(s, o.run_id);
                           return true;
                         }
                         helisim_msg_PilotCommand ps;
                         // The newest sample read at or before frame k; one read later (a controller behind the
                         // clock) waits in `ahead` for its frame.
                         const auto use = [&](const helisim_msg_PilotCommand& x) {
                           if (!pilot.have || x.stamp.frame > pilot.newest.stamp.frame) pilot.newest = x;
                           pilot.have = true;
                         };
                         if (pilot.have_ahead && pilot.ahead.stamp.frame <= s.stamp.frame)
                           use(pilot.ahead), pilot.have_ahead = false;
                         while (pilot_in->take(&ps, 1) == 1) {
                           if (ps.run_id != o.run_id) continue;
                           ++pilot.samples;
                           if (ps.stamp.frame <= s.stamp.frame)
                             use(ps);
                           else if (!pilot.have_ahead || ps.stamp.frame > pilot.ahead.stamp.frame)
                             pilot.ahead = ps, pilot.have_ahead = true;
                         }
                         const long long lag = pilot.have ? static_cast<long long>(s.stamp.frame) -
                                                                static_cast<long long>(pilot.newest.stamp.frame)
                                                          : -1;
                         const bool fresh = pilot.have && lag <= kPilotStaleFrames;
                         const bool selected = pilot.have && pilot.newest.pilot_selected;
                         const bool valid = fresh && pilot.newest.valid;
                         if (selected && !fresh) ++pilot.stale_frames;
                         if (selected && !valid) ++pilot.fallback_frames;
                         if (pilot.have) {
                           pilot.device_faults = pilot.newest.device_faults;
                           pilot.freeze_faults = pilot.newest.freeze_faults;
                           pilot.reconnects = pilot.newest.reconnects;
                         }
                         const double w = pilot.handover.step(valid, c.dt_s);
                         if (valid && !pilot.previous_valid) ++pilot.to_pilot;
                         if (!valid && pilot.previous_valid) ++pilot.to_controller;
                         pilot.previous_valid = valid;
                         if (valid && w > 0.0) ++pilot.lag_frames[std::min<long long>(lag, 2)];
                         if (pilot.map.rate) {  // the sticks as the NN's rate command; the law flies it
                           const Eigen::Vector3d rate(pilot.newest.rate_cmd_rad_s[0], pilot.newest.rate_cmd_rad_s[1],
                                                      pilot.newest.rate_cmd_rad_s[2]);
                           core.pilot_rate_command(rate, pilot.newest.climb_cmd_m_s, pilot.have ? w : 0.0);
                           cmd = core.step(s, o.run_id);
                           if (w >= 1.0) cmd.source = helisim_msg_SOURCE_PILOT, ++pilot.pilot_frames;
                           else if (w > 0.0) ++pilot.blend_frames;
                           return true;
                         }
                         cmd = core.step(s, o.run_id);
                         if (valid) core.hold_at(s);  // handed back, the law holds where the pilot left it
                         if (w <= 0.0) return true;
                         const auto sas = helisim::pilot::sas_offsets(pilot.map, s.gyro_rad_s[0], s.gyro_rad_s[1],
                                                                      s.gyro_rad_s[2]);
                         const double offsets[4] = {pilot.newest.coll_mr_rad, pilot.newest.b1_rad,
                                                    pilot.newest.a1_rad, pilot.newest.coll_tr_rad};
                         double* channels[4] = {&cmd.coll_mr_rad, &cmd.b1_rad, &cmd.a1_rad, &cmd.coll_tr_rad};
                         for (int i = 0; i < 4; ++i) {
                           // An unmapped channel stays the law's.
                           if (!pilot.map.axes[i].mapped) continue;
                           const double flown = trim[i] + offsets[i] + sas[i];
                           *channels[i] = (1.0 - w) * *channels[i] + w * flown;
                         }
                         if (w >= 1.0) {
                           cmd.source = helisim_msg_SOURCE_PILOT;
                           ++pilot.pilot_frames;
                         } else {
                           ++pilot.blend_frames;
                         }
                         return true;
                       });
    stats["service"] = "controller";
    core.summary(stats);
    if (with_pilot)
      stats["pilot"] = {{"map", pilot_map},
                        {"hover_trim_rad", {trim[0], trim[1], trim[2], trim[3]}},
                        {"blend_s", pilot.map.blend_s},
                        {"sas", pilot.map.sas},
                        {"augmentation", pilot.map.rate ? "rate" : pilot.map.sas ? "sas" : "none"},
                        {"samples", pilot.samples},
                        {"pilot_frames", pilot.pilot_frames},
                        {"blend_frames", pilot.blend_frames},
                        {"fallback_frames", pilot.fallback_frames},
                        {"stale_frames", pilot.stale_frames},
                        {"handovers_to_pilot", pilot.to_pilot},
                        {"handovers_to_controller", pilot.to_controller},
                        {"lag_frames", {{"0", pilot.lag_frames[0]}, {"1", pilot.lag_frames[1]}, {"2+", pilot.lag_frames[2]}}},
                        {"faults", {{"device_lost", pilot.device_faults}, {"axis_frozen", pilot.freeze_faults},
                                    {"reconnects", pilot.reconnects}}}};
    write_summary(o.summary_path, stats);
    return stats["completed"].get<bool>() ? 0 : 4;
  });
}
