// helisim-sensors: answers every truth sample with a sensor sample from libs/sensors (noise, bias and drift, scale
// factor, misalignment, quantization, Bessel anti-aliasing, latency, sample rates, failures). Seeded from the run
// seed and driven by sim time only, so lockstep runs are deterministic. The [sensors] table of the parameter file
// (and --set sensors.KEY=VALUE) configures it.
#include <fstream>
#include <sstream>

#include "helisim/parameter_file/sections.hpp"
#include "helisim/sensors/sensor.hpp"
#include "service.hpp"

namespace {

// The [sensors] table of a parameter file (a preset has none: the R-50 defaults), then the sensors.* overrides.
helisim::SimulationSections load_sections(const std::string& source, const std::vector<std::string>& overrides,
                                          double dt_s) {
  helisim::SimulationSections s;
  if (!helisim::preset(source)) {
    std::ifstream in(source);
    if (!in) throw helisim::runtime::InputError(source + ": cannot be read");
    std::stringstream text;
    text << in.rdbuf();
    auto load = helisim::parse_sections(text.str(), source, dt_s);
    if (load.error) throw helisim::runtime::InputError(load.error->message());
    s = load.sections;
  }
  for (const auto& a : overrides) {
    if (a.rfind("sensors.", 0) != 0) continue;  // Appendix A names are the flight model's
    if (auto e = helisim::apply_section_override(s, a, dt_s)) throw helisim::runtime::InputError(e->message());
  }
  return s;
}

helisim::sensors::Vec3 vec(const double* v) { return {v[0], v[1], v[2]}; }

}  // namespace

int main(int argc, char** argv) {
  using namespace helisim::runtime;
  namespace hs = helisim::sensors;
  CLI::App app{"helisim-sensors: sensor samples from the vehicle truth"};
  ServiceOptions o;
  std::string params = "r50";
  std::vector<std::string> overrides;
  long long seed = -1;
  double dt_s = 0.01;
  add_service_options(app, o);
  app.add_option("--params", params, "parameter file or preset ([sensors] table)");
  app.add_option("--set", overrides, "KEY=VALUE overrides (sensors.* keys; others are ignored here)");
  app.add_option("--seed", seed, "seed of the run (default: from --run-id)");
  app.add_option("--dt", dt_s, "frame period [s]")->check(CLI::Range(1e-4, 0.1));
  return service_main("helisim-sensors", app, argc, argv, [&] {
    const helisim::SimulationSections sections = load_sections(params, overrides, dt_s);
    const hs::SensorSuiteConfig& config = sections.sensors;
    const std::uint64_t run_seed = seed >= 0 ? static_cast<std::uint64_t>(seed) : o.run_id;
    hs::SensorSuiteState state;
    bool started = false;
    double previous_t = 0.0;
    hs::Vec3 previous_rates = hs::Vec3::Zero();
    unsigned long long nonfinite_truth = 0, gps_fixes = 0;

    const helisim::dds::Participant p(o.domain);
    const Topics t(p);
    const helisim::dds::Reader<helisim_msg_VehicleTruth> truth(p, t.truth, t.qos.stream);
    const helisim::dds::Writer<helisim_msg_SensorSample> out(p, t.sensors, t.qos.stream);
    auto stats = react(o, helisim_msg_SERVICE_SENSORS, p, t, truth, out,
                       [&](const helisim_msg_VehicleTruth& s, helisim_msg_SensorSample& r) {
                         hs::VehicleTruthInput x;
                         x.position_ned_m = vec(s.position_ned_m);
                         x.velocity_ned_m_s = vec(s.velocity_ned_m_s);
                         x.euler_rad = vec(s.euler_rad);
                         x.rates_body_rad_s = vec(s.rates_body_rad_s);
                         x.specific_force_body_m_s2 = vec(s.accel_body_m_s2);
                         const double now = s.stamp.sim_time_s;
                         // Frame step from the stamps (frames may be skipped in real time); the angular
                         // acceleration for the lever arm by a backward difference of the rates.
                         const double dt = started && now > previous_t ? now - previous_t : dt_s;
                         x.angular_accel_body_rad_s2 =
                             started ? ((x.rates_body_rad_s - previous_rates) / dt).eval() : hs::Vec3::Zero().eval();
                         if (!x.rates_body_rad_s.allFinite()) ++nonfinite_truth;
                         if (!started) {
                           hs::reset(config, state, run_seed, x, now, dt);
                           started = true;
                         }
                         const hs::SensorReadings m = hs::update(config, state, x, now, dt);
                         previous_t = now;
                         if (x.rates_body_rad_s.allFinite()) previous_rates = x.rates_body_rad_s;
                         r.stamp = s.stamp;
                         r.stamp.frame_id = helisim_msg_FRAME_BODY;
                         for (int i = 0; i < 3; ++i) {
                           r.gyro_rad_s[i] = m.gyro.value[i];
                           r.accel_m_s2[i] = m.accel.value[i];
                           r.euler_rad[i] = m.ahrs.value[i];
                           r.mag_body[i] = m.mag.value[i];
                           r.gps_position_ned_m[i] = m.gps_position.value[i];
                           r.gps_velocity_ned_m_s[i] = m.gps_velocity.value[i];
                         }
                         // A GPS fix in this sample: a new, valid position arrived at this frame.
                         r.gps_valid = m.gps_position.fresh && m.gps_position.valid;
                         if (r.gps_valid) ++gps_fixes;
                         return true;
                       });
    stats["service"] = "sensors";
    stats["seed"] = run_seed;
    stats["gps_fixes"] = gps_fixes;
    stats["nonfinite_truth"] = nonfinite_truth;
    stats["dropped_samples"] = {{"gyro", state.gyro.dropped_samples},
                                {"accel", state.accel.dropped_samples},
                                {"ahrs", state.ahrs.dropped_samples},
                                {"mag", state.mag.dropped_samples},
                                {"gps_position", state.gps_position.dropped_samples},
                                {"gps_velocity", state.gps_velocity.dropped_samples}};
    write_summary(o.summary_path, stats);
    return stats["completed"].get<bool>() ? 0 : 4;
  });
}
