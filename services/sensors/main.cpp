// helisim-sensors: answers every truth sample with a sensor sample from the plant's output equation
// (libs/plant measure(): libs/sensors' noise, bias and drift, scale factor, misalignment, quantization, low-pass and
// Bessel anti-aliasing, latency, sample rates, failures). Seeded from the run seed and driven by sim time only, so
// lockstep runs are deterministic. The [sensors] table of the parameter file (and --set sensors.KEY=VALUE)
// configures it.
#include "helisim/config_io/config_io.hpp"
#include "helisim/plant/plant.hpp"
#include "plant_messages.hpp"
#include "service.hpp"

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
  app.add_option("--set", overrides, "NAME=VALUE and table.key=VALUE overrides (the vehicle's; sensors.* matter here)");
  app.add_option("--seed", seed, "seed of the run (default: from --run-id)");
  app.add_option("--dt", dt_s, "frame period [s]")->check(CLI::Range(1e-4, 0.1));
  return service_main("helisim-sensors", app, argc, argv, [&] {
    const helisim::plant::PlantModel plant =
        helisim::plant::build_plant(helisim::config_io::load_vehicle({params, "", overrides, dt_s}), dt_s);
    const std::uint64_t run_seed = seed >= 0 ? static_cast<std::uint64_t>(seed) : o.run_id;
    helisim::plant::SensorOutputState state;
    unsigned long long gps_fixes = 0;

    const helisim::dds::Participant p(o.domain);
    const Topics t(p);
    const helisim::dds::Reader<helisim_msg_VehicleTruth> truth(p, t.truth, t.qos.stream);
    const helisim::dds::Writer<helisim_msg_SensorSample> out(p, t.sensors, t.qos.stream);
    auto stats = react(o, helisim_msg_SERVICE_SENSORS, p, t, truth, out,
                       [&](const helisim_msg_VehicleTruth& s, helisim_msg_SensorSample& r) {
                         const hs::SensorReadings m = helisim::plant::measure(plant, state, sensor_input(s),
                                                                              s.stamp.sim_time_s, run_seed);
                         r = sensor_message(m, s.stamp, o.run_id);
                         if (r.gps_valid) ++gps_fixes;
                         return true;
                       });
    stats["service"] = "sensors";
    stats["seed"] = run_seed;
    stats["gps_fixes"] = gps_fixes;
    stats["nonfinite_truth"] = state.nonfinite_truth;
    const auto& suite = state.suite;
    stats["dropped_samples"] = {{"gyro", suite.gyro.dropped_samples},
                                {"accel", suite.accel.dropped_samples},
                                {"ahrs", suite.ahrs.dropped_samples},
                                {"mag", suite.mag.dropped_samples},
                                {"gps_position", suite.gps_position.dropped_samples},
                                {"gps_velocity", suite.gps_velocity.dropped_samples}};
    write_summary(o.summary_path, stats);
    return stats["completed"].get<bool>() ? 0 : 4;
  });
}
