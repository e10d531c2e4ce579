#pragma once
/// @file synthetic.hpp
/// Synthetic flight records for testing validation: the plant (libs/plant) of a configuration with a hidden effect
/// written into it (extensions.hpp), flown from a hover trim over flat ground by a stabilising pilot (the LQR of
/// libs/hover_control, designed on the truth's airframe: a pilot who knows the aircraft but not its avionics), with
/// doublets and sine dwells added to the pilot's command on every axis. The rates recorded are the plant's gyro
/// response (PlantState::gyro_rad_s) plus white noise, the other channels the truth plus white noise, sampled at the
/// requested rate; h_agl is the CG's true height above the ground. Seeded (helisim::random, the same record on every
/// platform).

#include <cstdint>
#include <string>

#include "helisim/random/normal.hpp"
#include "helisim/validation/extensions.hpp"
#include "helisim/validation/record.hpp"

namespace helisim::validation {

struct SyntheticSettings {
  double duration_s = 40.0;
  double sample_hz = 100.0;     ///< 10 (the thesis's logger) or 100
  double steady_s = 3.0;        ///< no excitation at the start
  double preroll_s = 10.0;      ///< flown before the record starts, so that the pilot's integrators settle
  double noise_scale = 1.0;     ///< times the default sensor noise (rates 0.005 rad/s, angles 0.002 rad, 0.03 m/s)
  bool doublets = true;
  bool sine_dwells = true;
  double excitation_scale = 1.0;
  double height_agl_m = 10.0;   ///< CG height above the ground of the hover (ground effect records fly low)
  double collective_excitation_scale = 1.0;  ///< extra factor on the collective doublet and dwell
  /// Excitation per channel (coll_mr, b1, a1, coll_tr): false leaves out its doublet and dwell.
  std::array<bool, kControlCount> excited{{true, true, true, true}};
  /// Channels held at the trim throughout (no pilot, no excitation: the record's input is constant).
  std::array<bool, kControlCount> held{{false, false, false, false}};
  std::uint64_t seed = 1;
};

/// Simulates a record. `truth_base` is the aircraft's configuration, `truth` the hidden extension values
/// (nominal_extension(truth_base) for nothing hidden), flown as apply_extension(truth_base, truth). Empty error on
/// success.
FlightRecord generate_record(const VehicleConfig& truth_base, const ExtensionValues& truth,
                             const SyntheticSettings& settings, std::string* error = nullptr);

/// A hidden effect of a seeded random size, from the ranges the tests and the batch use:
/// time_delay 0.03-0.15 s per channel (the thesis measured 0.03-0.1 s after its fixes, Sec. 7.2); actuator_lag 0.04-0.15 s; yaw_damper 0.05-0.2 rad/(rad/s); payload 5-15 kg,
/// 0-0.08 m aft, 0-0.2 m down; hinge_offset x1.5-2.5; flybar_mixing k_MR, k_beta x0.6-0.8 or x1.2-1.4;
/// inertia x1.3-1.8 each; sensor_filter 2-8 Hz; sensor_bias +-0.01-0.03 rad/s each; ground_effect image gain
/// 0.1-0.4 or 1.6-2.5, away from the base's k = 1 (fly it low: adapt_flight); wind 2-5 m/s from any direction;
/// control_phase +-10-30 deg; input_scale x0.7-0.85 or x1.15-1.3 per channel; sensor_scale +-0.08-0.2 per axis.
/// The other values are the base's (nominal_extension).
ExtensionValues draw_effect(Effect effect, const VehicleConfig& base, random::NormalRng& rng);

/// How a record with this effect hidden is flown. ground_effect: a low hover, CG 0.6 m above ground (hub 1.16 m,
/// z = 0.76 R: T_IGE/T_OGE = 1.12 for k = 1) with collective doublets and dwells 2.5 times as large, so that the
/// height moves by about +-0.1 m and the thrust ratio with it; the others unchanged (10 m: the hub
/// 7 R up, T_IGE/T_OGE - 1 = 0.1 % for k = 1).
void adapt_flight(Effect effect, SyntheticSettings& settings);

}  // namespace helisim::validation
