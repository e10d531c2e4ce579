// Dryden turbulence (MIL-F-8785C / MIL-HDBK-1797 low altitude): scales at analytic points, variance = sigma^2,
// Welch PSDs of long sequences against the analytic forms (aliased to the sample rate), reproducibility by seed,
// no allocation.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <cstdio>
#include <functional>
#include <random>
#include <tuple>
#include <vector>

#include "allocation_counter.hpp"
#include "helisim/disturbances/wind.hpp"
#include "helisim/flight_model/constants.hpp"

namespace helisim::disturbances {
namespace {


// In-place radix-2 FFT (the test's own, independent of the code under test).
void fft(std::vector<std::complex<double>>& a) {
  const std::size_t n = a.size();
  for (std::size_t i = 1, j = 0; i < n; ++i) {
    std::size_t bit = n >> 1;
    for (; j & bit; bit >>= 1) j ^= bit;
    j ^= bit;
    if (i < j) std::swap(a[i], a[j]);
  }
  for (std::size_t len = 2; len <= n; len <<= 1) {
    const std::complex<double> w(std::cos(-2 * kPi / len), std::sin(-2 * kPi / len));
    for (std::size_t i = 0; i < n; i += len) {
      std::complex<double> wk(1.0);
      for (std::size_t k = 0; k < len / 2; ++k) {
        const auto u = a[i + k], v = a[i + k + len / 2] * wk;
        a[i + k] = u + v;
        a[i + k + len / 2] = u - v;
        wk *= w;
      }
    }
  }
}

// Welch, Hann window, 50% overlap, one-sided density [unit^2 / Hz] (scipy.signal.welch's 'density' convention).
struct Welch {
  std::vector<double> psd;
  int segments = 0;
};
Welch welch(const std::vector<double>& x, std::size_t n, double fs) {
  std::vector<double> w(n);
  double s2 = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    w[i] = 0.5 - 0.5 * std::cos(2 * kPi * i / n);  // periodic Hann
    s2 += w[i] * w[i];
  }
  Welch out;
  out.psd.assign(n / 2 + 1, 0.0);
  std::vector<std::complex<double>> buf(n);
  for (std::size_t start = 0; start + n <= x.size(); start += n / 2) {
    double mean = 0.0;
    for (std::size_t i = 0; i < n; ++i) mean += x[start + i];
    mean /= n;
    for (std::size_t i = 0; i < n; ++i) buf[i] = (x[start + i] - mean) * w[i];
    fft(buf);
    for (std::size_t k = 0; k <= n / 2; ++k) out.psd[k] += std::norm(buf[k]) * (k == 0 || k == n / 2 ? 1 : 2) / (fs * s2);
    ++out.segments;
  }
  for (auto& p : out.psd) p /= out.segments;
  return out;
}

// The sampled process's one-sided PSD per Hz: the continuous one-sided Phi(omega) [per rad/s] is pi Phi two-sided
// per Hz; sampling folds every image f + k fs onto [0, fs/2].
template <class Phi>
double aliased_psd_hz(Phi phi, double f, double fs) {
  double sum = 0.0;
  for (int k = -400; k <= 400; ++k) sum += kPi * phi(2 * kPi * std::abs(f + k * fs));
  return 2.0 * sum;
}

TEST(Dryden, ScalesAtAnalyticPoints) {
  const double w20 = 15.0 * kKnot;
  // At 1000 ft the low-altitude form is isotropic: 0.177 + 0.000823 * 1000 = 1, so L_u = L_v = L_w = h, sigma_u = sigma_w.
  const auto top = dryden_scales(1000.0 * kFt, w20);
  EXPECT_NEAR(top.length_u_m, 1000.0 * kFt, 1e-9);
  EXPECT_NEAR(top.sigma_u_m_s, top.sigma_w_m_s, 1e-12);
  // sigma_w = 0.1 W20 everywhere (MIL-F-8785C Fig. 10).
  EXPECT_NEAR(dryden_scales(10.0, w20).sigma_w_m_s, 0.1 * w20, 1e-12);
  // At 20 ft, by hand: 0.177 + 0.000823 * 20 = 0.19346; L_u = 20 / 0.19346^1.2 = 143.6 ft;
  // sigma_u / sigma_w = 1 / 0.19346^0.4 = 1.929 (rounded to the digits given).
  const auto low = dryden_scales(20.0 * kFt, w20);
  EXPECT_NEAR(low.length_u_m / kFt, 143.6, 0.05);
  EXPECT_NEAR(low.sigma_u_m_s / low.sigma_w_m_s, 1.929, 0.0005);
  EXPECT_NEAR(low.length_w_m, 20.0 * kFt, 1e-12);
}

TEST(Dryden, AnalyticFormsIntegrateToTheVariance) {
  // Trapezoid over a log grid, 1e-6 .. 1e6 rad/s: the forms' definition (each integrates to sigma^2).
  const auto sc = dryden_scales(15.0, 10.0);
  const double V = 12.0, b = 3.08;
  double iu = 0, iw = 0, ip = 0;
  for (int i = 0; i < 200000; ++i) {
    const double w0 = std::pow(10.0, -6 + 12.0 * i / 200000), w1 = std::pow(10.0, -6 + 12.0 * (i + 1) / 200000);
    iu += 0.5 * (dryden_psd_u(w0, sc.sigma_u_m_s, sc.length_u_m, V) + dryden_psd_u(w1, sc.sigma_u_m_s, sc.length_u_m, V)) * (w1 - w0);
    iw += 0.5 * (dryden_psd_vw(w0, sc.sigma_w_m_s, sc.length_w_m, V) + dryden_psd_vw(w1, sc.sigma_w_m_s, sc.length_w_m, V)) * (w1 - w0);
    ip += 0.5 * (dryden_psd_p(w0, sc, b, V) + dryden_psd_p(w1, sc, b, V)) * (w1 - w0);
  }
  // Quadrature error of 2e5 log-spaced points and the truncated tails (1/w^2 beyond 1e6): < 1e-5 relative.
  EXPECT_NEAR(iu / (sc.sigma_u_m_s * sc.sigma_u_m_s), 1.0, 1e-5);
  EXPECT_NEAR(iw / (sc.sigma_w_m_s * sc.sigma_w_m_s), 1.0, 1e-5);
  const double sp = dryden_sigma_p_rad_s(sc, b);
  EXPECT_NEAR(ip / (sp * sp), 1.0, 1e-5);
}

struct Series {
  std::vector<double> u, v, w, p, q, r;
};
Series generate(double altitude, double airspeed, std::size_t n, double dt, std::uint64_t seed) {
  WindConfig c;
  c.turbulence.enabled = true;
  c.turbulence.w20_m_s = 30.0 * kKnot;  // moderate
  WindState s;
  reset(c, s, seed);
  WindInputs in;
  in.altitude_m = altitude;
  in.airspeed_m_s = airspeed;
  Series out;
  for (auto* x : {&out.u, &out.v, &out.w, &out.p, &out.q, &out.r}) x->reserve(n);
  for (std::size_t k = 0; k < n; ++k) {
    in.time_s = k * dt;
    const auto sample = step(c, s, in, dt);
    out.u.push_back(sample.turbulence_m_s[0]);
    out.v.push_back(sample.turbulence_m_s[1]);
    out.w.push_back(sample.turbulence_m_s[2]);
    out.p.push_back(sample.gust_p_rad_s);
    out.q.push_back(sample.gust_q_rad_s);
    out.r.push_back(sample.gust_r_rad_s);
  }
  return out;
}

double variance(const std::vector<double>& x) {
  double m = 0, m2 = 0;
  for (double v : x) m += v;
  m /= x.size();
  for (double v : x) m2 += (v - m) * (v - m);
  return m2 / (x.size() - 1);
}

TEST(Dryden, VarianceIsSigmaSquared) {
  // h = 5 m, V = 40 m/s: correlation times L/V of 0.9 s (u, v) and 0.125 s (w); 2^19 samples at 100 Hz (5243 s).
  const double h = 5.0, V = 40.0, dt = 0.01;
  const auto s = generate(h, V, 1 << 19, dt, 7);
  const auto sc = dryden_scales(h, 30.0 * kKnot);
  // Relative std of a sample variance over T of a process with correlation time Tc: ~ sqrt(2 Tc / T)
  // (u: 1.9%, v: ~2.4% with its longer tail, w: 0.7%); tolerance 4 sigma of the longest.
  const double tol_uv = 4.0 * std::sqrt(2.0 * 1.5 * sc.length_u_m / V / (dt * (1 << 19)));
  EXPECT_NEAR(variance(s.u) / (sc.sigma_u_m_s * sc.sigma_u_m_s), 1.0, tol_uv);
  EXPECT_NEAR(variance(s.v) / (sc.sigma_v_m_s * sc.sigma_v_m_s), 1.0, tol_uv);
  EXPECT_NEAR(variance(s.w) / (sc.sigma_w_m_s * sc.sigma_w_m_s), 1.0, 4.0 * std::sqrt(2.0 * 1.5 * h / V / (dt * (1 << 19))));
  const double sp = dryden_sigma_p_rad_s(sc, 3.08);
  EXPECT_NEAR(variance(s.p) / (sp * sp), 1.0, 4.0 * std::sqrt(2.0 * 4 * 3.08 / (kPi * V) / (dt * (1 << 19))));
}

TEST(Dryden, WelchSpectraMatchTheAnalyticForms) {
  const double h = 20.0, V = 10.0, fs = 100.0, dt = 1.0 / fs, b = 3.08;
  const std::size_t nseg = 8192;
  const auto s = generate(h, V, 1 << 19, dt, 11);
  const auto sc = dryden_scales(h, 30.0 * kKnot);
  struct Case {
    const char* name;
    const std::vector<double>* x;
    std::function<double(double)> phi;
  };
  const std::vector<Case> cases = {
      {"u", &s.u, [&](double w) { return dryden_psd_u(w, sc.sigma_u_m_s, sc.length_u_m, V); }},
      {"v", &s.v, [&](double w) { return dryden_psd_vw(w, sc.sigma_v_m_s, sc.length_v_m, V); }},
      {"w", &s.w, [&](double w) { return dryden_psd_vw(w, sc.sigma_w_m_s, sc.length_w_m, V); }},
      {"p", &s.p, [&](double w) { return dryden_psd_p(w, sc, b, V); }},
  };
  for (const auto& c : cases) {
    const Welch est = welch(*c.x, nseg, fs);
    // 12 log-spaced bands 0.1 .. 40 Hz; in each, the mean of the estimate over the band's bins vs the mean of the
    // aliased analytic PSD at the same bins (so leakage-free shape differences cancel).
    const int bands = 12;
    double worst = 0.0, worst_dev = 0.0;
    for (int j = 0; j < bands; ++j) {
      const double f0 = 0.1 * std::pow(400.0, double(j) / bands), f1 = 0.1 * std::pow(400.0, double(j + 1) / bands);
      double m = 0, a = 0;
      int bins = 0;
      for (std::size_t k = 1; k < est.psd.size(); ++k) {
        const double f = k * fs / nseg;
        if (f < f0 || f >= f1) continue;
        m += est.psd[k];
        a += aliased_psd_hz(c.phi, f, fs);
        ++bins;
      }
      ASSERT_GT(bins, 2);
      // Welch statistics: per bin a chi^2 with 2 K dof, Hann 50% overlap giving ~K / 1.06 independent segments;
      // neighbouring Hann bins correlate (~x1.5 in variance). 5 sigma, plus 3% for the window's leakage bias
      // where the spectrum bends (resolution 0.012 Hz).
      const double rel_sigma = std::sqrt(1.06 * 1.5 / (est.segments * bins));
      const double ratio = m / a;
      worst = std::max(worst, std::abs(ratio - 1.0) / (5.0 * rel_sigma + 0.03));
      worst_dev = std::max(worst_dev, std::abs(ratio - 1.0));
      EXPECT_NEAR(ratio, 1.0, 5.0 * rel_sigma + 0.03) << c.name << " band " << f0 << "-" << f1 << " Hz, " << bins << " bins";
    }
    RecordProperty(std::string("worst_band_fraction_of_tolerance_") + c.name, std::to_string(worst));
    std::printf("Dryden %s: %d segments, largest |Welch/analytic - 1| over the bands %.3f, worst band at %.2f of its "
                "tolerance\n", c.name, est.segments, worst_dev, worst);
  }
}

TEST(Dryden, PitchAndYawRateGustSpectra) {
  // q and r below 5 Hz against Phi_q, Phi_r (not aliased: the backward difference is not the sampled continuous
  // process; its (sin x / x)^2 error is < 0.8% up to 5 Hz and aliasing of the ~1/w^2 tails < 2% there).
  const double h = 20.0, V = 10.0, fs = 100.0, b = 3.08;
  const std::size_t nseg = 8192;
  const auto s = generate(h, V, 1 << 19, 1.0 / fs, 13);
  const auto sc = dryden_scales(h, 30.0 * kKnot);
  for (const auto& [name, x, phi] :
       {std::tuple<const char*, const std::vector<double>*, std::function<double(double)>>{
            "q", &s.q, [&](double w) { return dryden_psd_q(w, sc, b, V); }},
        {"r", &s.r, [&](double w) { return dryden_psd_r(w, sc, b, V); }}}) {
    const Welch est = welch(*x, nseg, fs);
    double worst = 0.0;
    for (int j = 0; j < 8; ++j) {
      const double f0 = 0.1 * std::pow(50.0, j / 8.0), f1 = 0.1 * std::pow(50.0, (j + 1) / 8.0);
      double m = 0, a = 0;
      int bins = 0;
      for (std::size_t k = 1; k < est.psd.size(); ++k) {
        const double f = k * fs / nseg;
        if (f < f0 || f >= f1) continue;
        m += est.psd[k];
        a += 2.0 * kPi * phi(2 * kPi * f);  // one-sided per Hz
        ++bins;
      }
      // Welch statistics as above (5 sigma) + 3% leakage + 3% discretization and aliasing.
      const double tol = 5.0 * std::sqrt(1.06 * 1.5 / (est.segments * bins)) + 0.06;
      EXPECT_NEAR(m / a, 1.0, tol) << name << " " << f0 << "-" << f1 << " Hz";
      worst = std::max(worst, std::abs(m / a - 1.0));
    }
    std::printf("Dryden %s: largest |Welch/analytic - 1| over 8 bands 0.1-5 Hz %.3f\n", name, worst);
  }
  // The signs of the handbook's upper choice: q follows +dw/dt, r follows -dv/dt (cross-correlation at lag 0).
  double cq = 0, cr = 0;
  for (std::size_t k = 1; k < s.q.size(); ++k) cq += s.q[k] * (s.w[k] - s.w[k - 1]), cr += s.r[k] * (s.v[k] - s.v[k - 1]);
  EXPECT_GT(cq, 0.0);
  EXPECT_LT(cr, 0.0);
}

TEST(Dryden, SameSeedSameGustsOtherSeedOther) {
  const auto a = generate(10.0, 8.0, 5000, 0.01, 123);
  const auto b = generate(10.0, 8.0, 5000, 0.01, 123);
  const auto c = generate(10.0, 8.0, 5000, 0.01, 124);
  EXPECT_EQ(a.u, b.u);  // bit-identical
  EXPECT_EQ(a.v, b.v);
  EXPECT_EQ(a.w, b.w);
  EXPECT_EQ(a.p, b.p);
  EXPECT_EQ(a.q, b.q);
  EXPECT_EQ(a.r, b.r);
  EXPECT_NE(a.u, c.u);
  // And the seeds' streams are uncorrelated: |rho| < 4 / sqrt(N_eff) with N_eff ~ T / (2 L_w / V) = 200.
  double sab = 0, saa = 0, scc = 0;
  for (std::size_t k = 0; k < a.w.size(); ++k) sab += a.w[k] * c.w[k], saa += a.w[k] * a.w[k], scc += c.w[k] * c.w[k];
  EXPECT_LT(std::abs(sab / std::sqrt(saa * scc)), 4.0 / std::sqrt(200.0));
}

TEST(Dryden, EngineIsTheStandardOne) {
  // The standard fixes mt19937_64's 10000th output of the default seed: the noise is the same on every platform.
  std::mt19937_64 e;
  e.discard(9999);
  EXPECT_EQ(e(), 9981545732273789042ULL);
}

TEST(Dryden, StepAllocatesNothing) {
  WindConfig c;
  c.turbulence.enabled = true;
  c.gusts[0].length_m = 10.0;
  WindState s;
  reset(c, s, 1);
  WindInputs in;
  in.airspeed_m_s = 5.0;
  const long before = helisim::test::allocations();
  double sum = 0;
  for (int k = 0; k < 10000; ++k) {
    in.time_s = 0.01 * k;
    sum += step(c, s, in, 0.01).gust_body_m_s.sum();
  }
  EXPECT_EQ(helisim::test::allocations() - before, 0);
  EXPECT_TRUE(std::isfinite(sum));
}

}  // namespace
}  // namespace helisim::disturbances
