#pragma once
/// @file actuators.hpp
/// The four actuator channels of the R-50 (main-rotor collective, longitudinal and lateral swashplate tilt,
/// tail-rotor collective, in the order of helisim::cx) with the yaw-damper gyro ahead of the tail-rotor servo:
///
///     command' = linkage(command)                                 (swashplate phasing, throw; identity by default)
///     coll_TR command' += yaw_damper(r)                           (yaw_damper.hpp)
///     applied[i] = servo_i(command'[i])                           (servo.hpp)
///
/// The servos are off by default (enabled = false: the linkage's output passes straight through), so the thesis
/// comparisons keep the model the thesis linearized; the parameter file's [actuators] table turns them on. The
/// linkage is geometry, not a servo: it acts whether or not the servos are enabled, and is the identity by default.

#include <array>
#include <string>

#include "helisim/actuators/servo.hpp"
#include "helisim/actuators/yaw_damper.hpp"

namespace helisim::actuators {

inline constexpr int kChannels = 4;  ///< coll_mr, b1, a1, coll_tr
inline constexpr std::array<const char*, kChannels> kChannelNames = {"coll_mr", "b1", "a1", "coll_tr"};

struct ActuatorSuiteConfig {
  bool enabled = false;
  std::array<ServoConfig, kChannels> servo{};
  YawDamperConfig yaw_damper;
  /// Swashplate phasing [deg]: the cyclic commands reach the rotor rotated by this angle,
  /// b1' = b1 cos(phi) - a1 sin(phi), a1' = b1 sin(phi) + a1 cos(phi) (a rigging error of the mixing).
  double control_phase_deg = 0.0;
  /// Per channel (coll_mr, b1, a1, coll_tr): the factor from command to servo input (servo throw or gearing),
  /// applied after the phasing.
  std::array<double, kChannels> input_scale{{1.0, 1.0, 1.0, 1.0}};
};

using LinkageMatrix = std::array<std::array<double, kChannels>, kChannels>;

/// The linkage as a matrix: command' = L command, L = diag(input_scale) R(control_phase_deg) (R rotates b1, a1).
LinkageMatrix linkage_matrix(const ActuatorSuiteConfig& c);
/// command' = L command.
std::array<double, kChannels> linkage(const ActuatorSuiteConfig& c, const std::array<double, kChannels>& command_rad);
/// The command that gives servo inputs `servo_input_rad`: L^-1 applied (a trim at the rotor to a trim command).
std::array<double, kChannels> linkage_inverse(const ActuatorSuiteConfig& c,
                                              const std::array<double, kChannels>& servo_input_rad);

struct ActuatorSuiteState {
  std::array<ServoState, kChannels> servo{};
  YawDamperState yaw_damper;
};

/// Empty if usable at step dt_s, else "channel.key: reason".
std::string validate(const ActuatorSuiteConfig& c, double dt_s);

/// Every channel at rest at the servo inputs of the commands `controls_rad` (e.g. the trim command).
void reset(const ActuatorSuiteConfig& c, ActuatorSuiteState& s, const std::array<double, kChannels>& controls_rad);

/// The controls the rotor sees over the next step, from the commanded ones and the body yaw rate r. No allocation.
std::array<double, kChannels> step(const ActuatorSuiteConfig& c, ActuatorSuiteState& s,
                                   const std::array<double, kChannels>& command_rad, double r_rad_s, double dt_s);

}  // namespace helisim::actuators
