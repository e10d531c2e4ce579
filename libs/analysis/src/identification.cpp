#include "helisim/analysis/identification.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <limits>

#include "helisim/flight_model/constants.hpp"

namespace helisim {

namespace {

/// y = c0 + c1 t + A sin(w t) + B cos(w t) by least squares (with_trend false: no c1); returns the phasor A + jB of
/// y = Im((A + jB) e^{jwt}).
std::complex<double> sine_phasor(const std::vector<double>& t, const std::vector<double>& y, double w, bool with_trend) {
  const int n = with_trend ? 4 : 3;
  Eigen::MatrixXd X(static_cast<Eigen::Index>(t.size()), n);
  Eigen::VectorXd Y(static_cast<Eigen::Index>(t.size()));
  for (std::size_t k = 0; k < t.size(); ++k) {
    const auto i = static_cast<Eigen::Index>(k);
    X(i, 0) = std::sin(w * t[k]), X(i, 1) = std::cos(w * t[k]), X(i, 2) = 1.0;
    if (with_trend) X(i, 3) = t[k] - t.front();
    Y(i) = y[k];
  }
  const Eigen::VectorXd c = X.colPivHouseholderQr().solve(Y);
  return {c(0), c(1)};
}

}  // namespace

std::complex<double> dwell_response(const std::vector<double>& t, const std::vector<double>& u,
                                    const std::vector<double>& y, double freq_hz) {
  const double w = kTwoPi * freq_hz;
  return sine_phasor(t, y, w, true) / sine_phasor(t, u, w, false);
}

namespace {

constexpr double kNoLagTau = 1e-4;

struct PhaseFit {
  double td = 0, log_gain = 0, cost = 0, rms_phase = 0, rms_log = 0;
};

PhaseFit fit_at_tau(double tau, const std::vector<double>& w, const std::vector<double>& phase,
                    const std::vector<double>& log_mag) {
  // phase = -atan(w tau) - w Td  ->  Td by least squares; log|G| = log K - 1/2 log(1 + w^2 tau^2).
  PhaseFit f;
  double num = 0, den = 0, lk = 0;
  const std::size_t n = w.size();
  for (std::size_t k = 0; k < n; ++k) {
    num += w[k] * (-phase[k] - std::atan(w[k] * tau));
    den += w[k] * w[k];
    lk += log_mag[k] + 0.5 * std::log1p(w[k] * w[k] * tau * tau);
  }
  f.td = num / den;
  f.log_gain = lk / n;
  double sp = 0, sm = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const double ep = phase[k] + std::atan(w[k] * tau) + w[k] * f.td;
    const double em = log_mag[k] - f.log_gain + 0.5 * std::log1p(w[k] * w[k] * tau * tau);
    sp += ep * ep, sm += em * em;
  }
  f.cost = sp + sm;
  f.rms_phase = std::sqrt(sp / n), f.rms_log = std::sqrt(sm / n);
  return f;
}

}  // namespace

FirstOrderDelayFit fit_first_order_delay(const std::vector<double>& w, const std::vector<std::complex<double>>& h) {
  const double sign = h.front().real() < 0 ? -1.0 : 1.0;
  std::vector<double> phase(w.size()), log_mag(w.size());
  double previous = 0;
  for (std::size_t k = 0; k < w.size(); ++k) {
    double p = std::arg(sign * h[k]);
    if (k > 0) p += kTwoPi * std::round((previous - p) / kTwoPi);  // unwrapped from the lowest frequency
    phase[k] = previous = p;
    log_mag[k] = std::log(std::abs(h[k]));
  }
  // Coarse grid, then golden section about its best point.
  const int grid = 200;
  const double hi = 5.0;
  int best = 0;
  double best_cost = std::numeric_limits<double>::infinity();
  for (int i = 0; i <= grid; ++i) {
    const double c = fit_at_tau(hi * i / grid, w, phase, log_mag).cost;
    if (c < best_cost) best_cost = c, best = i;
  }
  double lo_t = hi * std::max(0, best - 1) / grid, hi_t = hi * std::min(grid, best + 1) / grid;
  const double g = (std::sqrt(5.0) - 1.0) / 2.0;
  for (int i = 0; i < 80; ++i) {
    const double a = hi_t - g * (hi_t - lo_t), b = lo_t + g * (hi_t - lo_t);
    if (fit_at_tau(a, w, phase, log_mag).cost < fit_at_tau(b, w, phase, log_mag).cost)
      hi_t = b;
    else
      lo_t = a;
  }
  const double tau = 0.5 * (lo_t + hi_t);
  const PhaseFit f = fit_at_tau(tau, w, phase, log_mag);
  FirstOrderDelayFit out;
  out.tau_s = tau;
  // Below 0.1 ms (a beyond 10^4 1/s) the response has no lag the band can resolve: a and b are infinite.
  const bool lag = tau >= kNoLagTau;
  out.a = lag ? 1.0 / tau : std::numeric_limits<double>::infinity();
  out.gain = sign * std::exp(f.log_gain);
  out.b = lag ? out.gain / tau : sign * std::numeric_limits<double>::infinity();
  out.td_s = f.td;
  out.rms_phase_deg = f.rms_phase * 180.0 / kPi;
  out.rms_gain_db = f.rms_log * 20.0 / std::log(10.0);
  return out;
}

