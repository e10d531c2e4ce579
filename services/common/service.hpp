#pragma once
/// @file service.hpp
/// What every helisim service shares: its command line, the frame protocol, timing statistics, its summary.
///
/// Frame protocol (docs/contract.md): in frame k the dynamics publishes truth(k) and clock(k); sensors and terrain
/// answer truth(k) with sensors(k) and ranging(k); the controller answers sensors(k) with actuators(k); each answer
/// is its role's frame_done(k) (a role with no answer to a frame publishes frame_done(k) instead); the recorder
/// acknowledges every kObserverAckFrames frames with frame_done. The dynamics flies actuators(k) over [t_k, t_k+1):
/// in lockstep it waits (bounded) until every required role has answered frame k (the recorder's acknowledgement
/// may lag) and flies the safe command for a refused command; in real time it
/// flies the newest valid command no older than the stale limit, else the safe command. Every participant announces
/// its role on helisim/participant when it joins.

#include <CLI/CLI.hpp>

#include <algorithm>
#include <atomic>
#include <mutex>
#include <optional>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sched.h>
#include <signal.h>
#include <string>
#include <sys/mman.h>
#include <thread>
#include <unistd.h>
#include <vector>

#include "errors.hpp"
#include "helisim/cores/frame_stamp.hpp"
#include "registry.hpp"
#include "topics.hpp"

