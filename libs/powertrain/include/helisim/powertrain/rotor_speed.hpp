#pragma once
/// @file rotor_speed.hpp
/// Rotor speed as a state with an engine and a speed governor, beside the 16-state flight model (which assumes a
/// constant rotor speed; the thesis, Section 3: "a speed governor on the engine can manage this, the assumption of
/// constant rotor speed ... "; it lists the rotor-speed degree of freedom as not modelled). Off by default.
///
///     I_R dOmega/dt = Q_e - Q_load                              (drivetrain referred to the main-rotor shaft)
///     tau_e dQ_e/dt = throttle * P_max / Omega - Q_e              (constant-power engine, first-order torque lag)
///     throttle = clamp(k_p e + k_i int e dt, 0, 1),  e = Omega_0 - Omega   (PI governor, conditional-integration anti-windup)
///
/// Q_load is the rotors' torque at the main-rotor shaft: (P_MR + P_TR) / Omega from the flight model's outputs
/// (`Outputs::power_mr_w`, `power_tr_w`). Per step: the governor with the speed at the step's start, the exact
/// ZOH step of the torque lag, then Omega by the mean engine torque over the step (exact for a constant torque).
///
/// Defaults: Omega_0 = the R-50's 870 rpm (Appendix A RPM_MR; the plant sets it from the airframe); I_R = 2.6 kg m^2 =
/// two blades of I_B = 0.868 slug ft^2 (1.176 kg m^2, Appendix A) plus ~10% for hub, tail rotor and engine (assumed);
/// P_max = 9 kW and tau_e = 0.1 s (assumed for the R-50's ~100 cc two-stroke class; the thesis gives no engine data);
/// k_p = 0.1 per rad/s, k_i = 0.1 per rad: loop crossover ~3.8 rad/s, PI zero at 1 rad/s, ~54 deg phase margin.
///
/// Governor events (scenario keys): from `governor_off_s` the governor is switched off and the throttle stays where
/// it was; from `governor_failure_s` it has failed and the throttle goes to `failure_throttle` (0: closed). With
/// `governor_enabled` false the throttle stays at its reset (trim) value throughout.

#include <limits>
#include <string>
#include "helisim/flight_model/constants.hpp"

namespace helisim::powertrain {

struct RotorSpeedConfig {
  bool enabled = false;
  double nominal_rad_s = 870.0 * kPi / 30.0;  ///< Omega_0
  double inertia_kg_m2 = 2.6;                                     ///< I_R
  double engine_max_power_w = 9000.0;                             ///< P_max
  double engine_time_constant_s = 0.1;                            ///< tau_e
  double governor_kp_per_rad_s = 0.1;                             ///< throttle per rad/s of speed error
  double governor_ki_per_rad = 0.1;                               ///< throttle per rad of integrated error
  bool governor_enabled = true;                                   ///< false: the throttle held at its reset value
  double governor_off_s = std::numeric_limits<double>::infinity();     ///< the governor switched off at [s]
  double governor_failure_s = std::numeric_limits<double>::infinity(); ///< the governor fails at [s]
  double failure_throttle = 0.0;                                  ///< the throttle after the failure [0, 1]
  double min_speed_rad_s = 1.0;  ///< floor of Omega in P_max / Omega (engine torque stays finite)
};

struct RotorSpeedState {
  double omega_rad_s = 0.0;
  double engine_torque_n_m = 0.0;
  double error_integral_rad = 0.0;
  double throttle = 0.0;
  bool governor_active = true;  ///< false after reset with the governor disabled, or after an off/failure event
};

/// Empty if usable, else "key: reason".
std::string validate(const RotorSpeedConfig& c);

/// Equilibrium at Omega_0 with load torque q_load (throttle = q_load Omega_0 / P_max, carried by the integrator).
void reset(const RotorSpeedConfig& c, RotorSpeedState& s, double load_torque_n_m);

/// One step of dt_s with the load torque held; returns Omega at the step's end. No allocation.
double step(const RotorSpeedConfig& c, RotorSpeedState& s, double load_torque_n_m, double dt_s);

/// The governor events due at time_s (switched off: the throttle held; failed: the throttle to failure_throttle).
void apply_events(const RotorSpeedConfig& c, RotorSpeedState& s, double time_s);

}  // namespace helisim::powertrain
