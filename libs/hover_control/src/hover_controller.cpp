#include "helisim/hover_control/hover_controller.hpp"

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <unsupported/Eigen/MatrixFunctions>
#include <algorithm>
#include <cmath>
#include <sstream>
#include "helisim/flight_model/constants.hpp"
#include "helisim/flight_model/kinematics.hpp"

namespace helisim {

namespace {

constexpr double kMaxHoverGroundSpeed_m_s = 0.05;

double wrap_angle(double a) { return std::remainder(a, 2.0 * kPi); }

bool is_rotor_state(int sx_index) {
  return sx_index == sx::beta_c_cr || sx_index == sx::beta_s_cr || sx_index == sx::a1s || sx_index == sx::b1s;
}

bool fail(std::string* error, const std::string& why) {
  if (error) *error = why;
  return false;
}

bool check_config(const HoverControllerConfig& c, std::string* error) {
  auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  if (!positive(c.dt_s) || c.dt_s > 0.1) return fail(error, "dt_s must be in (0, 0.1] s");
  const double limits[] = {c.max_horizontal_position_m, c.max_vertical_position_m, c.max_heading_rad,
                           c.max_horizontal_speed_m_s, c.max_vertical_speed_m_s, c.max_attitude_rad,
                           c.max_roll_pitch_rate_rad_s, c.max_yaw_rate_rad_s, c.max_collective_rad,
                           c.max_cyclic_rad, c.max_tail_rotor_rad, c.control_authority_rad,
                           c.max_position_error_m, c.max_heading_error_rad, c.riccati_tolerance};
  for (double v : limits)
    if (!positive(v)) return fail(error, "every Bryson limit, run-time limit and tolerance must be positive and finite");
  if (c.integral_action && !(positive(c.max_horizontal_position_integral_m_s) &&
                             positive(c.max_vertical_position_integral_m_s) && positive(c.max_heading_integral_rad_s)))
    return fail(error, "the Bryson limits on the integrators must be positive and finite");
  if (!(std::isfinite(c.max_rotor_tilt_rad) && c.max_rotor_tilt_rad >= 0.0))
    return fail(error, "max_rotor_tilt_rad must be finite and >= 0 (0: unweighted)");
  if (c.max_riccati_iterations < 1) return fail(error, "max_riccati_iterations must be at least 1");
  return true;
}

/// ZOH of xdot = F x + G w: exp([F G; 0 0] dt) = [Phi Gamma; 0 I].
void zero_order_hold(const Eigen::MatrixXd& F, const Eigen::MatrixXd& G, double dt, Eigen::MatrixXd& phi,
                     Eigen::MatrixXd& gamma) {
  const int n = static_cast<int>(F.rows()), m = static_cast<int>(G.cols());
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(n + m, n + m);
  M.topLeftCorner(n, n) = F * dt;
  M.topRightCorner(n, m) = G * dt;
  const Eigen::MatrixXd E = M.exp();
  phi = E.topLeftCorner(n, n);
  gamma = E.topRightCorner(n, m);
}

}  // namespace

std::optional<HoverControllerDesign> design_hover_controller(const Model& model, const Environment& env,
                                                             const TrimResult& hover_trim,
                                                             const HoverControllerConfig& config,
                                                             std::string* error) {
  if (!check_config(config, error)) return std::nullopt;
  if (!hover_trim.converged) {
    fail(error, "the trim did not converge: " + hover_trim.message);
    return std::nullopt;
  }
  const StateVector& x0 = hover_trim.state;
  const ControlVector& u0 = hover_trim.controls;
  if (!x0.allFinite() || !u0.allFinite()) {
    fail(error, "the trim is not finite");
    return std::nullopt;
  }
  const double ground_speed = Eigen::Vector3d(x0[sx::u], x0[sx::v], x0[sx::w]).norm();
  if (ground_speed > kMaxHoverGroundSpeed_m_s) {
    std::ostringstream why;
    why << "not a hover trim: ground speed " << ground_speed << " m/s (at most " << kMaxHoverGroundSpeed_m_s << ")";
    fail(error, why.str());
    return std::nullopt;
  }

  HoverControllerDesign d;
  d.config = config;
  d.model_options = model.options;
  d.trim_state = x0;
  d.trim_controls = u0;

  const LinearModel lin = linearize(model, env, x0, u0);
  const int na = lin.states.count;
  const int nc = na + 4;  // + north, east, down, psi
  const int ni = config.integral_action ? 4 : 0;
  const int n = nc + ni;
  d.analysis_count = na;
  d.state_count = n;
  auto col = [&](int sx_index) {
    for (int i = 0; i < na; ++i)
      if (lin.states.index[i] == sx_index) return i;
    return -1;
  };
  for (int i = 0; i < na; ++i) {
    d.analysis_index[i] = lin.states.index[i];
    d.state_names.emplace_back(lin.states.name[i]);
  }
  const int i_north = na, i_east = na + 1, i_down = na + 2, i_psi = na + 3;
  for (const char* name : {"north", "east", "down", "psi"}) d.state_names.emplace_back(name);
  if (ni)
    for (const char* name : {"int_north", "int_east", "int_down", "int_psi"}) d.state_names.emplace_back(name);

  // Continuous augmented model.
  d.F = Eigen::MatrixXd::Zero(nc, nc);
  d.G = Eigen::MatrixXd::Zero(nc, kControlCount);
  d.F.topLeftCorner(na, na) = lin.F;
  d.G.topRows(na) = lin.G;
  {
    // x_a' depends on psi only through the wind resolved into body axes.
    const double h = 1e-5;
    StateVector xp = x0, xm = x0, fp, fm;
    xp[sx::psi] += h;
    xm[sx::psi] -= h;
    derivatives(model, xp, u0, env, fp);
    derivatives(model, xm, u0, env, fm);
    for (int i = 0; i < na; ++i) d.F(i, i_psi) = (fp[lin.states.index[i]] - fm[lin.states.index[i]]) / (2.0 * h);
  }
  const double phi0 = x0[sx::phi], theta0 = x0[sx::theta], psi0 = x0[sx::psi];
  const Eigen::Matrix3d c_nb = helisim::ned_from_body(Eigen::Vector3d(phi0, theta0, psi0));
  const int body[3] = {col(sx::u), col(sx::v), col(sx::w)};
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) d.F(i_north + r, body[c]) = c_nb(r, c);
  d.F(i_psi, col(sx::q)) = std::sin(phi0) / std::cos(theta0);
  d.F(i_psi, col(sx::r)) = std::cos(phi0) / std::cos(theta0);

