// helisim-dynamics: flies the plant (libs/plant: airframe, actuators, wind and ground effect over the terrain) at
// 100 Hz, applies the latest valid actuator command, publishes the truth state, and drives the frame clock.
//
// Start-up: announce the run (helisim/participant), then wait (bounded by --join-timeout) until every required role
// has joined: announced with this run's id and contract version, and matched with the dynamics on every topic they
// share. Frame k: publish truth(k) (the state at t_k) and clock(k); take actuators(k), computed from truth(k);
// integrate over [t_k, t_k+1) with it. Lockstep: wait (bounded by --frame-timeout) until every required role has
// answered frame k; a refused command flies the safe command. Real time: frames start on absolute deadlines; the
// command for frame k is awaited until half a frame has passed, then the newest one no older than --stale-frames is
// used, else the safe command (the hover trim's controls). docs/contract.md has the rules.
#include <sched.h>
#include <sys/mman.h>
#include <time.h>
#include <unistd.h>

#include <array>
#include <sstream>

#include "helisim/cores/cores.hpp"
#include "helisim/realtime/clock.hpp"
#include "helisim/realtime/frame_account.hpp"
#include "helisim/realtime/stalls.hpp"
#include "service.hpp"

namespace {

using helisim::ControlVector;
using helisim::realtime::Commands;
using helisim::realtime::Completions;
using helisim::runtime::LockstepWait;
using helisim::runtime::Role;

struct DynamicsOptions {
  std::string params = "r50";
  std::vector<std::string> overrides;
  double duration_s = 60.0;
  double dt_s = 0.01;
  double altitude_m = 10.0;
  int stale_frames = 3;
  double frame_timeout_s = 2.0;
  std::vector<std::string> required = {"sensors", "terrain", "controller", "recorder"};
  std::string terrain = "builtin:flat";    ///< the ground under the rotor, for ground effect (docs/terrain.md)
  std::string terrain_backend = "embree";
  std::string wind_from;  ///< a scenario file whose [wind] table replaces the parameter file's
  long long seed = -1;  ///< turbulence seed; -1: from the run id
  int spin_us = 1000;   ///< real time: busy-wait this long before each frame's deadline (0: sleep to it)
  /// Lockstep: the recorder only observes and acknowledges every kObserverAckFrames frames (registry.hpp), so a frame
  /// may advance while its newest acknowledgement is up to this many frames behind (it catches up in batches on the
  /// CPU the others leave idle; the last frame waits for it). Within the writers' history (topics.hpp: 1024
  /// samples, 64 over shared memory), so it never loses a sample. 40: the recorder may be 32 frames behind, as
  /// when it acknowledged every frame (contract 2), plus the 8 between acknowledgements.
  int observer_lag_frames = 40;
};

/// The roles named by --required (registry.hpp), each once.
std::vector<const Role*> required_roles(const std::vector<std::string>& names) {
  std::vector<const Role*> roles;
  for (const auto& name : names) {
    const Role* r = helisim::runtime::find_role(name);
    if (!r || r->wait == LockstepWait::clock)
      throw helisim::runtime::InputError("--required '" + name + "': one of " +
                                         helisim::runtime::participant_role_names());
    if (std::find(roles.begin(), roles.end(), r) == roles.end()) roles.push_back(r);
  }
  return roles;
}

/// Refused commands by kind, for the summary.
nlohmann::json refusal_json(const helisim::realtime::RefusalCounts& r) {
  return {{"not_finite", r.not_finite}, {"out_of_range", r.out_of_range}, {"bad_stamp", r.bad_stamp},
          {"future_frame", r.future_frame}, {"past_frame", r.past_frame}, {"wrong_size", r.wrong_size}};
}

constexpr int kRoles = helisim_msg_SERVICE_RECORDER + 1;  ///< service ids are 0 .. kRoles - 1

/// What the dynamics knows of each role (docs/contract.md, "Frames"): whether a frame waits for it, and what it has
/// answered. Preallocated: the frame loop does not allocate.
class RoleBook {
 public:
  RoleBook(const std::vector<const Role*>& required, const ControlVector& safe, bool lockstep, long long observer_lag)
      : commands_({safe[0], safe[1], safe[2], safe[3]}, lockstep), observer_lag_(observer_lag) {
    for (const Role* r : required) required_[r->id] = r;
  }
  bool required(int id) const { return id >= 0 && id < kRoles && required_[id]; }
  bool controller_required() const { return required(helisim_msg_SERVICE_CONTROLLER); }
  Completions* completions(int id) { return required(id) ? &done_[id] : nullptr; }
  Commands& commands() { return commands_; }

