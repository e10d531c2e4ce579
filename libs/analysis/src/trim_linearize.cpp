#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "helisim/analysis/analysis.hpp"
#include "helisim/flight_model/constants.hpp"
#include "helisim/flight_model/kinematics.hpp"

namespace helisim {

namespace {


/// The trim problem: unknowns z = [theta, phi, coll_mr, b1, a1, coll_tr, (beta_c, beta_s), (a1s, b1s)] and
/// residuals = the derivatives of u, v, w, p, q, r and of every rotor state, which must all vanish.
class TrimProblem {
 public:
  TrimProblem(const Model& model, const Environment& env, const TrimTarget& target)
      : model_(model), env_(env), target_(target) {
    rotor_states_.clear();
    if (model.options.control_rotor) {
      rotor_states_.push_back(sx::beta_c_cr);
      rotor_states_.push_back(sx::beta_s_cr);
    }
    if (model.options.flapping == FlappingModel::kFirstOrder) {
      rotor_states_.push_back(sx::a1s);
      rotor_states_.push_back(sx::b1s);
    }
  }

  int size() const { return 6 + static_cast<int>(rotor_states_.size()); }

  void unpack(const Eigen::VectorXd& z, StateVector& x, ControlVector& u) const {
    x.setZero();
    x[sx::theta] = z[0];
    x[sx::phi] = z[1];
    x[sx::psi] = target_.heading_rad;
    u << z[2], z[3], z[4], z[5];
    const double c = std::cos(target_.heading_rad), s = std::sin(target_.heading_rad);
    const Eigen::Vector3d v_ned(target_.forward_m_s * c - target_.sideward_m_s * s,
                                target_.forward_m_s * s + target_.sideward_m_s * c, -target_.climb_m_s);
    const double cf = std::cos(z[1]), sf = std::sin(z[1]), ct = std::cos(z[0]), st = std::sin(z[0]);
    const double cp = std::cos(target_.heading_rad), sp = std::sin(target_.heading_rad);
    const Eigen::Matrix3d c_bn = body_from_ned(cf, sf, ct, st, cp, sp);
    const Eigen::Vector3d v_body = c_bn * v_ned;
    x[sx::u] = v_body.x();
    x[sx::v] = v_body.y();
    x[sx::w] = v_body.z();
    x[sx::down] = -target_.altitude_m;
    for (std::size_t i = 0; i < rotor_states_.size(); ++i) x[rotor_states_[i]] = z[6 + static_cast<int>(i)];
  }

  Eigen::VectorXd residual(const Eigen::VectorXd& z) const {
    StateVector x, xdot;
    ControlVector u;
    unpack(z, x, u);
    derivatives(model_, x, u, env_, xdot);
    Eigen::VectorXd r(size());
    for (int i = 0; i < 6; ++i) r[i] = xdot[sx::u + i];
    for (std::size_t i = 0; i < rotor_states_.size(); ++i) r[6 + static_cast<int>(i)] = xdot[rotor_states_[i]];
    return r;
  }