namespace helisim::runtime {

inline double wall_time_s() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

inline double monotonic_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

struct ServiceOptions {
  int domain = 0;
  unsigned long long run_id = 1;
  std::string mode = "lockstep";
  std::string summary_path;  ///< JSON summary written here on exit
  double idle_timeout_s = 5.0;  ///< no frame for this long: the run is over or the dynamics is gone; exit cleanly
  /// Start-up: the longest the dynamics waits for every role to join; the others wait this long (plus the idle
  /// timeout) for the first frame.
  double join_timeout_s = 20.0;
  std::string config_path;   ///< Cyclone DDS XML (lab deployment: interfaces, peers, shared memory); empty: CYCLONEDDS_URI
  /// Join without iceoryx whatever the configuration says (its <SharedMemory> turned off after it): the recorder
  /// under shared memory, whose lost samples only reliable DDSI sends again (docs/faults.md).
  bool no_shared_memory = false;
  int realtime_priority = 45;  ///< SCHED_FIFO priority in real time; set before parsing (dynamics 50, recorder 40)
  std::string realtime_warning;  ///< filled at parse time: empty when memory is locked and SCHED_FIFO was granted
  double started_s = 0.0;  ///< monotonic time when the options were parsed (the process's start, for rejoin times)
  /// A reactive service announces itself only once its output writer has matched this many readers (bounded by the
  /// join timeout): a reader matched after the first answers would receive them as history, after later frames.
  int expect_output_readers = 0;
};

inline std::string enter_realtime(const ServiceOptions& o, int priority);

/// Set by SIGINT or SIGTERM: the service finishes its current frame, writes its summary (the recorder closes its
/// file) and exits, instead of dying mid-write.
inline std::atomic<bool>& stop_requested() {
  static std::atomic<bool> flag{false};
  return flag;
}

inline void install_stop_handlers() {
  struct sigaction sa {};
  sa.sa_handler = [](int) { stop_requested().store(true); };
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

namespace detail {
/// The domain of --config; it must outlive every participant of the service, so it lives until exit.
inline std::unique_ptr<dds::Domain>& configured_domain() {
  static std::unique_ptr<dds::Domain> domain;
  return domain;
}
}  // namespace detail

/// The options every service takes. When parsing completes, --config is applied (a rejected configuration is a
/// command-line error: exit 2), and in real time memory is locked and SCHED_FIFO taken before any DDS thread starts,
/// so that Cyclone's receive threads inherit the priority.
inline void add_service_options(CLI::App& app, ServiceOptions& o) {
  app.add_option("--domain", o.domain, "DDS domain id")->check(CLI::Range(0, 230));
  app.add_option("--run-id", o.run_id, "run identifier; samples of other runs are ignored");
  app.add_option("--mode", o.mode, "lockstep or realtime")->check(CLI::IsMember({"lockstep", "realtime"}));
  app.add_option("--summary", o.summary_path, "write a JSON summary here on exit");
  app.add_option("--idle-timeout", o.idle_timeout_s, "seconds without a frame before exiting")->check(CLI::Range(0.1, 600.0));
  app.add_option("--join-timeout", o.join_timeout_s,
                 "start-up: seconds the dynamics waits for every role to join (the others: for the first frame)")
      ->check(CLI::Range(0.1, 600.0));
  app.add_option("--config", o.config_path, "Cyclone DDS XML configuration (deploy/lab/*.xml); default CYCLONEDDS_URI")
      ->check(CLI::ExistingFile);
  app.add_flag("--no-shared-memory", o.no_shared_memory,
               "join without iceoryx whatever --config or CYCLONEDDS_URI says (the rest of the configuration kept)");
  app.add_option("--expect-readers", o.expect_output_readers,
                 "announce once the output topic's writer has matched this many readers (bounded by --join-timeout)")
      ->check(CLI::Range(0, 16));
  app.parse_complete_callback([&o] {
    o.started_s = monotonic_s();
    install_stop_handlers();
    if (!o.config_path.empty() || o.no_shared_memory) {
      // A later entry of Cyclone's configuration list overrides an earlier one's settings.
      std::string uri = o.config_path.empty() ? (std::getenv("CYCLONEDDS_URI") ? std::getenv("CYCLONEDDS_URI") : "")
                                              : "file://" + std::filesystem::absolute(o.config_path).string();
      if (o.no_shared_memory)
        uri += std::string(uri.empty() ? "" : ",") +
               "<CycloneDDS><Domain Id=\"any\"><SharedMemory><Enable>false</Enable></SharedMemory></Domain></CycloneDDS>";
      setenv("CYCLONEDDS_URI", uri.c_str(), 1);
      try {
        detail::configured_domain() = std::make_unique<dds::Domain>(o.domain, uri);
      } catch (const dds::Error& e) {
        throw CLI::ValidationError("--config", (o.config_path.empty() ? uri : o.config_path) +
                                                   ": Cyclone DDS rejected the configuration (" + e.what() +
                                                   "; its reason is printed above)");
      }
    }
    o.realtime_warning = enter_realtime(o, o.realtime_priority);
  });
}

/// Percentiles of a sample set (kept in a preallocated buffer; the sort happens at the end of a run).
class Percentiles {
 public:
  explicit Percentiles(std::size_t capacity) { values_.reserve(capacity); }
  void add(double v) {
    if (values_.size() < values_.capacity()) values_.push_back(v);
    max_ = std::max(max_, v);
  }
  nlohmann::json summary() {
    std::sort(values_.begin(), values_.end());
    auto at = [&](double q) {
      return values_.empty() ? 0.0 : values_[std::min(values_.size() - 1, std::size_t(q * (values_.size() - 1) + 0.5))];
    };
    return {{"p50", at(0.5)}, {"p99", at(0.99)}, {"max", max_}, {"samples", values_.size()}};
  }

 private:
  std::vector<double> values_;
  double max_ = 0.0;
};

/// Health of a service over the last window of frames, published on helisim/health once per window.
class HealthReporter {
 public:
  static constexpr int kWindow = 100;  ///< frames per report: 1 s at 100 Hz
  HealthReporter(const dds::Participant& p, const Topics& t, helisim_msg_ServiceId id, unsigned long long run_id)
      : writer_(p, t.health, t.qos.health), id_(id), run_id_(run_id) {}
  /// One finished frame: its start jitter and processing latency [us], and whether it missed its deadline.
  void frame(const helisim_msg_Stamp& stamp, double jitter_us, double latency_us, bool missed, unsigned long long faults) {
    jitter_[count_] = jitter_us;
    latency_[count_] = latency_us;
    ++count_, ++frames_;
    misses_ += missed ? 1 : 0;
    faults_ = faults;
    max_jitter_ = std::max(max_jitter_, jitter_us);
    if (count_ == kWindow) publish(stamp);
  }

 private:
  void publish(const helisim_msg_Stamp& stamp) {
    std::sort(jitter_, jitter_ + count_);
    std::sort(latency_, latency_ + count_);
    helisim_msg_ServiceHealth h{};
    h.stamp = stamp;
    h.stamp.frame_id = helisim_msg_FRAME_NONE;
    h.service = id_;
    h.pid = static_cast<int32_t>(getpid());
    h.frames_done = frames_;
    h.deadline_misses = misses_;
    h.period_jitter_p50_us = jitter_[count_ / 2];
    h.period_jitter_p99_us = jitter_[std::min(count_ - 1, (count_ * 99) / 100)];
    h.period_jitter_max_us = max_jitter_;
    h.latency_p99_us = latency_[std::min(count_ - 1, (count_ * 99) / 100)];
    h.faults = faults_;
    h.run_id = run_id_;
    writer_.write(h);
    count_ = 0;
  }
  dds::Writer<helisim_msg_ServiceHealth> writer_;
  helisim_msg_ServiceId id_;
  unsigned long long run_id_;
  double jitter_[kWindow] = {}, latency_[kWindow] = {};
  int count_ = 0;
  unsigned long long frames_ = 0, misses_ = 0, faults_ = 0;
  double max_jitter_ = 0.0;
};

inline void publish_done(const dds::Writer<helisim_msg_FrameDone>& w, helisim_msg_ServiceId service,
                         const helisim_msg_Stamp& s, unsigned long long run_id) {
  helisim_msg_FrameDone d{};
  d.stamp = s;
  d.stamp.frame_id = helisim_msg_FRAME_NONE;
  d.service = service;
  d.run_id = run_id;
  w.write(d);
}

/// This participant's announcement of its role (docs/contract.md, "Joining"); the dynamics fills in the run's mode,
/// period, last frame and safe command.
inline helisim_msg_ParticipantAnnouncement announcement(helisim_msg_ServiceId id, unsigned long long run_id) {
  helisim_msg_ParticipantAnnouncement a{};
  a.service = id;
  a.contract_version = helisim_msg_CONTRACT_VERSION;
  a.run_id = run_id;
  a.pid = static_cast<int32_t>(getpid());
  return a;
}

/// Publishes a participant's announcement once; it stays available to later readers while this object lives.
class Announcer {
 public:
  Announcer(const dds::Participant& p, const Topics& t, const helisim_msg_ParticipantAnnouncement& a)
      : writer_(p, t.participant, t.qos.participant) {
    writer_.write(a);
  }

 private:
  dds::Writer<helisim_msg_ParticipantAnnouncement> writer_;
};

inline void write_summary(const std::string& path, const nlohmann::json& j) {
  if (path.empty()) return;
  std::ofstream(path) << j.dump(2) << "\n";
}

/// Real-time mode: lock memory and take SCHED_FIFO at `priority` where the system allows; returns the warning
/// (empty when both succeeded). Lockstep needs neither.
inline std::string enter_realtime(const ServiceOptions& o, int priority) {
  if (o.mode != "realtime") return {};
  std::string warning;
  if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) warning += "memory not locked; ";
  sched_param sp{};
  sp.sched_priority = priority;
  if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0) warning += "SCHED_FIFO not available; ";
  if (!warning.empty()) std::fprintf(stderr, "helisim: warning: %srunning best effort\n", warning.c_str());
  return warning;
}

