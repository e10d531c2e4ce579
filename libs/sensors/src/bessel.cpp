#include "helisim/sensors/bessel.hpp"

#include <cmath>
#include "helisim/flight_model/constants.hpp"

namespace helisim::sensors {

Biquad bessel2_lowpass(double cutoff_hz, double dt_s) {
  const double wc = 2.0 * kPi * cutoff_hz;
  const double w0 = wc / kBessel2CutoffRatio;
  const double k = wc / std::tan(0.5 * wc * dt_s);
  // Denominator A K^2 (1 - z^-1)^2 + B K (1 - z^-2) + (1 + z^-1)^2 with A = 1/(3 w0^2), B = 1/w0; numerator (1 + z^-1)^2.
  const double a = k * k / (3.0 * w0 * w0), b = k / w0;
  const double a0 = a + b + 1.0;
  Biquad f;
  f.b0 = 1.0 / a0;
  f.b1 = 2.0 / a0;
  f.b2 = 1.0 / a0;
  f.a1 = (2.0 - 2.0 * a) / a0;
  f.a2 = (a - b + 1.0) / a0;
  return f;
}

}  // namespace helisim::sensors
