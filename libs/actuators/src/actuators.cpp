#include "helisim/actuators/actuators.hpp"

#include <cmath>

#include "helisim/flight_model/constants.hpp"

namespace helisim::actuators {

std::string validate(const ActuatorSuiteConfig& c, double dt_s) {
  for (int i = 0; i < kChannels; ++i) {
    const std::string e = validate(c.servo[i], dt_s);
    if (!e.empty()) return std::string(kChannelNames[i]) + "." + e;
  }
  if (!(c.yaw_damper.authority_rad >= 0.0)) return "yaw_damper.authority_rad: must be >= 0";
  if (!(std::abs(c.control_phase_deg) <= 180.0)) return "control_phase_deg: must be within +-180 deg";
  for (int i = 0; i < kChannels; ++i)
    if (!(c.input_scale[i] > 0.0 && std::isfinite(c.input_scale[i])))
      return std::string(kChannelNames[i]) + ".input_scale: must be finite and > 0";
  return {};
}

LinkageMatrix linkage_matrix(const ActuatorSuiteConfig& c) {
  const double phi = c.control_phase_deg * kDegree, cp = std::cos(phi), sp = std::sin(phi);
  LinkageMatrix l{};
  l[0][0] = c.input_scale[0];
  l[1][1] = c.input_scale[1] * cp;
  l[1][2] = -c.input_scale[1] * sp;
  l[2][1] = c.input_scale[2] * sp;
  l[2][2] = c.input_scale[2] * cp;
  l[3][3] = c.input_scale[3];
  return l;
}

std::array<double, kChannels> linkage(const ActuatorSuiteConfig& c, const std::array<double, kChannels>& u) {
  if (c.control_phase_deg == 0.0 && c.input_scale == std::array<double, kChannels>{{1.0, 1.0, 1.0, 1.0}}) return u;
  const LinkageMatrix l = linkage_matrix(c);
  std::array<double, kChannels> out{};
  for (int i = 0; i < kChannels; ++i)
    for (int j = 0; j < kChannels; ++j) out[i] += l[i][j] * u[j];
  return out;
}

std::array<double, kChannels> linkage_inverse(const ActuatorSuiteConfig& c, const std::array<double, kChannels>& v) {
  // L^-1 = R(-phi) diag(1 / input_scale).
  const double phi = c.control_phase_deg * kDegree, cp = std::cos(phi), sp = std::sin(phi);
  const double b1 = v[1] / c.input_scale[1], a1 = v[2] / c.input_scale[2];
  return {{v[0] / c.input_scale[0], b1 * cp + a1 * sp, -b1 * sp + a1 * cp, v[3] / c.input_scale[3]}};
}

void reset(const ActuatorSuiteConfig& c, ActuatorSuiteState& s, const std::array<double, kChannels>& command) {
  const std::array<double, kChannels> u = linkage(c, command);
  for (int i = 0; i < kChannels; ++i) reset(c.servo[i], s.servo[i], u[i]);
  s.yaw_damper = YawDamperState{};
}

std::array<double, kChannels> step(const ActuatorSuiteConfig& c, ActuatorSuiteState& s,
                                   const std::array<double, kChannels>& command, double r_rad_s, double dt_s) {
  std::array<double, kChannels> u = linkage(c, command);
  u[3] += step(c.yaw_damper, s.yaw_damper, r_rad_s, dt_s);
  if (!c.enabled) return u;
  for (int i = 0; i < kChannels; ++i) u[i] = step(c.servo[i], s.servo[i], u[i], dt_s);
  return u;
}

}  // namespace helisim::actuators
