#pragma once
/// @file config_io.hpp
/// The one loader of a vehicle's configuration, for the command line and every service: a preset name or a parameter
/// file (parameter_file/vehicle.hpp parses its text), a scenario's [wind] table, then the overrides. File I/O lives
/// here so that the libraries below stay pure. Every error is a helisim::InputError "file:line: key: reason".

#include <string>
#include <vector>

#include "helisim/parameter_file/vehicle.hpp"

namespace helisim::config_io {

/// The file's bytes; InputError "PATH: cannot be read" when it cannot be opened.
std::string read_text_file(const std::string& path);

/// Where a vehicle's configuration comes from, in the order it is applied.
struct VehicleSource {
  std::string params = "r50";           ///< a preset name or a parameter file
  std::string wind_from;                ///< a scenario file whose [wind] table replaces the vehicle's (empty: none)
  std::vector<std::string> overrides;   ///< NAME=VALUE (Appendix A) and table.key=VALUE, in order
  double dt_s = 0.01;                   ///< the frame period the sensor and actuator tables are checked against
};

/// Loads, applies and checks the configuration. Throws InputError.
VehicleConfig load_vehicle(const VehicleSource& source);

/// A scenario file's [wind] table (the same keys as a parameter file's [wind]), over the still-air defaults.
/// Any other vehicle table in the file ([sensors], [actuators], ...) is refused: a scenario sets the weather, the
/// parameter file the vehicle. Throws InputError.
disturbances::WindConfig load_scenario_wind(const std::string& path);

/// The configuration's source as parameter-file text, for a dataset's metadata: the file as written, or the preset.
std::string vehicle_source_text(const std::string& params);

}  // namespace helisim::config_io
