// helisim-terrain: height above terrain and the R-50's 8 ultrasonic ranging channels over a terrain from libs/terrain
// (built-in, mesh, heightmap or OctoMap; Embree or OctoMap ray casting). Thin: libs/cores TerrainCore loads the
// terrain once and answers each truth sample with a Ranging sample.
#include <sys/resource.h>

#include "helisim/cores/cores.hpp"
#include "helisim/terrain_io/terrain_io.hpp"
#include "service.hpp"

namespace {

double cpu_time_s() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + u.ru_stime.tv_sec + 1e-6 * (u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

}  // namespace

int main(int argc, char** argv) {
  using namespace helisim::runtime;
  namespace ht = helisim::terrain;
  CLI::App app{"helisim-terrain: height above terrain and 8-channel ultrasonic ranging"};
  ServiceOptions o;
  add_service_options(app, o);
  helisim::cores::TerrainConfig c;
  app.add_option("--terrain", c.spec, "builtin:flat|slope|hills|steps[:key=value,...], FILE.obj|.stl|.csv|.bt|.ot");
  app.add_option("--backend", c.backend, "embree or octomap")->check(CLI::IsMember({"embree", "octomap"}));
  app.add_option("--resolution", c.resolution_m, "voxel size of a mesh converted for octomap [m]")->check(CLI::Range(0.01, 10.0));
  app.add_option("--rate", c.rate_hz, "ranging update rate [Hz]")->check(CLI::Range(10.0, 40.0));
  app.add_option("--rays", c.rays, "rays per channel cone")->check(CLI::Range(1, ht::kMaxRaysPerCone));
  app.add_option("--seed", c.seed, "seed of the ranging noise, dropouts and false echoes");
  app.add_flag("--noiseless", c.noiseless, "no noise, dropouts or false echoes");
  return service_main("helisim-terrain", app, argc, argv, [&] {
    std::unique_ptr<helisim::cores::TerrainCore> core;
    try {
      core = std::make_unique<helisim::cores::TerrainCore>(c);
    } catch (const ht::TerrainInputError& e) {
      throw InputError(std::string("--terrain: ") + e.what());
    }
    const helisim::dds::Participant p(o.domain);
    const Topics t(p);
    const helisim::dds::Reader<helisim_msg_VehicleTruth> truth(p, t.truth, t.qos.stream);
    const helisim::dds::Writer<helisim_msg_Ranging> out(p, t.ranging, t.qos.stream);
    const double cpu_start = cpu_time_s(), wall_start = monotonic_s();
    auto stats = react(o, helisim_msg_SERVICE_TERRAIN, p, t, truth, out,
                       [&](const helisim_msg_VehicleTruth& s, helisim_msg_Ranging& r) {
                         r = core->step(s, o.run_id);
                         return true;
                       });
    const double cpu_s = cpu_time_s() - cpu_start, wall_s = monotonic_s() - wall_start;
    stats["service"] = "terrain";
    core->summary(stats);
    stats["cpu_s"] = cpu_s;
    stats["wall_s"] = wall_s;
    stats["cpu_percent"] = wall_s > 0.0 ? 100.0 * cpu_s / wall_s : 0.0;
    write_summary(o.summary_path, stats);
    return stats["completed"].get<bool>() ? 0 : 4;
  });
}
