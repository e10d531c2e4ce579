#pragma once
/// @file clock.hpp
/// Absolute CLOCK_MONOTONIC deadlines, as the real-time loops (the dynamics' frames, the stall probe's wake-ups)
/// keep them: timespec arithmetic and a sleep to a deadline that survives signals.
#include <cerrno>
#include <time.h>

namespace helisim::realtime {

/// `t` plus `ns` nanoseconds (negative: earlier; a negative offset borrows a second).
inline timespec add_ns(timespec t, long long ns) {
  long long total = t.tv_nsec + ns;
  long long carry = total / 1000000000LL, rest = total % 1000000000LL;
  if (rest < 0) rest += 1000000000LL, --carry;
  t.tv_sec += carry;
  t.tv_nsec = rest;
  return t;
}

/// b - a [s].
inline double seconds_between(const timespec& a, const timespec& b) {
  return double(b.tv_sec - a.tv_sec) + 1e-9 * double(b.tv_nsec - a.tv_nsec);
}

/// A time point as seconds of CLOCK_MONOTONIC (as std::chrono::steady_clock counts them on Linux).
inline double to_seconds(const timespec& t) { return double(t.tv_sec) + 1e-9 * double(t.tv_nsec); }

/// Sleeps to the absolute CLOCK_MONOTONIC `deadline` (clock_nanosleep TIMER_ABSTIME), restarting after a signal.
inline void sleep_until(const timespec& deadline) {
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &deadline, nullptr) == EINTR) {
  }
}

}  // namespace helisim::realtime