  // Discrete model: ZOH for the continuous part, forward-Euler integrators of the errors.
  Eigen::MatrixXd ad, bd;
  zero_order_hold(d.F, d.G, config.dt_s, ad, bd);
  d.A = Eigen::MatrixXd::Zero(n, n);
  d.B = Eigen::MatrixXd::Zero(n, kControlCount);
  d.A.topLeftCorner(nc, nc) = ad;
  d.B.topRows(nc) = bd;
  for (int k = 0; k < ni; ++k) {
    d.A(nc + k, nc + k) = 1.0;
    d.A(nc + k, i_north + k) = config.dt_s;
  }

  // Bryson weights.
  const HoverControllerConfig& c = config;
  auto bryson = [](double limit) { return limit > 0.0 ? 1.0 / (limit * limit) : 0.0; };
  Eigen::VectorXd q = Eigen::VectorXd::Zero(n);
  for (int i = 0; i < na; ++i) {
    switch (lin.states.index[i]) {
      case sx::u: case sx::v: q[i] = bryson(c.max_horizontal_speed_m_s); break;
      case sx::w: q[i] = bryson(c.max_vertical_speed_m_s); break;
      case sx::p: case sx::q: q[i] = bryson(c.max_roll_pitch_rate_rad_s); break;
      case sx::r: q[i] = bryson(c.max_yaw_rate_rad_s); break;
      case sx::phi: case sx::theta: q[i] = bryson(c.max_attitude_rad); break;
      default: q[i] = bryson(c.max_rotor_tilt_rad); break;
    }
  }
  q[i_north] = q[i_east] = bryson(c.max_horizontal_position_m);
  q[i_down] = bryson(c.max_vertical_position_m);
  q[i_psi] = bryson(c.max_heading_rad);
  if (ni) {
    q[nc] = q[nc + 1] = bryson(c.max_horizontal_position_integral_m_s);
    q[nc + 2] = bryson(c.max_vertical_position_integral_m_s);
    q[nc + 3] = bryson(c.max_heading_integral_rad_s);
  }
  d.Q = q.asDiagonal();
  Eigen::Vector4d r;
  r[cx::coll_mr] = bryson(c.max_collective_rad);
  r[cx::b1] = r[cx::a1] = bryson(c.max_cyclic_rad);
  r[cx::coll_tr] = bryson(c.max_tail_rotor_rad);
  d.R = r.asDiagonal();

