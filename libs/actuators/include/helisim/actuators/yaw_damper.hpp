#pragma once
/// @file yaw_damper.hpp
/// The R-50's yaw-damper gyro: the hobby-style rate gyro between the receiver and the tail-rotor servo that the
/// flight tests flew with ("yaw damper incl. in flight test", thesis Fig. F.2; Section 7.2.2), feeding the body yaw
/// rate r back into the tail-rotor collective:
///
///     delta_coll_TR = clamp(-K * r_hp, -authority, +authority),   r_hp = r * tau s / (1 + tau s)  (tau <= 0: r_hp = r)
///
/// Sign: the flight model's control derivative dr_dot/d(coll_TR) is positive (Appendix D: +156.2 1/s^2), so -K r
/// with K > 0 opposes the yaw rate. Default gain K = 0.0024 rad per rad/s: the gain that moves the simulated yaw
/// damping of Appendix D (r_dot = -1.464 r + 156.16 coll_TR) to the flight-identified -1.838 1/s of Table 7.2, which
/// was measured with the damper on: K = (1.838 - 1.464) / 156.16. Off by default (the thesis's model comparisons
/// are without it); switch it on in the parameter file ([actuators] yaw_damper_enabled = true).

namespace helisim::actuators {

struct YawDamperConfig {
  bool enabled = false;
  double gain_rad_per_rad_s = 0.0024;  ///< K
  double washout_time_constant_s = 0.0;  ///< tau of an optional washout (heading-free damper); <= 0: pure rate feedback
  double authority_rad = 0.1;          ///< clamp of the damper's share of the tail-rotor collective
};

struct YawDamperState {
  double washout_lowpass_rad_s = 0.0;  ///< low-passed r; r_hp = r - this
};

/// The damper's increment to the tail-rotor collective for yaw rate r_rad_s (0 when disabled).
double step(const YawDamperConfig& config, YawDamperState& state, double r_rad_s, double dt_s);

}  // namespace helisim::actuators
