// helisim-dynamics: flies the plant (libs/plant: airframe, actuators, wind and ground effect over the terrain) at
// 100 Hz, applies the latest valid actuator command, publishes the truth state, and drives the frame clock.
//
// Frame k: publish truth(k) (the state at t_k) and clock(k); take actuators(k), computed from truth(k); integrate
// over [t_k, t_k+1) with it. Lockstep: wait (bounded) for frame_done(k) of every required service. Real time: frames
// start on absolute deadlines; the command for frame k is awaited until half a frame has passed, then the newest one
// no older than --stale-frames is used, else the safe command (the hover trim's controls).
#include <Eigen/Geometry>
#include <sched.h>
#include <sys/mman.h>
#include <time.h>
#include <unistd.h>

#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "helisim/config_io/config_io.hpp"
#include "helisim/plant/plant.hpp"
#include "helisim/realtime/clock.hpp"
#include "helisim/realtime/stalls.hpp"
#include "helisim/terrain_io/terrain_io.hpp"
#include "plant_messages.hpp"
#include "service.hpp"

namespace {

using helisim::ControlVector;
using helisim::StateVector;
namespace sx = helisim::sx;

struct DynamicsOptions {
  std::string params = "r50";
  std::vector<std::string> overrides;
  double duration_s = 60.0;
  double dt_s = 0.01;
  double altitude_m = 10.0;
  int stale_frames = 3;
  double frame_timeout_s = 2.0;
  std::vector<std::string> required = {"sensors", "terrain", "controller", "recorder"};
  double startup_timeout_s = 20.0;
  std::string terrain = "builtin:flat";    ///< the ground under the rotor, for ground effect (docs/terrain.md)
  std::string terrain_backend = "embree";
  std::string wind_from;  ///< a scenario file whose [wind] table replaces the parameter file's
  long long seed = -1;  ///< turbulence seed; -1: from the run id
  int spin_us = 1000;   ///< real time: busy-wait this long before each frame's deadline (0: sleep to it)
  /// Lockstep: the recorder only observes, so a frame may advance while it is up to this many frames behind (it
  /// catches up in batches on the CPU the others leave idle; the last frame waits for it). Within the writers'
  /// history (topics.hpp: 1024 samples, 64 over shared memory), so it never loses a sample.
  int observer_lag_frames = 32;
};

helisim_msg_ServiceId service_id(const std::string& name) {
  static const std::map<std::string, helisim_msg_ServiceId> ids = {{"sensors", helisim_msg_SERVICE_SENSORS},
                                                                   {"terrain", helisim_msg_SERVICE_TERRAIN},
                                                                   {"controller", helisim_msg_SERVICE_CONTROLLER},
                                                                   {"recorder", helisim_msg_SERVICE_RECORDER}};
  const auto it = ids.find(name);
  if (it == ids.end()) throw std::invalid_argument("unknown service '" + name + "' in --required");
  return it->second;
}

std::string service_name(int id) {
  switch (id) {
    case helisim_msg_SERVICE_SENSORS: return "sensors";
    case helisim_msg_SERVICE_TERRAIN: return "terrain";
    case helisim_msg_SERVICE_CONTROLLER: return "controller";
    case helisim_msg_SERVICE_RECORDER: return "recorder";
    default: return "dynamics";
  }
}


bool valid_command(const helisim_msg_ActuatorCommand& c) {
  ControlVector u;
  u << c.coll_mr_rad, c.b1_rad, c.a1_rad, c.coll_tr_rad;
  return helisim::check_controls(u).empty();
}

using helisim::realtime::add_ns;
using helisim::realtime::seconds_between;
using helisim::realtime::sleep_until;
using helisim::realtime::to_seconds;

}  // namespace

