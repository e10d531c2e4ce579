#pragma once
/// @file actuators.hpp
/// The four actuator channels of the R-50 (main-rotor collective, longitudinal and lateral swashplate tilt,
/// tail-rotor collective, in the order of helisim::cx) with the yaw-damper gyro ahead of the tail-rotor servo:
///
///     coll_TR command' = coll_TR command + yaw_damper(r)          (yaw_damper.hpp)
///     applied[i] = servo_i(command'[i])                           (servo.hpp)
///
/// Off by default (enabled = false: commands pass straight through), so the thesis comparisons keep the model the
/// thesis linearized; the parameter file's [actuators] table turns it on.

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
};

struct ActuatorSuiteState {
  std::array<ServoState, kChannels> servo{};
  YawDamperState yaw_damper;
};

/// Empty if usable at step dt_s, else "channel.key: reason".
std::string validate(const ActuatorSuiteConfig& c, double dt_s);

/// Every channel at rest at `controls_rad` (e.g. the trim).
void reset(const ActuatorSuiteConfig& c, ActuatorSuiteState& s, const std::array<double, kChannels>& controls_rad);

/// The controls the rotor sees over the next step, from the commanded ones and the body yaw rate r. No allocation.
std::array<double, kChannels> step(const ActuatorSuiteConfig& c, ActuatorSuiteState& s,
                                   const std::array<double, kChannels>& command_rad, double r_rad_s, double dt_s);

}  // namespace helisim::actuators
