// `helisim run --executor fused`: the five roles' cores (libs/cores) and the recorder's tables in one process with no
// DDS, in the lockstep frame order of docs/contract.md: truth(k), clock(k); sensors(k) and ranging(k) from truth(k);
// actuators(k) from sensors(k); the recorder's frame_done(k) every kObserverAckFrames frames and in the last; then the
// command chosen as the dynamics chooses it (libs/realtime/frame_account.hpp) flies over [t_k, t_k+1). Each core gets the configuration `helisim run` gives its
// service on the command line, so the two executors record the same rows.
#include <malloc.h>
#include <signal.h>
#include <sys/resource.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>

#include "fused.hpp"
#include "helisim/cores/cores.hpp"
#include "helisim/cores/frame_stamp.hpp"
#include "helisim/realtime/frame_account.hpp"
#include "helisim/terrain_io/terrain_io.hpp"
#include "recording.hpp"

namespace helisim::cli {

namespace {

namespace fs = std::filesystem;

/// A number as a service receives it: `helisim run` passes it through std::to_string (6 decimals), the service parses
/// it back. The fused cores take the same value, so that both executors fly the same numbers.
double as_passed(double v) { return std::stod(std::to_string(v)); }

/// Frames of rows per chunk: 10 s. The recorder service's chunk is its flush period, 1 s; here no other process
/// reads the file while it is written, and a chunk's fixed costs (zlib's state, HDF5's chunk index) are paid a
/// tenth as often.
constexpr std::size_t kChunkFrames = 1000;

std::atomic<bool>& interrupted() {
  static std::atomic<bool> flag{false};
  return flag;
}

/// CPU time of this process (user and system) [s].
double cpu_time_s() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + u.ru_stime.tv_sec + 1e-6 * (u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

double wall_time_s() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

}  // namespace

void check_fused_options(const RunOptions& o) {
  const auto refuse = [](const std::string& what) {
    throw RunInputError("--executor fused: " + what + " needs the distributed run (--executor dds)");
  };
  if (o.realtime) refuse("real time");
  if (!o.without.empty()) refuse("--without (an outside participant)");
  for (const auto& role : o.omit)
    if (role != "recorder") refuse("--omit " + role);
  if (o.shared_memory) refuse("--shm");
  if (!o.config.empty()) refuse("--config (a DDS configuration)");
  if (o.domain >= 0) refuse("--domain");
  if (o.restarts >= 0) refuse("--restart");
  if (!o.launch.empty()) refuse("[services] launch");
  if (o.stall_probe) refuse("--stall-probe");
  if (!o.flightgear.empty()) refuse("--flightgear (the viewer service)");
}

int run_fused(const RunOptions& o, unsigned long long run_id, std::ostream& out, std::ostream& err) {
  const auto entered = std::chrono::steady_clock::now();
  check_fused_options(o);
  const double dt_s = 0.01;
  const std::string seed_text = std::to_string(o.seed);
  cores::DynamicsConfig dc;
  dc.params = o.params, dc.overrides = o.overrides, dc.wind_from = o.wind_from, dc.dt_s = dt_s;
  dc.altitude_m = as_passed(o.altitude_m), dc.terrain = o.terrain, dc.terrain_backend = o.terrain_backend;
  dc.seed = std::stoull(seed_text);
  cores::SensorsConfig sc;
  sc.params = o.params, sc.overrides = o.overrides, sc.seed = std::stoull(seed_text), sc.dt_s = dt_s;
  cores::TerrainConfig tc;
  tc.spec = o.terrain, tc.backend = o.terrain_backend, tc.seed = std::stoull(seed_text);
  cores::ControllerConfig cc;
  cc.params = o.params, cc.overrides = o.overrides, cc.dt_s = dt_s;
  cc.altitude_m = as_passed(o.altitude_m), cc.inputs = o.inputs;
  cc.heading_tolerance_rad = WaypointConfig{}.heading_tolerance_rad;
  if (o.descend_to_m >= 0.0) {
    cc.descend_to_m = as_passed(o.descend_to_m), cc.descent_rate_m_s = as_passed(o.descent_rate_m_s);
    cc.descent_start_s = as_passed(o.descent_start_s);
  }
  if (!o.controller.empty()) cc.law = o.controller;
  if (o.controller == "open-loop")  // it trims the plant the dynamics flies: the same terrain and wind
    cc.terrain = o.terrain, cc.terrain_backend = o.terrain_backend, cc.wind_from = o.wind_from;
  if (!o.waypoints.empty()) {
    cc.waypoints = o.waypoints;
    cc.waypoint_radius_m = as_passed(o.waypoint_radius_m), cc.waypoint_hold_s = as_passed(o.waypoint_hold_s);
  }
  if (o.scenario == "builtin:nn-doublets") cc.inversion_error = "fig8.3", cc.pitch_doublets = true;
  const long long frames = std::llround(as_passed(o.duration_s) / dt_s);

  std::unique_ptr<cores::DynamicsCore> dynamics;
  std::unique_ptr<cores::SensorsCore> sensors;
  std::unique_ptr<cores::TerrainCore> ranging;
  std::unique_ptr<cores::ControllerCore> controller;
  try {
    dynamics = std::make_unique<cores::DynamicsCore>(dc);
    sensors = std::make_unique<cores::SensorsCore>(sc);
    ranging = std::make_unique<cores::TerrainCore>(tc);
    controller = std::make_unique<cores::ControllerCore>(cc);
  } catch (const ::helisim::terrain::TerrainInputError& e) {
    throw RunInputError(std::string("terrain: ") + e.what());
  } catch (const InputError& e) {
    throw RunInputError(e.what());
  } catch (const std::invalid_argument& e) {
    throw RunInputError(e.what());
  }

  // --omit recorder: the roles fly, nothing is written.
  const bool recording = o.omit.empty();
  std::string dataset;
  std::unique_ptr<recorder::Recording> rec;
  if (recording) {
    fs::path path = o.out.empty() ? fs::path("out") / "helisim-run.h5" : fs::path(o.out);
    if (path.has_parent_path()) fs::create_directories(path.parent_path());
    dataset = recorder::next_free_path(path.string());
    recorder::RunDescription run;
    run.scenario = o.scenario, run.params = o.params, run.wind_from = o.wind_from, run.overrides = o.overrides;
    run.run_id = run_id, run.seed = o.seed;
    try {
      recorder::TableOptions storage;
      recorder::parse_compression(o.compression, storage);
      rec = std::make_unique<recorder::Recording>(
          recorder::DatasetWriter::create(dataset, recorder::run_metadata(run)), storage, "", kChunkFrames);
    } catch (const recorder::DatasetError& bad) {
      throw RunInputError(std::string("--out: ") + bad.what());
    }
  }
  err << "helisim run: fused executor (one process, no DDS), run id " << run_id << "\n";
  // As in the recorder: zlib allocates and clears its ~300 KB of state for every chunk it compresses; keep freed
  // memory in the heap instead of faulting it back in page by page.
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 256 << 20);

