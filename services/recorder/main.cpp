// helisim-recorder: subscribes every topic and writes one HDF5 dataset per run (dataset_writer.hpp): one compound
// table per topic, named after it ("helisim_truth", ...), each row `frame`, `sim_time_s`, `receive_wall_time_s`, then
// the topic's fields (recorder_rows.hpp declares them); the parameters, scenario, software version and seed as
// attributes. Never overwrites a file.
#include <malloc.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "dataset_writer.hpp"
#include "recording.hpp"
#include "service.hpp"

using helisim::recorder::kFlushFrames;
constexpr std::size_t kCommandRuns = 512;  ///< runs of frames without a fresh command kept for the summary
constexpr std::size_t kMissingRuns = 512;  ///< runs of missing frames per stream in the summary

int main(int argc, char** argv) {
  using namespace helisim::runtime;
  CLI::App app{"helisim-recorder: every topic into an HDF5 dataset"};
  ServiceOptions o;
  o.realtime_priority = 40;  // below the frame's producers
  add_service_options(app, o);
  std::string out = "out/helisim-run.h5", scenario = "builtin:default", params = "r50";
  long seed = 1;
  std::string continue_from;
  app.add_option("--out", out, "dataset path (never overwritten: .1, .2, ... are inserted)");
  app.add_option("--continue-from", continue_from,
                 "a restarted recorder: the earlier recorder's file, whose rows the new file starts with (it is only read)");
  app.add_option("--scenario", scenario, "scenario name, for the metadata");
  app.add_option("--params", params, "parameter file or preset, for the metadata");
  std::vector<std::string> overrides;
  std::string wind_from;
  app.add_option("--set", overrides, "the run's overrides, for the metadata (the resolved parameter file)");
  app.add_option("--wind-from", wind_from, "the scenario whose [wind] table the run flies, for the metadata")
      ->check(CLI::ExistingFile);
  app.add_option("--seed", seed, "seed, for the metadata");
  std::vector<std::string> expect;
  app.add_option("--expect", expect,
                 "roles whose streams to match before announcing (sensors, terrain, controller): a run's frames start "
                 "only after the recorder announced, so no early sample reaches it as history out of order");
  std::string compression = "1";
  app.add_option("--compression", compression, "every table's storage: 0 (uncompressed), 1-9 (gzip level) or lz4")
      ->check(CLI::IsMember({"0", "1", "2", "3", "4", "5", "6", "7", "8", "9", "lz4"}));
  return service_main("helisim-recorder", app, argc, argv, [&]() -> int {
    // zlib allocates and clears its ~300 KB of state for every chunk it compresses: keep freed memory in the heap
    // (glibc would return it to the system, and every chunk would fault it back in page by page).
    mallopt(M_MMAP_THRESHOLD, 32 << 20);
    mallopt(M_TRIM_THRESHOLD, 256 << 20);
    helisim::recorder::TableOptions storage;
    helisim::recorder::parse_compression(compression, storage);
    if (storage.lz4 && !helisim::recorder::lz4_available())
      throw InputError("--compression lz4: the LZ4 filter (HDF5 plugin 32004, Debian package hdf5-filter-plugin) is "
                       "not installed");
    const std::string path = helisim::recorder::next_free_path(out);
    helisim::recorder::RunDescription run;
    run.scenario = scenario, run.params = params, run.wind_from = wind_from, run.mode = o.mode;
    run.continue_from = continue_from, run.overrides = overrides, run.run_id = o.run_id, run.seed = seed;
    const helisim::recorder::Metadata meta = helisim::recorder::run_metadata(run);
    helisim::recorder::DatasetWriter file = [&] {  // a file that cannot be created is bad input (--out)
      try {
        return helisim::recorder::DatasetWriter::create(path, meta);
      } catch (const helisim::recorder::DatasetError& e) {
        throw InputError(std::string("--out: ") + e.what());
      }
    }();
    // Written now as well as at the end: if this recorder is killed, its successor learns the file to continue.
    write_summary(o.summary_path, {{"service", "recorder"}, {"dataset", path}, {"completed", false}});
    helisim::recorder::Recording rec(std::move(file), storage, continue_from);
    helisim::recorder::DatasetWriter& writer = rec.writer;
    auto& truth_table = rec.truth;
    auto& sensor_table = rec.sensors;
    auto& ranging_table = rec.ranging;
    auto& actuator_table = rec.actuators;
    auto& clock_table = rec.clock;
    auto& done_table = rec.done;
    auto& environment_table = rec.environment;
    auto& pilot_table = rec.pilot;
    const unsigned long long copied_rows = rec.copied_rows;
    const std::string& continue_warning = rec.continue_warning;
    if (!continue_warning.empty())
      std::fprintf(stderr, "helisim-recorder: warning: --continue-from: %s\n", continue_warning.c_str());

    const helisim::dds::Participant p(o.domain);
    const Topics t(p);
    const helisim::dds::Reader<helisim_msg_VehicleTruth> truth(p, t.truth, t.qos.stream);
    const helisim::dds::Reader<helisim_msg_SensorSample> sensors(p, t.sensors, t.qos.stream);
    const helisim::dds::Reader<helisim_msg_Ranging> ranging(p, t.ranging, t.qos.stream);
    const helisim::dds::Reader<helisim_msg_ActuatorCommand> actuators(p, t.actuators, t.qos.stream);
    // The recorder keeps every clock sample (the other services need only the latest).
    const helisim::dds::Reader<helisim_msg_FrameClock> clock(p, t.frame_clock, t.qos.stream);
    const helisim::dds::Reader<helisim_msg_FrameDone> done_in(p, t.frame_done, t.qos.done_in);
    const helisim::dds::Reader<helisim_msg_EnvironmentSample> environment(p, t.environment, t.qos.stream);
    const helisim::dds::Reader<helisim_msg_PilotCommand> pilot(p, t.pilot, t.qos.stream);
    const helisim::dds::Writer<helisim_msg_FrameDone> done_out(p, t.frame_done, t.qos.done);
    HealthReporter health(p, t, helisim_msg_SERVICE_RECORDER, o.run_id);
    // Bounded: a role that never appears is the dynamics' to report (its join timeout names it).
    const auto expected = [&](const char* role) { return std::find(expect.begin(), expect.end(), role) != expect.end(); };
    for (const double until = monotonic_s() + o.join_timeout_s; monotonic_s() < until && !stop_requested().load();) {
      if ((!expected("sensors") || sensors.matched_writers() > 0) && (!expected("terrain") || ranging.matched_writers() > 0) &&
          (!expected("controller") || actuators.matched_writers() > 0) && done_in.matched_writers() >= 1)
        break;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    const Announcer announcer(p, t, announcement(helisim_msg_SERVICE_RECORDER, o.run_id));
    double previous_arrival = -1.0;
    double frame_period_us = -1.0;  // the clock's dt_s; unknown until its first sample
    helisim::dds::WaitSet waitset(p);
    // Lockstep: woken by the frame's truth only; the frame's other samples are taken with it or with the next truth
    // (every reader keeps its history), so the recorder wakes once a frame instead of once a sample. Real time:
    // woken by every sample, so that a row's receive_wall_time_s is when it arrived (within the wake-up latency).
    waitset.attach(truth);
    if (o.mode == "realtime") {
      waitset.attach(sensors);
      waitset.attach(ranging);
      waitset.attach(actuators);
      waitset.attach(clock);
    }

    unsigned long long clock_rows = 0;
    long long last_clock = -1;
    unsigned long long rows = 0, truth_rows = 0, last_truth = truth_table.copied >= 0 ? truth_table.copied : 0;
    long long stop_frame = -1;
    double last_activity = monotonic_s(), first_truth_s = -1.0;
    bool any = truth_table.copied >= 0;
    unsigned long long repeated_rows = 0;
    // The frames of the truth received that flew no fresh command (the safe one, or an older one held), as runs:
    // what a stall or a partition of the controller's host cost.
    helisim::recorder::FrameRuns<kCommandRuns> safe_runs, held_runs;
    // The acknowledgements (registry.hpp): frame_done of every kObserverAckFrames-th frame and of the last one.
    // Its own rows of the frame_done table are written as they are published (a frame the dynamics sends again is
    // acknowledged again, not written twice).
    long long acknowledged = -1;
    helisim_msg_Stamp last_stamp{};
    const auto acknowledge = [&](const helisim_msg_Stamp& stamp, bool again) {
      publish_done(done_out, helisim_msg_SERVICE_RECORDER, stamp, o.run_id);
      if (again) return;
      helisim_msg_FrameDone d{};
      d.stamp = stamp;
      d.stamp.frame_id = helisim_msg_FRAME_NONE;
      d.service = helisim_msg_SERVICE_RECORDER;
      d.run_id = o.run_id;
      if (static_cast<long long>(stamp.frame) > done_table.copied) done_table.write(writer, d, wall_time_s()), ++rows;
      acknowledged = static_cast<long long>(stamp.frame);
    };
    for (;;) {
      waitset.wait(std::chrono::milliseconds(10));
      bool got = false;
      helisim_msg_VehicleTruth s;
      while (truth.take(&s, 1) == 1) {
        if (s.run_id != o.run_id || static_cast<long long>(s.stamp.frame) <= truth_table.copied) continue;
        if (truth_rows > 0 && s.stamp.frame <= last_truth) {  // a frame the dynamics sent again: answered again
          if (s.stamp.frame == last_truth) acknowledge(s.stamp, true);
          continue;
        }
        truth_table.write(writer, s, wall_time_s());
        if (s.stamp.frame > 0 && s.command_frame == helisim_msg_COMMAND_FRAME_SAFE)
          safe_runs.note(static_cast<long long>(s.stamp.frame));
        else if (s.stamp.frame > 0 && s.command_frame + 1 < s.stamp.frame)
          held_runs.note(static_cast<long long>(s.stamp.frame));
        ++rows, ++truth_rows, got = any = true;
        if (first_truth_s < 0.0) first_truth_s = monotonic_s();
        last_truth = s.stamp.frame;
        // Every second, the complete chunks (a second of rows each) reach the file: a recorder killed now loses at
        // most the last two seconds, and its successor gets them back from the writers' 10 s of history
        // (topics.hpp).
        if (s.stamp.frame % kFlushFrames == 0) writer.flush_complete_chunks();
        last_stamp = s.stamp;
        if (helisim::recorder::acknowledges(s.stamp.frame, stop_frame)) acknowledge(s.stamp, false);
        // The period jitter is that of the truth's arrivals against the clock's frame period (0 until both known).
        const double now = monotonic_s();
        const bool known = previous_arrival >= 0.0 && frame_period_us > 0.0;
        health.frame(s.stamp, known ? std::abs((now - previous_arrival) * 1e6 - frame_period_us) : 0.0, 0.0, false, 0);
        previous_arrival = now;
      }
      helisim_msg_SensorSample ss;
      while (sensors.take(&ss, 1) == 1) {
        if (ss.run_id != o.run_id || !sensor_table.new_answer(ss.stamp.frame, repeated_rows)) continue;
        sensor_table.write(writer, ss, wall_time_s());
        ++rows, got = true;
      }
      helisim_msg_Ranging rs;
      while (ranging.take(&rs, 1) == 1) {
        if (rs.run_id != o.run_id || !ranging_table.new_answer(rs.stamp.frame, repeated_rows)) continue;
        ranging_table.write(writer, rs, wall_time_s());
        ++rows, got = true;
      }
      helisim_msg_ActuatorCommand as;
      while (actuators.take(&as, 1) == 1) {
        if (as.run_id != o.run_id || !actuator_table.new_answer(as.stamp.frame, repeated_rows)) continue;
        actuator_table.write(writer, as, wall_time_s());
        ++rows, got = true;
      }
      helisim_msg_FrameClock cs;
      while (clock.take(&cs, 1) == 1) {
        if (cs.run_id != o.run_id) continue;
        if (std::isfinite(cs.dt_s) && cs.dt_s > 0.0) frame_period_us = cs.dt_s * 1e6;
        if (cs.stopping) stop_frame = static_cast<long long>(cs.stamp.frame);
        if (clock_rows > 0 && static_cast<long long>(cs.stamp.frame) <= last_clock) continue;  // sent again
        if (static_cast<long long>(cs.stamp.frame) <= clock_table.copied) continue;
        clock_table.write(writer, cs, wall_time_s());
        ++clock_rows, last_clock = static_cast<long long>(cs.stamp.frame);
        ++rows, got = true;
      }
      helisim_msg_EnvironmentSample es;
      while (environment.take(&es, 1) == 1) {
        if (es.run_id != o.run_id || static_cast<long long>(es.stamp.frame) <= environment_table.copied) continue;
        environment_table.write(writer, es, wall_time_s());
        ++rows;
      }
      helisim_msg_PilotCommand pc;
      while (pilot.take(&pc, 1) == 1) {
        if (pc.run_id != o.run_id || !pilot_table.new_answer(pc.stamp.frame, repeated_rows)) continue;
        pilot_table.write(writer, pc, wall_time_s());
        ++rows;
      }
      helisim_msg_FrameDone ds;
      while (done_in.take(&ds, 1) == 1) {
        if (ds.run_id != o.run_id || ds.service == helisim_msg_SERVICE_RECORDER ||
            static_cast<long long>(ds.stamp.frame) <= done_table.copied)
          continue;
        done_table.write(writer, ds, wall_time_s());
        ++rows;
      }
      // The last frame is acknowledged once both its truth and the stopping clock are in, whichever came first.
      if (stop_frame >= 0 && truth_rows > 0 && static_cast<long long>(last_truth) >= stop_frame &&
          acknowledged < static_cast<long long>(last_truth))
        acknowledge(last_stamp, false);
      if (got) last_activity = monotonic_s();
      // After the last frame: drain what is still in flight (the last commands), then close. Quickly when every
      // running producer's last frame is in (a stream with no writer has none to wait for), else after 1 s idle: a
      // lost sample's repair (heartbeat, NACK, resend; each may be lost too) takes a few 100 ms heartbeat periods,
      // and Cyclone's writers linger 1 s for it (fault_campaign_test's 5 % loss lost actuators(500) at 0.3 s).
      const double idle = monotonic_s() - last_activity;
      const auto has_last = [&](long long newest, int writers) { return writers == 0 || newest >= stop_frame; };
      const bool last_frame_in = stop_frame >= 0 && any && last_truth >= static_cast<unsigned long long>(stop_frame);
      const bool streams_in = has_last(sensor_table.newest, sensors.matched_writers()) &&
                              has_last(ranging_table.newest, ranging.matched_writers()) &&
                              has_last(actuator_table.newest, actuators.matched_writers());
      // And not before the dynamics has left (its clock unmatched): a lost acknowledgement of the last frame gets
      // the frame resent, acknowledged again above (the idle bound below ends the wait for a dynamics that stays).
      if (last_frame_in && idle > (streams_in ? 0.02 : 1.0) && clock.matched_writers() == 0) break;
      // Before the first truth the dynamics may still be waiting for the roles to join; after a stopping clock with
      // no frame to come (a failed start-up), 1 s.
      if (idle > (stop_frame >= 0 ? std::min(1.0, o.idle_timeout_s) : any ? o.idle_timeout_s : o.join_timeout_s + o.idle_timeout_s) ||
          stop_requested().load())
        break;
    }
    sensor_table.sort_if_late(writer);
    ranging_table.sort_if_late(writer);
    actuator_table.sort_if_late(writer);
    pilot_table.sort_if_late(writer);
    writer.close();
    const long long last_frame = static_cast<long long>(last_truth);
    const nlohmann::json late_rows = {{"sensors", sensor_table.late_rows},
                                      {"ranging", ranging_table.late_rows},
                                      {"actuators", actuator_table.late_rows}};
    const nlohmann::json missing_frames = {{"sensors", sensor_table.missing_frames(last_frame)},
                                           {"ranging", ranging_table.missing_frames(last_frame)},
                                           {"actuators", actuator_table.missing_frames(last_frame)}};
    // Which frames were lost, and which flew no fresh command: runs [first, last], the first kMissingRuns per stream.
    nlohmann::json missing_runs = nlohmann::json::object(), missing_runs_left_out = nlohmann::json::object();
    const auto runs_json = [](const auto& runs, std::size_t n) {
      nlohmann::json a = nlohmann::json::array();
      for (std::size_t i = 0; i < n; ++i) a.push_back({runs[i].first, runs[i].second});
      return a;
    };
    const auto add_missing = [&](const char* stream, const auto& table) {
      unsigned long long left_out = 0;
      const auto runs = table.missing_runs(last_frame, kMissingRuns, left_out);
      missing_runs[stream] = runs_json(runs, runs.size());
      missing_runs_left_out[stream] = left_out;
    };
    add_missing("sensors", sensor_table);
    add_missing("ranging", ranging_table);
    add_missing("actuators", actuator_table);
    const auto command_json = [&](const auto& r) {
      return nlohmann::json{{"frames", r.frames}, {"runs", runs_json(r.runs, r.count)}, {"runs_left_out", r.runs_left_out}};
    };
    const nlohmann::json command_runs = {{"safe", command_json(safe_runs)}, {"held", command_json(held_runs)}};
    const bool completed = stop_frame >= 0 && any && last_truth >= static_cast<unsigned long long>(stop_frame);
    nlohmann::json stats = {{"service", "recorder"},     {"dataset", path},          {"rows", rows},
                            {"frames_done", truth_rows},  {"last_frame", last_truth}, {"completed", completed},
                            {"continues_from", continue_from}, {"copied_rows", copied_rows},
                            {"repeated_rows", repeated_rows},
                            {"late_rows", late_rows},
                            {"missing_frames", missing_frames},
                            {"missing_frame_runs", missing_runs},
                            {"missing_frame_runs_left_out", missing_runs_left_out},
                            {"not_fresh_command_frames", command_runs},
                            {"continue_warning", continue_warning},
                            {"joined_after_s", first_truth_s < 0.0 ? -1.0 : first_truth_s - o.started_s}};
    // Which of its readers iceoryx carries: none under `helisim run --shm`, which starts the recorder on the loopback
    // (run.cpp), so that what it misses is sent again.
    nlohmann::json on_shared_memory = nlohmann::json::array();
    const auto note_shared_memory = [&](const auto& reader, const char* topic) {
      if (reader.shared_memory()) on_shared_memory.push_back(topic);
    };
    note_shared_memory(truth, names::kTruth), note_shared_memory(sensors, names::kSensors);
    note_shared_memory(ranging, names::kRanging), note_shared_memory(actuators, names::kActuators);
    note_shared_memory(clock, names::kFrameClock), note_shared_memory(environment, names::kEnvironment);
    note_shared_memory(pilot, names::kPilot);
    stats["readers_on_shared_memory"] = on_shared_memory;
    write_summary(o.summary_path, stats);
    return completed ? 0 : 4;
  });
}
