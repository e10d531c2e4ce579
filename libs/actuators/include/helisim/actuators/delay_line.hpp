#pragma once
/// @file delay_line.hpp
/// A pure time delay y(t) = x(t - T_d) on a fixed-capacity ring buffer: no heap allocation, ever.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>

namespace helisim::actuators {

/// Holds the last N samples pushed at a fixed step dt. delayed(T_d) interpolates linearly between the two samples
/// bracketing t - T_d, so that delays that are not multiples of dt are honoured (exact for multiples of dt).
template <std::size_t N>
class DelayLine {
 public:
  static constexpr std::size_t capacity = N;
  /// Fills the whole history with x (the steady state before t = 0).
  void fill(double x) {
    buffer_.fill(x);
    head_ = 0;
  }
  void push(double x) {
    head_ = (head_ + 1) % N;
    buffer_[head_] = x;
  }
  /// Sample pushed k steps ago (k = 0: the newest); k is clamped to the capacity.
  double at(std::size_t k) const {
    k = std::min(k, N - 1);
    return buffer_[(head_ + N - k) % N];
  }
  /// x(t - delay_steps * dt) for a non-negative, possibly fractional number of steps (clamped to N - 1).
  double delayed(double delay_steps) const {
    delay_steps = std::clamp(delay_steps, 0.0, static_cast<double>(N - 1));
    const double whole = std::floor(delay_steps);
    const double frac = delay_steps - whole;
    const auto k = static_cast<std::size_t>(whole);
    if (frac == 0.0) return at(k);
    return (1.0 - frac) * at(k) + frac * at(k + 1);
  }

 private:
  std::array<double, N> buffer_{};
  std::size_t head_ = 0;
};

}  // namespace helisim::actuators
