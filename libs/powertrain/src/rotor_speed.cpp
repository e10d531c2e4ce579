#include "helisim/powertrain/rotor_speed.hpp"

#include <algorithm>
#include <cmath>

namespace helisim::powertrain {

std::string validate(const RotorSpeedConfig& c) {
  if (!(c.nominal_rad_s > 0.0)) return "nominal_rad_s: must be positive";
  if (!(c.inertia_kg_m2 > 0.0)) return "inertia_kg_m2: must be positive";
  if (!(c.engine_max_power_w > 0.0)) return "engine_max_power_w: must be positive";
  if (!(c.engine_time_constant_s > 0.0)) return "engine_time_constant_s: must be positive";
  if (!(c.governor_kp_per_rad_s >= 0.0) || !(c.governor_ki_per_rad >= 0.0)) return "governor gains: must be >= 0";
  if (!(c.failure_throttle >= 0.0 && c.failure_throttle <= 1.0)) return "failure_throttle: must be in [0, 1]";
  if (!(c.governor_off_s >= 0.0) || !(c.governor_failure_s >= 0.0)) return "governor event times: must be >= 0";
  return {};
}

void reset(const RotorSpeedConfig& c, RotorSpeedState& s, double q_load) {
  s.omega_rad_s = c.nominal_rad_s;
  s.engine_torque_n_m = q_load;
  s.throttle = std::clamp(q_load * c.nominal_rad_s / c.engine_max_power_w, 0.0, 1.0);
  s.error_integral_rad = c.governor_ki_per_rad > 0.0 ? s.throttle / c.governor_ki_per_rad : 0.0;
  s.governor_active = c.governor_enabled;
}

void apply_events(const RotorSpeedConfig& c, RotorSpeedState& s, double time_s) {
  if (time_s >= c.governor_failure_s) {
    s.governor_active = false;
    s.throttle = c.failure_throttle;
  } else if (time_s >= c.governor_off_s) {
    s.governor_active = false;
  }
}

double step(const RotorSpeedConfig& c, RotorSpeedState& s, double q_load, double dt) {
  if (!std::isfinite(q_load)) q_load = s.engine_torque_n_m;  // hold the balance rather than integrate a NaN
  if (s.governor_active) {
    const double e = c.nominal_rad_s - s.omega_rad_s;
    const double raw = c.governor_kp_per_rad_s * e + c.governor_ki_per_rad * (s.error_integral_rad + e * dt);
    // Conditional integration: the integrator stops while the throttle is saturated in the error's direction.
    if ((raw < 1.0 || e < 0.0) && (raw > 0.0 || e > 0.0)) s.error_integral_rad += e * dt;
    s.throttle = std::clamp(c.governor_kp_per_rad_s * e + c.governor_ki_per_rad * s.error_integral_rad, 0.0, 1.0);
  }
  const double q_cmd = s.throttle * c.engine_max_power_w / std::max(s.omega_rad_s, c.min_speed_rad_s);
  // Exact step of the lag and the exact mean of its torque over the step.
  const double a = std::exp(-dt / c.engine_time_constant_s);
  const double q0 = s.engine_torque_n_m;
  s.engine_torque_n_m = q_cmd + (q0 - q_cmd) * a;
  const double mean = q_cmd + (q0 - q_cmd) * (1.0 - a) * c.engine_time_constant_s / dt;
  s.omega_rad_s = std::max(0.0, s.omega_rad_s + dt * (mean - q_load) / c.inertia_kg_m2);
  return s.omega_rad_s;
}

}  // namespace helisim::powertrain
