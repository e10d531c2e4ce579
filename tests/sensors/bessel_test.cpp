// The 2nd-order Bessel anti-aliasing filter: -3 dB point and DC group delay against the analytic prototype.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <cstdio>

#include "helisim/sensors/bessel.hpp"
#include "helisim/flight_model/constants.hpp"

namespace helisim::sensors {
namespace {


std::complex<double> response(const Biquad& f, double w, double dt) {
  const std::complex<double> z1 = std::polar(1.0, -w * dt), z2 = z1 * z1;
  return (f.b0 + f.b1 * z1 + f.b2 * z2) / (1.0 + f.a1 * z1 + f.a2 * z2);
}

TEST(Bessel, CutoffRatioIsTheRootOfThePolynomial) {
  // |H(j x)|^2 = 9 / (x^4 + 3 x^2 + 9) = 1/2 at x^2 = (-3 + sqrt(45)) / 2.
  EXPECT_NEAR(kBessel2CutoffRatio, std::sqrt((-3.0 + std::sqrt(45.0)) / 2.0), 1e-15);
}

TEST(Bessel, MinusThreeDecibelsAtTheCutoff) {
  for (double fs : {100.0, 400.0, 1000.0}) {
    for (double fc : {5.0, 10.0, 20.0}) {
      const double dt = 1.0 / fs;
      const Biquad f = bessel2_lowpass(fc, dt);
      EXPECT_NEAR(std::abs(response(f, 0.0, dt)), 1.0, 1e-12);  // unit DC gain
      // Prewarped bilinear: the analog -3 dB point maps exactly onto f_c.
      EXPECT_NEAR(std::abs(response(f, 2 * kPi * fc, dt)), std::sqrt(0.5), 1e-12) << fs << " " << fc;
      // And, measured: a sine at f_c through the filter state, amplitude after settling.
      BiquadState3 s;
      double peak = 0.0;
      const int n = static_cast<int>(3.0 * fs);
      for (int k = 0; k < n; ++k) {
        const double y = s.filter(f, Eigen::Vector3d::Constant(std::sin(2 * kPi * fc * k * dt)))[0];
        if (k > n / 2) peak = std::max(peak, std::abs(y));
      }
      // Sampled peak of a sine: low by at most 1 - cos(pi fc / fs) (< 4.9% at fs/fc = 10; 0.05% at 100).
      EXPECT_LE(peak, std::sqrt(0.5) + 1e-9);
      EXPECT_GE(peak, std::sqrt(0.5) * std::cos(kPi * fc / fs) - 1e-9);
      std::printf("fs %.0f Hz, fc %.0f Hz: |H(f_c)| = %.12f, measured sine peak %.5f\n", fs, fc,
                  std::abs(response(f, 2 * kPi * fc, dt)), peak);
    }
  }
}

TEST(Bessel, GroupDelayAtDcIsTheAnalyticValue) {
  for (double fs : {100.0, 1000.0}) {
    const double fc = 10.0, dt = 1.0 / fs;
    const Biquad f = bessel2_lowpass(fc, dt);
    // Group delay -d(phase)/dw by a central difference at w -> 0 (h = 1e-3 rad/s: truncation ~1e-9 relative).
    const double h = 1e-3, w = 1e-2;
    const double gd = -(std::arg(response(f, w + h, dt)) - std::arg(response(f, w - h, dt))) / (2 * h);
    const double w0 = 2 * kPi * fc / kBessel2CutoffRatio;
    const double warp = (kPi * fc * dt) / std::tan(kPi * fc * dt);  // K dt / 2 of the bilinear map at DC
    EXPECT_NEAR(gd, warp / w0, 1e-9) << fs;
    // Against the analog prototype: within the stated (pi f_c T)^2 / 3 (3.3% at fs/fc = 10, 0.03% at 100).
    EXPECT_NEAR(gd * w0, 1.0, std::pow(kPi * fc * dt, 2) / 3.0 * 1.05) << fs;
    std::printf("fs %.0f Hz, fc 10 Hz: DC group delay %.5f ms, analog %.5f ms\n", fs, gd * 1e3, 1e3 / w0);
  }
}

}  // namespace
}  // namespace helisim::sensors
