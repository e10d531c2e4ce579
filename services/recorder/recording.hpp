#pragma once
/// @file recording.hpp
/// A run's dataset as the recorder writes it, whichever executor feeds it (the recorder service over DDS, or
/// `helisim run --executor fused` in one process): the file with the run's metadata, and one table per topic whose
/// rows recorder_rows.hpp declares. Every second of frames the complete chunks reach the file.
#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <new>
#include <utility>
#include <string>
#include <vector>

#include "dataset_writer.hpp"
#include "helisim/config_io/config_io.hpp"
#include "helisim/realtime/frame_account.hpp"
#include "recorder_rows.hpp"

namespace helisim::recorder {

inline constexpr std::size_t kFlushFrames = 100;  ///< the file is flushed every second of frames

/// Whether the recorder acknowledges frame `frame` with frame_done (services/common/registry.hpp): every
/// kObserverAckFrames-th frame, and the last one (`last`, -1 while unknown). The dynamics lets a frame start while
/// the newest acknowledgement is at most --observer-lag-frames behind.
inline bool acknowledges(unsigned long long frame, long long last, int every = helisim::realtime::kObserverAckFrames) {
  return (frame + 1) % static_cast<unsigned long long>(every) == 0 || (last >= 0 && static_cast<long long>(frame) >= last);
}
inline constexpr std::size_t kTrackedFrames = std::size_t{1} << 26;  ///< frames whose rows are kept once (7.7 days at 100 Hz)

/// A set of frame numbers below kTrackedFrames, one bit each. Its 8 MiB are taken once, zeroed by the kernel as
/// pages are first touched (calloc of a fresh mapping), so that marking a frame never allocates, however long the
/// run: a 100 Hz path takes no heap memory.
class FrameSet {
 public:
  FrameSet() : words_(static_cast<std::uint64_t*>(std::calloc(kWords, sizeof(std::uint64_t)))) {
    if (!words_) throw std::bad_alloc();
  }
  FrameSet(const FrameSet&) = delete;
  FrameSet& operator=(const FrameSet&) = delete;
  FrameSet(FrameSet&& other) noexcept : words_(other.words_) { other.words_ = nullptr; }
  ~FrameSet() { std::free(words_); }

  bool contains(unsigned long long frame) const {
    return words_ && frame < kTrackedFrames && (words_[frame / 64] >> (frame % 64) & 1u) != 0;
  }
  /// Frames at or beyond kTrackedFrames are not kept.
  void insert(unsigned long long frame) {
    if (words_ && frame < kTrackedFrames) words_[frame / 64] |= std::uint64_t{1} << (frame % 64);
  }

 private:
  static constexpr std::size_t kWords = kTrackedFrames / 64;
  std::uint64_t* words_;
};

/// A topic's table in the file, its row type `Row` declared in recorder_rows.hpp.
template <class Row>
struct Table {
  TableSchema schema = Row::schema();
  TableHandle handle{};
  std::size_t rows_per_frame = 1;
  long long copied = -1;  ///< the newest frame copied from the earlier recorder's file (-1: none)
  long long newest = -1;  ///< the newest frame written
  /// Frames written: a stream's samples can arrive out of order (a writer matched late delivers its history after
  /// live samples), and every one of them is written once.
  FrameSet written;
  unsigned long long late_rows = 0;  ///< rows written after a newer frame's (the table is sorted at the end)

  /// Whether the answer for `frame` is to be written: it is not in the earlier recorder's file (`copied`), and it
  /// is not an answer again to a frame already written (a restarted service answers the last frames of its
  /// predecessor; the row kept is the first, the one the other services used). Marks it written.
  bool new_answer(unsigned long long frame, unsigned long long& repeated_rows) {
    const auto f = static_cast<long long>(frame);
    if (f <= copied) return false;
    if (written.contains(frame)) {
      ++repeated_rows;
      return false;
    }
    written.insert(frame);  // a frame beyond kTrackedFrames is written as it comes (no answer lies that far ahead)
    if (f < newest) ++late_rows;
    newest = std::max(newest, f);
    return true;
  }

  /// Frames in [0, last] neither written nor copied.
  unsigned long long missing_frames(long long last) const {
    unsigned long long missing = 0;
    for (long long f = copied + 1; f <= last; ++f)
      if (!written.contains(static_cast<unsigned long long>(f))) ++missing;
    return missing;
  }

  /// Runs [first, last] of frames in [0, last] neither written nor copied, at most `max_runs` of them (the count of
  /// runs left out in `left_out`). Called once, at the end of the run.
  std::vector<std::pair<long long, long long>> missing_runs(long long last, std::size_t max_runs,
                                                             unsigned long long& left_out) const {
    std::vector<std::pair<long long, long long>> runs;
    left_out = 0;
    long long previous = -2;  // the last missing frame
    for (long long f = copied + 1; f <= last; ++f) {
      if (written.contains(static_cast<unsigned long long>(f))) continue;
      if (previous == f - 1) {
        if (runs.back().second == f - 1) runs.back().second = f;  // else: in a run left out
      } else if (runs.size() < max_runs) {
        runs.push_back({f, f});
      } else {
        ++left_out;
      }
      previous = f;
    }
    return runs;
  }