int main(int argc, char** argv) {
  using namespace helisim::runtime;
  CLI::App app{"helisim-dynamics: the flight model at 100 Hz, the truth state and the frame clock"};
  ServiceOptions o;
  o.realtime_priority = 50;  // above every other service: the frame's producer runs first
  DynamicsOptions d;
  add_service_options(app, o);
  app.add_option("--params", d.params, "parameter file or preset");
  app.add_option("--set", d.overrides, "NAME=VALUE overrides");
  app.add_option("--duration", d.duration_s, "simulated time [s]")->check(CLI::Range(0.0, 1e6));
  app.add_option("--dt", d.dt_s, "frame period [s]")->check(CLI::Range(1e-4, 0.1));
  app.add_option("--altitude", d.altitude_m, "initial hover height of the CG [m]")->check(CLI::Range(0.0, 5000.0));
  app.add_option("--stale-frames", d.stale_frames, "a command older than this many frames is stale")
      ->check(CLI::Range(1, 1000));
  app.add_option("--frame-timeout", d.frame_timeout_s, "lockstep: longest wait for a frame's services [s]")
      ->check(CLI::Range(0.01, 60.0));
  app.add_option("--required", d.required, "services a lockstep frame waits for");
  app.add_option("--terrain", d.terrain, "terrain under the rotor for ground effect (builtin:flat, FILE)");
  app.add_option("--terrain-backend", d.terrain_backend, "embree or octomap")
      ->check(CLI::IsMember({"embree", "octomap"}));
  app.add_option("--wind-from", d.wind_from, "a scenario file whose [wind] table replaces the parameter file's")
      ->check(CLI::ExistingFile);
  app.add_option("--seed", d.seed, "seed of the turbulence (default: from --run-id)");
  app.add_option("--observer-lag-frames", d.observer_lag_frames,
                 "lockstep: frames the recorder may finish behind the others (0: every frame waits for it)")
      ->check(CLI::Range(0, 60));
  app.add_option("--spin-us", d.spin_us, "real time: busy-wait this many us before each frame deadline")
      ->check(CLI::Range(0, 5000));
  app.add_option("--startup-timeout", d.startup_timeout_s, "longest wait for the services to appear [s]")
      ->check(CLI::Range(0.1, 600.0));
  return service_main("helisim-dynamics", app, argc, argv, [&]() -> int {
    const bool lockstep = o.mode == "lockstep";
    std::set<int> required;
    for (const auto& name : d.required) required.insert(service_id(name));

    const helisim::VehicleConfig vehicle =
        helisim::config_io::load_vehicle({d.params, d.wind_from, d.overrides, d.dt_s});
    std::unique_ptr<helisim::terrain::Terrain> terrain;
    try {
      terrain = helisim::terrain::load_terrain(d.terrain, helisim::terrain::parse_backend(d.terrain_backend));
    } catch (const helisim::terrain::TerrainInputError& e) {
      throw helisim::InputError(std::string("--terrain: ") + e.what());
    }
    const helisim::plant::PlantModel plant = helisim::plant::build_plant(vehicle, d.dt_s, terrain.get());
    // The hover trim at the start, in the plant's steady air and in ground effect over the terrain.
    helisim::TrimTarget target;
    target.altitude_m = d.altitude_m;
    const helisim::plant::PlantTrim trimmed = helisim::plant::trim(plant, target);
    if (!trimmed.trim.converged) throw helisim::InputError("no hover trim: " + trimmed.trim.message);
    const ControlVector safe_command = trimmed.trim.controls;  // the documented fallback: the hover trim's controls
    helisim::plant::PlantState vehicle_state;
    helisim::plant::reset(plant, vehicle_state, trimmed.trim.state, trimmed.trim.controls,
                          d.seed >= 0 ? static_cast<std::uint64_t>(d.seed) : o.run_id);
    helisim::plant::PlantTruth plant_truth;

    const std::string& rt_warning = o.realtime_warning;

    const helisim::dds::Participant p(o.domain);
    const Topics t(p);
    const helisim::dds::Writer<helisim_msg_VehicleTruth> truth_out(p, t.truth, t.qos.stream);
    const helisim::dds::Writer<helisim_msg_FrameClock> clock_out(p, t.frame_clock, t.qos.latest);
    const helisim::dds::Writer<helisim_msg_EnvironmentSample> environment_out(p, t.environment, t.qos.stream);
    const helisim::dds::Reader<helisim_msg_ActuatorCommand> commands(p, t.actuators, t.qos.stream);
    const helisim::dds::Reader<helisim_msg_FrameDone> done_in(p, t.frame_done, t.qos.done);
    helisim::dds::WaitSet waitset(p);
    waitset.attach(commands);
    waitset.attach(done_in);

    // Start-up barrier (bounded): every required service has matched the truth and frame_done topics.
    const double startup_deadline = monotonic_s() + d.startup_timeout_s;
    const int truth_readers = int(required.count(helisim_msg_SERVICE_SENSORS) + required.count(helisim_msg_SERVICE_TERRAIN) +
                                  required.count(helisim_msg_SERVICE_RECORDER));
    while (truth_out.matched_readers() < truth_readers || done_in.matched_writers() < int(required.size()) ||
           (required.count(helisim_msg_SERVICE_CONTROLLER) && commands.matched_writers() < 1)) {
      if (monotonic_s() > startup_deadline) {
        throw std::runtime_error("start-up: the required services did not appear within " +
                                 std::to_string(d.startup_timeout_s) + " s (truth readers " +
                                 std::to_string(truth_out.matched_readers()) + ", frame_done writers " +
                                 std::to_string(done_in.matched_writers()) + ")");
      }
      usleep(10000);
    }

    const long long frames = std::llround(d.duration_s / d.dt_s);
    ControlVector applied = safe_command;
    unsigned long long applied_frame = 0, rejected = 0, stale = 0, late = 0, deadline_misses = 0;
    Percentiles jitter_us(std::size_t(frames) + 1), latency_us(std::size_t(frames) + 1);
    std::string failure;
    helisim_msg_ActuatorCommand newest{};
    bool have_command = false;
    std::map<int, unsigned long long> done_frame;  // service -> newest frame it finished
    for (int s : required) done_frame[s] = 0;
    std::map<int, bool> done_any;

    HealthReporter health(p, t, helisim_msg_SERVICE_DYNAMICS, o.run_id);
    double frame_jitter_us = 0.0;
    bool frame_missed = false;
    // Frames that started more than a period late, for `helisim run` to set beside the stall probe's log
    // (libs/realtime/stalls.hpp). Preallocated: logging in the loop does not allocate.
    std::vector<helisim::realtime::DeadlineMiss> miss_log;
    miss_log.reserve(4096);
    double frame_started_s = -1.0, previous_work_s = 0.0;
    timespec start{};
    clock_gettime(CLOCK_MONOTONIC, &start);
    const double wall_start = monotonic_s();
    long long k = 0, last_published = 0;
    // Frames service s may finish behind frame k: the recorder up to --observer-lag-frames, except at the end.
    auto lag_allowed = [&](int s) -> unsigned long long {
      return s == helisim_msg_SERVICE_RECORDER && k < frames ? static_cast<unsigned long long>(d.observer_lag_frames)
                                                            : 0ULL;
    };
    unsigned long long resent = 0;
    constexpr double kResendAfter_s = 0.5;
    for (; k <= frames; ++k) {
      if (stop_requested().load()) {
        failure = "frame " + std::to_string(k) + ": stopped (SIGINT or SIGTERM)";
        break;
      }
      if (!lockstep) {
        if (frame_started_s >= 0.0) previous_work_s = monotonic_s() - frame_started_s;
        const timespec deadline = add_ns(start, std::llround(k * d.dt_s * 1e9));
        // Sleep to --spin-us before the deadline, then spin: a vCPU that halts is slow to wake (and the host may
        // run something else on it), a spinning one starts the frame on time.
        if (d.spin_us > 0) {
          sleep_until(add_ns(deadline, -1000LL * d.spin_us));
          timespec now{};
          do clock_gettime(CLOCK_MONOTONIC, &now);
          while (seconds_between(now, deadline) > 0.0);
        } else {
          sleep_until(deadline);
        }
        timespec now{};
        clock_gettime(CLOCK_MONOTONIC, &now);
        const double late_s = seconds_between(deadline, now);
        frame_jitter_us = std::abs(late_s) * 1e6;
        frame_missed = late_s > d.dt_s;
        jitter_us.add(frame_jitter_us);
        frame_started_s = monotonic_s();
        if (frame_missed) {
          ++deadline_misses;
          if (miss_log.size() < miss_log.capacity())
            miss_log.push_back({static_cast<unsigned long long>(k), to_seconds(deadline),
                                to_seconds(now), sched_getcpu(), previous_work_s});
        }
      }
      const double published_at = monotonic_s();
      // The air and the ground effect over [t_k, t_k+1), from the state at t_k; then the truth at t_k.
      helisim::plant::prepare(plant, vehicle_state);
      helisim::plant::truth(plant, vehicle_state, plant_truth);
      helisim_msg_VehicleTruth truth = truth_message(plant_truth, k, d.dt_s, applied_frame, o.run_id);
      truth.rejected_commands = rejected;
      truth.stale_frames = stale;
      truth_out.write(truth);
      last_published = k;
      helisim_msg_FrameClock c{};
      c.stamp = stamp(k, d.dt_s, helisim_msg_FRAME_NONE);
      c.mode = lockstep ? helisim_msg_MODE_LOCKSTEP : helisim_msg_MODE_REALTIME;
      c.dt_s = d.dt_s;
      c.run_id = o.run_id;
      c.stopping = k == frames;
      clock_out.write(c);

      // Collect this frame's command and completions.
      // Frame 0 also waits out the services' first connections (a shared-memory subscriber that is still being
      // connected, a controller designing its law): it has the startup bound, every later frame --frame-timeout.
      const double frame_timeout_s = k == 0 ? std::max(d.frame_timeout_s, d.startup_timeout_s) : d.frame_timeout_s;
      const double wait_until = monotonic_s() + (lockstep ? frame_timeout_s : 0.5 * d.dt_s);
      double resend_at = monotonic_s() + kResendAfter_s;
      bool command_now = false;
      for (;;) {
        // Lockstep: a frame that is slow to finish gets its truth and clock again (the services answer a frame
        // once). This covers a sample lost while a subscriber's shared-memory connection was still being made.
        if (lockstep && monotonic_s() > resend_at) {
          truth_out.write(truth);
          clock_out.write(c);
          ++resent;
          resend_at = monotonic_s() + kResendAfter_s;
        }
        helisim_msg_ActuatorCommand cmd;
        while (commands.take(&cmd, 1) == 1) {
          if (cmd.run_id != o.run_id) continue;
          if (!valid_command(cmd)) {
            ++rejected;
            continue;
          }
          if (!have_command || cmd.stamp.frame >= newest.stamp.frame) newest = cmd, have_command = true;
          if (cmd.stamp.frame == static_cast<unsigned long long>(k)) {
            command_now = true;
            latency_us.add((monotonic_s() - published_at) * 1e6);
          }
        }
        helisim_msg_FrameDone fd;
        while (done_in.take(&fd, 1) == 1) {
          if (fd.run_id != o.run_id || !required.count(fd.service)) continue;
          done_frame[fd.service] = std::max<unsigned long long>(done_frame[fd.service], fd.stamp.frame);
          done_any[fd.service] = true;
        }
        bool all_done = true;
        for (int s : required)
          all_done = all_done && done_any[s] && done_frame[s] + lag_allowed(s) >= static_cast<unsigned long long>(k);
        const bool controller_ok = !required.count(helisim_msg_SERVICE_CONTROLLER) || command_now;
        if (lockstep ? (all_done && controller_ok) : command_now) break;
        const double remaining = wait_until - monotonic_s();
        if (remaining <= 0.0) break;
        waitset.wait(std::chrono::nanoseconds(std::llround(std::min(remaining, 0.05) * 1e9)));
      }
      if (lockstep) {
        std::string missing;
        for (int s : required)
          if (!done_any[s] || done_frame[s] + lag_allowed(s) < static_cast<unsigned long long>(k))
            missing += " " + service_name(s);
        if (required.count(helisim_msg_SERVICE_CONTROLLER) && !command_now) missing += " (no command)";
        if (!missing.empty()) {
          failure = "frame " + std::to_string(k) + ": not finished within " + std::to_string(frame_timeout_s) +
                    " s by:" + missing;
          break;
        }
      } else if (!command_now) {
        ++late;
      }
      health.frame(c.stamp, frame_jitter_us, (monotonic_s() - published_at) * 1e6, frame_missed, rejected + stale);
      if (k == frames) break;
      // The command to apply over [t_k, t_k+1): the newest valid one, unless stale.
      if (have_command && static_cast<long long>(newest.stamp.frame) >= k - d.stale_frames) {
        applied << newest.coll_mr_rad, newest.b1_rad, newest.a1_rad, newest.coll_tr_rad;
        applied_frame = newest.stamp.frame;
      } else {
        applied = safe_command;
        ++stale;
      }
      environment_out.write(environment_message(vehicle_state.env, static_cast<unsigned long long>(k), d.dt_s, o.run_id));
      // The command through the servos and the yaw damper, the vehicle integrated to t_k+1 (libs/plant).
      helisim::plant::advance(plant, vehicle_state, applied);
      if (vehicle_state.diverged) {
        failure = "frame " + std::to_string(k) + ": the state is no longer finite";
        break;
      }
    }
    if (!failure.empty()) {
      // Tell every service the run is over, so that none waits for a frame that will not come.
      helisim_msg_FrameClock c{};
      c.stamp = stamp(static_cast<unsigned long long>(last_published), d.dt_s, helisim_msg_FRAME_NONE);
      c.run_id = o.run_id;
      c.stopping = true;
      clock_out.write(c);
      std::fprintf(stderr, "helisim-dynamics: %s\n", failure.c_str());
    }
    const double wall = monotonic_s() - wall_start;
    nlohmann::json misses = nlohmann::json::array();
    for (const auto& m : miss_log)
      misses.push_back({{"frame", m.frame}, {"deadline_s", m.deadline_s}, {"woke_s", m.woke_s}, {"cpu", m.cpu},
                        {"previous_work_s", m.previous_work_s}});
    nlohmann::json summary = {{"service", "dynamics"},
                              {"mode", o.mode},
                              {"frames", std::min<long long>(k, frames) + (failure.empty() ? 1 : 0)},
                              {"duration_s", d.duration_s},
                              {"wall_s", wall},
                              {"real_time_factor", wall > 0 ? d.duration_s / wall : 0.0},
                              {"deadline_misses", deadline_misses},
                              {"deadline_miss_log", misses},  // CLOCK_MONOTONIC [s]
                              {"period_s", d.dt_s},
                              {"jitter_us", jitter_us.summary()},
                              {"latency_us", latency_us.summary()},
                              {"rejected_commands", rejected},
                              {"stale_frames", stale},
                              {"late_commands", late},
                              {"resent_frames", resent},
                              {"plant_faults", {{"rejected_commands", vehicle_state.faults.rejected_commands},
                                                {"nonfinite_states", vehicle_state.faults.nonfinite_states},
                                                {"invalid_ground_effect", vehicle_state.faults.invalid_ground_effect},
                                                {"invalid_heights", vehicle_state.faults.invalid_heights}}},
                              {"completed", failure.empty()},
                              {"failure", failure},
                              {"realtime_warning", rt_warning}};
    // Let the readers take the last samples before the participant goes (bounded).
    usleep(100000);
    write_summary(o.summary_path, summary);
    return failure.empty() ? 0 : 4;
  });
}
