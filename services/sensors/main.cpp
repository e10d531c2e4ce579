// helisim-sensors: answers every truth sample with a sensor sample from the plant's output equation
// (libs/cores SensorsCore: libs/plant measure(), libs/sensors' noise, bias and drift, scale factor, misalignment,
// quantization, low-pass and Bessel anti-aliasing, latency, sample rates, failures). Seeded from the run seed and
// driven by sim time only, so lockstep runs are deterministic. The [sensors] table of the parameter file (and --set
// sensors.KEY=VALUE) configures it.
#include "helisim/cores/cores.hpp"
#include "service.hpp"

int main(int argc, char** argv) {
  using namespace helisim::runtime;
  CLI::App app{"helisim-sensors: sensor samples from the vehicle truth"};
  ServiceOptions o;
  helisim::cores::SensorsConfig c;
  long long seed = -1;
  add_service_options(app, o);
  app.add_option("--params", c.params, "parameter file or preset ([sensors] table)");
  app.add_option("--set", c.overrides, "NAME=VALUE and table.key=VALUE overrides (the vehicle's; sensors.* matter here)");
  app.add_option("--seed", seed, "seed of the run (default: from --run-id)");
  app.add_option("--dt", c.dt_s, "frame period [s]")->check(CLI::Range(1e-4, 0.1));
  return service_main("helisim-sensors", app, argc, argv, [&] {
    c.seed = seed >= 0 ? static_cast<std::uint64_t>(seed) : o.run_id;
    helisim::cores::SensorsCore core(c);
    const helisim::dds::Participant p(o.domain);
    const Topics t(p);
    const helisim::dds::Reader<helisim_msg_VehicleTruth> truth(p, t.truth, t.qos.stream);
    const helisim::dds::Writer<helisim_msg_SensorSample> out(p, t.sensors, t.qos.stream);
    auto stats = react(o, helisim_msg_SERVICE_SENSORS, p, t, truth, out,
                       [&](const helisim_msg_VehicleTruth& s, helisim_msg_SensorSample& r) {
                         r = core.step(s, o.run_id);
                         return true;
                       });
    stats["service"] = "sensors";
    core.summary(stats);
    write_summary(o.summary_path, stats);
    return stats["completed"].get<bool>() ? 0 : 4;
  });
}
