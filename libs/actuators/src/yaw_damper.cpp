#include "helisim/actuators/yaw_damper.hpp"

#include <algorithm>
#include <cmath>

namespace helisim::actuators {

double step(const YawDamperConfig& c, YawDamperState& s, double r_rad_s, double dt_s) {
  if (!c.enabled || !std::isfinite(r_rad_s)) return 0.0;
  double r = r_rad_s;
  if (c.washout_time_constant_s > 0.0) {
    // r_hp = r - lowpass(r): the exact ZOH step of the low-pass 1 / (1 + tau s).
    const double a = std::exp(-dt_s / c.washout_time_constant_s);
    s.washout_lowpass_rad_s = a * s.washout_lowpass_rad_s + (1.0 - a) * r;
    r -= s.washout_lowpass_rad_s;
  }
  return std::clamp(-c.gain_rad_per_rad_s * r, -c.authority_rad, c.authority_rad);
}

}  // namespace helisim::actuators