  struct sigaction sa {};
  sa.sa_handler = [](int) { interrupted().store(true); };
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  const ControlVector& safe = dynamics->safe_command();
  realtime::Commands commands({safe[0], safe[1], safe[2], safe[3]});
  unsigned long long command_frame = helisim_msg_COMMAND_FRAME_SAFE;
  std::string failure;
  const auto start = std::chrono::steady_clock::now();
  const double cpu_start = cpu_time_s();
  long long k = 0;
  for (; k <= frames; ++k) {
    if (interrupted().load()) {
      failure = "frame " + std::to_string(k) + ": stopped (SIGINT or SIGTERM)";
      break;
    }
    const auto frame = static_cast<unsigned long long>(k);
    const double now_s = wall_time_s();
    helisim_msg_VehicleTruth truth = dynamics->truth(frame, command_frame, run_id);
    truth.rejected_commands = commands.counts().rejected;
    truth.stale_frames = commands.counts().safe;
    if (rec) rec->truth.write(rec->writer, truth, now_s);
    helisim_msg_FrameClock clock{};
    clock.stamp = runtime::stamp(frame, dt_s, helisim_msg_FRAME_NONE);
    clock.mode = helisim_msg_MODE_LOCKSTEP;
    clock.dt_s = dt_s;
    clock.run_id = run_id;
    clock.stopping = k == frames;
    if (rec) rec->clock.write(rec->writer, clock, now_s);
    const helisim_msg_SensorSample measured = sensors->step(truth, run_id);
    if (rec) rec->sensors.write(rec->writer, measured, now_s);
    const helisim_msg_Ranging ranged = ranging->step(truth, run_id);
    if (rec) rec->ranging.write(rec->writer, ranged, now_s);
    const helisim_msg_ActuatorCommand cmd = controller->step(measured, run_id);
    if (rec) rec->actuators.write(rec->writer, cmd, now_s);
    // The answers are their roles' frame_done; the recorder acknowledges every kObserverAckFrames-th and the last frame.
    if (rec && recorder::acknowledges(frame, frames)) {
      helisim_msg_FrameDone done{};
      done.stamp = clock.stamp;
      done.service = helisim_msg_SERVICE_RECORDER;
      done.run_id = run_id;
      rec->done.write(rec->writer, done, now_s);
    }
    commands.receive({k, {cmd.coll_mr_rad, cmd.b1_rad, cmd.a1_rad, cmd.coll_tr_rad}}, cores::command_refusal(cmd, dt_s), k);
    if (k == frames) break;
    const realtime::Commands::Choice choice = commands.choose(k, true, 3);
    ControlVector applied;
    applied << choice.command.u[0], choice.command.u[1], choice.command.u[2], choice.command.u[3];
    command_frame = choice.flown == realtime::Commands::Flown::safe ? helisim_msg_COMMAND_FRAME_SAFE
                                                                     : static_cast<unsigned long long>(choice.command.frame);
    if (rec) rec->environment.write(rec->writer, dynamics->environment(frame, run_id), now_s);
    if (!dynamics->advance(applied)) {
      failure = "frame " + std::to_string(k) + ": the state is no longer finite";
      break;
    }
  }
  if (rec) rec->writer.close();
  const double loop_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const double loop_cpu_s = cpu_time_s() - cpu_start;
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - entered).count();
  const long long flown = std::min(k, frames) + (failure.empty() ? 1 : 0);

