#include "helisim/realtime/stalls.hpp"

#include <algorithm>
#include <map>

namespace helisim::realtime {

const char* to_string(MissCause cause) {
  switch (cause) {
    case MissCause::platform_stall: return "platform_stall";
    case MissCause::previous_frame_overrun: return "previous_frame_overrun";
    default: return "unexplained";
  }
}

double stalled_seconds(const std::vector<Stall>& stalls, double from_s, double to_s) {
  std::map<int, double> per_cpu;
  for (const Stall& s : stalls) {
    const double overlap = std::min(s.end_s, to_s) - std::max(s.start_s, from_s);
    if (overlap > 0.0) per_cpu[s.cpu] += overlap;
  }
  double most = 0.0;
  for (const auto& [cpu, seconds] : per_cpu) most = std::max(most, seconds);
  return most;
}

MissCause classify_miss(const DeadlineMiss& miss, const std::vector<Stall>& stalls, double period_s) {
  const double late_s = miss.woke_s - miss.deadline_s;
  const double covered_s = stalled_seconds(stalls, miss.deadline_s - period_s, miss.woke_s);
  if (covered_s >= late_s - period_s) return MissCause::platform_stall;
  if (miss.previous_work_s > period_s) return MissCause::previous_frame_overrun;
  return MissCause::unexplained;
}

MissCauses classify_misses(const std::vector<DeadlineMiss>& misses, const std::vector<Stall>& stalls, double period_s) {
  MissCauses causes;
  for (const DeadlineMiss& m : misses) {
    switch (classify_miss(m, stalls, period_s)) {
      case MissCause::platform_stall: ++causes.platform_stall; break;
      case MissCause::previous_frame_overrun: ++causes.previous_frame_overrun; break;
      default: ++causes.unexplained; break;
    }
  }
  return causes;
}

StallRecorder::StallRecorder(int cpu, double threshold_s, std::size_t capacity)
    : cpu_(cpu), threshold_s_(threshold_s), histogram_(kBuckets, 0) {
  stalls_.reserve(capacity);
}

void StallRecorder::wake(double expected_s, double actual_s) {
  const double late_s = std::max(0.0, actual_s - expected_s);
  ++wakeups_;
  max_late_s_ = std::max(max_late_s_, late_s);
  ++histogram_[std::min(kBuckets - 1, static_cast<std::size_t>(late_s / kBucketWidth_s))];
  if (late_s <= threshold_s_) return;
  if (stalls_.size() < stalls_.capacity())
    stalls_.push_back({cpu_, expected_s, actual_s});
  else
    ++dropped_;
}

double StallRecorder::late_quantile_s(double q) const {
  if (wakeups_ == 0) return 0.0;
  const double wanted = q * static_cast<double>(wakeups_);
  double seen = 0.0;
  for (std::size_t b = 0; b < kBuckets; ++b) {
    seen += static_cast<double>(histogram_[b]);
    if (seen >= wanted) return static_cast<double>(b + 1) * kBucketWidth_s;
  }
  return static_cast<double>(kBuckets) * kBucketWidth_s;
}

}  // namespace helisim::realtime
