// The identification algorithms of Section 7.2 on data whose answer is known: a sine dwell's gain and phase, Eq. 7.3
// fitted to an exact first-order-plus-delay response, and the Levenberg-Marquardt output-error fit (Eq. 7.16)
// recovering the parameters of the model that made the data.

#include <gtest/gtest.h>

#include <cmath>

#include "helisim/analysis/identification.hpp"
#include "helisim/flight_model/constants.hpp"

namespace helisim {
namespace {

TEST(Identification, DwellResponseIgnoresOffsetAndDrift) {
  const double f = 0.75, w = kTwoPi * f;
  const std::complex<double> h = std::polar(3.2, -1.1);
  std::vector<double> t, u, y;
  for (int k = 0; k < 800; ++k) {  // 6 periods at 100 Hz
    const double ts = 10.0 + 0.01 * k;
    t.push_back(ts), u.push_back(0.035 * std::sin(w * ts));
    y.push_back(0.4 - 0.02 * ts + 0.035 * std::abs(h) * std::sin(w * ts + std::arg(h)));
  }
  const std::complex<double> got = dwell_response(t, u, y, f);
  // A linear trend leaks into the Fourier coefficient by its residual after the fit: zero for an exact line.
  EXPECT_NEAR(std::abs(got - h), 0.0, 1e-9);
}

TEST(Identification, FirstOrderDelayFitRecoversTable7_2Pitch) {
  const double a = 2.772, b = -14.716, td = 0.115;  // Table 7.2, q
  std::vector<double> w;
  std::vector<std::complex<double>> h;
  for (double hz = 0.5; hz <= 2.0001; hz += 0.25) {
    w.push_back(kTwoPi * hz);
    h.push_back(b * std::exp(std::complex<double>(0, -w.back() * td)) / std::complex<double>(a, w.back()));
  }
  const FirstOrderDelayFit fit = fit_first_order_delay(w, h);
  // Exact data: the fit's only error is the golden-section search's precision.
  EXPECT_NEAR(fit.a, a, 1e-5 * a);
  EXPECT_NEAR(fit.b, b, 1e-5 * std::abs(b));
  EXPECT_NEAR(fit.td_s, td, 1e-7);
  EXPECT_LT(fit.rms_phase_deg, 1e-5);
}

TEST(Identification, FirstOrderDelayFitOfAPureDelayHasNoLag) {
  std::vector<double> w;
  std::vector<std::complex<double>> h;
  for (double hz = 0.3; hz <= 2.0001; hz += 0.1) {
    w.push_back(kTwoPi * hz);
    h.push_back(6.0 * std::exp(std::complex<double>(0, -w.back() * 0.08)));
  }
  const FirstOrderDelayFit fit = fit_first_order_delay(w, h);
  EXPECT_LT(fit.tau_s, 1e-6);
  EXPECT_GT(fit.a, 1e5);
  EXPECT_NEAR(fit.gain, 6.0, 1e-9);
  EXPECT_NEAR(fit.td_s, 0.08, 1e-6);
}

TEST(Identification, OutputErrorFitRecoversTheModelThatMadeTheData) {
  // Eq. 7.18's structure with Table 7.4's values, started from Table 7.2's diagonal as the thesis.
  ParametrizedLinearModel m;
  m.states = 3, m.inputs = 1;
  m.build = [](const Eigen::VectorXd& a, Eigen::MatrixXd& A, Eigen::MatrixXd& B) {
    A << a(0), a(1), a(2), a(3), a(4), 0.0, a(5), 0.0, a(6);
    B << a(7), a(8), 0.0;
  };
  Eigen::VectorXd truth(9);
  truth << -4.9153, 0.5747, 0.5641, -0.8205, -2.7600, -5.9641, -2.9033, 2.5303, -11.4687;
  std::vector<double> t;
  Eigen::MatrixXd u = Eigen::MatrixXd::Zero(121, 1);
  for (int k = 0; k <= 120; ++k) {
    t.push_back(0.1 * k);
    u(k, 0) = (t.back() >= 1.0 && t.back() < 3.0) ? 0.02 : 0.0;
  }
  const Eigen::MatrixXd y = simulate_linear(m, truth, t, u);
  Eigen::VectorXd a0 = Eigen::VectorXd::Zero(9);
  a0(0) = -5.6, a0(4) = -2.772, a0(6) = -1.838, a0(8) = -14.716;
  const OutputErrorFit fit = fit_output_error(m, a0, t, u, y, {0, 1, 2}, {1.0, 1.0, 1.0});
  EXPECT_LT(fit.cost, 1e-16 * fit.initial_cost + 1e-20);
  for (int i = 0; i < 9; ++i) EXPECT_NEAR(fit.theta(i), truth(i), 1e-5 * std::max(1.0, std::abs(truth(i)))) << i;
}

}  // namespace
}  // namespace helisim