/// The loop of a service that answers one input stream: for every input sample of this run, `compute(in, out)`
/// fills the output, which is published: it is the frame's frame_done (compute returns false to skip it: then
/// frame_done is published instead). Ends after the frame the clock
/// marks as the last, or when no input came for the idle timeout (the dynamics is gone). Returns the statistics.
/// A sample more than this many frames behind the clock is history from before the service joined.
inline constexpr long long kLateJoinFrames = 2;
/// The longest a starting service waits for the clock's first sample before it answers its input [s].
inline constexpr double kClockWait_s = 2.0;
/// The longest a service that answered the last frame stays for the dynamics to leave [s] (above its resend period).
inline constexpr double kLinger_s = 2.0;

template <class In, class Out, class Compute>
nlohmann::json react(const ServiceOptions& o, helisim_msg_ServiceId id, const dds::Participant& p, const Topics& t,
                     const dds::Reader<In>& in, const dds::Writer<Out>& out, Compute compute) {
  const dds::Reader<helisim_msg_FrameClock> clock(p, t.frame_clock, t.qos.latest);
  // frame_done, for a frame without an answer, in the roles that may write it (registry.hpp).
  const auto& writes = role(id).writes;
  std::optional<dds::Writer<helisim_msg_FrameDone>> done;
  if (std::find(writes.begin(), writes.end(), names::kFrameDone) != writes.end()) done.emplace(p, t.frame_done, t.qos.done);
  HealthReporter health(p, t, id, o.run_id);
  for (const double until = monotonic_s() + o.join_timeout_s; monotonic_s() < until && !stop_requested().load();) {
    if (out.matched_readers() >= o.expect_output_readers) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  const Announcer announcer(p, t, announcement(id, o.run_id));
  double previous_arrival = -1.0;
  unsigned long long frames = 0, skipped = 0, last_frame = 0, history_skipped = 0, deadline_misses = 0;
  const bool realtime = o.mode == "realtime";
  long long stop_frame = -1;
  std::atomic<long long> clock_frame{-1};
  double last_activity = monotonic_s(), first_answer_s = -1.0;
  Percentiles latency_us(1 << 20);
  std::mutex busy;  // the listener's thread and this one both drain the input
  In sample;
  Out result;
  bool last_written = false;  // the newest frame's answer was published (compute returned true)
  unsigned long long answered_again = 0;
  helisim_msg_FrameClock tick{};
  // The dynamics' newest frame, as far as this service has heard (the clock reader keeps only the latest).
  auto read_clock = [&] {
    if (!clock.take_latest(tick) || tick.run_id != o.run_id) return false;
    clock_frame.store(std::max(clock_frame.load(), static_cast<long long>(tick.stamp.frame)));
    if (tick.stopping) stop_frame = static_cast<long long>(tick.stamp.frame);
    return true;
  };
  // Answers everything waiting: compute, publish, frame_done, health. No allocation (preallocated statistics).
  auto drain = [&] {
    const std::lock_guard<std::mutex> lock(busy);
    if (frames == 0) {
      // The late-join rule below needs the clock's frame. A restarted service may receive the input's history
      // before the clock's sample: the input then waits in its reader (this thread's next look, within 5 ms, takes
      // it). Bounded, for a dynamics that publishes no clock: after kClockWait_s from the start it answers anyway.
      read_clock();
      if (clock_frame.load() < 0 && monotonic_s() - o.started_s < kClockWait_s) return;
    }
    while (in.take(&sample, 1) == 1) {
      if (sample.run_id != o.run_id) continue;
      // A service that (re)joins a running frame gets the writers' history first: frames the dynamics has long
      // passed are skipped, not answered (answering them would only feed old samples into the service's state).
      // Once it has answered a frame it answers every later one, however late (a stall of the machine must not
      // turn into missed frames).
      if (frames == 0 && static_cast<long long>(sample.stamp.frame) + kLateJoinFrames < clock_frame.load()) {
        ++history_skipped;
        continue;
      }
      // The dynamics sends a slow frame again (lockstep, every 0.5 s): the newest frame gets its answer again,
      // unchanged and not recomputed (a reader whose shared-memory connection was still being made when the first
      // answer went out gets it now; the service's state does not see the frame twice). Older frames are ignored.
      if (frames > 0 && sample.stamp.frame <= last_frame) {
        if (sample.stamp.frame == last_frame) {
          if (last_written)
            out.write(result);
          else if (done)
            publish_done(*done, id, sample.stamp, o.run_id);
          ++answered_again;
        }
        continue;
      }
      const double start = monotonic_s();
      result = Out{};
      last_written = compute(sample, result);
      if (last_written) {
        result.run_id = o.run_id;
        out.write(result);
      } else {
        ++skipped;
        if (done) publish_done(*done, id, sample.stamp, o.run_id);
      }
      const double processing_us = (monotonic_s() - start) * 1e6;
      latency_us.add(processing_us);
      // A reactive service's period jitter is that of its input's arrivals (meaningful in real time), against the
      // frame clock's period.
      const double period_us = tick.dt_s * 1e6;
      const double period_error_us =
          previous_arrival < 0.0 || period_us <= 0.0 ? 0.0 : std::abs((start - previous_arrival) * 1e6 - period_us);
      previous_arrival = start;
      // Real time: an answer that took longer than a frame period missed its frame's deadline.
      const bool missed = realtime && period_us > 0.0 && processing_us > period_us;
      deadline_misses += missed ? 1 : 0;
      health.frame(sample.stamp, period_error_us, processing_us, missed, skipped);
      if (frames == 0) first_answer_s = monotonic_s();
      ++frames;
      last_frame = sample.stamp.frame;
      last_activity = monotonic_s();
    }
  };
  // Inputs are answered on the receiving thread; this thread looks at the clock, the end and the idle bound every
  // kWatchPeriod (it is not woken by every clock sample: in lockstep that would be thousands of wake-ups a second
  // for nothing). Over iceoryx shared memory Cyclone 0.10 does not release the chunks a sample taken inside a
  // listener held (TOO_MANY_CHUNKS_HELD_IN_PARALLEL): there this thread drains the input after a waitset wake-up.
  constexpr auto kWatchPeriod = std::chrono::milliseconds(5);
  std::unique_ptr<dds::DataAvailableListener> listener;
  dds::WaitSet waitset(p);
  if (in.shared_memory())
    waitset.attach(in);
  else
    listener = std::make_unique<dds::DataAvailableListener>(in, drain);
  bool completed = false;
  for (;;) {
    if (listener)
      std::this_thread::sleep_for(kWatchPeriod);  // a waitset with nothing attached does not wait
    else
      waitset.wait(kWatchPeriod);
    drain();  // anything that arrived before the listener was attached
    const std::lock_guard<std::mutex> lock(busy);
    if (read_clock()) last_activity = monotonic_s();
    completed = stop_frame >= 0 && frames > 0 && last_frame >= static_cast<unsigned long long>(stop_frame);
    // Before the first frame the dynamics may still be waiting for the other roles to join; after a stopping clock
    // the last frame's input has 1 s to come (none comes after a failed start-up).
    const double idle_bound_s = stop_frame >= 0          ? std::min(1.0, o.idle_timeout_s)
                                : clock_frame.load() < 0 ? o.join_timeout_s + o.idle_timeout_s
                                                         : o.idle_timeout_s;
    if (completed || monotonic_s() - last_activity > idle_bound_s || stop_requested().load()) break;
  }
  // The last answer may not have reached the dynamics yet: over iceoryx a sample whose writer's participant is
  // deleted before the reader has taken it in can be dropped, and the dynamics then sends the frame again. Stay,
  // answering it, until the dynamics has left (the clock's writer unmatched), at most kLinger_s.
  if (completed)
    for (const double until = monotonic_s() + kLinger_s;
         monotonic_s() < until && clock.matched_writers() > 0 && !stop_requested().load();) {
      if (listener)
        std::this_thread::sleep_for(kWatchPeriod);
      else
        waitset.wait(kWatchPeriod);
      drain();
    }
  const std::lock_guard<std::mutex> lock(busy);
  return {{"frames_done", frames}, {"last_frame", last_frame}, {"skipped", skipped}, {"completed", completed},
          {"history_skipped", history_skipped}, {"answered_again", answered_again}, {"processing_us", latency_us.summary()},
          {"deadline_misses", deadline_misses},
          {"joined_after_s", first_answer_s < 0.0 ? -1.0 : first_answer_s - o.started_s},
          {"realtime_warning", o.realtime_warning}};
}

/// Runs a service's main inside the error handling every service shares: bad options and InputError exit
/// kExitBadInput, DDS failures kExitDds, any other exception kExitRunFailed; `body` returns the status otherwise.
template <class Body>
int service_main(const char* name, CLI::App& app, int argc, char** argv, Body body) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return kExitBadInput;
  }
  try {
    return body();
  } catch (const InputError& e) {
    std::fprintf(stderr, "%s: %s\n", name, e.what());
    return kExitBadInput;
  } catch (const std::invalid_argument& e) {  // the libraries' checks of their input
    std::fprintf(stderr, "%s: %s\n", name, e.what());
    return kExitBadInput;
  } catch (const dds::Error& e) {
    std::fprintf(stderr, "%s: DDS: %s\n", name, e.what());
    return kExitDds;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: failed: %s\n", name, e.what());
    return kExitRunFailed;
  } catch (...) {
    std::fprintf(stderr, "%s: failed: an unknown exception\n", name);
    return kExitRunFailed;
  }
}

}  // namespace helisim::runtime
