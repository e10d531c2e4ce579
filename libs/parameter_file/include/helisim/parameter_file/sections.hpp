#pragma once
/// @file sections.hpp
/// The parameter file's tables beside the Appendix A names: [sensors], [actuators] and [wind], in SI units with the
/// unit in each key's name (the flight-model parser skips these tables):
///
///     [sensors.gyro]
///     noise_density = 8.7e-4        # rad/s/sqrt(Hz)
///     latency_s = 0.02
///     [[sensors.gyro.failures]]
///     kind = "stuck"                # stuck, dropout, bias_jump, latency_spike
///     start_s = 10.0
///     duration_s = 2.0
///     [actuators]
///     enabled = true
///     [actuators.coll_tr]
///     delay_s = 0.05
///     [actuators.yaw_damper]
///     enabled = true
///     [wind]
///     speed_20ft_m_s = 5.0
///     [wind.turbulence]
///     enabled = true
///     [[wind.gusts]]
///     start_s = 5.0
///     length_m = 20.0
///     amplitude_ned_m_s = [0.0, 0.0, -2.0]
///
/// Every key, its unit, bounds and default is listed by section_keys() (docs/sensors.md has the table). Errors name
/// the source, line, key and reason, as the flight-model parser's do. No file I/O.

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "helisim/actuators/actuators.hpp"
#include "helisim/disturbances/wind.hpp"
#include "helisim/parameter_file/parameter_file.hpp"
#include "helisim/powertrain/rotor_speed.hpp"
#include "helisim/sensors/sensor.hpp"

namespace helisim {

struct SimulationSections {
  sensors::SensorSuiteConfig sensors = sensors::r50_sensor_defaults();
  actuators::ActuatorSuiteConfig actuators;
  disturbances::WindConfig wind;
  powertrain::RotorSpeedConfig rotor_speed;  ///< [rotor_speed]: engine and governor, off by default
};

struct SectionLoad {
  SimulationSections sections;
  std::optional<ParameterError> error;
};

/// True for the top-level table names this file handles ("sensors", "actuators", "wind", "rotor_speed").
bool is_section_name(std::string_view name);

/// Parses the [sensors], [actuators] and [wind] tables of a parameter file's text over the defaults; the rest of the
/// file (Appendix A names) is ignored here. Checks every channel with validate(..., dt_s).
SectionLoad parse_sections(std::string_view text, const std::string& source, double dt_s = 0.01);

/// Applies one dotted override, e.g. "sensors.gyro.latency_s=0.02" or "wind.turbulence.enabled=true".
std::optional<ParameterError> apply_section_override(SimulationSections& s, std::string_view assignment,
                                                     double dt_s = 0.01);

/// One line per key: "sensors.gyro.latency_s  number  [s]  default 0.01".
std::vector<std::string> section_keys();

}  // namespace helisim
