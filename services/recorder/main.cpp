// helisim-recorder: subscribes every topic and writes one HDF5 dataset per run (dataset_writer.hpp): one compound
// table per topic, named after it ("helisim_truth", ...), each row `frame`, `sim_time_s`, `receive_wall_time_s`, then
// the topic's fields (recorder_rows.hpp declares them); the parameters, scenario, software version and seed as
// attributes. Never overwrites a file.
#include <malloc.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <fstream>
#include <sstream>
#include <vector>

#include "dataset_writer.hpp"
#include "helisim/config_io/config_io.hpp"
#include "recorder_rows.hpp"
#include "service.hpp"

namespace {

using helisim::recorder::ActuatorRow;
using helisim::recorder::ClockRow;
using helisim::recorder::DatasetWriter;
using helisim::recorder::DoneRow;
using helisim::recorder::EnvironmentRow;
using helisim::recorder::RangingRow;
using helisim::recorder::SensorRow;
using helisim::recorder::TableHandle;
using helisim::recorder::TableSchema;
using helisim::recorder::TruthRow;

constexpr std::size_t kFlushFrames = 100;  ///< the file is flushed every second of frames
constexpr std::size_t kTrackedFrames = std::size_t{1} << 26;  ///< frames whose rows are kept once (7.7 days at 100 Hz)

/// A topic's table in the file, its row type `Row` declared in recorder_rows.hpp.
template <class Row>
struct Table {
  TableSchema schema = Row::schema();
  TableHandle handle{};
  std::size_t rows_per_frame = 1;
  long long copied = -1;  ///< the newest frame copied from the earlier recorder's file (-1: none)
  long long newest = -1;  ///< the newest frame written
  /// Frames written, by frame: a stream's samples can arrive out of order (a writer matched late delivers its
  /// history after live samples), and every one of them is written once. 2^16 frames (11 min at 100 Hz) reserved.
  std::vector<unsigned char> written = std::vector<unsigned char>(std::size_t{1} << 16, 0);
  unsigned long long late_rows = 0;  ///< rows written after a newer frame's (the table is sorted at the end)

  /// Whether the answer for `frame` is to be written: it is not in the earlier recorder's file (`copied`), and it
  /// is not an answer again to a frame already written (a restarted service answers the last frames of its
  /// predecessor; the row kept is the first, the one the other services used). Marks it written.
  bool new_answer(unsigned long long frame, unsigned long long& repeated_rows) {
    const auto f = static_cast<long long>(frame);
    if (f <= copied) return false;
    if (frame < written.size() && written[frame]) {
      ++repeated_rows;
      return false;
    }
    if (frame < kTrackedFrames) {  // a frame beyond is written as it comes (no answer lies that far ahead)
      if (frame >= written.size()) written.resize(std::min<std::size_t>(kTrackedFrames, std::max<std::size_t>(frame + 1, 2 * written.size())), 0);
      written[frame] = 1;
    }
    if (f < newest) ++late_rows;
    newest = std::max(newest, f);
    return true;
  }

  /// Frames in [0, last] neither written nor copied.
  unsigned long long missing_frames(long long last) const {
    unsigned long long missing = 0;
    for (long long f = copied + 1; f <= last; ++f)
      if (static_cast<std::size_t>(f) >= written.size() || !written[static_cast<std::size_t>(f)]) ++missing;
    return missing;
  }

  /// Rows that came out of frame order are put in it before the file closes.
  void sort_if_late(DatasetWriter& writer) const {
    if (late_rows > 0) writer.sort_rows(handle, offsetof(Row, frame));
  }

  /// Adds the empty table to `writer`. One chunk holds the rows of one flush period (kFlushFrames frames): a flush
  /// then writes whole chunks, and never recompresses a partly filled chunk of older rows (with 1024-row chunks that
  /// cost more CPU than the rest of the recorder together).
  void add(DatasetWriter& writer, int gzip_level) {
    handle = writer.add_table(Row::kTable, schema, sizeof(Row), {kFlushFrames * rows_per_frame, gzip_level});
  }

  /// A restarted recorder's new file starts with every row the earlier recorder's file holds (`from`, left as it
  /// was); `copied` becomes the newest frame copied, so that the DDS history received again is not written twice.
  /// An unreadable earlier file (a crash between flushes) is reported in `warning` and skipped: the history still
  /// arrives.
  void copy_earlier_rows(DatasetWriter& writer, const std::string& from, unsigned long long& copied_rows,
                         std::string& warning) {
    if (from.empty()) return;
    try {
      const std::vector<Row> rows = helisim::recorder::read_records<Row>(from, Row::kTable, schema);
      if (!rows.empty()) writer.append(handle, rows.data(), rows.size());
      copied_rows += rows.size();
      for (const Row& r : rows) copied = std::max(copied, static_cast<long long>(r.frame));
    } catch (const helisim::recorder::DatasetError& e) {
      warning += std::string(e.what()) + "; ";
    }
  }

