// The frame rules of docs/contract.md as the dynamics applies them: which command a frame flies, and how each
// role's answers are counted.
#include "helisim/realtime/frame_account.hpp"

#include <gtest/gtest.h>

namespace {

using helisim::realtime::Commands;
using helisim::realtime::Completions;
using helisim::realtime::Refusal;

const std::array<double, 4> kSafe = {0.1, 0.2, 0.3, 0.4};

Commands::Command command(long long frame, double value) { return {frame, {value, value, value, value}}; }

TEST(Commands, LockstepFliesTheFramesOwnCommand) {
  Commands c(kSafe);
  c.receive(command(0, 0.5), Refusal::none, 0);
  EXPECT_TRUE(c.answered(0));
  const auto choice = c.choose(0, true, 3);
  EXPECT_EQ(choice.flown, Commands::Flown::current);
  EXPECT_EQ(choice.command.frame, 0);
  EXPECT_EQ(choice.command.u[0], 0.5);
  EXPECT_EQ(c.counts().answered, 1u);
  EXPECT_EQ(c.counts().late, 0u);
}

TEST(Commands, LockstepRefusedCommandFliesTheSafeCommandNeverAnOlderOne) {
  Commands c(kSafe);
  c.receive(command(0, 0.5), Refusal::none, 0);
  c.choose(0, true, 3);
  c.receive(command(1, 0.7), Refusal::out_of_range, 1);  // answered, refused
  EXPECT_TRUE(c.answered(1));
  const auto choice = c.choose(1, true, 3);
  EXPECT_EQ(choice.flown, Commands::Flown::safe);
  EXPECT_EQ(choice.command.frame, -1);
  EXPECT_EQ(choice.command.u, kSafe);
  EXPECT_EQ(c.counts().rejected, 1u);
  EXPECT_EQ(c.counts().safe, 1u);
  EXPECT_EQ(c.counts().stale, 0u);
  EXPECT_EQ(c.counts().answered, 2u);
}

TEST(Commands, AFutureFrameIsRefusedAndAnswersTheCurrentFrameWithTheSafeCommand) {
  Commands c(kSafe);
  c.receive(command(5, 0.5), Refusal::none, 2);
  EXPECT_TRUE(c.answered(2));
  EXPECT_FALSE(c.answered(5));
  EXPECT_EQ(c.counts().rejected, 1u);
  EXPECT_EQ(c.refusals().future_frame, 1u);
  EXPECT_EQ(c.counts().answered, 1u);
  const auto choice = c.choose(2, true, 3);
  EXPECT_EQ(choice.flown, Commands::Flown::safe);
  EXPECT_EQ(choice.command.u, kSafe);
  // The frame's own command after it: a repeat, not flown.
  c.receive(command(2, 0.5), Refusal::none, 2);
  EXPECT_EQ(c.counts().repeated, 1u);
}

TEST(Commands, APastFrameIsRefusedAndAnswersTheCurrentFrameOnce) {
  Commands c(kSafe);
  for (long long k = 0; k <= 4; ++k) {
    c.receive(command(k, 0.5), Refusal::none, k);
    c.choose(k, true, 3);
  }
  c.receive(command(2, 0.6), Refusal::none, 5);  // older than the newest answer (4)
  c.receive(command(1, 0.6), Refusal::none, 5);
  EXPECT_TRUE(c.answered(5));
  EXPECT_EQ(c.refusals().past_frame, 2u);
  EXPECT_EQ(c.counts().rejected, 2u);
  EXPECT_EQ(c.counts().answered, 6u);  // frame 5 once
  EXPECT_EQ(c.choose(5, true, 3).flown, Commands::Flown::safe);
  // The newest answer's frame again (the resend rule) is a repeat, not a refusal.
  c.receive(command(5, 0.6), Refusal::none, 6);
  EXPECT_EQ(c.counts().repeated, 1u);
  EXPECT_FALSE(c.answered(6));
}

TEST(Commands, RefusalsAreCountedByKind) {
  Commands c(kSafe);
  c.receive(command(0, 0.1), Refusal::not_finite, 0);
  c.receive(command(1, 0.1), Refusal::out_of_range, 1);
  c.receive(command(2, 0.1), Refusal::bad_stamp, 2);
  c.receive(command(3, 0.1), Refusal::bad_stamp, 3);
  EXPECT_EQ(c.refusals().not_finite, 1u);
  EXPECT_EQ(c.refusals().out_of_range, 1u);
  EXPECT_EQ(c.refusals().bad_stamp, 2u);
  EXPECT_EQ(c.refusals().future_frame + c.refusals().past_frame, 0u);
  EXPECT_EQ(c.counts().rejected, 4u);
  EXPECT_EQ(c.choose(3, true, 3).flown, Commands::Flown::safe);
}

TEST(Commands, AWrongSizeIsRefusedAndAnswersTheCurrentFrame) {
  Commands c(kSafe);
  c.refuse_malformed(0);
  c.receive(command(0, 0.5), Refusal::none, 0);  // the frame's own command after it: a repeat
  EXPECT_EQ(c.refusals().wrong_size, 1u);
  EXPECT_EQ(c.counts().repeated, 1u);
  EXPECT_EQ(c.choose(0, true, 3).flown, Commands::Flown::safe);
  c.receive(command(1, 0.5), Refusal::none, 1);
  c.refuse_malformed(1);  // after the answer: counted, the answer stands
  EXPECT_EQ(c.refusals().wrong_size, 2u);
  EXPECT_EQ(c.choose(1, true, 3).flown, Commands::Flown::current);
}

TEST(Commands, RealTimeARefusalOfAnotherFrameAnswersNone) {
  Commands c(kSafe, false);
  c.receive(command(4, 0.5), Refusal::none, 4);
  c.receive(command(9, 0.5), Refusal::none, 5);  // future
  c.refuse_malformed(5);
  EXPECT_FALSE(c.answered(5));
  EXPECT_EQ(c.counts().rejected, 2u);
  c.receive(command(5, 0.6), Refusal::none, 6);  // late, valid: flown as the newest
  EXPECT_EQ(c.counts().late, 1u);
  EXPECT_EQ(c.refusals().past_frame, 0u);
  EXPECT_EQ(c.choose(6, false, 3).command.frame, 5);
}

TEST(Commands, AStampsTimeMatchesWithinHalfAPeriod) {
  EXPECT_TRUE(helisim::realtime::stamp_time_matches(7, 0.07, 0.01));
  EXPECT_TRUE(helisim::realtime::stamp_time_matches(7, 0.0749, 0.01));
  EXPECT_FALSE(helisim::realtime::stamp_time_matches(7, 0.0751, 0.01));
  EXPECT_FALSE(helisim::realtime::stamp_time_matches(7, 1.07, 0.01));
}

TEST(Commands, TheFirstAnswerToAFrameCountsLaterOnesAreRepeats) {
  Commands c(kSafe);
  c.receive(command(3, 0.5), Refusal::none, 3);
  c.receive(command(3, 0.9), Refusal::none, 3);
  c.receive(command(3, 0.9), Refusal::not_finite, 3);
  EXPECT_EQ(c.choose(3, true, 3).command.u[0], 0.5);
  EXPECT_EQ(c.counts().repeated, 2u);
  EXPECT_EQ(c.counts().rejected, 0u);
}

TEST(Commands, RealTimeFliesAnOlderCommandUpToTheStaleLimitThenTheSafeOne) {
  Commands c(kSafe);
  c.receive(command(10, 0.5), Refusal::none, 10);
  EXPECT_EQ(c.choose(10, false, 3).flown, Commands::Flown::current);
  for (long long k = 11; k <= 13; ++k) {
    const auto choice = c.choose(k, false, 3);
    EXPECT_EQ(choice.flown, Commands::Flown::older) << k;
    EXPECT_EQ(choice.command.frame, 10);
  }
  EXPECT_EQ(c.choose(14, false, 3).flown, Commands::Flown::safe);
  EXPECT_EQ(c.counts().stale, 3u);
  EXPECT_EQ(c.counts().safe, 1u);
  // Frame 12's answer arrives during frame 15: late, but the newest valid one.
  c.receive(command(12, 0.6), Refusal::none, 15);
  EXPECT_EQ(c.counts().late, 1u);
  EXPECT_EQ(c.choose(15, false, 3).command.frame, 12);
}

TEST(Commands, RealTimeRefusedCurrentFallsBackToTheNewestValid) {
  Commands c(kSafe);
  c.receive(command(0, 0.5), Refusal::none, 0);
  c.choose(0, false, 3);
  c.receive(command(1, 2.0), Refusal::out_of_range, 1);
  const auto choice = c.choose(1, false, 3);
  EXPECT_EQ(choice.flown, Commands::Flown::older);
  EXPECT_EQ(choice.command.u[0], 0.5);
}

TEST(Completions, CountsEachFrameOnceAndRefusesFutureFrames) {
  Completions d;
  EXPECT_FALSE(d.finished(0));
  d.receive(0, 0, false);
  d.receive(0, 1, false);  // again
  d.receive(7, 1, false);  // not yet published
  d.receive(1, 1, true);
  EXPECT_TRUE(d.finished(1));
  EXPECT_FALSE(d.finished(2));
  EXPECT_TRUE(d.finished(33, 32));  // an observer may lag
  EXPECT_FALSE(d.finished(34, 32));
  EXPECT_EQ(d.counts().answered, 2u);
  EXPECT_EQ(d.counts().repeated, 1u);
  EXPECT_EQ(d.counts().rejected, 1u);
  EXPECT_EQ(d.counts().late, 1u);
}

TEST(Completions, AnAcknowledgementCoversEveryFrameUpToIt) {
  Completions d;
  d.receive_through(7, 10);   // frames 0..7: 8 frames
  d.receive_through(7, 11);   // again
  d.receive_through(5, 11);   // older than the newest: a repeat
  d.receive_through(20, 11);  // not yet published
  EXPECT_EQ(d.counts().answered, 8u);
  EXPECT_EQ(d.counts().repeated, 2u);
  EXPECT_EQ(d.counts().rejected, 1u);
  EXPECT_TRUE(d.finished(39, 32));  // 8 frames per acknowledgement within a lag of 32
  EXPECT_FALSE(d.finished(40, 32));
  d.receive_through(15, 40);
  EXPECT_EQ(d.counts().answered, 16u);
  EXPECT_TRUE(d.finished(47, 32));
}

}  // namespace
