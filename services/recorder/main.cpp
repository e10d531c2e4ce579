// helisim-recorder: subscribes every topic and writes one HDF5 dataset per run (dataset_writer.hpp): one compound
// table per topic, named after it ("helisim_truth", ...), each row `frame`, `sim_time_s`, `receive_wall_time_s`, then
// the topic's fields; the parameters, scenario, software version and seed as attributes. Never overwrites a file.
#include <malloc.h>

#include <fstream>
#include <sstream>

#include "dataset_writer.hpp"
#include "helisim/config_io/config_io.hpp"
#include "service.hpp"

namespace {

using helisim::recorder::DatasetWriter;
using helisim::recorder::TableHandle;
using helisim::recorder::TableSchema;

constexpr std::size_t kFlushFrames = 100;  ///< the file is flushed every second of frames

#define ROW_HEADER                 \
  std::uint64_t frame;             \
  double sim_time_s;               \
  double receive_wall_time_s;

struct TruthRow {
  ROW_HEADER
  double position_ned_m[3], velocity_ned_m_s[3], velocity_body_m_s[3], quaternion_wxyz[4], euler_rad[3];
  double rates_body_rad_s[3], accel_body_m_s2[3], rotor_tilt_rad[4], thrust_mr_n, inflow_mr_m_s;
  double controls_applied_rad[4];
  std::uint64_t command_frame, rejected_commands, stale_frames;
  double ground_effect_thrust_ratio, hub_height_agl_m;
};
struct SensorRow {
  ROW_HEADER
  double gyro_rad_s[3], accel_m_s2[3], euler_rad[3], mag_body[3], gps_position_ned_m[3], gps_velocity_ned_m_s[3];
  std::uint8_t gps_valid;
};
struct RangingRow {
  ROW_HEADER
  double height_agl_m, range_m[8];
  std::uint8_t valid[8];
};
struct ActuatorRow {
  ROW_HEADER
  double coll_mr_rad, b1_rad, a1_rad, coll_tr_rad;
  std::uint32_t source;
};
struct ClockRow {
  ROW_HEADER
  double dt_s;
  std::uint32_t mode;
  std::uint8_t stopping;
};
struct EnvironmentRow {
  ROW_HEADER
  double wind_ned_m_s[3], gust_body_m_s[3], air_density_kg_m3;
};
struct DoneRow {
  ROW_HEADER
  std::uint32_t service;
};

#define F(schema, Row, member) HELISIM_SCHEMA_FIELD(schema, Row, member)

template <class Row>
TableSchema header_schema() {
  TableSchema s;
  F(s, Row, frame);
  F(s, Row, sim_time_s);
  F(s, Row, receive_wall_time_s);
  return s;
}

template <class Row>
void fill_header(Row& row, const helisim_msg_Stamp& stamp) {
  row.frame = stamp.frame;
  row.sim_time_s = stamp.sim_time_s;
  row.receive_wall_time_s = helisim::runtime::wall_time_s();
}

template <std::size_t N>
void copy(double (&to)[N], const double (&from)[N]) {
  for (std::size_t i = 0; i < N; ++i) to[i] = from[i];
}

/// A restarted recorder's new file starts with every row the earlier recorder's file holds (`from`, left as it was);
/// returns the newest frame copied (-1: none), so that the DDS history received again is not written twice. An
/// unreadable earlier file (a crash between flushes) is reported in `warning` and skipped: the history still arrives.
template <class Row>
long long copy_earlier_rows(DatasetWriter& writer, TableHandle table, const std::string& from, const std::string& name,
                            const TableSchema& schema, unsigned long long& copied, std::string& warning) {
  if (from.empty()) return -1;
  try {
    const std::vector<Row> rows = helisim::recorder::read_records<Row>(from, name, schema);
    if (!rows.empty()) writer.append(table, rows.data(), rows.size());
    copied += rows.size();
    long long newest = -1;
    for (const Row& r : rows) newest = std::max(newest, static_cast<long long>(r.frame));
    return newest;
  } catch (const helisim::recorder::DatasetError& e) {
    warning += std::string(e.what()) + "; ";
    return -1;
  }
}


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
    DatasetWriter writer = DatasetWriter::create(path, meta);
    // Written now as well as at the end: if this recorder is killed, its successor learns the file to continue.
    write_summary(o.summary_path, {{"service", "recorder"}, {"dataset", path}, {"completed", false}});