  // Riccati difference equation from P = Q.
  const Eigen::MatrixXd& A = d.A;
  const Eigen::MatrixXd& B = d.B;
  Eigen::MatrixXd P = d.Q, K(kControlCount, n);
  bool converged = false;
  int it = 0;
  for (; it < c.max_riccati_iterations; ++it) {
    const Eigen::MatrixXd pa = P * A, pb = P * B;
    K = (d.R + B.transpose() * pb).ldlt().solve(pb.transpose() * A);
    Eigen::MatrixXd next = d.Q + A.transpose() * (pa - pb * K);
    next = 0.5 * (next + next.transpose()).eval();
    if (!next.allFinite()) break;
    const double change = (next - P).cwiseAbs().maxCoeff();
    const double scale = next.cwiseAbs().maxCoeff();
    P = next;
    if (change <= c.riccati_tolerance * scale) {
      converged = true;
      ++it;
      break;
    }
  }
  if (!converged) {
    std::ostringstream why;
    why << "the Riccati iteration did not converge in " << it << " iterations";
    fail(error, why.str());
    return std::nullopt;
  }
  d.P = P;
  K = (d.R + B.transpose() * P * B).ldlt().solve(B.transpose() * P * A);
  d.K = K;
  d.riccati_iterations = it;
  Eigen::VectorXcd ev = Eigen::EigenSolver<Eigen::MatrixXd>(A - B * K, false).eigenvalues();
  std::sort(ev.data(), ev.data() + ev.size(),
            [](const std::complex<double>& a, const std::complex<double>& b) { return std::abs(a) > std::abs(b); });
  d.closed_loop_eigenvalues = ev;
  if (!(std::abs(ev[0]) < 1.0)) {
    std::ostringstream why;
    why << "the LQR loop is not stable: |z| = " << std::abs(ev[0]);
    fail(error, why.str());
    return std::nullopt;
  }

  // Open-loop estimator of the unmeasured rotor states: their rows of the continuous model, ZOH.
  std::vector<int> rotor_cols, measured_cols;
  for (int i = 0; i < na; ++i) {
    if (is_rotor_state(lin.states.index[i])) {
      d.rotor_index[d.rotor_count] = lin.states.index[i];
      d.rotor_design_row[d.rotor_count] = i;
      ++d.rotor_count;
      rotor_cols.push_back(i);
    } else {
      d.measured_index[d.measured_count++] = lin.states.index[i];
      measured_cols.push_back(i);
    }
  }
  d.measured_index[d.measured_count++] = sx::psi;
  measured_cols.push_back(i_psi);
  const int nr = d.rotor_count, nm = d.measured_count;
  if (nr > 0) {
    Eigen::MatrixXd frr(nr, nr), frw(nr, nm + kControlCount);
    for (int i = 0; i < nr; ++i) {
      for (int j = 0; j < nr; ++j) frr(i, j) = d.F(rotor_cols[i], rotor_cols[j]);
      for (int j = 0; j < nm; ++j) frw(i, j) = d.F(rotor_cols[i], measured_cols[j]);
      for (int j = 0; j < kControlCount; ++j) frw(i, nm + j) = d.G(rotor_cols[i], j);
    }
    const Eigen::VectorXcd rotor_poles = Eigen::EigenSolver<Eigen::MatrixXd>(frr, false).eigenvalues();
    if (!(rotor_poles.real().maxCoeff() < 0.0)) {
      fail(error, "the unmeasured rotor states are not stable on their own: their open-loop estimate would diverge");
      return std::nullopt;
    }
    Eigen::MatrixXd phi, gamma;
    zero_order_hold(frr, frw, c.dt_s, phi, gamma);
    d.Phi = phi;
    d.Gamma = gamma;
  } else {
    d.Phi.resize(0, 0);
    d.Gamma.resize(0, nm + kControlCount);
  }
  if (error) error->clear();
  return d;
}

HoverControllerState initial_hover_controller_state(const HoverControllerDesign& design) {
  HoverControllerState s;
  s.rotor_estimate.resize(design.rotor_count);
  for (int i = 0; i < design.rotor_count; ++i) s.rotor_estimate[i] = design.trim_state[design.rotor_index[i]];
  s.last_command = design.trim_controls;
  return s;
}

HoverMeasurement measurement_from_state(const StateVector& x) {
  HoverMeasurement m;
  m.u = x[sx::u];
  m.v = x[sx::v];
  m.w = x[sx::w];
  m.p = x[sx::p];
  m.q = x[sx::q];
  m.r = x[sx::r];
  m.phi = x[sx::phi];
  m.theta = x[sx::theta];
  m.psi = x[sx::psi];
  m.north = x[sx::north];
  m.east = x[sx::east];
  m.down = x[sx::down];
  return m;
}