  /// Lockstep: frame k (of `last`) has been answered by every required role: its answer sample of frame k (sensors,
  /// ranging) or frame_done(k), from the controller a command for frame k, valid or refused, and from an observer an
  /// acknowledgement at most its lag before, except in the last frame.
  bool finished(long long k, long long last) const { return missing(k, last).empty(); }
  /// The roles frame k still waits for, e.g. " sensors controller (no command)"; empty when it waits for none.
  std::string missing(long long k, long long last) const {
    std::string m;
    for (const Role* r : required_) {
      if (!r) continue;
      const long long lag = r->wait == LockstepWait::observer && k < last ? observer_lag_ : 0;
      if (r->answers_with_command) {
        if (!commands_.answered(k)) m += " " + r->name + " (no command)";
      } else if (!done_[r->id].finished(k, lag)) {
        m += " " + r->name;
      }
    }
    return m;
  }

  /// Every role's account after `frames` frames were published.
  nlohmann::json summary(long long frames) const {
    nlohmann::json s = nlohmann::json::object();
    for (const Role& r : helisim::runtime::roles()) {
      if (r.wait == LockstepWait::clock) continue;
      const helisim::realtime::RoleCounts& c = r.answers_with_command ? commands_.counts() : done_[r.id].counts();
      s[r.name] = {{"required", required(r.id)},
                   {"answered", c.answered},
                   {"late", c.late},
                   {"unanswered", required(r.id) ? std::max(0LL, frames - static_cast<long long>(c.answered)) : 0LL},
                   {"rejected", c.rejected + (r.answers_with_command ? done_[r.id].counts().rejected : 0ULL)},
                   {"repeated", c.repeated},
                   {"stale", c.stale},
                   {"safe", c.safe},
                   {"frames_done", c.answered}};
      if (r.answers_with_command) s[r.name]["rejected_by_kind"] = refusal_json(commands_.refusals());
    }
    return s;
  }

 private:
  std::array<const Role*, kRoles> required_{};
  std::array<Completions, kRoles> done_{};
  Commands commands_;
  long long observer_lag_;
};

/// A role's participant as the start-up check has seen it.
struct Joined {
  bool announced = false;
  helisim_msg_ParticipantAnnouncement announcement{};
  helisim::dds::ParticipantKey key;
  unsigned long long other_run_id = 0;  ///< an announcement for the role from another run (ignored), for the message
};

/// The dynamics' own endpoints, for the start-up check of who is matched with them.
struct Endpoints {
  const helisim::dds::Writer<helisim_msg_VehicleTruth>& truth;
  const helisim::dds::Writer<helisim_msg_FrameClock>& clock;
  const helisim::dds::Writer<helisim_msg_EnvironmentSample>& environment;
  const helisim::dds::Reader<helisim_msg_SensorSample>& sensors;
  const helisim::dds::Reader<helisim_msg_Ranging>& ranging;
  const helisim::dds::Reader<helisim_msg_ActuatorCommand>& actuators;
  const helisim::dds::Reader<helisim_msg_FrameDone>& frame_done;

