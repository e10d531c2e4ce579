// Deadline misses told apart by cause (libs/realtime/stalls.hpp): synthetic stall and miss logs with known answers.
#include <gtest/gtest.h>

#include "helisim/realtime/stalls.hpp"

#include "allocation_counter.hpp"

namespace helisim::realtime {
namespace {

constexpr double kPeriod_s = 0.01;  // 100 Hz

TEST(StalledSeconds, OverlapPerCpuTakesTheLargest) {
  // CPU 0: 5 ms inside the window and 3 ms straddling its end; CPU 1: 6 ms inside.
  const std::vector<Stall> stalls = {{0, 1.000, 1.005}, {0, 1.018, 1.024}, {1, 1.010, 1.016}, {1, 2.0, 2.1}};
  EXPECT_NEAR(stalled_seconds(stalls, 1.0, 1.021), 0.005 + 0.003, 1e-12);  // CPU 0: 8 ms > CPU 1: 6 ms
  EXPECT_NEAR(stalled_seconds(stalls, 1.009, 1.017), 0.006, 1e-12);       // CPU 1 only
  EXPECT_EQ(stalled_seconds(stalls, 3.0, 4.0), 0.0);                       // nothing in the window
}

TEST(ClassifyMiss, AStallCoveringTheLatenessIsThePlatforms) {
  // Deadline 10.000 s, started 25 ms late; the probe on CPU 1 was stopped 10.002..10.024 (22 ms >= 25 - 10 ms).
  const DeadlineMiss miss{1000, 10.000, 10.025, 1, 0.0004};
  EXPECT_EQ(classify_miss(miss, {{1, 10.002, 10.024}}, kPeriod_s), MissCause::platform_stall);
  // A stall during the frame before (window starts one period early) delays this one through it.
  EXPECT_EQ(classify_miss(miss, {{0, 9.992, 10.010}}, kPeriod_s), MissCause::platform_stall);
  // 5 ms of stall cannot explain 15 ms beyond the period.
  EXPECT_EQ(classify_miss(miss, {{1, 10.002, 10.007}}, kPeriod_s), MissCause::unexplained);
  // Without a stall, a frame before that took 22 ms is the cause.
  DeadlineMiss overran = miss;
  overran.previous_work_s = 0.022;
  EXPECT_EQ(classify_miss(overran, {}, kPeriod_s), MissCause::previous_frame_overrun);
  // A stall on another CPU long before is not evidence.
  EXPECT_EQ(classify_miss(miss, {{0, 5.0, 5.03}}, kPeriod_s), MissCause::unexplained);
}

TEST(ClassifyMiss, CountsAddUpToTheMisses) {
  const std::vector<DeadlineMiss> misses = {{1, 1.0, 1.02, 0, 0.0}, {2, 2.0, 2.015, 0, 0.012}, {3, 3.0, 3.05, 1, 0.0}};
  const std::vector<Stall> stalls = {{0, 0.995, 1.019}};
  const MissCauses c = classify_misses(misses, stalls, kPeriod_s);
  EXPECT_EQ(c.platform_stall, 1u);
  EXPECT_EQ(c.previous_frame_overrun, 1u);
  EXPECT_EQ(c.unexplained, 1u);
}

TEST(StallRecorder, RecordsOnlyLateWakeupsAndCountsWhatItCannotKeep) {
  StallRecorder r(3, 2e-3, 2);
  r.wake(1.0, 1.00005);  // 50 us: on time
  r.wake(2.0, 2.003);    // 3 ms: a stall
  r.wake(3.0, 3.0021);   // 2.1 ms: a stall
  r.wake(4.0, 4.010);    // 10 ms: a stall beyond the capacity of 2
  EXPECT_EQ(r.wakeups(), 4u);
  ASSERT_EQ(r.stalls().size(), 2u);
  EXPECT_EQ(r.dropped(), 1u);
  EXPECT_EQ(r.stalls()[0].cpu, 3);
  EXPECT_DOUBLE_EQ(r.stalls()[0].start_s, 2.0);
  EXPECT_NEAR(r.max_late_s(), 0.010, 1e-12);
  // Median of {0.05, 2.1, 3, 10} ms at the bucket width (50 us): the second value's bucket.
  EXPECT_NEAR(r.late_quantile_s(0.5), 2.1e-3, StallRecorder::kBucketWidth_s);
}

TEST(StallRecorder, WakingAllocatesNothing) {
  StallRecorder r(0, 2e-3, 16);
  const long before = helisim::test::g_allocations;
  for (int i = 0; i < 1000; ++i) r.wake(i * 1e-3, i * 1e-3 + (i % 100 == 0 ? 5e-3 : 1e-5));
  EXPECT_EQ(helisim::test::g_allocations - before, 0);  // the probe's timer loop: preallocated log and histogram
  EXPECT_EQ(r.stalls().size(), 10u);
}

}  // namespace
}  // namespace helisim::realtime