 private:
  const Model& model_;
  const Environment& env_;
  TrimTarget target_;
  std::vector<int> rotor_states_;
};

}  // namespace

namespace {

struct NewtonResult {
  Eigen::VectorXd z;
  Eigen::VectorXd residual;
  int iterations = 0;
};

/// Newton's method with a central-difference Jacobian, steps capped at 0.2 rad and a backtracking line search.
NewtonResult newton(const TrimProblem& problem, Eigen::VectorXd z) {
  const int n = problem.size();
  Eigen::VectorXd r = problem.residual(z);
  const double tolerance = 1e-10;
  int iteration = 0;
  for (; iteration < 60 && r.allFinite() && r.cwiseAbs().maxCoeff() > tolerance; ++iteration) {
    Eigen::MatrixXd jacobian(n, n);
    for (int j = 0; j < n; ++j) {
      const double h = 1e-7;
      Eigen::VectorXd zp = z, zm = z;
      zp[j] += h;
      zm[j] -= h;
      jacobian.col(j) = (problem.residual(zp) - problem.residual(zm)) / (2.0 * h);
    }
    Eigen::VectorXd step = -jacobian.colPivHouseholderQr().solve(r);
    if (!step.allFinite()) break;
    const double largest = step.cwiseAbs().maxCoeff();
    if (largest > 0.2) step *= 0.2 / largest;
    double alpha = 1.0;
    const double norm0 = r.norm();
    Eigen::VectorXd z_next = z + step, r_next = problem.residual(z_next);
    for (int halving = 0; halving < 30 && !(r_next.allFinite() && r_next.norm() < norm0); ++halving) {
      alpha *= 0.5;
      z_next = z + alpha * step;
      r_next = problem.residual(z_next);
    }
    if (!(r_next.allFinite() && r_next.norm() < norm0)) break;  // no descent from here
    z = z_next;
    r = r_next;
  }
  return {z, r, iteration};
}

bool solved(const NewtonResult& r) { return r.residual.allFinite() && r.residual.cwiseAbs().maxCoeff() <= 1e-8; }

}  // namespace

TrimResult trim(const Model& model, const Environment& env, const TrimTarget& target) {
  TrimResult result;
  const TrimProblem problem(model, env, target);
  const int n = problem.size();
  Eigen::VectorXd start = Eigen::VectorXd::Zero(n);
  start[2] = 0.1;  // collective near hover
  start[5] = 0.05;
  NewtonResult best = newton(problem, start);
  // Continuation when Newton stalls far from hover: walk the target out from hover in 4, 8, then 16 steps, each
  // solution starting the next.
  for (int pieces = 4; !solved(best) && pieces <= 16; pieces *= 2) {
    Eigen::VectorXd z = start;
    NewtonResult step_result;
    bool ok = true;
    for (int k = 1; k <= pieces && ok; ++k) {
      TrimTarget partial = target;
      const double f = double(k) / pieces;
      partial.forward_m_s *= f;
      partial.sideward_m_s *= f;
      partial.climb_m_s *= f;
      step_result = newton(TrimProblem(model, env, partial), z);
      ok = solved(step_result);
      z = step_result.z;
      best.iterations += step_result.iterations;
    }
    if (ok) {
      const int spent = best.iterations;
      best = step_result;
      best.iterations = spent;
    }
  }
  const Eigen::VectorXd& z = best.z;
  const Eigen::VectorXd& r = best.residual;
  const int iteration = best.iterations;
  result.iterations = iteration;
  result.residual = r.allFinite() ? r.cwiseAbs().maxCoeff() : std::numeric_limits<double>::infinity();
  problem.unpack(z, result.state, result.controls);
  StateVector xdot;
  derivatives(model, result.state, result.controls, env, xdot, &result.outputs);
  result.converged = result.residual <= 1e-8;
  std::ostringstream why;
  if (!result.converged) {
    why << "no trim found: residual " << result.residual << " after " << iteration << " iterations";
  } else {
    for (int i = 0; i < kControlCount; ++i) {
      if (std::abs(result.controls[i]) > 0.5) {
        why << "no trim within the control range: " << control_names()[i] << " = " << result.controls[i]
            << " rad (limit 0.5 rad)";
        result.converged = false;
        break;
      }
    }
    if (result.converged && (std::abs(z[0]) > 0.5 * kPi / 2 || std::abs(z[1]) > 0.5 * kPi / 2)) {
      why << "no trim within the attitude range: theta = " << z[0] << ", phi = " << z[1] << " rad";
      result.converged = false;
    }
    if (result.converged && result.outputs.thrust_mr_n <= 0.0) {
      why << "no trim: main-rotor thrust is not positive";
      result.converged = false;
    }
  }
  result.message = why.str();
  return result;
}

LinearModel linearize(const Model& model, const Environment& env, const StateVector& x0, const ControlVector& u0) {
  return linearize(
      analysis_states(model.options),
      [&](const StateVector& x, const ControlVector& u, StateVector& xdot) { derivatives(model, x, u, env, xdot); },
      x0, u0);
}

LinearModel linearize(const StateSelection& states, const DerivativeFunction& f, const StateVector& x0,
                      const ControlVector& u0) {
  LinearModel lin;
  lin.states = states;
  const int n = lin.states.count;
  lin.F.resize(n, n);
  lin.G.resize(n, kControlCount);
  StateVector fp, fm;
  auto rows = [&](const StateVector& plus, const StateVector& minus, double h, Eigen::Ref<Eigen::VectorXd> out) {
    for (int i = 0; i < n; ++i) out[i] = (plus[lin.states.index[i]] - minus[lin.states.index[i]]) / (2.0 * h);
  };
  for (int j = 0; j < n; ++j) {
    const double h = 1e-5;
    StateVector xp = x0, xm = x0;
    xp[lin.states.index[j]] += h;
    xm[lin.states.index[j]] -= h;
    f(xp, u0, fp);
    f(xm, u0, fm);
    rows(fp, fm, h, lin.F.col(j));
  }
  for (int j = 0; j < kControlCount; ++j) {
    const double h = 1e-6;
    ControlVector up = u0, um = u0;
    up[j] += h;
    um[j] -= h;
    f(x0, up, fp);
    f(x0, um, fm);
    rows(fp, fm, h, lin.G.col(j));
  }
  return lin;
}

}  // namespace helisim