  /// Whether `key`'s participant is matched with the dynamics on `topic` (true when the dynamics has no endpoint
  /// there); `why` gets the incompatible-QoS count of that endpoint when it is not.
  template <class Endpoint>
  static bool matched(const Endpoint& e, const helisim::dds::ParticipantKey& key, std::string& why) {
    for (const auto& k : endpoint_participants(e))
      if (k == key) return true;
    const auto [count, policy] = e.incompatible_qos();
    if (count > 0)
      why = " (" + std::to_string(count) + " endpoint(s) with an incompatible QoS there, the last in its " +
            helisim::dds::qos_policy_name(policy) + " policy)";
    return false;
  }
  /// A topic the role reads (`role_reads`) is checked against the dynamics' writer, one it writes against the
  /// dynamics' reader; a topic the dynamics does not write (or read) is not checked.
  bool matched(const std::string& topic, bool role_reads, const helisim::dds::ParticipantKey& key,
               std::string& why) const {
    namespace n = helisim::runtime::names;
    if (role_reads) {
      if (topic == n::kTruth) return matched(truth, key, why);
      if (topic == n::kFrameClock) return matched(clock, key, why);
      if (topic == n::kEnvironment) return matched(environment, key, why);
    } else {
      if (topic == n::kSensors) return matched(sensors, key, why);
      if (topic == n::kRanging) return matched(ranging, key, why);
      if (topic == n::kActuators) return matched(actuators, key, why);
      if (topic == n::kFrameDone) return matched(frame_done, key, why);
    }
    return true;
  }

