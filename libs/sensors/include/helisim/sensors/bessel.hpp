#pragma once
/// @file bessel.hpp
/// The 2nd-order Bessel anti-aliasing filter ahead of the R-50's rate sensors (thesis Section 7.2.2: "a Bessel
/// anti-aliasing filter for the rate sensor" and, later, "the primary contributor of time delay for very low
/// frequency is the analog anti-aliasing filter at the input to the rate sensors").
///
/// Analog prototype with -3 dB at w_c (Bessel polynomial s^2 + 3 s + 3, frequency-normalized):
///     H(s) = 1 / (1 + s / w0 + s^2 / (3 w0^2)),   w0 = w_c / 1.36165   (|H(j w_c)|^2 = 1/2)
///     group delay at DC: tau_g(0) = 1 / w0 = 1.36165 / w_c   (maximally flat group delay)
/// Discretized with the bilinear transform prewarped at w_c, s = K (1 - z^-1) / (1 + z^-1), K = w_c / tan(w_c dt / 2):
/// the discrete -3 dB point is exactly f_c; the DC group delay is tau_g(0) K dt / 2 (within 3.3% of the analog
/// value for f_c <= f_s / 10).

#include <Eigen/Core>

namespace helisim::sensors {

/// 1.36165: the -3 dB frequency of s^2 + 3 s + 3 normalized to unit DC group delay (root of w^4 + 3 w^2 - 9 = 0).
inline constexpr double kBessel2CutoffRatio = 1.3616541287161306;

struct Biquad {
  double b0 = 1, b1 = 0, b2 = 0, a1 = 0, a2 = 0;  ///< y = b0 x + b1 x1 + b2 x2 - a1 y1 - a2 y2
};

/// The discrete Bessel filter for cutoff_hz at step dt_s.
Biquad bessel2_lowpass(double cutoff_hz, double dt_s);

/// Transposed direct form II state for three channels.
struct BiquadState3 {
  Eigen::Vector3d z1 = Eigen::Vector3d::Zero(), z2 = Eigen::Vector3d::Zero();
  /// Steady state at input x (unit DC gain).
  void settle(const Biquad& f, const Eigen::Vector3d& x) {
    // y = x: z1 = y - b0 x, z2 = b2 x - a2 y.
    z2 = (f.b2 - f.a2) * x;
    z1 = (1.0 - f.b0) * x;
  }
  Eigen::Vector3d filter(const Biquad& f, const Eigen::Vector3d& x) {
    const Eigen::Vector3d y = f.b0 * x + z1;
    z1 = f.b1 * x - f.a1 * y + z2;
    z2 = f.b2 * x - f.a2 * y;
    return y;
  }
};

}  // namespace helisim::sensors
