#pragma once
/// @file vehicle.hpp
/// The one configuration of a vehicle: a parameter file's Appendix A names (parameter_file.hpp) and its tables
/// (sections.hpp), parsed together, with NAME=VALUE and table.key=VALUE overrides. Every command that flies or
/// analyses the vehicle reads it through here (libs/config_io reads the file; libs/plant builds the vehicle). No file
/// I/O.

#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>

#include "helisim/parameter_file/parameter_file.hpp"
#include "helisim/parameter_file/sections.hpp"

namespace helisim {

/// Bad input (a file, a key, a value, an option): reported as "file:line: key: reason", exit status 2.
struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
  explicit InputError(const ParameterError& e) : std::runtime_error(e.message()) {}
};

struct VehicleConfig {
  ParameterSet airframe = *preset("r50");  ///< Appendix A, in its units
  SimulationSections sections;             ///< [model], [sensors], [actuators], [wind], [ground_effect]
};

struct VehicleLoad {
  VehicleConfig config;
  std::optional<ParameterError> error;
};

/// A preset as a vehicle: "r50", "r50-avionics", "r50-appendix-a" (parameters with the default tables), or
/// "r50-flight" (r50_flight_text()).
std::optional<VehicleConfig> preset_vehicle(std::string_view name);

/// The `r50-flight` preset as parameter-file text: `r50-avionics` with Chapter 7's findings as table keys (the
/// measured delays of Table 7.2, the yaw-damper gyro, the rate gyro's Bessel anti-aliasing filter), each with its
/// source in a comment.
std::string_view r50_flight_text();

/// Parses a parameter file's text: the Appendix A names over the base preset, then the tables over their defaults.
VehicleLoad parse_vehicle_text(std::string_view text, const std::string& source, double dt_s = 0.01);

/// Applies one override: "table.key=VALUE" (a table key, as TOML) or "NAME=VALUE" (an Appendix A name).
std::optional<ParameterError> apply_vehicle_override(VehicleConfig& config, std::string_view assignment,
                                                     double dt_s = 0.01);

/// The whole configuration as a parameter file that parse_vehicle_text() reads back to the same values: every
/// Appendix A name, then every table key that differs from its default.
std::string to_vehicle_text(const VehicleConfig& config, const std::string& header_comment);

}  // namespace helisim