  /// Rows that came out of frame order are put in it before the file closes.
  void sort_if_late(DatasetWriter& writer) const {
    if (late_rows > 0) writer.sort_rows(handle, offsetof(Row, frame));
  }

  /// Adds the empty table to `writer`, a chunk holding the rows of `chunk_frames` frames. The recorder's chunk is its
  /// flush period (kFlushFrames): a flush then writes whole chunks, and never recompresses a partly filled chunk of
  /// older rows (with 1024-row chunks that cost more CPU than the rest of the recorder together).
  void add(DatasetWriter& writer, TableOptions storage, std::size_t chunk_frames) {
    storage.chunk_rows = chunk_frames * rows_per_frame;
    handle = writer.add_table(Row::kTable, schema, sizeof(Row), storage);
  }

  /// A restarted recorder's new file starts with every row the earlier recorder's file holds (`from`, left as it
  /// was); `copied` becomes the newest frame copied, so that the DDS history received again is not written twice.
  /// An unreadable earlier file (a crash between flushes) is reported in `warning` and skipped: the history still
  /// arrives.
  void copy_earlier_rows(DatasetWriter& writer, const std::string& from, unsigned long long& copied_rows,
                         std::string& warning) {
    if (from.empty()) return;
    try {
      const std::vector<Row> rows = read_records<Row>(from, Row::kTable, schema);
      if (!rows.empty()) writer.append(handle, rows.data(), rows.size());
      copied_rows += rows.size();
      for (const Row& r : rows) copied = std::max(copied, static_cast<long long>(r.frame));
    } catch (const DatasetError& e) {
      warning += std::string(e.what()) + "; ";
    }
  }

  /// Writes the row of `sample`, taken at `receive_wall_time_s`: built on the stack and copied into the table's chunk
  /// buffer (no allocation per row).
  void write(DatasetWriter& writer, const typename Row::Sample& sample, double receive_wall_time_s) const {
    Row r{};
    r.fill(sample, receive_wall_time_s);
    writer.append_record(handle, r);
  }
};

/// Runs [first, last] of consecutive frames with some property (e.g. flown on the safe command), noted frame by
/// frame in increasing order into a fixed array: no allocation in the frame's path. Runs beyond `N` are counted in
/// `runs_left_out`, their frames still in `frames`.
template <std::size_t N>
struct FrameRuns {
  std::array<std::pair<long long, long long>, N> runs{};
  std::size_t count = 0;
  unsigned long long frames = 0, runs_left_out = 0;
  long long last_noted = -2;

  void note(long long frame) {
    ++frames;
    if (count > 0 && last_noted == frame - 1 && runs[count - 1].second == frame - 1)
      runs[count - 1].second = frame;
    else if (count < N)
      runs[count++] = {frame, frame};
    else if (last_noted != frame - 1)
      ++runs_left_out;
    last_noted = frame;
  }
};

/// What the root group's attributes record of the run.
struct RunDescription {
  std::string scenario = "builtin:default", params = "r50", wind_from, mode = "lockstep", continue_from;
  std::vector<std::string> overrides;
  unsigned long long run_id = 0;
  long seed = 1;
};

/// The root group's attributes: software, scenario, mode, the resolved parameter file, its source, run id, seed.
inline Metadata run_metadata(const RunDescription& d) {
  Metadata meta;
  meta.text = {{"software", "helisim 0.1.0"},
               {"scenario", d.scenario},
               {"mode", d.mode},
               {"parameters", to_vehicle_text(config_io::load_vehicle({d.params, d.wind_from, d.overrides}),
                                              "the vehicle of this run: " + d.params)},
               {"parameter_source", d.params},
               {"run_id", std::to_string(d.run_id)}};
  meta.numbers = {{"seed", double(d.seed)}};
  if (!d.continue_from.empty()) meta.text.push_back({"continues_from", d.continue_from});
  return meta;
}

/// The file and its tables, created empty (an earlier recorder's rows copied in first when given), each chunked by
/// `chunk_frames` frames of rows.
struct Recording {
  /// `storage`: the tables' compression (its chunk_rows is set per table from `chunk_frames`).
  Recording(DatasetWriter w, const TableOptions& storage, const std::string& continue_from,
            std::size_t chunk_frames = kFlushFrames)
      : writer(std::move(w)) {
    done.rows_per_frame = 1;  // frame_done: the recorder's acknowledgements, one per 8 frames (a chunk: 8 s)
    each([&](auto& table) { table.add(writer, storage, chunk_frames); });
    each([&](auto& table) { table.copy_earlier_rows(writer, continue_from, copied_rows, continue_warning); });
    writer.flush();
  }
  template <class F>
  void each(F f) {
    f(truth);
    f(sensors);
    f(ranging);
    f(actuators);
    f(clock);
    f(done);
    f(environment);
    f(pilot);
  }

  DatasetWriter writer;
  Table<TruthRow> truth;
  Table<SensorRow> sensors;
  Table<RangingRow> ranging;
  Table<ActuatorRow> actuators;
  Table<ClockRow> clock;
  Table<DoneRow> done;
  Table<EnvironmentRow> environment;
  Table<PilotRow> pilot;  ///< empty unless a pilot flew (helisim run --pilot)
  unsigned long long copied_rows = 0;
  std::string continue_warning;
};

}  // namespace helisim::recorder