  nlohmann::json services = nlohmann::json::object();
  nlohmann::json s = {{"service", "sensors"}, {"frames_done", flown}};
  sensors->summary(s);
  services["sensors"] = s;
  s = {{"service", "terrain"}, {"frames_done", flown}};
  ranging->summary(s);
  services["terrain"] = s;
  s = {{"service", "controller"}, {"frames_done", flown}};
  controller->summary(s);
  services["controller"] = s;
  const plant::PlantState& state = dynamics->state();
  services["dynamics"] = {{"service", "dynamics"},
                          {"frames", flown},
                          {"rejected_commands", commands.counts().rejected},
                          {"stale_frames", commands.counts().safe},
                          {"plant_faults", {{"rejected_commands", state.faults.rejected_commands},
                                            {"nonfinite_states", state.faults.nonfinite_states},
                                            {"invalid_ground_effect", state.faults.invalid_ground_effect},
                                            {"invalid_heights", state.faults.invalid_heights}}},
                          {"completed", failure.empty()},
                          {"failure", failure}};
  if (recording) services["recorder"] = {{"service", "recorder"}, {"dataset", dataset}, {"frames_done", flown}};
  nlohmann::json roles = nlohmann::json::object();
  for (const char* name : {"sensors", "terrain", "recorder"})
    roles[name] = {{"played_by", recording || name != std::string("recorder") ? "fused" : "nobody"},
                   {"answered", recording || name != std::string("recorder") ? flown : 0},
                   {"unanswered", 0}};
  roles["controller"] = {{"played_by", "fused"},
                         {"answered", commands.counts().answered},
                         {"unanswered", flown - static_cast<long long>(commands.counts().answered)},
                         {"rejected", commands.counts().rejected},
                         {"safe", commands.counts().safe}};
  nlohmann::json summary = {{"executor", "fused"},
                            {"mode", "lockstep"},
                            {"scenario", o.scenario},
                            {"seed", o.seed},
                            {"run_id", run_id},
                            {"duration_s", o.duration_s},
                            {"wall_s", wall_s},
                            {"loop_s", loop_s},
                            {"loop_cpu_s", loop_cpu_s},
                            {"real_time_factor", loop_s > 0.0 ? o.duration_s / loop_s : 0.0},
                            {"real_time_factor_per_cpu_s", loop_cpu_s > 0.0 ? o.duration_s / loop_cpu_s : 0.0},
                            {"frames", flown},
                            {"roles", roles},
                            {"services", services},
                            {"dataset", dataset},
                            {"dataset_parts", recording ? nlohmann::json::array({dataset}) : nlohmann::json::array()},
                            {"faults", nlohmann::json::array()},
                            {"interrupted", interrupted().load()},
                            {"ok", failure.empty()}};
  for (const char* key : {"tracking", "off_axis", "nn", "waypoints"})
    if (services["controller"].contains(key)) summary[key] = services["controller"][key];
  if (o.json) {
    out << summary.dump(2) << "\n";
  } else {
    out << "helisim run: lockstep, fused executor, " << o.duration_s << " s simulated in " << wall_s
        << " s wall (real-time factor " << summary["real_time_factor"].get<double>() << "), " << flown
        << " frames\n  dataset: " << dataset << "\n";
  }
  if (!failure.empty()) err << "helisim run: " << failure << "\n";
  return failure.empty() ? 0 : 1;
}

}  // namespace helisim::cli