    TableSchema truth_schema = header_schema<TruthRow>();
    F(truth_schema, TruthRow, position_ned_m);
    F(truth_schema, TruthRow, velocity_ned_m_s);
    F(truth_schema, TruthRow, velocity_body_m_s);
    F(truth_schema, TruthRow, quaternion_wxyz);
    F(truth_schema, TruthRow, euler_rad);
    F(truth_schema, TruthRow, rates_body_rad_s);
    F(truth_schema, TruthRow, accel_body_m_s2);
    F(truth_schema, TruthRow, rotor_tilt_rad);
    F(truth_schema, TruthRow, thrust_mr_n);
    F(truth_schema, TruthRow, inflow_mr_m_s);
    F(truth_schema, TruthRow, controls_applied_rad);
    F(truth_schema, TruthRow, command_frame);
    F(truth_schema, TruthRow, rejected_commands);
    F(truth_schema, TruthRow, stale_frames);
    F(truth_schema, TruthRow, ground_effect_thrust_ratio);
    F(truth_schema, TruthRow, hub_height_agl_m);
    TableSchema sensor_schema = header_schema<SensorRow>();
    F(sensor_schema, SensorRow, gyro_rad_s);
    F(sensor_schema, SensorRow, accel_m_s2);
    F(sensor_schema, SensorRow, euler_rad);
    F(sensor_schema, SensorRow, mag_body);
    F(sensor_schema, SensorRow, gps_position_ned_m);
    F(sensor_schema, SensorRow, gps_velocity_ned_m_s);
    F(sensor_schema, SensorRow, gps_valid);
    TableSchema ranging_schema = header_schema<RangingRow>();
    F(ranging_schema, RangingRow, height_agl_m);
    F(ranging_schema, RangingRow, range_m);
    F(ranging_schema, RangingRow, valid);
    TableSchema actuator_schema = header_schema<ActuatorRow>();
    F(actuator_schema, ActuatorRow, coll_mr_rad);
    F(actuator_schema, ActuatorRow, b1_rad);
    F(actuator_schema, ActuatorRow, a1_rad);
    F(actuator_schema, ActuatorRow, coll_tr_rad);
    F(actuator_schema, ActuatorRow, source);
    TableSchema clock_schema = header_schema<ClockRow>();
    F(clock_schema, ClockRow, dt_s);
    F(clock_schema, ClockRow, mode);
    F(clock_schema, ClockRow, stopping);
    TableSchema environment_schema = header_schema<EnvironmentRow>();
    F(environment_schema, EnvironmentRow, wind_ned_m_s);
    F(environment_schema, EnvironmentRow, gust_body_m_s);
    F(environment_schema, EnvironmentRow, air_density_kg_m3);
    TableSchema done_schema = header_schema<DoneRow>();
    F(done_schema, DoneRow, service);
    // One chunk holds the rows of one flush period (kFlushFrames frames; frame_done has a row per service and
    // frame): a flush then writes whole chunks, and never recompresses a partly filled chunk of older rows (with
    // 1024-row chunks that cost more CPU than the rest of the recorder together).
    const auto add_table = [&](const char* name, const TableSchema& schema, std::size_t row_size,
                               std::size_t rows_per_frame = 1) {
      return writer.add_table(name, schema, row_size, {kFlushFrames * rows_per_frame, gzip_level});
    };
    const TableHandle truth_table = add_table("helisim_truth", truth_schema, sizeof(TruthRow));
    const TableHandle sensor_table = add_table("helisim_sensors", sensor_schema, sizeof(SensorRow));
    const TableHandle ranging_table = add_table("helisim_ranging", ranging_schema, sizeof(RangingRow));
    const TableHandle actuator_table = add_table("helisim_actuators", actuator_schema, sizeof(ActuatorRow));
    const TableHandle clock_table = add_table("helisim_frame_clock", clock_schema, sizeof(ClockRow));
    const TableHandle done_table = add_table("helisim_frame_done", done_schema, sizeof(DoneRow), 4);
    const TableHandle environment_table = add_table("helisim_environment", environment_schema, sizeof(EnvironmentRow));
    unsigned long long copied_rows = 0;
    std::string continue_warning;
    const auto continue_table = [&](auto row_type, TableHandle table, const char* name, const TableSchema& schema) {
      return copy_earlier_rows<decltype(row_type)>(writer, table, continue_from, name, schema, copied_rows,
                                                   continue_warning);
    };
    const long long copied_truth = continue_table(TruthRow{}, truth_table, "helisim_truth", truth_schema);
    const long long copied_sensors = continue_table(SensorRow{}, sensor_table, "helisim_sensors", sensor_schema);
    const long long copied_ranging = continue_table(RangingRow{}, ranging_table, "helisim_ranging", ranging_schema);
    const long long copied_actuators = continue_table(ActuatorRow{}, actuator_table, "helisim_actuators", actuator_schema);
    const long long copied_clock = continue_table(ClockRow{}, clock_table, "helisim_frame_clock", clock_schema);
    const long long copied_done = continue_table(DoneRow{}, done_table, "helisim_frame_done", done_schema);
    const long long copied_environment =
        continue_table(EnvironmentRow{}, environment_table, "helisim_environment", environment_schema);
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
    const helisim::dds::Reader<helisim_msg_FrameDone> done_in(p, t.frame_done, t.qos.stream);
    const helisim::dds::Reader<helisim_msg_EnvironmentSample> environment(p, t.environment, t.qos.stream);
    const helisim::dds::Writer<helisim_msg_FrameDone> done_out(p, t.frame_done, t.qos.done);
    HealthReporter health(p, t, helisim_msg_SERVICE_RECORDER, o.run_id);
    double previous_arrival = -1.0;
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
    unsigned long long rows = 0, truth_rows = 0, last_truth = copied_truth >= 0 ? copied_truth : 0;
    long long stop_frame = -1;
    double last_activity = monotonic_s(), first_truth_s = -1.0;
    bool any = copied_truth >= 0;
    // The newest frame of each stream that ends with the last frame: the run is recorded when all have it.
    long long newest_sensors = -1, newest_ranging = -1, newest_actuators = -1;
    unsigned long long repeated_rows = 0;
    // Whether a frame's answer is to be written: it is not in the earlier recorder's file (`copied`), and it is not
    // an answer again to a frame already written (a restarted service answers the last frames of its predecessor;
    // the row kept is the first, the one the other services used). Advances `newest` when it is written.
    const auto new_answer = [&](unsigned long long frame, long long copied, long long& newest) {
      const auto f = static_cast<long long>(frame);
      if (f <= copied) return false;
      if (f <= newest) {
        ++repeated_rows;
        return false;
      }
      newest = f;
      return true;
    };
    for (;;) {
      waitset.wait(std::chrono::milliseconds(10));
      bool got = false;
      helisim_msg_VehicleTruth s;
      while (truth.take(&s, 1) == 1) {
        if (s.run_id != o.run_id || static_cast<long long>(s.stamp.frame) <= copied_truth) continue;
        if (truth_rows > 0 && s.stamp.frame <= last_truth) continue;  // a frame the dynamics sent again
        TruthRow r{};
        fill_header(r, s.stamp);
        copy(r.position_ned_m, s.position_ned_m);
        copy(r.velocity_ned_m_s, s.velocity_ned_m_s);
        copy(r.velocity_body_m_s, s.velocity_body_m_s);
        copy(r.quaternion_wxyz, s.quaternion_wxyz);
        copy(r.euler_rad, s.euler_rad);
        copy(r.rates_body_rad_s, s.rates_body_rad_s);
        copy(r.accel_body_m_s2, s.accel_body_m_s2);
        copy(r.rotor_tilt_rad, s.rotor_tilt_rad);
        r.thrust_mr_n = s.thrust_mr_n;
        r.inflow_mr_m_s = s.inflow_mr_m_s;
        copy(r.controls_applied_rad, s.controls_applied_rad);
        r.command_frame = s.command_frame;
        r.rejected_commands = s.rejected_commands;
        r.stale_frames = s.stale_frames;
        r.ground_effect_thrust_ratio = s.ground_effect_thrust_ratio;
        r.hub_height_agl_m = s.hub_height_agl_m;
        writer.append_record(truth_table, r);
        ++rows, ++truth_rows, got = any = true;
        if (first_truth_s < 0.0) first_truth_s = monotonic_s();
        last_truth = s.stamp.frame;
        // Every second, the complete chunks (a second of rows each) reach the file: a recorder killed now loses at
        // most the last two seconds, and its successor gets them back from the writers' 10 s of history
        // (topics.hpp).
        if (s.stamp.frame % kFlushFrames == 0) writer.flush_complete_chunks();
        publish_done(done_out, helisim_msg_SERVICE_RECORDER, s.stamp, o.run_id);
        const double now = monotonic_s();
        health.frame(s.stamp, previous_arrival < 0.0 ? 0.0 : std::abs((now - previous_arrival) * 1e6 - 1e4), 0.0,
                     false, 0);
        previous_arrival = now;
      }
      helisim_msg_SensorSample ss;
      while (sensors.take(&ss, 1) == 1) {
        if (ss.run_id != o.run_id || !new_answer(ss.stamp.frame, copied_sensors, newest_sensors)) continue;
        SensorRow r{};
        fill_header(r, ss.stamp);
        copy(r.gyro_rad_s, ss.gyro_rad_s);
        copy(r.accel_m_s2, ss.accel_m_s2);
        copy(r.euler_rad, ss.euler_rad);
        copy(r.mag_body, ss.mag_body);
        copy(r.gps_position_ned_m, ss.gps_position_ned_m);
        copy(r.gps_velocity_ned_m_s, ss.gps_velocity_ned_m_s);
        r.gps_valid = ss.gps_valid ? 1 : 0;
        writer.append_record(sensor_table, r);
        ++rows, got = true;
      }
      helisim_msg_Ranging rs;
      while (ranging.take(&rs, 1) == 1) {
        if (rs.run_id != o.run_id || !new_answer(rs.stamp.frame, copied_ranging, newest_ranging)) continue;
        RangingRow r{};
        fill_header(r, rs.stamp);
        r.height_agl_m = rs.height_agl_m;
        copy(r.range_m, rs.range_m);
        for (int i = 0; i < 8; ++i) r.valid[i] = rs.valid[i] ? 1 : 0;
        writer.append_record(ranging_table, r);
        ++rows, got = true;
      }
      helisim_msg_ActuatorCommand as;
      while (actuators.take(&as, 1) == 1) {
        if (as.run_id != o.run_id || !new_answer(as.stamp.frame, copied_actuators, newest_actuators)) continue;
        ActuatorRow r{};
        fill_header(r, as.stamp);
        r.coll_mr_rad = as.coll_mr_rad, r.b1_rad = as.b1_rad, r.a1_rad = as.a1_rad, r.coll_tr_rad = as.coll_tr_rad;
        r.source = static_cast<std::uint32_t>(as.source);
        writer.append_record(actuator_table, r);
        ++rows, got = true;
      }
      helisim_msg_FrameClock cs;
      while (clock.take(&cs, 1) == 1) {
        if (cs.run_id != o.run_id) continue;
        if (cs.stopping) stop_frame = static_cast<long long>(cs.stamp.frame);
        if (clock_rows > 0 && static_cast<long long>(cs.stamp.frame) <= last_clock) continue;  // sent again
        if (static_cast<long long>(cs.stamp.frame) <= copied_clock) continue;
        ClockRow r{};
        fill_header(r, cs.stamp);
        r.dt_s = cs.dt_s;
        r.mode = static_cast<std::uint32_t>(cs.mode);
        r.stopping = cs.stopping ? 1 : 0;
        writer.append_record(clock_table, r);
        ++clock_rows, last_clock = static_cast<long long>(cs.stamp.frame);
        ++rows, got = true;
      }
      helisim_msg_EnvironmentSample es;
      while (environment.take(&es, 1) == 1) {
        if (es.run_id != o.run_id || static_cast<long long>(es.stamp.frame) <= copied_environment) continue;
        EnvironmentRow r{};
        fill_header(r, es.stamp);
        copy(r.wind_ned_m_s, es.wind_ned_m_s);
        copy(r.gust_body_m_s, es.gust_body_m_s);
        r.air_density_kg_m3 = es.air_density_kg_m3;
        writer.append_record(environment_table, r);
        ++rows;
      }
      helisim_msg_FrameDone ds;
      while (done_in.take(&ds, 1) == 1) {
        if (ds.run_id != o.run_id || static_cast<long long>(ds.stamp.frame) <= copied_done) continue;
        DoneRow r{};
        fill_header(r, ds.stamp);
        r.service = static_cast<std::uint32_t>(ds.service);
        writer.append_record(done_table, r);
        ++rows;
      }
      if (got) last_activity = monotonic_s();
      // After the last frame: drain what is still in flight (the last commands), then close. Quickly when every
      // running producer's last frame is in (a stream with no writer has none to wait for), else after 0.3 s idle.
      const double idle = monotonic_s() - last_activity;
      const auto has_last = [&](long long newest, int writers) { return writers == 0 || newest >= stop_frame; };
      const bool last_frame_in = stop_frame >= 0 && any && last_truth >= static_cast<unsigned long long>(stop_frame);
      const bool streams_in = has_last(newest_sensors, sensors.matched_writers()) &&
                              has_last(newest_ranging, ranging.matched_writers()) &&
                              has_last(newest_actuators, actuators.matched_writers());
      if (last_frame_in && idle > (streams_in ? 0.02 : 0.3)) break;
      if (idle > o.idle_timeout_s || stop_requested().load()) break;
    }
    writer.close();
    const bool completed = stop_frame >= 0 && any && last_truth >= static_cast<unsigned long long>(stop_frame);
    nlohmann::json stats = {{"service", "recorder"},     {"dataset", path},          {"rows", rows},
                            {"frames_done", truth_rows},  {"last_frame", last_truth}, {"completed", completed},
                            {"continues_from", continue_from}, {"copied_rows", copied_rows},
                            {"repeated_rows", repeated_rows},
                            {"continue_warning", continue_warning},
                            {"joined_after_s", first_truth_s < 0.0 ? -1.0 : first_truth_s - o.started_s}};
    write_summary(o.summary_path, stats);
    return completed ? 0 : 4;
  });
}
