#pragma once
/// @file sections.hpp
/// The parameter file's tables beside the Appendix A names: [model], [sensors], [actuators], [wind] and
/// [ground_effect], in SI units with the unit in each key's name (the flight-model parser skips these tables):
///
///     [model]
///     control_rotor = true          # false: no Hiller control rotor (Section 5.7)
///     flapping = "quasi-steady"     # or "first-order" (the 10-DOF model)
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
///     [ground_effect]
///     enabled = true
///     image_gain = 1.0              # Cheeseman-Bennett image strength k
///
///     [rotor_speed]
///     enabled = true                # Omega a state: engine, PI governor, drivetrain inertia (libs/powertrain)
///     governor_off_s = 5.0          # a scenario event: the governor switched off, the throttle held
///
/// Every key, its unit, bounds and default is listed by section_keys() (docs/sensors.md has the table). Errors name
/// the source, line, key and reason, as the flight-model parser's do. No file I/O.

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "helisim/actuators/actuators.hpp"
#include "helisim/disturbances/wind.hpp"
#include "helisim/flight_model/ground_effect.hpp"
#include "helisim/flight_model/model.hpp"
#include "helisim/parameter_file/parameter_file.hpp"
#include "helisim/powertrain/rotor_speed.hpp"
#include "helisim/sensors/sensor.hpp"

namespace helisim {

struct SimulationSections {
  ModelOptions model;                        ///< [model]: control rotor, flapping
  sensors::SensorSuiteConfig sensors = sensors::r50_sensor_defaults();
  actuators::ActuatorSuiteConfig actuators;  ///< [actuators]: off by default
  disturbances::WindConfig wind;             ///< [wind]: still air by default
  GroundEffectConfig ground_effect;          ///< [ground_effect]: Cheeseman-Bennett, on by default
  /// [rotor_speed]: off by default (the thesis's constant rotor speed); nominal_rad_s is the airframe's RPM_MR, set
  /// by the plant, not a key.
  powertrain::RotorSpeedConfig rotor_speed;
};

struct SectionLoad {
  SimulationSections sections;
  std::optional<ParameterError> error;
};

/// True for the top-level table names this file handles ("model", "sensors", "actuators", "wind", "ground_effect",
/// "rotor_speed").
bool is_section_name(std::string_view name);

/// Parses the tables of a parameter file's text over the defaults; the rest of the file (Appendix A names) is left to
/// parse_parameter_text. Checks every channel with validate(..., dt_s).
SectionLoad parse_sections(std::string_view text, const std::string& source, double dt_s = 0.01);

/// Applies one dotted override, e.g. "sensors.gyro.latency_s=0.02" or "wind.turbulence.enabled=true".
std::optional<ParameterError> apply_section_override(SimulationSections& s, std::string_view assignment,
                                                     double dt_s = 0.01);

/// One line per key: "sensors.gyro.latency_s  [s]  default 0.01".
std::vector<std::string> section_keys();

/// Every key as a dotted name with its default value as TOML text, and a different valid value (for the test that
/// every key changes what the plant computes).
struct SectionKey {
  std::string name, default_value, other_value;
};
std::vector<SectionKey> section_key_list();

/// The tables of `s` that differ from the defaults, as parameter-file text that parse_sections() reads back to `s`.
std::string to_sections_text(const SimulationSections& s);

}  // namespace helisim
