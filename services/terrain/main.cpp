// helisim-terrain: height above terrain and the R-50's 8 ultrasonic ranging channels over a terrain from libs/terrain
// (built-in, mesh, heightmap or OctoMap; Embree or OctoMap ray casting). Thin: load the terrain once, then per frame
// call ranging_step and copy the reading into the Ranging topic.
#include <sys/resource.h>

#include <Eigen/Geometry>
#include <cmath>
#include <limits>

#include "helisim/terrain/ranging.hpp"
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
  std::string spec = "builtin:flat", backend = "embree";
  double resolution_m = 0.1, rate_hz = 20.0;
  int rays = 16;
  std::uint64_t seed = 1;
  bool noiseless = false;
  app.add_option("--terrain", spec, "builtin:flat|slope|hills|steps[:key=value,...], FILE.obj|.stl|.csv|.bt|.ot");
  app.add_option("--backend", backend, "embree or octomap")->check(CLI::IsMember({"embree", "octomap"}));
  app.add_option("--resolution", resolution_m, "voxel size of a mesh converted for octomap [m]")->check(CLI::Range(0.01, 10.0));
  app.add_option("--rate", rate_hz, "ranging update rate [Hz]")->check(CLI::Range(10.0, 40.0));
  app.add_option("--rays", rays, "rays per channel cone")->check(CLI::Range(1, ht::kMaxRaysPerCone));
  app.add_option("--seed", seed, "seed of the ranging noise, dropouts and false echoes");
  app.add_flag("--noiseless", noiseless, "no noise, dropouts or false echoes");
  return service_main("helisim-terrain", app, argc, argv, [&] {
    std::unique_ptr<ht::Terrain> terrain;
    try {
      terrain = ht::load_terrain(spec, ht::parse_backend(backend), resolution_m);
    } catch (const ht::TerrainInputError& e) {
      throw InputError(std::string("--terrain: ") + e.what());
    }
    ht::RangingConfig config = ht::default_ranging_config();
    config.update_rate_hz = rate_hz;
    config.seed = seed;
    for (auto& ch : config.channels) {
      ch.rays = rays;
      if (noiseless) ch.noise_sigma_m = ch.noise_sigma_per_m = ch.dropout_probability = ch.false_echo_probability = 0.0;
    }
    const ht::RangingModel model = ht::build_ranging_model(config);
    ht::RangingState state = ht::make_ranging_state(model);
    const helisim::dds::Participant p(o.domain);
    const Topics t(p);
    const helisim::dds::Reader<helisim_msg_VehicleTruth> truth(p, t.truth, t.qos.stream);
    const helisim::dds::Writer<helisim_msg_Ranging> out(p, t.ranging, t.qos.stream);
    long invalid_height = 0, bad_truth = 0;
    const double cpu_start = cpu_time_s(), wall_start = monotonic_s();
    auto stats = react(o, helisim_msg_SERVICE_TERRAIN, p, t, truth, out,
                       [&](const helisim_msg_VehicleTruth& s, helisim_msg_Ranging& r) {
                         r.stamp = s.stamp;
                         r.stamp.frame_id = helisim_msg_FRAME_BODY;
                         const Eigen::Vector3d cg(s.position_ned_m[0], s.position_ned_m[1], s.position_ned_m[2]);
                         const Eigen::Quaterniond q(s.quaternion_wxyz[0], s.quaternion_wxyz[1], s.quaternion_wxyz[2],
                                                    s.quaternion_wxyz[3]);  // body from NED
                         if (!cg.allFinite() || !q.coeffs().allFinite() || q.norm() < 0.5) {
                           // A broken truth sample: counted, answered with invalid readings, survived.
                           ++bad_truth;
                           r.height_agl_m = std::numeric_limits<double>::quiet_NaN();
                           for (int i = 0; i < 8; ++i) {
                             r.valid[i] = false;
                             r.range_m[i] = std::numeric_limits<double>::quiet_NaN();
                           }
                           return true;
                         }
                         const Eigen::Matrix3d ned_from_body = q.normalized().conjugate().toRotationMatrix();
                         ht::ranging_step(model, *terrain, cg, ned_from_body, s.stamp.sim_time_s, state);
                         const ht::RangingReading& m = state.reading;
                         if (!m.height.valid) ++invalid_height;
                         r.height_agl_m = m.height.valid ? m.height.height_m : std::numeric_limits<double>::quiet_NaN();
                         for (int i = 0; i < 8; ++i) {
                           r.valid[i] = m.channels[i].valid;
                           r.range_m[i] = m.channels[i].valid ? m.channels[i].range_m
                                                              : std::numeric_limits<double>::quiet_NaN();
                         }
                         return true;
                       });
    const double cpu_s = cpu_time_s() - cpu_start, wall_s = monotonic_s() - wall_start;
    stats["service"] = "terrain";
    stats["terrain"] = spec;
    stats["backend"] = terrain->backend();
    stats["rays_per_channel"] = rays;
    stats["ranging_updates"] = state.reading.updates;
    stats["invalid_height_frames"] = invalid_height;
    stats["bad_truth_frames"] = bad_truth;
    stats["cpu_s"] = cpu_s;
    stats["wall_s"] = wall_s;
    stats["cpu_percent"] = wall_s > 0.0 ? 100.0 * cpu_s / wall_s : 0.0;
    write_summary(o.summary_path, stats);
    return stats["completed"].get<bool>() ? 0 : 4;
  });
}
