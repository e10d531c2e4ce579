// The recorder's once-per-frame bookkeeping (services/recorder/recording.hpp, Table::new_answer and missing_frames):
// samples arriving out of order, repeated or missing, over a run longer than any reserve, checked against a
// std::set kept beside it, and with no allocation once the table exists.
#include <gtest/gtest.h>

#include <set>

#include "allocation_counter.hpp"
#include "recording.hpp"

namespace {

using helisim::recorder::FrameSet;
using helisim::recorder::kTrackedFrames;
using helisim::recorder::SensorRow;
using helisim::recorder::Table;

TEST(FrameSet, HoldsWhatWasInsertedAndNothingElse) {
  FrameSet s;
  for (unsigned long long f : {0ull, 1ull, 63ull, 64ull, 65ull, 1ull << 20, static_cast<unsigned long long>(kTrackedFrames) - 1}) {
    EXPECT_FALSE(s.contains(f)) << f;
    s.insert(f);
    EXPECT_TRUE(s.contains(f)) << f;
  }
  EXPECT_FALSE(s.contains(2));
  EXPECT_FALSE(s.contains(62));
  EXPECT_FALSE(s.contains(66));
  s.insert(static_cast<unsigned long long>(kTrackedFrames));  // beyond the kept range: not kept, and not a fault
  EXPECT_FALSE(s.contains(kTrackedFrames));
}

// Three hours at 100 Hz (more than the old 2^16-frame reserve, which then grew by doubling in the frame path): every
// frame once, a late block delivered after newer frames, every tenth frame answered twice, every 1000th lost.
TEST(RecordingTable, OutOfOrderRepeatedAndMissingFramesWithoutAllocation) {
  Table<SensorRow> table;
  constexpr unsigned long long kFrames = 3ull * 3600 * 100;
  std::set<unsigned long long> truth_written;  // the independent record, filled before the counted loop
  std::vector<unsigned long long> arrivals;
  arrivals.reserve(2 * kFrames);
  for (unsigned long long f = 0; f < kFrames; ++f) {
    if (f % 1000 == 999) continue;         // lost
    if (f >= 500 && f < 600) continue;     // delivered late, below
    arrivals.push_back(f);
    if (f % 10 == 3) arrivals.push_back(f);  // answered again (a restarted service)
    if (f == 2000)
      for (unsigned long long g = 500; g < 600; ++g) arrivals.push_back(g);
  }
  for (auto f : arrivals) truth_written.insert(f);
  const unsigned long long expected_repeats = arrivals.size() - truth_written.size();
  const unsigned long long expected_late = 100;  // frames 500-599 arrive after frame 2000
  const unsigned long long expected_missing = kFrames - truth_written.size();

  unsigned long long repeated = 0, accepted = 0;
  const long before = helisim::test::allocations();
  for (auto f : arrivals) accepted += table.new_answer(f, repeated) ? 1 : 0;
  const long allocated = helisim::test::allocations() - before;

  EXPECT_EQ(allocated, 0) << "Table::new_answer allocated in the frame path";
  EXPECT_EQ(accepted, truth_written.size());
  EXPECT_EQ(repeated, expected_repeats);
  EXPECT_EQ(table.late_rows, expected_late);
  EXPECT_EQ(table.missing_frames(static_cast<long long>(kFrames - 1)), expected_missing);
}

// Frames up to the newest copied from an earlier recorder's file are neither written again nor missing.
TEST(RecordingTable, FramesCopiedFromAnEarlierFileAreNotWrittenAgain) {
  Table<SensorRow> table;
  table.copied = 99;
  unsigned long long repeated = 0;
  EXPECT_FALSE(table.new_answer(50, repeated));
  EXPECT_FALSE(table.new_answer(99, repeated));
  EXPECT_TRUE(table.new_answer(100, repeated));
  EXPECT_EQ(repeated, 0u);
  EXPECT_EQ(table.missing_frames(101), 1u);  // frame 101 only
}

}  // namespace