namespace {

using MeasuredVector = Eigen::Matrix<double, kMaxHoverEstimatorInputs - kControlCount, 1>;

void propagate_rotor_estimate(const HoverControllerDesign& d, HoverControllerState& s, const MeasuredVector& y,
                              const ControlVector& du) {
  const int nr = d.rotor_count, nm = d.measured_count;
  if (nr == 0) return;
  Eigen::Matrix<double, kMaxHoverRotorStates, 1> dev, next;
  for (int i = 0; i < nr; ++i) dev[i] = s.rotor_estimate[i] - d.trim_state[d.rotor_index[i]];
  for (int i = 0; i < nr; ++i) {
    double v = 0.0;
    for (int j = 0; j < nr; ++j) v += d.Phi(i, j) * dev[j];
    for (int j = 0; j < nm; ++j) v += d.Gamma(i, j) * y[j];
    for (int j = 0; j < kControlCount; ++j) v += d.Gamma(i, nm + j) * du[j];
    next[i] = v;
  }
  for (int i = 0; i < nr; ++i) s.rotor_estimate[i] = d.trim_state[d.rotor_index[i]] + next[i];
}

}  // namespace

ControlVector hover_control_update(const HoverControllerDesign& d, HoverControllerState& s,
                                   const HoverMeasurement& m, const HoverSetpoint& sp) {
  ++s.steps;
  const ControlVector& u0 = d.trim_controls;
  const double values[] = {m.u, m.v, m.w, m.p, m.q, m.r, m.phi, m.theta, m.psi, m.north, m.east, m.down,
                           sp.north_m, sp.east_m, sp.down_m, sp.psi_rad};
  bool finite = true;
  for (double v : values) finite = finite && std::isfinite(v);
  if (!finite) {
    ++s.rejected_measurements;
    propagate_rotor_estimate(d, s, s.last_measured, s.last_command - u0);
    return s.last_command;
  }

  StateVector x = StateVector::Zero();
  x[sx::u] = m.u;
  x[sx::v] = m.v;
  x[sx::w] = m.w;
  x[sx::p] = m.p;
  x[sx::q] = m.q;
  x[sx::r] = m.r;
  x[sx::phi] = m.phi;
  x[sx::theta] = m.theta;
  for (int i = 0; i < d.rotor_count; ++i) x[d.rotor_index[i]] = s.rotor_estimate[i];
  const StateVector dev = x - d.trim_state;

  MeasuredVector y = MeasuredVector::Zero();
  for (int i = 0; i < d.measured_count; ++i) {
    const int k = d.measured_index[i];
    y[i] = k == sx::psi ? wrap_angle(m.psi - d.trim_state[sx::psi]) : dev[k];
  }

  // Errors, clamped (setpoint handling), the horizontal ones rotated into the trim-heading frame.
  const HoverControllerConfig& c = d.config;
  Eigen::Vector2d e_h(m.north - sp.north_m, m.east - sp.east_m);
  double e_down = m.down - sp.down_m;
  double e_psi = wrap_angle(m.psi - sp.psi_rad);
  bool limited = false;
  if (e_h.norm() > c.max_position_error_m) {
    e_h *= c.max_position_error_m / e_h.norm();
    limited = true;
  }
  if (std::abs(e_down) > c.max_position_error_m) {
    e_down = std::copysign(c.max_position_error_m, e_down);
    limited = true;
  }
  if (std::abs(e_psi) > c.max_heading_error_rad) {
    e_psi = std::copysign(c.max_heading_error_rad, e_psi);
    limited = true;
  }
  const double turn = d.trim_state[sx::psi] - m.psi;
  const double ct = std::cos(turn), st = std::sin(turn);
  auto rotate = [ct, st](double n, double e) { return Eigen::Vector2d(ct * n - st * e, st * n + ct * e); };

  const int na = d.analysis_count;
  Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxHoverDesignStates, 1> z(d.state_count);
  for (int i = 0; i < na; ++i) z[i] = dev[d.analysis_index[i]];
  const Eigen::Vector2d e_design = rotate(e_h.x(), e_h.y());
  z[na] = e_design.x();
  z[na + 1] = e_design.y();
  z[na + 2] = e_down;
  z[na + 3] = e_psi;
  if (c.integral_action) {
    const Eigen::Vector2d i_design = rotate(s.integral[0], s.integral[1]);
    z[na + 4] = i_design.x();
    z[na + 5] = i_design.y();
    z[na + 6] = s.integral[2];
    z[na + 7] = s.integral[3];
  }

  ControlVector du = -(d.K * z);
  bool saturated = false;
  for (int j = 0; j < kControlCount; ++j) {
    if (std::abs(du[j]) > c.control_authority_rad) {
      du[j] = std::copysign(c.control_authority_rad, du[j]);
      saturated = true;
    }
  }
  if (saturated) ++s.saturated_steps;
  // Conditional integration: only in the linear region, so the integrators cannot wind up.
  if (c.integral_action && !saturated && !limited) s.integral += c.dt_s * Eigen::Vector4d(e_h.x(), e_h.y(), e_down, e_psi);

  const ControlVector u = u0 + du;
  propagate_rotor_estimate(d, s, y, du);
  s.last_measured = y;
  s.last_command = u;
  return u;
}

}  // namespace helisim
