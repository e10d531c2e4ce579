#pragma once
/// @file identification.hpp
/// The thesis's system-identification procedures (Section 7.2), as algorithms on time histories: the gain and phase
/// of a sine dwell, the first-order-plus-delay fit of Eq. 7.3, and the Levenberg-Marquardt output-error fit of a
/// linear model (Eq. 7.11-7.16). Pure: no I/O, no simulation of a vehicle (libs/flight_test flies the procedures).

#include <complex>
#include <functional>
#include <vector>

#include <Eigen/Core>

namespace helisim {

/// Output over input at f of one sine dwell: the sine and cosine amplitudes at f of y and of u by least squares over
/// the samples, y's together with an offset and a linear trend (the slow drift of an open-loop hover), u's with an
/// offset.
std::complex<double> dwell_response(const std::vector<double>& t_s, const std::vector<double>& u,
                                    const std::vector<double>& y, double freq_hz);

/// Eq. 7.3: rate / input = b e^{-s Td} / (s + a).
struct FirstOrderDelayFit {
  double a = 0.0;       ///< 1/s (the table prints -a); infinite when the response shows no lag (tau < 0.1 ms)
  double b = 0.0;       ///< rate per input and second
  double td_s = 0.0;
  double tau_s = 0.0;   ///< 1 / a
  double gain = 0.0;    ///< b / a, the low-frequency gain (Eq. 7.8)
  double rms_phase_deg = 0.0;    ///< residual of the phase, Eq. 7.7
  double rms_gain_db = 0.0;      ///< residual of the magnitude, Eq. 7.5
};

/// Fits Eq. 7.3 to measured responses as Section 7.2.2 does, with every point instead of two: the phase of Eq. 7.7,
/// -atan(w tau) - w Td, is fitted for tau = 1/a (a golden-section search over [0, 5] s) and Td (linear least squares
/// at each tau), together with the magnitude of Eq. 7.5 for the gain (log-magnitude least squares); phase in rad and
/// log-magnitude weighted alike. The sign of b is the sign of the lowest frequency's real part.
FirstOrderDelayFit fit_first_order_delay(const std::vector<double>& freq_rad_s,
                                         const std::vector<std::complex<double>>& response);

/// A linear model xdot = A(theta) x + B(theta) u whose entries depend on parameters theta.
struct ParametrizedLinearModel {
  int states = 0, inputs = 0;
  std::function<void(const Eigen::VectorXd& theta, Eigen::MatrixXd& A, Eigen::MatrixXd& B)> build;
};

/// The model's output: x(t_k) from x(t_0) = 0 with u held over each sample interval, by RK4 with `substeps` steps per
/// interval. Rows of u: samples; columns: inputs. Returns samples x states.
Eigen::MatrixXd simulate_linear(const ParametrizedLinearModel& model, const Eigen::VectorXd& theta,
                                const std::vector<double>& t_s, const Eigen::MatrixXd& u, int substeps = 10);

struct OutputErrorFit {
  Eigen::VectorXd theta;
  double cost = 0.0;          ///< V = 1/2 sum e^2, Eq. 7.11
  double initial_cost = 0.0;
  int iterations = 0;
  bool converged = false;     ///< a step changed V by less than 1e-6 relative, or none lowered it (else the bound was hit)
};

/// Eq. 7.11-7.16: minimizes V = 1/2 sum_k sum_i w_i^2 (y_i(t_k) - x_i(t_k; theta))^2 over the states in `outputs`
/// (weights `weights`, one per output) by Levenberg-Marquardt, theta_{k+1} = theta_k - (J^T J + mu I)^-1 J^T e, J by
/// central differences; mu divided by 10 after a step that lowers V, multiplied by 10 (and the step refused)
/// otherwise. At most `max_iterations` accepted steps.
OutputErrorFit fit_output_error(const ParametrizedLinearModel& model, const Eigen::VectorXd& theta0,
                                const std::vector<double>& t_s, const Eigen::MatrixXd& u,
                                const Eigen::MatrixXd& measured, const std::vector<int>& outputs,
                                const std::vector<double>& weights, int max_iterations = 300);

}  // namespace helisim
