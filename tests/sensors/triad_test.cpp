// One sensor channel (gyro/accelerometer/AHRS/magnetometer/GPS share it): Allan deviation of the white noise and
// of the bias random walk, latency and the Bessel filter's delay by cross-correlation, output rates, quantization,
// scale factor and misalignment, failure injection (stuck, dropout, bias jump, latency spike), non-finite input,
// reproducibility, no allocation.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "allocation_counter.hpp"
#include "helisim/random/normal.hpp"
#include "helisim/sensors/sensor.hpp"
#include "helisim/flight_model/constants.hpp"

namespace helisim::sensors {
namespace {


TriadConfig clean(double rate_hz = 100.0) {
  TriadConfig c;
  c.sample_rate_hz = rate_hz;
  return c;
}

// Overlapping Allan deviation at tau = m tau0 of rate samples y (IEEE Std 952-1997, Eq. C.15 via the angle theta).
double allan_deviation(const std::vector<double>& y, double tau0, std::size_t m) {
  std::vector<double> theta(y.size() + 1, 0.0);
  for (std::size_t i = 0; i < y.size(); ++i) theta[i + 1] = theta[i] + y[i] * tau0;
  const std::size_t n = theta.size();
  double sum = 0.0;
  for (std::size_t k = 0; k + 2 * m < n; ++k) {
    const double d = theta[k + 2 * m] - 2.0 * theta[k + m] + theta[k];
    sum += d * d;
  }
  const double tau = m * tau0;
  return std::sqrt(sum / (2.0 * tau * tau * (n - 2 * m)));
}

std::vector<double> run_x_axis(const TriadConfig& c, std::size_t n, double dt, std::uint64_t seed) {
  TriadState s;
  reset(c, s, seed, Vec3::Zero(), 0.0, dt);
  std::vector<double> out;
  out.reserve(n);
  for (std::size_t k = 0; k < n; ++k) out.push_back(update(c, s, Vec3::Zero(), k * dt, dt).value[0]);
  return out;
}

TEST(Triad, AllanDeviationAtOneSecondIsTheNoiseDensity) {
  TriadConfig c = clean();
  c.noise_density = 0.05 * kPi / 180.0;  // the default gyro's 0.05 deg/s/sqrt(Hz)
  c.filter_enabled = true;               // DC gain 1: the filter leaves tau >> 1 / f_c alone
  const double dt = 0.01;
  const auto y = run_x_axis(c, 300000, dt, 3);  // 3000 s
  const double adev1 = allan_deviation(y, dt, 100);
  const double adev10 = allan_deviation(y, dt, 1000);
  // 3000 independent 1 s clusters: relative std of the estimate <= 1 / sqrt(2 (3000 - 1)) = 1.3%; 5% is ~4 sigma.
  EXPECT_NEAR(adev1 / c.noise_density, 1.0, 0.05);
  // White noise: sigma_A(10 s) = N / sqrt(10); 300 clusters, 1 / sqrt(598) = 4.1% -> 15%.
  EXPECT_NEAR(adev10 * std::sqrt(10.0) / c.noise_density, 1.0, 0.15);
  std::printf("gyro ADEV(1 s) = %.4e rad/s (N = %.4e), ADEV(10 s) * sqrt(10) = %.4e\n", adev1, c.noise_density,
              adev10 * std::sqrt(10.0));
}

TEST(Triad, BiasRandomWalkRegionRisesAsSqrtTauOverThree) {
  TriadConfig c = clean();
  c.noise_density = 1e-4;
  c.bias_random_walk = 1e-4;  // K: sigma_A(tau) = K sqrt(tau / 3) dominates beyond tau ~ sqrt(3) N / K ~ 1.7 s
  const double dt = 0.01;
  // Average the Allan variance over 16 seeds of 2000 s each (29 non-overlapping 2-tau differences per run at
  // tau = 50 s: 16 x ~20 effective dof -> relative std of sigma_A ~ 4%); tolerance 15%.
  double avar50 = 0.0, avar5 = 0.0;
  for (std::uint64_t seed = 1; seed <= 16; ++seed) {
    const auto y = run_x_axis(c, 200000, dt, seed);
    avar50 += std::pow(allan_deviation(y, dt, 5000), 2) / 16.0;
    avar5 += std::pow(allan_deviation(y, dt, 500), 2) / 16.0;
  }
  const auto model = [&](double tau) {
    return std::sqrt(c.noise_density * c.noise_density / tau + c.bias_random_walk * c.bias_random_walk * tau / 3.0);
  };
  EXPECT_NEAR(std::sqrt(avar50) / model(50.0), 1.0, 0.15);
  EXPECT_NEAR(std::sqrt(avar5) / model(5.0), 1.0, 0.15);
  // The slope: between 5 and 50 s the deviation rises (random walk region) by close to sqrt(10) = 3.16.
  EXPECT_GT(std::sqrt(avar50 / avar5), 2.5);
  std::printf("bias RW: ADEV(5 s) = %.4e (model %.4e), ADEV(50 s) = %.4e (model %.4e)\n", std::sqrt(avar5), model(5.0),
              std::sqrt(avar50), model(50.0));
}

TEST(Triad, BiasInstabilityBumpFollowsTheGaussMarkovAllanVariance) {
  TriadConfig c = clean();
  c.noise_density = 2e-5;
  c.bias_instability = 1e-4;
  c.bias_correlation_time_s = 10.0;
  const double dt = 0.01, tc = c.bias_correlation_time_s;
  // IEEE Std 952 Annex C: first-order Gauss-Markov plus white noise.
  const auto model = [&](double tau) {
    const double x = tau / tc;
    const double gm = 2 * c.bias_instability * c.bias_instability * tc / tau *
                      (1 - 0.5 / x * (3 - 4 * std::exp(-x) + std::exp(-2 * x)));
    return std::sqrt(gm + c.noise_density * c.noise_density / tau);
  };
  // 8 seeds x 2000 s; at tau = 20 s, 8 x 49 clusters (>= 390 dof) -> ~4% relative std; tolerance 15%.
  double a2 = 0, a20 = 0, a200 = 0;
  for (std::uint64_t seed = 1; seed <= 8; ++seed) {
    const auto y = run_x_axis(c, 200000, dt, seed);
    a2 += std::pow(allan_deviation(y, dt, 200), 2) / 8;
    a20 += std::pow(allan_deviation(y, dt, 2000), 2) / 8;
    a200 += std::pow(allan_deviation(y, dt, 20000), 2) / 8;
  }
  EXPECT_NEAR(std::sqrt(a2) / model(2.0), 1.0, 0.15);
  EXPECT_NEAR(std::sqrt(a20) / model(20.0), 1.0, 0.15);
  EXPECT_NEAR(std::sqrt(a200) / model(200.0), 1.0, 0.3);  // 8 runs x 10 clusters of 200 s: ~15% relative std
  // The bump: the deviation near 2 T_c exceeds both sides.
  EXPECT_GT(std::sqrt(a20), std::sqrt(a2));
  EXPECT_GT(std::sqrt(a20), std::sqrt(a200));
  std::printf("bias instability (sigma_b 1e-4, T_c 10 s): ADEV(2/20/200 s) = %.3e/%.3e/%.3e, model %.3e/%.3e/%.3e\n",
              std::sqrt(a2), std::sqrt(a20), std::sqrt(a200), model(2.0), model(20.0), model(200.0));
}

// Peak of the cross-correlation of the output with the input over lags 0..max, refined by a parabola [steps].
double xcorr_delay_steps(const std::vector<double>& in, const std::vector<double>& out, int max_lag, bool refine = true) {
  std::vector<double> r(max_lag + 1, 0.0);
  for (int lag = 0; lag <= max_lag; ++lag)
    for (std::size_t k = lag; k < in.size(); ++k) r[lag] += in[k - lag] * out[k];
  int best = 0;
  for (int lag = 1; lag <= max_lag; ++lag)
    if (r[lag] > r[best]) best = lag;
  if (!refine || best == 0 || best == max_lag) return best;
  const double a = r[best - 1], b = r[best], c = r[best + 1];
  return best + 0.5 * (a - c) / (a - 2 * b + c);
}

TEST(Triad, LatencyMeasuredByCrossCorrelation) {
  for (double latency : {0.0, 0.01, 0.03, 0.1}) {
    TriadConfig c = clean();
    c.latency_s = latency;
    TriadState s;
    const double dt = 0.01;
    reset(c, s, 1, Vec3::Zero(), 0.0, dt);
    helisim::random::NormalRng rng(5);
    std::vector<double> in, out;
    for (int k = 0; k < 5000; ++k) {
      in.push_back(rng.normal());
      out.push_back(update(c, s, Vec3(in.back(), 0, 0), k * dt, dt).value[0]);
    }
    // White input, no filter: the correlation is a single spike at the latency (an integer of 10 ms steps).
    const double measured = xcorr_delay_steps(in, out, 30, false) * dt;
    EXPECT_NEAR(measured, latency, 1e-9) << latency;
    std::printf("latency %.3f s: cross-correlation peak at %.3f s\n", latency, measured);
  }
}

TEST(Triad, BesselDelayPlusLatencyBySineDwellAndImpulseCentroid) {
  // 1 kHz simulation, f_c = 10 Hz, latency 20 ms. Analog Bessel: phase -atan(3 x / (3 - x^2)), x = w / w0,
  // w0 = 2 pi f_c / 1.36165; DC group delay 1 / w0 = 21.67 ms. The bilinear transform at f_s / f_c = 100 moves
  // frequencies by (pi f T)^2 / 3 < 0.04%: tolerance 0.05 ms on delays of ~40 ms.
  TriadConfig c = clean(1000.0);
  c.filter_enabled = true;
  c.filter_cutoff_hz = 10.0;
  c.latency_s = 0.02;
  const double dt = 0.001, w0 = 2 * kPi * c.filter_cutoff_hz / kBessel2CutoffRatio;
  for (double f : {0.5, 2.0, 5.0}) {
    TriadState s;
    reset(c, s, 1, Vec3::Zero(), 0.0, dt);
    const double w = 2 * kPi * f;
    // Settle 2 s, then project 10 whole periods onto sin and cos: the phase lag of the output.
    double ps = 0, pc = 0;
    const int settle = 2000, n = static_cast<int>(std::lround(10.0 / f / dt));
    for (int k = 0; k < settle + n; ++k) {
      const double y = update(c, s, Vec3(std::sin(w * k * dt), 0, 0), k * dt, dt).value[0];
      if (k >= settle) ps += y * std::sin(w * k * dt), pc += y * std::cos(w * k * dt);
    }
    const double delay = -std::atan2(pc, ps) / w;
    const double x = w / w0;
    const double analytic = std::atan2(3 * x, 3 - x * x) / w + c.latency_s;
    EXPECT_NEAR(delay, analytic, 5e-5) << f;
    std::printf("Bessel(10 Hz) + 20 ms latency at %.1f Hz: measured phase delay %.5f s, analytic %.5f s\n", f, delay,
                analytic);
  }
  // Impulse response: its centroid is the DC group delay (plus the latency); its sum the DC gain 1.
  TriadState s;
  reset(c, s, 1, Vec3::Zero(), 0.0, dt);
  double sum = 0, moment = 0;
  for (int k = 0; k < 2000; ++k) {
    const double y = update(c, s, Vec3(k == 0 ? 1.0 / dt : 0.0, 0, 0), k * dt, dt).value[0] * dt;
    sum += y;
    moment += y * k * dt;
  }
  EXPECT_NEAR(sum, 1.0, 1e-9);                                   // 2 s >> the filter's settling (~0.1 s)
  EXPECT_NEAR(moment / sum, 1.0 / w0 + c.latency_s, 5e-5);       // bilinear: 1/w0 (pi f_c T / tan(pi f_c T)) = -0.03%
  std::printf("impulse centroid %.5f s, analytic 1/w0 + latency %.5f s\n", moment / sum, 1.0 / w0 + c.latency_s);
}

TEST(Triad, OutputRatesEqualTheConfiguration) {
  for (double rate : {100.0, 50.0, 20.0, 10.0, 5.0}) {
    TriadConfig c = clean(rate);
    c.latency_s = 0.05;
    TriadState s;
    const double dt = 0.01;
    reset(c, s, 1, Vec3::Zero(), 0.0, dt);
    int fresh = 0;
    double last = -1.0, min_gap = 1e9, max_gap = 0.0;
    for (int k = 0; k < 1000; ++k) {  // 10 s
      const auto r = update(c, s, Vec3(k, 0, 0), k * dt, dt);
      if (!r.fresh) continue;
      ++fresh;
      if (last >= 0.0) min_gap = std::min(min_gap, r.sample_time_s - last), max_gap = std::max(max_gap, r.sample_time_s - last);
      last = r.sample_time_s;
    }
    // Samples at n / f_s from t = 0; delivered by the last call (9.99 s) if n / f_s + 0.05 <= 9.99.
    EXPECT_EQ(fresh, static_cast<int>(std::floor((9.99 - 0.05) * rate + 1e-9)) + 1) << rate;
    EXPECT_NEAR(min_gap, 1.0 / rate, 1e-9);  // evenly spaced sample times
    EXPECT_NEAR(max_gap, 1.0 / rate, 1e-9);
    std::printf("rate %.0f Hz: %d fresh samples in 10 s, spacing %.6f-%.6f s\n", rate, fresh, min_gap, max_gap);
  }
}

TEST(Triad, QuantizationScaleFactorMisalignmentSaturation) {
  TriadConfig c = clean();
  c.resolution = 0.01;
  c.range = 1.0;
  c.scale_factor = Vec3(0.02, 0.0, 0.0);
  c.misalignment_rad = Vec3(0.0, 0.0, 0.01);  // about z: x leaks into y
  TriadState s;
  reset(c, s, 1, Vec3::Zero(), 0.0, 0.01);
  const auto r = update(c, s, Vec3(0.5, 0.0, 0.0), 0.0, 0.01);
  // x: 0.5 * 1.02 = 0.51 on the LSB grid; y: -[eps x] x = -(0.01 * 0.5) = -0.005 -> rounds half away to -0.01.
  EXPECT_NEAR(r.value[0], 0.51, 1e-12);
  EXPECT_NEAR(r.value[1], -0.01, 1e-12);
  const auto big = update(c, s, Vec3(5.0, -5.0, 0.0), 0.01, 0.01);
  EXPECT_DOUBLE_EQ(big.value[0], 1.0);  // full scale
  EXPECT_NEAR(big.value[2], 0.0, 1e-12);
}

TEST(Triad, StuckDropoutBiasJumpLatencySpike) {
  TriadConfig c = clean();
  c.failures[0] = {FailureKind::kStuck, 1.0, 0.5, Vec3::Zero(), 0.0};
  c.failures[1] = {FailureKind::kDropout, 2.0, 0.3, Vec3::Zero(), 0.0};
  c.failures[2] = {FailureKind::kBiasJump, 3.0, 1.0, Vec3(0.2, 0, 0), 0.0};
  c.failures[3] = {FailureKind::kLatencySpike, 5.0, 1.0, Vec3::Zero(), 0.1};
  TriadState s;
  const double dt = 0.01;
  reset(c, s, 1, Vec3::Zero(), 0.0, dt);
  int dropouts = 0;
  for (int k = 0; k < 700; ++k) {
    const double t = k * dt, x = std::sin(t);
    const auto r = update(c, s, Vec3(x, 0, 0), t, dt);
    if (t >= 1.0 && t < 1.5) { EXPECT_DOUBLE_EQ(r.value[0], std::sin(0.99)) << t; }  // frozen at the last output
    if (t >= 2.0 && t < 2.3) {
      EXPECT_FALSE(r.valid);
      EXPECT_FALSE(r.fresh);
      ++dropouts;
    }
    if (t > 2.3 + 1e-9 && t < 3.0) { EXPECT_TRUE(r.valid && r.fresh) << t; }
    if (t > 3.0 + 1e-9 && t < 4.0 - 1e-9) { EXPECT_NEAR(r.value[0] - x, 0.2, 1e-12) << t; }  // the jump
    if (t > 4.0 + 1e-9 && t < 5.0) { EXPECT_NEAR(r.value[0], x, 1e-12) << t; }
    // During the spike the output is the input of 0.1 s before; the 0.1 s at its start deliver nothing new.
    if (t > 5.1 + 1e-9 && t < 6.0 - 1e-9) { EXPECT_NEAR(r.value[0], std::sin(t - 0.1), 1e-12) << t; }
    if (t > 5.0 + 1e-9 && t < 5.1 - 1e-9) { EXPECT_FALSE(r.fresh) << t; }
  }
  EXPECT_EQ(dropouts, 30);
  EXPECT_EQ(s.dropped_samples, 30u);
}

TEST(Triad, RuntimeInjectionAndNonFiniteTruth) {
  TriadConfig c = clean();
  TriadState s;
  reset(c, s, 1, Vec3::Zero(), 0.0, 0.01);
  update(c, s, Vec3(1, 2, 3), 0.0, 0.01);
  ASSERT_TRUE(inject(s, {FailureKind::kBiasJump, 0.05, 1.0, Vec3(0, 0, 1), 0.0}));
  EXPECT_NEAR(update(c, s, Vec3(1, 2, 3), 0.05, 0.01).value[2], 4.0, 1e-12);
  const auto r = update(c, s, Vec3(std::nan(""), 0, 0), 0.06, 0.01);
  EXPECT_FALSE(r.valid);
  EXPECT_TRUE(r.value.allFinite());  // the last good truth is held
  EXPECT_EQ(s.nonfinite_inputs, 1u);
  for (int i = 1; i < kMaxFailures; ++i) EXPECT_TRUE(inject(s, {FailureKind::kStuck, 9.0, 1.0, Vec3::Zero(), 0.0}));
  EXPECT_FALSE(inject(s, {FailureKind::kStuck, 9.0, 1.0, Vec3::Zero(), 0.0}));  // all slots taken
}

TEST(Triad, SameSeedSameNoise) {
  TriadConfig c = clean();
  c.noise_density = 1e-3;
  c.bias_sigma = 1e-2;
  c.bias_random_walk = 1e-4;
  EXPECT_EQ(run_x_axis(c, 2000, 0.01, 77), run_x_axis(c, 2000, 0.01, 77));
  EXPECT_NE(run_x_axis(c, 2000, 0.01, 77), run_x_axis(c, 2000, 0.01, 78));
}

TEST(Triad, ValidateNamesTheKey) {
  TriadConfig c = clean(200.0);
  EXPECT_EQ(validate(c, 0.01).rfind("sample_rate_hz", 0), 0u);
  c = clean();
  c.latency_s = 5.0;
  EXPECT_EQ(validate(c, 0.01).rfind("latency_s", 0), 0u);
  c = clean();
  c.filter_enabled = true;
  c.filter_cutoff_hz = 60.0;
  EXPECT_EQ(validate(c, 0.01).rfind("filter_cutoff_hz", 0), 0u);
}

TEST(Triad, UpdateAllocatesNothing) {
  TriadConfig c = clean();
  c.noise_density = 1e-3;
  c.filter_enabled = true;
  c.latency_s = 0.05;
  c.resolution = 1e-3;
  TriadState s;
  reset(c, s, 1, Vec3::Zero(), 0.0, 0.01);
  const long before = helisim::test::allocations();
  double sum = 0;
  for (int k = 0; k < 10000; ++k) sum += update(c, s, Vec3(std::sin(0.01 * k), 0, 0), 0.01 * k, 0.01).value[0];
  EXPECT_EQ(helisim::test::allocations() - before, 0);
  EXPECT_TRUE(std::isfinite(sum));
}

}  // namespace
}  // namespace helisim::sensors
