#pragma once
/// @file synthetic.hpp
/// Synthetic flight records for testing validation: the plant (extensions.hpp) with a hidden effect, flown from a
/// hover trim by a stabilising pilot (the LQR of libs/hover_control, designed on the unextended truth parameters:
/// a pilot who knows the aircraft but not its avionics), with doublets and sine dwells added to the pilot's command
/// on every axis, sensor noise, and sampling at the requested rate. Seeded: the same settings give the same record.

#include <cstdint>
#include <string>

#include "helisim/flight_model/parameters.hpp"
#include "helisim/validation/extensions.hpp"
#include "helisim/validation/record.hpp"

namespace helisim::validation {

struct SyntheticSettings {
  double duration_s = 40.0;
  double sample_hz = 100.0;     ///< 10 (the thesis's logger) or 100
  double steady_s = 3.0;        ///< no excitation at the start
  double noise_scale = 1.0;     ///< times the default sensor noise (rates 0.005 rad/s, angles 0.002 rad, 0.03 m/s)
  bool doublets = true;
  bool sine_dwells = true;
  double excitation_scale = 1.0;
  std::uint32_t seed = 1;
};

/// Simulates a record. `truth_base` are the aircraft's parameters, `truth` the hidden extension values
/// (nominal_extension(truth_base) for nothing hidden). Empty error on success.
FlightRecord generate_record(const ParameterSet& truth_base, const ModelOptions& options, const ExtensionValues& truth,
                             const SyntheticSettings& settings, std::string* error = nullptr);

}  // namespace helisim::validation