  /// Writes the row of `sample`, received now: built on the stack and copied into the table's chunk buffer (no
  /// allocation per row).
  void write(DatasetWriter& writer, const typename Row::Sample& sample) const {
    Row r{};
    r.fill(sample, helisim::runtime::wall_time_s());
    writer.append_record(handle, r);
  }
};


}  // namespace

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
  int gzip_level = 1;
  app.add_option("--gzip-level", gzip_level, "gzip level of every table, 0-9 (0: uncompressed)")->check(CLI::Range(0, 9));
  return service_main("helisim-recorder", app, argc, argv, [&]() -> int {
    // zlib allocates and clears its ~300 KB of state for every chunk it compresses: keep freed memory in the heap
    // (glibc would return it to the system, and every chunk would fault it back in page by page).
    mallopt(M_MMAP_THRESHOLD, 32 << 20);
    mallopt(M_TRIM_THRESHOLD, 256 << 20);
    const std::string path = helisim::recorder::next_free_path(out);
    helisim::recorder::Metadata meta;
    meta.text = {{"software", "helisim 0.1.0"},     {"scenario", scenario}, {"mode", o.mode},
                 {"parameters", helisim::to_vehicle_text(helisim::config_io::load_vehicle({params, wind_from, overrides}),
                                                         "the vehicle of this run: " + params)},
                 {"parameter_source", params},
                 {"run_id", std::to_string(o.run_id)}};
    meta.numbers = {{"seed", double(seed)}};
    if (!continue_from.empty()) meta.text.push_back({"continues_from", continue_from});
    DatasetWriter writer = [&] {  // a file that cannot be created is bad input (--out)
      try {
        return DatasetWriter::create(path, meta);
      } catch (const helisim::recorder::DatasetError& e) {
        throw InputError(std::string("--out: ") + e.what());
      }
    }();
    // Written now as well as at the end: if this recorder is killed, its successor learns the file to continue.
    write_summary(o.summary_path, {{"service", "recorder"}, {"dataset", path}, {"completed", false}});

    Table<TruthRow> truth_table;
    Table<SensorRow> sensor_table;
    Table<RangingRow> ranging_table;
    Table<ActuatorRow> actuator_table;
    Table<ClockRow> clock_table;
    Table<DoneRow> done_table;
    done_table.rows_per_frame = 4;  // frame_done has a row per service and frame
    Table<EnvironmentRow> environment_table;
    const auto each_table = [&](auto f) {
      f(truth_table);
      f(sensor_table);
      f(ranging_table);
      f(actuator_table);
      f(clock_table);
      f(done_table);
      f(environment_table);
    };
    each_table([&](auto& table) { table.add(writer, gzip_level); });
    unsigned long long copied_rows = 0;
    std::string continue_warning;
    each_table([&](auto& table) { table.copy_earlier_rows(writer, continue_from, copied_rows, continue_warning); });
    if (!continue_warning.empty())
      std::fprintf(stderr, "helisim-recorder: warning: --continue-from: %s\n", continue_warning.c_str());
    writer.flush();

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
    const helisim::dds::Writer<helisim_msg_FrameDone> done_out(p, t.frame_done, t.qos.done);
    HealthReporter health(p, t, helisim_msg_SERVICE_RECORDER, o.run_id);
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
    for (;;) {
      waitset.wait(std::chrono::milliseconds(10));
      bool got = false;
      helisim_msg_VehicleTruth s;
      while (truth.take(&s, 1) == 1) {
        if (s.run_id != o.run_id || static_cast<long long>(s.stamp.frame) <= truth_table.copied) continue;
        if (truth_rows > 0 && s.stamp.frame <= last_truth) {  // a frame the dynamics sent again: answered again
          if (s.stamp.frame == last_truth) publish_done(done_out, helisim_msg_SERVICE_RECORDER, s.stamp, o.run_id);
          continue;
        }
        truth_table.write(writer, s);
        ++rows, ++truth_rows, got = any = true;
        if (first_truth_s < 0.0) first_truth_s = monotonic_s();
        last_truth = s.stamp.frame;
        // Every second, the complete chunks (a second of rows each) reach the file: a recorder killed now loses at
        // most the last two seconds, and its successor gets them back from the writers' 10 s of history
        // (topics.hpp).
        if (s.stamp.frame % kFlushFrames == 0) writer.flush_complete_chunks();
        publish_done(done_out, helisim_msg_SERVICE_RECORDER, s.stamp, o.run_id);
        // The period jitter is that of the truth's arrivals against the clock's frame period (0 until both known).
        const double now = monotonic_s();
        const bool known = previous_arrival >= 0.0 && frame_period_us > 0.0;
        health.frame(s.stamp, known ? std::abs((now - previous_arrival) * 1e6 - frame_period_us) : 0.0, 0.0, false, 0);
        previous_arrival = now;
      }
      helisim_msg_SensorSample ss;
      while (sensors.take(&ss, 1) == 1) {
        if (ss.run_id != o.run_id || !sensor_table.new_answer(ss.stamp.frame, repeated_rows)) continue;
        sensor_table.write(writer, ss);
        ++rows, got = true;
      }
      helisim_msg_Ranging rs;
      while (ranging.take(&rs, 1) == 1) {
        if (rs.run_id != o.run_id || !ranging_table.new_answer(rs.stamp.frame, repeated_rows)) continue;
        ranging_table.write(writer, rs);
        ++rows, got = true;
      }
      helisim_msg_ActuatorCommand as;
      while (actuators.take(&as, 1) == 1) {
        if (as.run_id != o.run_id || !actuator_table.new_answer(as.stamp.frame, repeated_rows)) continue;
        actuator_table.write(writer, as);
        ++rows, got = true;
      }
      helisim_msg_FrameClock cs;
      while (clock.take(&cs, 1) == 1) {
        if (cs.run_id != o.run_id) continue;
        if (std::isfinite(cs.dt_s) && cs.dt_s > 0.0) frame_period_us = cs.dt_s * 1e6;
        if (cs.stopping) stop_frame = static_cast<long long>(cs.stamp.frame);
        if (clock_rows > 0 && static_cast<long long>(cs.stamp.frame) <= last_clock) continue;  // sent again
        if (static_cast<long long>(cs.stamp.frame) <= clock_table.copied) continue;
        clock_table.write(writer, cs);
        ++clock_rows, last_clock = static_cast<long long>(cs.stamp.frame);
        ++rows, got = true;
      }
      helisim_msg_EnvironmentSample es;
      while (environment.take(&es, 1) == 1) {
        if (es.run_id != o.run_id || static_cast<long long>(es.stamp.frame) <= environment_table.copied) continue;
        environment_table.write(writer, es);
        ++rows;
      }
      helisim_msg_FrameDone ds;
      while (done_in.take(&ds, 1) == 1) {
        if (ds.run_id != o.run_id || static_cast<long long>(ds.stamp.frame) <= done_table.copied) continue;
        done_table.write(writer, ds);
        ++rows;
      }
      if (got) last_activity = monotonic_s();
      // After the last frame: drain what is still in flight (the last commands), then close. Quickly when every
      // running producer's last frame is in (a stream with no writer has none to wait for), else after 0.3 s idle.
      const double idle = monotonic_s() - last_activity;
      const auto has_last = [&](long long newest, int writers) { return writers == 0 || newest >= stop_frame; };
      const bool last_frame_in = stop_frame >= 0 && any && last_truth >= static_cast<unsigned long long>(stop_frame);
      const bool streams_in = has_last(sensor_table.newest, sensors.matched_writers()) &&
                              has_last(ranging_table.newest, ranging.matched_writers()) &&
                              has_last(actuator_table.newest, actuators.matched_writers());
      if (last_frame_in && idle > (streams_in ? 0.02 : 0.3)) break;
      // Before the first truth the dynamics may still be waiting for the roles to join; after a stopping clock with
      // no frame to come (a failed start-up), 1 s.
      if (idle > (stop_frame >= 0 ? std::min(1.0, o.idle_timeout_s) : any ? o.idle_timeout_s : o.join_timeout_s + o.idle_timeout_s) ||
          stop_requested().load())
        break;
    }
    sensor_table.sort_if_late(writer);
    ranging_table.sort_if_late(writer);
    actuator_table.sort_if_late(writer);
    writer.close();
    const long long last_frame = static_cast<long long>(last_truth);
    const nlohmann::json late_rows = {{"sensors", sensor_table.late_rows},
                                      {"ranging", ranging_table.late_rows},
                                      {"actuators", actuator_table.late_rows}};
    const nlohmann::json missing_frames = {{"sensors", sensor_table.missing_frames(last_frame)},
                                           {"ranging", ranging_table.missing_frames(last_frame)},
                                           {"actuators", actuator_table.missing_frames(last_frame)}};
    const bool completed = stop_frame >= 0 && any && last_truth >= static_cast<unsigned long long>(stop_frame);
    nlohmann::json stats = {{"service", "recorder"},     {"dataset", path},          {"rows", rows},
                            {"frames_done", truth_rows},  {"last_frame", last_truth}, {"completed", completed},
                            {"continues_from", continue_from}, {"copied_rows", copied_rows},
                            {"repeated_rows", repeated_rows},
                            {"late_rows", late_rows},
                            {"missing_frames", missing_frames},
                            {"continue_warning", continue_warning},
                            {"joined_after_s", first_truth_s < 0.0 ? -1.0 : first_truth_s - o.started_s}};
    write_summary(o.summary_path, stats);
    return completed ? 0 : 4;
  });
}
