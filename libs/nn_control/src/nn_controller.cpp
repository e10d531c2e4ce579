#include "helisim/nn_control/nn_controller.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <sstream>

#include "helisim/flight_model/kinematics.hpp"
#include "helisim/flight_model/constants.hpp"

namespace helisim {
namespace {

/// Moment controls in the order of Eq. 8.1's delta: lateral, longitudinal cyclic, tail-rotor collective.
constexpr std::array<int, 3> kMomentControls{cx::a1, cx::b1, cx::coll_tr};

int position_of(const StateSelection& s, int sx_index) {
  for (int i = 0; i < s.count; ++i)
    if (s.index[i] == sx_index) return i;
  return -1;
}

double clamp(double x, double limit) { return std::max(-limit, std::min(limit, x)); }

/// P of A^T P + P A = -I for A = [0 1; -ki -kp], and zeta = e^T P b with b = (0, 1): the (1,2), (2,2) entries.
void lyapunov_pb(double kp, double ki, double& p12, double& p22) {
  if (ki > 0.0) {
    p12 = 1.0 / (2.0 * ki);
    p22 = (p12 + 0.5) / kp;
  } else {  // pure P: scalar error dynamics e_dot = -kp e
    p12 = 0.0;
    p22 = 1.0 / (2.0 * kp);
  }
}

int delay_steps(const NnControllerConfig& c, double dt_s) {
  return std::min(kNnMaxDelaySteps - 1, static_cast<int>(std::lround(c.actuator_delay_s / dt_s)));
}

/// Uniform in [-1, 1) from a 32-bit LCG (Numerical Recipes constants): deterministic initial V without <random>.
double lcg_uniform(unsigned& s) {
  s = 1664525u * s + 1013904223u;
  return (s >> 8) * (2.0 / 16777216.0) - 1.0;
}

}  // namespace

InversionModel inversion_model_from_linear(const LinearModel& hover, bool diagonal_only, double scale,
                                           bool quasi_steady_rotor) {
  InversionModel m;
  const std::array<int, 3> rates{position_of(hover.states, sx::p), position_of(hover.states, sx::q),
                                 position_of(hover.states, sx::r)};
  for (int i = 0; i < 3; ++i) {
    if (rates[i] < 0) continue;  // unreachable with the model's analysis states, which always include p, q, r
    for (int j = 0; j < 3; ++j) {
      m.a2(i, j) = rates[j] < 0 ? 0.0 : hover.F(rates[i], rates[j]);
      m.b(i, j) = hover.G(rates[i], kMomentControls[j]);
    }
  }
  if (quasi_steady_rotor) {
    std::array<int, 4> rotor{};
    int nr = 0;
    for (int sxi : {static_cast<int>(sx::beta_c_cr), static_cast<int>(sx::beta_s_cr), static_cast<int>(sx::a1s),
                    static_cast<int>(sx::b1s)}) {
      const int pos = position_of(hover.states, sxi);
      if (pos >= 0) rotor[nr++] = pos;
    }
    if (nr > 0) {
      Eigen::MatrixXd frr(nr, nr), fwr(3, nr), frw(nr, 3), gr(nr, 3);
      for (int a = 0; a < nr; ++a) {
        for (int b = 0; b < nr; ++b) frr(a, b) = hover.F(rotor[a], rotor[b]);
        for (int i = 0; i < 3; ++i) {
          fwr(i, a) = rates[i] < 0 ? 0.0 : hover.F(rates[i], rotor[a]);
          frw(a, i) = rates[i] < 0 ? 0.0 : hover.F(rotor[a], rates[i]);
          gr(a, i) = hover.G(rotor[a], kMomentControls[i]);
        }
      }
      const Eigen::MatrixXd frr_inv = frr.inverse();
      m.a2 -= fwr * frr_inv * frw;
      m.b -= fwr * frr_inv * gr;
    }
  }
  if (diagonal_only) {
    m.a2 = Eigen::Matrix3d(m.a2.diagonal().asDiagonal());
    m.b = Eigen::Matrix3d(m.b.diagonal().asDiagonal());
  }
  m.a2 *= scale;
  m.b *= scale;
  return m;
}

NnControllerConfig make_nn_controller_config(const TrimResult& hover_trim, const LinearModel& hover) {
  NnControllerConfig c;
  c.trim_controls = hover_trim.controls;
  c.model = inversion_model_from_linear(hover);
  c.trim_attitude_rad = Eigen::Vector2d(hover_trim.state[sx::phi], hover_trim.state[sx::theta]);
  return c;
}

NnMeasurement nn_measurement_from_state(const StateVector& x) {
  NnMeasurement m;
  m.velocity_body_m_s = Eigen::Vector3d(x[sx::u], x[sx::v], x[sx::w]);
  m.rate_rad_s = Eigen::Vector3d(x[sx::p], x[sx::q], x[sx::r]);
  m.euler_rad = Eigen::Vector3d(x[sx::phi], x[sx::theta], x[sx::psi]);
  m.position_ned_m = Eigen::Vector3d(x[sx::north], x[sx::east], x[sx::down]);
  return m;
}

NnMeasurement nn_measurement_from_readings(const sensors::SensorReadings& r) {
  NnMeasurement m;
  m.rate_rad_s = r.gyro.value;
  m.euler_rad = r.ahrs.value;
  m.position_ned_m = r.gps_position.value;
  m.velocity_body_m_s = body_from_ned(r.ahrs.value) * r.gps_velocity.value;
  return m;
}

std::string check_nn_controller_config(const NnControllerConfig& c) {
  std::ostringstream why;
  if (!c.trim_controls.allFinite()) why << "trim_controls not finite; ";
  if (!c.model.a2.allFinite() || !c.model.b.allFinite()) why << "inversion model not finite; ";
  else if (std::abs(c.model.b.determinant()) < 1e-9) why << "inversion model B is singular; ";
  if ((c.command_filter_s.array() <= 0.0).any()) why << "command_filter_s must be > 0; ";
  if ((c.kp_1_s.array() <= 0.0).any()) why << "kp_1_s must be > 0; ";
  if ((c.ki_1_s2.array() < 0.0).any()) why << "ki_1_s2 must be >= 0; ";
  if (c.gamma_w < 0 || c.gamma_v < 0 || c.kappa < 0) why << "gamma_w, gamma_v, kappa must be >= 0; ";
  if (!c.axis_learning_rate.allFinite() || (c.axis_learning_rate.array() < 0.0).any())
    why << "axis_learning_rate must be >= 0; ";
  if (!(c.adaptation_dead_zone_rad_s >= 0.0)) why << "adaptation_dead_zone_rad_s must be >= 0; ";
  if (!(c.rate_mode_longitudinal_velocity_gain_rad_m_s >= 0.0) ||
      !std::isfinite(c.rate_mode_longitudinal_velocity_gain_rad_m_s))
    why << "rate_mode_longitudinal_velocity_gain_rad_m_s must be finite and >= 0; ";
  if (!(c.control_authority_rad > 0)) why << "control_authority_rad must be > 0; ";
  if (c.actuator_delay_s < 0 || c.actuator_time_constant_s < 0 || c.output_filter_s < 0) why << "actuator model must be >= 0; ";
  if (!c.input_scale.allFinite() || (c.input_scale.array() <= 0.0).any()) why << "input_scale must be > 0; ";
  return why.str();
}

NnControllerState initial_nn_controller_state(const NnControllerConfig& config) {
  NnControllerState s;
  s.last_command = config.trim_controls;
  for (auto& d : s.delay_line) d.setZero();
  nn_reset_weights(config, s);
  return s;
}

void nn_set_enabled(NnControllerState& state, bool enabled) {
  state.nn_enabled = enabled;
  if (!enabled) state.u_ad.setZero();
}

void nn_reset_weights(const NnControllerConfig& config, NnControllerState& state) {
  unsigned seed = config.initial_v_seed;
  for (int j = 0; j < kNnHidden; ++j)
    for (int i = 0; i < kNnInputs; ++i) state.v(i, j) = config.initial_v_spread * lcg_uniform(seed);
  state.w.setZero();
  state.u_ad.setZero();
}

ControlVector nn_control_update(const NnControllerConfig& c, NnControllerState& s, const NnMeasurement& m,
                                const NnSetpoint& sp, double dt_s) {
  const bool finite = m.velocity_body_m_s.allFinite() && m.rate_rad_s.allFinite() && m.euler_rad.allFinite() &&
                      m.position_ned_m.allFinite() && sp.rate_rad_s.allFinite() && sp.velocity_ned_m_s.allFinite() &&
                      sp.position_ned_m.allFinite() && std::isfinite(sp.heading_rad) && std::isfinite(dt_s) &&
                      dt_s > 0.0;
  if (!finite) {
    ++s.rejected_measurements;
    return s.last_command;
  }
  const Eigen::Vector3d& omega = m.rate_rad_s;
  const double phi = m.euler_rad[0], theta = m.euler_rad[1], psi = m.euler_rad[2];
  if (!s.initialized) {
    s.attitude_ref_rad = m.euler_rad;
    s.height_ref_down_m = sp.mode == NnMode::kRate ? sp.position_ned_m[2] : m.position_ned_m[2];
    s.initialized = true;
  }

  // Velocity over ground, NED, from the body velocity (3-2-1 Euler angles).
  const Eigen::Vector3d v_ned = ned_from_body(m.euler_rad) * m.velocity_body_m_s;
  const double cp = std::cos(psi), spsi = std::sin(psi);  // the heading frame of the outer loops

  // Outer loops -> rate command omega_cmd (and the down reference for the collective).
  Eigen::Vector3d omega_cmd;
  double down_rate_cmd = 0.0;
  if (sp.mode == NnMode::kRate) {
    // RCAH: the attitude reference integrates the commanded Euler rates (body rates to first order about hover).
    s.attitude_ref_rad += dt_s * sp.rate_rad_s;
    Eigen::Vector3d att_err = s.attitude_ref_rad - m.euler_rad;
    att_err[2] = std::remainder(att_err[2], kTwoPi);
    omega_cmd = sp.rate_rad_s + c.attitude_gain_1_s.cwiseProduct(att_err);
    if (c.rate_mode_lateral_velocity_hold && sp.rate_rad_s[0] == 0.0) {
      // Lateral ground velocity in the heading frame -> roll reference (right roll accelerates to the right).
      const double dv_y = spsi * v_ned[0] - cp * v_ned[1];  // 0 - v_y
      const double unclamped = c.velocity_gain_rad_m_s * dv_y + c.velocity_ki_rad_m * s.velocity_integral_m[1];
      if (std::abs(unclamped) < c.max_tilt_rad) s.velocity_integral_m[1] += dt_s * dv_y;
      s.attitude_ref_rad[0] = c.trim_attitude_rad[0] + clamp(unclamped, c.max_tilt_rad);
      omega_cmd[0] = c.tilt_gain_1_s * (s.attitude_ref_rad[0] - phi);
    }
    if (c.rate_mode_longitudinal_velocity_gain_rad_m_s > 0.0) {
      // Longitudinal drift hold under the pilot's pitch command: the pitch attitude reference is biased nose down
      // when drifting backwards (and up when forwards), flown at the attitude-hold gain, so that the doublets do not
      // leave the R-50 in rearward flight, where it is directionally divergent.
      const double dv_x = -(cp * v_ned[0] + spsi * v_ned[1]);  // 0 - v_x, heading frame
      const double theta_bias = -clamp(c.rate_mode_longitudinal_velocity_gain_rad_m_s * dv_x, c.max_tilt_rad);
      omega_cmd[1] += c.attitude_gain_1_s[1] * theta_bias;
    }
    s.height_ref_down_m = sp.position_ned_m[2];
  } else {
    Eigen::Vector3d v_cmd = sp.velocity_ned_m_s;
    if (sp.mode == NnMode::kPosition) {
      v_cmd = c.position_gain_1_s * (sp.position_ned_m - m.position_ned_m);
      const double h = v_cmd.head<2>().norm();
      if (h > c.max_speed_m_s) v_cmd.head<2>() *= c.max_speed_m_s / h;
      v_cmd[2] = clamp(v_cmd[2], c.max_climb_m_s);
      s.height_ref_down_m = sp.position_ned_m[2];
    } else {
      s.height_ref_down_m += dt_s * v_cmd[2];
      down_rate_cmd = v_cmd[2];
    }
    // Horizontal velocity error in the heading frame -> pitch (nose down to accelerate forward) and roll.
    const Eigen::Vector2d dv_ned = v_cmd.head<2>() - v_ned.head<2>();
    const Eigen::Vector2d dv(cp * dv_ned[0] + spsi * dv_ned[1], -spsi * dv_ned[0] + cp * dv_ned[1]);
    const double tilt = c.max_tilt_rad;
    const Eigen::Vector2d unclamped = c.velocity_gain_rad_m_s * dv + c.velocity_ki_rad_m * s.velocity_integral_m;
    if (std::abs(unclamped[0]) < tilt && std::abs(unclamped[1]) < tilt) s.velocity_integral_m += dt_s * dv;
    const double theta_cmd = c.trim_attitude_rad[1] - clamp(unclamped[0], tilt);
    const double phi_cmd = c.trim_attitude_rad[0] + clamp(unclamped[1], tilt);
    s.attitude_ref_rad = Eigen::Vector3d(phi_cmd, theta_cmd, sp.heading_rad);
    omega_cmd[0] = c.tilt_gain_1_s * (phi_cmd - phi);
    omega_cmd[1] = c.tilt_gain_1_s * (theta_cmd - theta);
    omega_cmd[2] = c.heading_gain_1_s * std::remainder(sp.heading_rad - psi, kTwoPi);
  }
  for (int i = 0; i < 3; ++i) omega_cmd[i] = clamp(omega_cmd[i], c.max_rate_cmd_rad_s);

  // Reference model and PI on the rate error (Eq. 8.3).
  const Eigen::Vector3d ref_dot = (omega_cmd - s.rate_ref_rad_s).cwiseQuotient(c.command_filter_s);
  s.rate_error_rad_s = s.rate_ref_rad_s - omega;
  s.rate_error_integral_rad += dt_s * s.rate_error_rad_s;
  const Eigen::Vector3d u_pd =
      c.kp_1_s.cwiseProduct(s.rate_error_rad_s) + c.ki_1_s2.cwiseProduct(s.rate_error_integral_rad);

  // NN forward pass (Fig. 8.2) on states and the last pseudo-control (U depends on U_ad: no algebraic loop).
  NnInputVector xbar;
  xbar << c.bias_v, omega, phi, theta, m.velocity_body_m_s,
      c.pseudo_control_input ? s.pseudo_control : Eigen::Vector3d::Zero();
  xbar = xbar.cwiseQuotient(c.input_scale);
  const Eigen::Matrix<double, kNnHidden, 1> z = s.v.transpose() * xbar;
  Eigen::Matrix<double, kNnHidden + 1, 1> sigma;
  Eigen::Matrix<double, kNnHidden, 1> dsigma;  // diagonal of sigma' below its zero bias row
  sigma[0] = c.bias_w;
  for (int j = 0; j < kNnHidden; ++j) {
    const double sj = 1.0 / (1.0 + std::exp(-c.activation * z[j]));
    sigma[j + 1] = sj;
    dsigma[j] = c.activation * sj * (1.0 - sj);
  }
  s.u_ad = s.nn_enabled ? Eigen::Vector3d(s.w.transpose() * sigma) : Eigen::Vector3d::Zero();

  // Pseudo-control (Eq. 8.2) and the approximate inverse (Eq. 8.5, x1 = 0).
  s.pseudo_control = ref_dot + u_pd - s.u_ad;
  const Eigen::Vector3d delta_cmd = c.model.b.inverse() * (s.pseudo_control - c.model.a2 * omega);
  Eigen::Vector3d delta = delta_cmd;
  bool saturated = false;
  for (int i = 0; i < 3; ++i) {
    delta[i] = clamp(delta_cmd[i], c.control_authority_rad);
    saturated = saturated || delta[i] != delta_cmd[i];
  }
  if (saturated) ++s.saturated_steps;
  if (c.output_filter_s > 0.0) {
    s.output_filtered += (1.0 - std::exp(-dt_s / c.output_filter_s)) * (delta - s.output_filtered);
    delta = s.output_filtered;
  }

  // PCH: the actuator model (delay line, lag) gives delta-hat; the undelivered pseudo-control is the hedge.
  const int n = delay_steps(c, dt_s);
  s.delay_line[s.delay_head] = delta;
  const Eigen::Vector3d delayed = s.delay_line[(s.delay_head - n + kNnMaxDelaySteps) % kNnMaxDelaySteps];
  s.delay_head = (s.delay_head + 1) % kNnMaxDelaySteps;
  if (c.actuator_time_constant_s > 0.0)
    s.actuator_estimate += (1.0 - std::exp(-dt_s / c.actuator_time_constant_s)) * (delayed - s.actuator_estimate);
  else
    s.actuator_estimate = delayed;
  s.hedge = c.model.b * (delta_cmd - s.actuator_estimate);

  // Weight update (Kim & Calise 1997 with e-modification), forward Euler.
  if (s.nn_enabled && s.rate_error_rad_s.norm() >= c.adaptation_dead_zone_rad_s) {
    Eigen::Vector3d zeta;
    double e_norm2 = 0.0;
    for (int i = 0; i < 3; ++i) {
      double p12, p22;
      lyapunov_pb(c.kp_1_s[i], c.ki_1_s2[i], p12, p22);
      zeta[i] = c.axis_learning_rate[i] * (p12 * s.rate_error_integral_rad[i] + p22 * s.rate_error_rad_s[i]);
      e_norm2 += s.rate_error_integral_rad[i] * s.rate_error_integral_rad[i] +
                 s.rate_error_rad_s[i] * s.rate_error_rad_s[i];
    }
    const double e_norm = std::sqrt(e_norm2);
    Eigen::Matrix<double, kNnHidden + 1, 1> sigma_hat = sigma;  // sigma - sigma' V^T xbar
    sigma_hat.tail<kNnHidden>() -= dsigma.cwiseProduct(z);
    const Eigen::Matrix<double, kNnHidden, 1> back = dsigma.cwiseProduct(s.w.bottomRows<kNnHidden>() * zeta);
    const NnOuterWeights w_dot = -c.gamma_w * (sigma_hat * zeta.transpose() + c.kappa * e_norm * s.w);
    const NnInnerWeights v_dot = -c.gamma_v * (xbar * back.transpose() + c.kappa * e_norm * s.v);
    s.w += dt_s * w_dot;
    s.v += dt_s * v_dot;
    const double nw = s.w.norm(), nv = s.v.norm();
    if (nw > c.max_weight_norm || nv > c.max_weight_norm) ++s.weight_clamps;
    if (nw > c.max_weight_norm) s.w *= c.max_weight_norm / nw;
    if (nv > c.max_weight_norm) s.v *= c.max_weight_norm / nv;
  }

  // Hedged reference model: omega_c_dot = (omega_cmd - omega_c) / tau - nu_h.
  s.rate_ref_dot_rad_s2 = ref_dot;
  s.rate_ref_rad_s += dt_s * (ref_dot - s.hedge);

  // Collective: PID on the height (down) error, z down; more collective climbs.
  const double e_z = m.position_ned_m[2] - s.height_ref_down_m;  // > 0: too low
  const double e_vz = v_ned[2] - down_rate_cmd;                  // > 0: sinking too fast
  const double coll_unclamped = c.height_kp_rad_m * e_z + c.height_kd_rad_m_s * e_vz +
                                c.height_ki_rad_m_s * s.height_integral_m_s;
  if (std::abs(coll_unclamped) < c.control_authority_rad) s.height_integral_m_s += dt_s * e_z;

  ControlVector u = c.trim_controls;
  u[cx::coll_mr] += clamp(coll_unclamped, c.control_authority_rad);
  for (int i = 0; i < 3; ++i) u[kMomentControls[i]] += delta[i];
  s.last_command = u;
  ++s.steps;
  return u;
}

}  // namespace helisim
