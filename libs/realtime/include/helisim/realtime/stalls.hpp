#pragma once
/// @file stalls.hpp
/// Why a real-time frame started late: the platform (the vCPU or the whole machine stopped running this system) or
/// helisim itself (the frame before it overran, or nothing seen).
///
/// A stall probe (tools/stall_probe) runs one thread per CPU at the top SCHED_FIFO priority, woken every
/// millisecond on an absolute deadline. Nothing in the system below that priority can delay it, so a wake-up that is
/// late by more than a threshold is a span in which that CPU did not run this system's threads: the hypervisor took
/// the vCPU, or the kernel ran with preemption off. The dynamics logs each frame that starts more than one period late;
/// `classify_miss` compares the two logs (both on CLOCK_MONOTONIC, which every process shares).
#include <cstddef>
#include <vector>

namespace helisim::realtime {

/// A span in which the probe thread of one CPU could not run [s, CLOCK_MONOTONIC].
struct Stall {
  int cpu = -1;
  double start_s = 0.0;  ///< the wake-up the probe asked for
  double end_s = 0.0;    ///< the wake-up it got
};

/// A frame that started more than one period after its deadline.
struct DeadlineMiss {
  unsigned long long frame = 0;
  double deadline_s = 0.0;  ///< the frame's absolute deadline [s, CLOCK_MONOTONIC]
  double woke_s = 0.0;      ///< when the frame started [s, CLOCK_MONOTONIC]
  int cpu = -1;             ///< the CPU it started on
  double previous_work_s = 0.0;  ///< how long the frame before it took, from its start to its sleep [s]
};

enum class MissCause {
  platform_stall,          ///< the probe's stalls cover all but at most one period of the lateness
  previous_frame_overrun,  ///< no such stall, and the frame before took longer than a period
  unexplained,             ///< neither: a delay inside helisim's process (or a scheduler effect the probe missed)
};

const char* to_string(MissCause cause);

/// Seconds of [from_s, to_s] covered by the stalls of one CPU, the largest over CPUs (stalls of one CPU never
/// overlap each other: one probe thread, one wake-up at a time).
double stalled_seconds(const std::vector<Stall>& stalls, double from_s, double to_s);

/// The cause of one miss. The window is the period before the deadline plus the lateness: a stall there delays the
/// frame either directly or through the frame before it. If the stalls cover at least the lateness minus one
/// period, the frame would have started within its period without them: `platform_stall`.
MissCause classify_miss(const DeadlineMiss& miss, const std::vector<Stall>& stalls, double period_s);

/// Counts per cause over a run.
struct MissCauses {
  std::size_t platform_stall = 0, previous_frame_overrun = 0, unexplained = 0;
};
MissCauses classify_misses(const std::vector<DeadlineMiss>& misses, const std::vector<Stall>& stalls, double period_s);

/// A wake-up recorder for one probe thread: preallocated, so that recording in the timer loop never allocates.
class StallRecorder {
 public:
  StallRecorder(int cpu, double threshold_s, std::size_t capacity);
  /// One wake-up: asked for `expected_s`, got `actual_s`. Late by more than the threshold: a stall.
  void wake(double expected_s, double actual_s);
  int cpu() const { return cpu_; }
  std::size_t wakeups() const { return wakeups_; }
  std::size_t dropped() const { return dropped_; }  ///< stalls beyond the capacity (counted, not stored)
  double max_late_s() const { return max_late_s_; }
  const std::vector<Stall>& stalls() const { return stalls_; }
  /// Late-wake-up histogram: counts per bucket of `kBucketWidth_s`, the last bucket open-ended.
  static constexpr double kBucketWidth_s = 50e-6;
  static constexpr std::size_t kBuckets = 400;  ///< 0 to 20 ms
  const std::vector<std::size_t>& histogram() const { return histogram_; }
  /// The lateness below which a fraction q of the wake-ups fall (bucket resolution) [s].
  double late_quantile_s(double q) const;

 private:
  int cpu_;
  double threshold_s_;
  std::vector<Stall> stalls_;
  std::vector<std::size_t> histogram_;
  std::size_t wakeups_ = 0, dropped_ = 0;
  double max_late_s_ = 0.0;
};

}  // namespace helisim::realtime
