#include "helisim/actuators/servo.hpp"

#include <algorithm>
#include <cmath>

namespace helisim::actuators {

namespace {

// Exact solution over dt of e'' + 2 zeta wn e' + wn^2 e = 0, e = x - c (c held constant).
void second_order_step(double wn, double zeta, double dt, double& e, double& v) {
  const double e0 = e, v0 = v;
  if (zeta < 1.0 - 1e-9) {
    const double wd = wn * std::sqrt(1.0 - zeta * zeta);
    const double decay = std::exp(-zeta * wn * dt);
    const double c = std::cos(wd * dt), s = std::sin(wd * dt);
    const double b = (v0 + zeta * wn * e0) / wd;
    e = decay * (e0 * c + b * s);
    v = decay * (v0 * c - (zeta * wn * b + wd * e0) * s);
  } else if (zeta <= 1.0 + 1e-9) {
    const double decay = std::exp(-wn * dt);
    const double b = v0 + wn * e0;
    e = decay * (e0 + b * dt);
    v = decay * (b - wn * (e0 + b * dt));
  } else {
    const double root = wn * std::sqrt(zeta * zeta - 1.0);
    const double r1 = -zeta * wn + root, r2 = -zeta * wn - root;
    const double a1 = (v0 - r2 * e0) / (r1 - r2), a2 = e0 - a1;
    const double x1 = std::exp(r1 * dt), x2 = std::exp(r2 * dt);
    e = a1 * x1 + a2 * x2;
    v = a1 * r1 * x1 + a2 * r2 * x2;
  }
}

}  // namespace

std::string validate(const ServoConfig& c, double dt_s) {
  if (!(dt_s > 0.0) || !std::isfinite(dt_s)) return "dt_s: must be positive";
  if (!(c.min_rad < c.max_rad)) return "min_rad: must be less than max_rad";
  if (!(c.delay_s >= 0.0)) return "delay_s: must be >= 0";
  if (c.delay_s / dt_s > static_cast<double>(kMaxDelaySteps - 2))
    return "delay_s: longer than the ring buffer (" + std::to_string(kMaxDelaySteps - 2) + " steps of dt)";
  if (c.order == LagOrder::kFirst && !(c.time_constant_s > 0.0)) return "time_constant_s: must be positive";
  if (c.order == LagOrder::kSecond && !(c.natural_frequency_rad_s > 0.0 && c.damping_ratio > 0.0))
    return "natural_frequency_rad_s, damping_ratio: must be positive";
  if (!(c.free_play_rad >= 0.0)) return "free_play_rad: must be >= 0";
  return {};
}

void reset(const ServoConfig& c, ServoState& s, double position_rad) {
  const double x = std::clamp(position_rad, c.min_rad, c.max_rad);
  s.commands.fill(x);
  s.position_rad = x;
  s.rate_rad_s = 0.0;
  s.output_rad = x;
}

double step(const ServoConfig& c, ServoState& s, double command_rad, double dt_s) {
  // A non-finite command is not a position: hold the last one (the caller counts rejects).
  if (!std::isfinite(command_rad)) command_rad = s.commands.at(0);
  s.commands.push(command_rad);
  // The command applied over this step is the one issued delay_s before its start.
  const double target = std::clamp(s.commands.delayed(c.delay_s / dt_s), c.min_rad, c.max_rad);
  const double x0 = s.position_rad;
  double x = x0, v = s.rate_rad_s;
  switch (c.order) {
    case LagOrder::kNone:
      x = target;
      break;
    case LagOrder::kFirst:
      x = target + (x0 - target) * std::exp(-dt_s / c.time_constant_s);
      break;
    case LagOrder::kSecond: {
      double e = x0 - target;
      second_order_step(c.natural_frequency_rad_s, c.damping_ratio, dt_s, e, v);
      x = target + e;
      break;
    }
  }
  if (c.rate_limit_rad_s > 0.0) {
    const double max_change = c.rate_limit_rad_s * dt_s;
    x = std::clamp(x, x0 - max_change, x0 + max_change);
    v = std::clamp(v, -c.rate_limit_rad_s, c.rate_limit_rad_s);
  }
  x = std::clamp(x, c.min_rad, c.max_rad);
  if (c.order != LagOrder::kSecond) v = (x - x0) / dt_s;
  s.position_rad = x;
  s.rate_rad_s = v;
  // Free play: the linkage output is dragged along only once the servo has crossed the gap.
  const double half = 0.5 * c.free_play_rad;
  if (x - s.output_rad > half) s.output_rad = x - half;
  else if (x - s.output_rad < -half) s.output_rad = x + half;
  return s.output_rad;
}

}  // namespace helisim::actuators