 private:
  template <class T>
  static std::vector<helisim::dds::ParticipantKey> endpoint_participants(const helisim::dds::Writer<T>& w) {
    return w.reader_participants();
  }
  template <class T>
  static std::vector<helisim::dds::ParticipantKey> endpoint_participants(const helisim::dds::Reader<T>& r) {
    return r.writer_participants();
  }
};

/// What keeps `role` from having joined: "" when it has (announced with this run's id, and matched on every topic
/// it shares with the dynamics).
std::string join_problem(const Role& role, const Joined& j, const Endpoints& e) {
  if (!j.announced)
    return role.name + ": no announcement on " + helisim::runtime::names::kParticipant +
           (j.other_run_id ? " (one for run id " + std::to_string(j.other_run_id) + " was ignored)" : "");
  std::string problem;
  for (const bool reads : {true, false})
    for (const auto& topic : reads ? role.reads : role.writes) {
      std::string why;
      if (!e.matched(topic, reads, j.key, why))
        problem += (problem.empty() ? "" : ", ") + std::string(reads ? "reading " : "writing ") + topic + why;
    }
  if (problem.empty()) return "";
  return role.name + " (pid " + std::to_string(j.announcement.pid) + "): announced, not yet matched on " + problem;
}

/// Start-up (bounded by `timeout_s`): takes the announcements until every required role has joined. Returns the
/// failure ("" once all have joined): a role that announced another contract version is refused at once, two
/// participants in one role are refused, and at the timeout the roles still missing are named.
std::string join(const std::vector<const Role*>& required, const Endpoints& e,
                 const helisim::dds::Reader<helisim_msg_ParticipantAnnouncement>& announcements,
                 unsigned long long run_id, double timeout_s, std::array<Joined, kRoles>& joined) {
  using helisim::runtime::monotonic_s;
  const double deadline = monotonic_s() + timeout_s;
  for (;;) {
    helisim_msg_ParticipantAnnouncement a;
    dds_sample_info_t info;
    while (announcements.take(a, info)) {
      if (a.service < 0 || a.service >= kRoles || a.service == helisim_msg_SERVICE_DYNAMICS) continue;
      Joined& j = joined[a.service];
      const std::string name = helisim::runtime::role(a.service).name;
      if (a.run_id != run_id) {
        j.other_run_id = a.run_id;
        continue;
      }
      if (a.contract_version != helisim_msg_CONTRACT_VERSION)
        return "start-up: refused the " + name + " (pid " + std::to_string(a.pid) + "): it implements contract version " +
               std::to_string(a.contract_version) + ", this run version " + std::to_string(helisim_msg_CONTRACT_VERSION);
      helisim::dds::ParticipantKey key;
      if (!announcements.writer_participant(info.publication_handle, key)) continue;  // gone already
      if (j.announced && !(j.key == key))
        return "start-up: two participants announce the " + name + " (pids " + std::to_string(j.announcement.pid) +
               " and " + std::to_string(a.pid) + ")";
      j.announced = true;
      j.announcement = a;
      j.key = key;
    }
    std::string missing;
    for (const Role* r : required) {
      const std::string problem = join_problem(*r, joined[r->id], e);
      if (!problem.empty()) missing += (missing.empty() ? "" : "; ") + problem;
    }
    if (missing.empty()) return "";
    if (helisim::runtime::stop_requested().load()) return "start-up: stopped (SIGINT or SIGTERM) while waiting for: " + missing;
    if (monotonic_s() > deadline) {
      std::ostringstream m;
      m << "start-up: not every role joined within " << timeout_s << " s (--join-timeout): " << missing;
      return m.str();
    }
    usleep(10000);
  }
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
  app.add_option("--frame-timeout", d.frame_timeout_s, "lockstep: longest wait for a frame's answers [s]")
      ->check(CLI::Range(0.01, 60.0));
  app.add_option("--required", d.required,
                 "roles that must join and that every lockstep frame waits for (" + participant_role_names() + ")");
  app.add_option("--terrain", d.terrain, "terrain under the rotor for ground effect (builtin:flat, FILE)");
  app.add_option("--terrain-backend", d.terrain_backend, "embree or octomap")
      ->check(CLI::IsMember({"embree", "octomap"}));
  app.add_option("--wind-from", d.wind_from, "a scenario file whose [wind] table replaces the parameter file's")
      ->check(CLI::ExistingFile);
  app.add_option("--seed", d.seed, "seed of the turbulence (default: from --run-id)");
  app.add_option("--observer-lag-frames", d.observer_lag_frames,
                 "lockstep: frames the recorder's newest acknowledgement may lag the frame (at least the " +
                     std::to_string(kObserverAckFrames) + " frames between its acknowledgements)")
      ->check(CLI::Range(kObserverAckFrames, 56));  // + the 8 between acknowledgements: within 64 (shm history)
  app.add_option("--spin-us", d.spin_us, "real time: busy-wait this many us before each frame deadline")
      ->check(CLI::Range(0, 5000));
  return service_main("helisim-dynamics", app, argc, argv, [&]() -> int {
    const bool lockstep = o.mode == "lockstep";
    const std::vector<const Role*> required = required_roles(d.required);

    helisim::cores::DynamicsConfig dc;
    dc.params = d.params, dc.overrides = d.overrides, dc.wind_from = d.wind_from, dc.dt_s = d.dt_s;
    dc.altitude_m = d.altitude_m, dc.terrain = d.terrain, dc.terrain_backend = d.terrain_backend;
    dc.seed = d.seed >= 0 ? static_cast<std::uint64_t>(d.seed) : o.run_id;
    helisim::cores::DynamicsCore core(dc);
    const ControlVector safe_command = core.safe_command();  // the documented fallback: the hover trim's controls
    const helisim::plant::PlantState& vehicle_state = core.state();

    const std::string& rt_warning = o.realtime_warning;
    const long long frames = std::llround(d.duration_s / d.dt_s);

    const helisim::dds::Participant p(o.domain);
    const Topics t(p);
    const helisim::dds::Writer<helisim_msg_VehicleTruth> truth_out(p, t.truth, t.qos.stream);
    const helisim::dds::Writer<helisim_msg_FrameClock> clock_out(p, t.frame_clock, t.qos.latest);
    const helisim::dds::Writer<helisim_msg_EnvironmentSample> environment_out(p, t.environment, t.qos.stream);
    const helisim::dds::Reader<helisim_msg_ActuatorCommand> commands_in(p, t.actuators, t.qos.stream);
    // A reactive role's answer sample is its frame_done (docs/contract.md, "Frames"): read only for the frame.
    const helisim::dds::Reader<helisim_msg_SensorSample> sensors_in(p, t.sensors, t.qos.stream);
    const helisim::dds::Reader<helisim_msg_Ranging> ranging_in(p, t.ranging, t.qos.stream);
    const helisim::dds::Reader<helisim_msg_FrameDone> done_in(p, t.frame_done, t.qos.done_in);
    const helisim::dds::Reader<helisim_msg_ParticipantAnnouncement> announcements(p, t.participant, t.qos.participant_in);
    helisim::dds::WaitSet waitset(p);
    waitset.attach(commands_in);
    waitset.attach(sensors_in);
    waitset.attach(ranging_in);
    waitset.attach(done_in);
    // The run as an outside participant needs it before frame 0: its id, mode, period, last frame, safe command.
    helisim_msg_ParticipantAnnouncement own = announcement(helisim_msg_SERVICE_DYNAMICS, o.run_id);
    own.mode = lockstep ? helisim_msg_MODE_LOCKSTEP : helisim_msg_MODE_REALTIME;
    own.dt_s = d.dt_s;
    own.last_frame = static_cast<unsigned long long>(frames);
    for (int i = 0; i < 4; ++i) own.safe_command_rad[i] = safe_command[i];
    const Announcer announcer(p, t, own);

    std::array<Joined, kRoles> joined{};
    const Endpoints endpoints{truth_out, clock_out, environment_out, sensors_in, ranging_in, commands_in, done_in};
    std::string failure = join(required, endpoints, announcements, o.run_id, o.join_timeout_s, joined);
    const double joined_after_s = monotonic_s() - o.started_s;

    ControlVector applied = safe_command;
    // The frame of the command flown over the last frame; truth(0)'s state is the trim the safe command holds.
    unsigned long long command_frame = helisim_msg_COMMAND_FRAME_SAFE;
    unsigned long long late = 0, deadline_misses = 0;
    Percentiles jitter_us(std::size_t(frames) + 1), latency_us(std::size_t(frames) + 1);
    RoleBook book(required, safe_command, lockstep, d.observer_lag_frames);
    Commands& commands = book.commands();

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
    long long k = 0, last_published = -1;
    unsigned long long resent = 0;
    constexpr double kResendAfter_s = 0.5;
    // When each recent truth was published (wall clock, as DDS source timestamps are): a frame_done written more
    // than a period after its truth is late.
    constexpr long long kPublished = 256;
    std::array<double, kPublished> published_wall_s{};
    double published_at = 0.0;
    // Takes every answer waiting while the dynamics is at frame `current` (frame_account.hpp): commands, checked and
    // counted; completions, counted per role.
    auto take_answers = [&](long long current) {
      helisim_msg_ActuatorCommand cmd;
      dds_sample_info_t info;
      bool well_formed = false;
      while (commands_in.take_checked(cmd, info, well_formed)) {
        if (cmd.run_id != o.run_id || !book.controller_required()) continue;
        if (!well_formed) {
          commands.refuse_malformed(current);
          continue;
        }
        const bool was_answered = commands.answered(current);
        commands.receive({static_cast<long long>(std::min<unsigned long long>(cmd.stamp.frame, 1ULL << 62)),
                          {cmd.coll_mr_rad, cmd.b1_rad, cmd.a1_rad, cmd.coll_tr_rad}},
                         helisim::cores::command_refusal(cmd, d.dt_s), current);
        if (!was_answered && commands.answered(current)) latency_us.add((monotonic_s() - published_at) * 1e6);
      }
      // A completion of `service`: its answer sample or frame_done; an observer's covers every frame up to it.
      const auto complete = [&](int service, unsigned long long frame, const dds_sample_info_t& si) {
        Completions* c = book.completions(service);
        if (!c) return;
        if (helisim::runtime::role(service).wait == LockstepWait::observer) return c->receive_through(frame, current);
        const long long f = static_cast<long long>(std::min<unsigned long long>(frame, 1ULL << 62));
        const bool late_done = !lockstep && f <= current &&
                               (current - f >= kPublished ||
                                1e-9 * static_cast<double>(si.source_timestamp) - published_wall_s[f % kPublished] > d.dt_s);
        c->receive(frame, current, late_done);
      };
      helisim_msg_SensorSample ss;
      while (sensors_in.take(ss, info))
        if (ss.run_id == o.run_id) complete(helisim_msg_SERVICE_SENSORS, ss.stamp.frame, info);
      helisim_msg_Ranging rs;
      while (ranging_in.take(rs, info))
        if (rs.run_id == o.run_id) complete(helisim_msg_SERVICE_TERRAIN, rs.stamp.frame, info);
      helisim_msg_FrameDone fd;
      while (done_in.take(fd, info))
        if (fd.run_id == o.run_id && fd.service != helisim_msg_SERVICE_CONTROLLER && fd.service >= 0 && fd.service < kRoles)
          complete(fd.service, fd.stamp.frame, info);
    };
    for (; failure.empty() && k <= frames; ++k) {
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
      published_at = monotonic_s();
      // The air and the ground effect over [t_k, t_k+1), from the state at t_k; then the truth at t_k.
      helisim_msg_VehicleTruth truth = core.truth(static_cast<unsigned long long>(k), command_frame, o.run_id);
      truth.rejected_commands = commands.counts().rejected;
      truth.stale_frames = commands.counts().safe;
      published_wall_s[k % kPublished] = wall_time_s();
      truth_out.write(truth);
      last_published = k;
      helisim_msg_FrameClock c{};
      c.stamp = stamp(k, d.dt_s, helisim_msg_FRAME_NONE);
      c.mode = lockstep ? helisim_msg_MODE_LOCKSTEP : helisim_msg_MODE_REALTIME;
      c.dt_s = d.dt_s;
      c.run_id = o.run_id;
      c.stopping = k == frames;
      clock_out.write(c);

      // This frame's answers. Lockstep: until every required role has answered frame k (bounded by --frame-timeout;
      // frame 0 also waits out the first shared-memory connections, with the join bound). Real time: until the
      // controller's command for frame k, at most half a frame.
      const double frame_timeout_s = k == 0 ? std::max(d.frame_timeout_s, o.join_timeout_s) : d.frame_timeout_s;
      const double wait_until = monotonic_s() + (lockstep ? frame_timeout_s : 0.5 * d.dt_s);
      double resend_at = monotonic_s() + kResendAfter_s;
      for (;;) {
        // Lockstep: a frame that is slow to finish gets its truth and clock again (the services answer a frame
        // once). This covers a sample lost while a subscriber's shared-memory connection was still being made.
        if (lockstep && monotonic_s() > resend_at) {
          truth_out.write(truth);
          clock_out.write(c);
          ++resent;
          resend_at = monotonic_s() + kResendAfter_s;
        }
        take_answers(k);
        if (lockstep ? book.finished(k, frames) : !book.controller_required() || commands.answered(k)) break;
        const double remaining = wait_until - monotonic_s();
        if (remaining <= 0.0) break;
        waitset.wait(std::chrono::nanoseconds(std::llround(std::min(remaining, 0.05) * 1e9)));
      }
      if (lockstep) {
        const std::string missing = book.missing(k, frames);
        if (!missing.empty()) {
          failure = "frame " + std::to_string(k) + ": not finished within " + std::to_string(frame_timeout_s) +
                    " s by:" + missing;
          break;
        }
      } else if (book.controller_required() && !commands.answered(k)) {
        ++late;
      }
      health.frame(c.stamp, frame_jitter_us, (monotonic_s() - published_at) * 1e6, frame_missed,
                   commands.counts().rejected + commands.counts().safe);
      if (k == frames) break;
      // The command to fly over [t_k, t_k+1) (frame_account.hpp): actuators(k) when valid; in real time else the
      // newest valid one up to --stale-frames old; else the safe command.
      const Commands::Choice choice = commands.choose(k, lockstep, d.stale_frames);
      applied << choice.command.u[0], choice.command.u[1], choice.command.u[2], choice.command.u[3];
      command_frame = choice.flown == Commands::Flown::safe ? helisim_msg_COMMAND_FRAME_SAFE
                                                             : static_cast<unsigned long long>(choice.command.frame);
      environment_out.write(core.environment(static_cast<unsigned long long>(k), o.run_id));
      // The command through the servos and the yaw damper, the vehicle integrated to t_k+1 (libs/plant).
      if (!core.advance(applied)) {
        failure = "frame " + std::to_string(k) + ": the state is no longer finite";
        break;
      }
    }
    if (!failure.empty()) {
      // Tell every service the run is over, so that none waits for a frame that will not come.
      helisim_msg_FrameClock c{};
      c.stamp = stamp(static_cast<unsigned long long>(std::max(0LL, last_published)), d.dt_s, helisim_msg_FRAME_NONE);
      c.run_id = o.run_id;
      c.stopping = true;
      clock_out.write(c);
      std::fprintf(stderr, "helisim-dynamics: %s\n", failure.c_str());
    }
    const double wall = monotonic_s() - wall_start;
    // Let the readers take the last samples before the participant goes (bounded), and count the answers that
    // arrive meanwhile (real time: the last frames' late ones).
    for (const double until = monotonic_s() + 0.1; monotonic_s() < until;) {
      if (last_published >= 0) take_answers(last_published);
      usleep(10000);
    }
    nlohmann::json misses = nlohmann::json::array();
    for (const auto& m : miss_log)
      misses.push_back({{"frame", m.frame}, {"deadline_s", m.deadline_s}, {"woke_s", m.woke_s}, {"cpu", m.cpu},
                        {"previous_work_s", m.previous_work_s}});
    nlohmann::json roles = book.summary(last_published + 1);
    for (const Role* r : required) {
      const Joined& j = joined[r->id];
      roles[r->name]["pid"] = j.announced ? j.announcement.pid : 0;
      roles[r->name]["joined"] = j.announced;
    }
    // The frame path's readers that iceoryx carries (with --shm: all three; docs/runtime.md, "QoS").
    nlohmann::json on_shared_memory = nlohmann::json::array();
    if (commands_in.shared_memory()) on_shared_memory.push_back(helisim::runtime::names::kActuators);
    if (sensors_in.shared_memory()) on_shared_memory.push_back(helisim::runtime::names::kSensors);
    if (ranging_in.shared_memory()) on_shared_memory.push_back(helisim::runtime::names::kRanging);
    nlohmann::json summary = {{"service", "dynamics"},
                              {"mode", o.mode},
                              {"domain", o.domain},
                              {"run_id", o.run_id},
                              {"contract_version", helisim_msg_CONTRACT_VERSION},
                              {"frames", std::min<long long>(k, frames) + (failure.empty() ? 1 : 0)},
                              {"duration_s", d.duration_s},
                              {"wall_s", wall},
                              {"real_time_factor", wall > 0 ? d.duration_s / wall : 0.0},
                              {"joined_after_s", joined_after_s},
                              {"deadline_misses", deadline_misses},
                              {"deadline_miss_log", misses},  // CLOCK_MONOTONIC [s]
                              {"period_s", d.dt_s},
                              {"jitter_us", jitter_us.summary()},
                              {"latency_us", latency_us.summary()},
                              {"rejected_commands", commands.counts().rejected},
                              {"rejected_by_kind", refusal_json(commands.refusals())},
                              {"repeated_commands", commands.counts().repeated},
                              {"stale_frames", commands.counts().safe},
                              {"older_command_frames", commands.counts().stale},
                              {"late_commands", late},
                              {"resent_frames", resent},
                              {"roles", roles},
                              {"readers_on_shared_memory", on_shared_memory},
                              {"plant_faults", {{"rejected_commands", vehicle_state.faults.rejected_commands},
                                                {"nonfinite_states", vehicle_state.faults.nonfinite_states},
                                                {"invalid_ground_effect", vehicle_state.faults.invalid_ground_effect},
                                                {"invalid_heights", vehicle_state.faults.invalid_heights}}},
                              {"completed", failure.empty()},
                              {"failure", failure},
                              {"realtime_warning", rt_warning}};
    write_summary(o.summary_path, summary);
    return failure.empty() ? kExitOk : kExitRunFailed;
  });
}
