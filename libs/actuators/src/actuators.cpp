#include "helisim/actuators/actuators.hpp"

namespace helisim::actuators {

std::string validate(const ActuatorSuiteConfig& c, double dt_s) {
  for (int i = 0; i < kChannels; ++i) {
    const std::string e = validate(c.servo[i], dt_s);
    if (!e.empty()) return std::string(kChannelNames[i]) + "." + e;
  }
  if (!(c.yaw_damper.authority_rad >= 0.0)) return "yaw_damper.authority_rad: must be >= 0";
  return {};
}

void reset(const ActuatorSuiteConfig& c, ActuatorSuiteState& s, const std::array<double, kChannels>& u) {
  for (int i = 0; i < kChannels; ++i) reset(c.servo[i], s.servo[i], u[i]);
  s.yaw_damper = YawDamperState{};
}

std::array<double, kChannels> step(const ActuatorSuiteConfig& c, ActuatorSuiteState& s,
                                   const std::array<double, kChannels>& command, double r_rad_s, double dt_s) {
  std::array<double, kChannels> u = command;
  u[3] += step(c.yaw_damper, s.yaw_damper, r_rad_s, dt_s);
  if (!c.enabled) return u;
  for (int i = 0; i < kChannels; ++i) u[i] = step(c.servo[i], s.servo[i], u[i], dt_s);
  return u;
}

}  // namespace helisim::actuators