Eigen::MatrixXd simulate_linear(const ParametrizedLinearModel& model, const Eigen::VectorXd& theta,
                                const std::vector<double>& t, const Eigen::MatrixXd& u, int substeps) {
  Eigen::MatrixXd A(model.states, model.states), B(model.states, model.inputs);
  model.build(theta, A, B);
  Eigen::MatrixXd out = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(t.size()), model.states);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(model.states);
  for (std::size_t k = 1; k < t.size(); ++k) {
    const double h = (t[k] - t[k - 1]) / substeps;
    const Eigen::VectorXd bu = B * u.row(static_cast<Eigen::Index>(k - 1)).transpose();
    for (int s = 0; s < substeps; ++s) {
      const Eigen::VectorXd k1 = A * x + bu, k2 = A * (x + 0.5 * h * k1) + bu, k3 = A * (x + 0.5 * h * k2) + bu,
                            k4 = A * (x + h * k3) + bu;
      x += h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4);
    }
    out.row(static_cast<Eigen::Index>(k)) = x.transpose();
  }
  return out;
}

namespace {

Eigen::VectorXd residuals(const ParametrizedLinearModel& model, const Eigen::VectorXd& theta,
                          const std::vector<double>& t, const Eigen::MatrixXd& u, const Eigen::MatrixXd& measured,
                          const std::vector<int>& outputs, const std::vector<double>& weights) {
  const Eigen::MatrixXd x = simulate_linear(model, theta, t, u);
  const Eigen::Index n = x.rows();
  Eigen::VectorXd e(n * static_cast<Eigen::Index>(outputs.size()));
  for (std::size_t i = 0; i < outputs.size(); ++i)
    e.segment(static_cast<Eigen::Index>(i) * n, n) = weights[i] * (x.col(outputs[i]) - measured.col(outputs[i]));
  return e;
}

}  // namespace

OutputErrorFit fit_output_error(const ParametrizedLinearModel& model, const Eigen::VectorXd& theta0,
                                const std::vector<double>& t, const Eigen::MatrixXd& u,
                                const Eigen::MatrixXd& measured, const std::vector<int>& outputs,
                                const std::vector<double>& weights, int max_iterations) {
  OutputErrorFit fit;
  fit.theta = theta0;
  Eigen::VectorXd e = residuals(model, fit.theta, t, u, measured, outputs, weights);
  fit.cost = fit.initial_cost = 0.5 * e.squaredNorm();
  double mu = 1e-3;
  const Eigen::Index np = theta0.size();
  for (int attempt = 0; attempt < 50 * max_iterations && fit.iterations < max_iterations; ++attempt) {
    Eigen::MatrixXd J(e.size(), np);
    for (Eigen::Index j = 0; j < np; ++j) {
      const double h = 1e-6 * std::max(1.0, std::abs(fit.theta(j)));
      Eigen::VectorXd tp = fit.theta, tm = fit.theta;
      tp(j) += h, tm(j) -= h;
      J.col(j) = (residuals(model, tp, t, u, measured, outputs, weights) -
                  residuals(model, tm, t, u, measured, outputs, weights)) / (2 * h);
    }
    const Eigen::MatrixXd H = J.transpose() * J;
    const Eigen::VectorXd g = J.transpose() * e;
    bool accepted = false;
    while (mu < 1e12) {
      const Eigen::VectorXd step =
          (H + mu * Eigen::MatrixXd::Identity(np, np)).ldlt().solve(g);  // Eq. 7.16
      const Eigen::VectorXd trial = fit.theta - step;
      const Eigen::VectorXd et = residuals(model, trial, t, u, measured, outputs, weights);
      const double cost = 0.5 * et.squaredNorm();
      if (std::isfinite(cost) && cost < fit.cost) {
        const double change = (fit.cost - cost) / std::max(fit.cost, 1e-300);
        fit.theta = trial, e = et, fit.cost = cost, mu = std::max(mu / 10.0, 1e-12);
        ++fit.iterations;
        accepted = true;
        if (change < 1e-6) fit.converged = true;
        break;
      }
      mu *= 10.0;
    }
    if (!accepted) fit.converged = true;  // no step lowers V: a minimum to the precision of J
    if (fit.converged) break;
  }
  return fit;
}

}  // namespace helisim
