#pragma once
/// @file servo.hpp
/// One actuator channel (swashplate servo or tail-rotor servo): pure delay, position limits, first- or second-order
/// lag with a rate limit, and free play in the linkage. The thesis (Section 7.2.2) attributes the R-50's measured
/// 0.03-0.1 s from rate sensor to actuator, and 0.1-0.3 s overall, to sensor filtering, software, "play in
/// mechanical linkages and finally actuators"; this is that chain's actuator end.
///
/// Signal path, per step of length dt:
///
///     c(t) --delay T_d--> c_d = clamp(c(t - T_d), min, max)
///          --lag-->       x:  first order   tau xdot = c_d - x                              (exact ZOH step)
///                             second order  xddot = wn^2 (c_d - x) - 2 zeta wn xdot          (exact ZOH step)
///                             with |xdot| <= rate_limit (the step's change is clamped to rate_limit * dt)
///          --free play--> y:  y follows x only once |x - y| > b/2, then y = x -+ b/2 (a dead band of width b)
///
/// Between steps the command is held (zero-order hold), so the first-order step response is exactly
/// x_k = c (1 - exp(-k dt / tau)) and the second-order one the analytic step response, sample for sample.
/// Config is const and shared; ServoState is per channel; no heap allocation.

#include <string>

#include "helisim/actuators/delay_line.hpp"

namespace helisim::actuators {

/// Capacity of the pure-delay ring buffer: 256 steps = 2.56 s at 100 Hz, 0.256 s at 1 kHz.
inline constexpr std::size_t kMaxDelaySteps = 256;

enum class LagOrder { kNone = 0, kFirst = 1, kSecond = 2 };

struct ServoConfig {
  LagOrder order = LagOrder::kFirst;
  /// First-order time constant. Default 0.05 s: a 2000s-era hobby/industrial servo (~60 deg in 0.1-0.2 s,
  /// bandwidth ~3 Hz); the thesis gives no servo data, see docs/sensors.md.
  double time_constant_s = 0.05;
  double natural_frequency_rad_s = 30.0;  ///< second order: wn [rad/s]
  double damping_ratio = 0.7;             ///< second order: zeta [-]
  double rate_limit_rad_s = 3.0;          ///< |dx/dt| limit of the servo output in blade/swashplate angle [rad/s]; <= 0: none
  double min_rad = -0.5;                  ///< position limits of the channel [rad]
  double max_rad = 0.5;
  double free_play_rad = 0.0;  ///< total width b of the linkage dead band [rad]
  /// Pure delay from command to servo. Default 0.03 s: the low end of the thesis's measured 0.03-0.1 s from rate
  /// sensor to actuator (Section 7.2.2, after Table 7.2).
  double delay_s = 0.03;
};

struct ServoState {
  DelayLine<kMaxDelaySteps> commands;
  double position_rad = 0.0;  ///< x, servo output before the free play
  double rate_rad_s = 0.0;    ///< xdot
  double output_rad = 0.0;    ///< y, what the rotor sees
};

/// Empty if the config is usable with step dt_s, else the key and reason ("delay_s: ...").
std::string validate(const ServoConfig& config, double dt_s);

/// Steady state at `position_rad` (history of commands, servo and linkage all there).
void reset(const ServoConfig& config, ServoState& state, double position_rad);

/// Advances one step of dt_s with command `command_rad` (held over the step); returns the output y at the step's end.
double step(const ServoConfig& config, ServoState& state, double command_rad, double dt_s);

}  // namespace helisim::actuators
