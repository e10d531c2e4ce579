// Dumps what the scipy cross-check of the sensor and turbulence models needs (sensors_scipy_crosscheck.py):
//   sensors_dump bessel FC_HZ FS_HZ              -> "b0 b1 b2 a1 a2" of the discrete Bessel filter
//   sensors_dump dryden H_M V_M_S N SEED         -> N x 4 little-endian doubles u, v, w [m/s], p [rad/s] at 100 Hz,
//                                                   W20 = 30 kt, then "sigma_u sigma_v sigma_w L_u L_v L_w sigma_p" on stderr
//   sensors_dump gyro N SEED                     -> N doubles: the default R-50 gyro's x axis at rest, 100 Hz
#include <cstdio>
#include <cstdlib>
#include <string>

#include "helisim/disturbances/wind.hpp"
#include "helisim/sensors/sensor.hpp"

int main(int argc, char** argv) {
  const std::string what = argc > 1 ? argv[1] : "";
  if (what == "bessel" && argc == 4) {
    const auto f = helisim::sensors::bessel2_lowpass(std::atof(argv[2]), 1.0 / std::atof(argv[3]));
    std::printf("%.17g %.17g %.17g %.17g %.17g\n", f.b0, f.b1, f.b2, f.a1, f.a2);
    return 0;
  }
  if (what == "dryden" && argc == 6) {
    namespace d = helisim::disturbances;
    d::WindConfig c;
    c.turbulence.enabled = true;
    c.turbulence.w20_m_s = 30.0 * d::kKnot;
    d::WindState s;
    d::reset(c, s, std::strtoull(argv[5], nullptr, 10));
    d::WindInputs in;
    in.altitude_m = std::atof(argv[2]);
    in.airspeed_m_s = std::atof(argv[3]);
    const long n = std::atol(argv[4]);
    for (long k = 0; k < n; ++k) {
      in.time_s = 0.01 * k;
      const auto w = d::step(c, s, in, 0.01);
      const double row[4] = {w.turbulence_m_s[0], w.turbulence_m_s[1], w.turbulence_m_s[2], w.gust_p_rad_s};
      std::fwrite(row, sizeof(double), 4, stdout);
    }
    const auto sc = d::dryden_scales(in.altitude_m, c.turbulence.w20_m_s);
    std::fprintf(stderr, "%.17g %.17g %.17g %.17g %.17g %.17g %.17g\n", sc.sigma_u_m_s, sc.sigma_v_m_s, sc.sigma_w_m_s,
                 sc.length_u_m, sc.length_v_m, sc.length_w_m, d::dryden_sigma_p_rad_s(sc, c.turbulence.span_m));
    return 0;
  }
  if (what == "gyro" && argc == 4) {
    namespace s = helisim::sensors;
    auto c = s::r50_sensor_defaults().gyro;
    c.resolution = 0.0;
    c.bias_sigma = 0.0;
    s::TriadState st;
    s::reset(c, st, std::strtoull(argv[3], nullptr, 10), s::Vec3::Zero(), 0.0, 0.01);
    const long n = std::atol(argv[2]);
    for (long k = 0; k < n; ++k) {
      const double v = s::update(c, st, s::Vec3::Zero(), 0.01 * k, 0.01).value[0];
      std::fwrite(&v, sizeof(double), 1, stdout);
    }
    std::fprintf(stderr, "%.17g %.17g\n", c.noise_density, c.bias_random_walk);
    return 0;
  }
  std::fprintf(stderr, "usage: sensors_dump bessel FC FS | dryden H V N SEED | gyro N SEED\n");
  return 2;
}
