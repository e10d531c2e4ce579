#include "helisim/disturbances/wind.hpp"

#include <algorithm>
#include <cmath>

#include "helisim/flight_model/kinematics.hpp"
#include "helisim/flight_model/constants.hpp"

namespace helisim::disturbances {

namespace {

// One-step covariance of the unit-variance Dryden v/w cascade x1' = (-x1 + n)/T, x2' = (-x2 + x1)/T with
// n of intensity q = T (so that y = sqrt(3) x1 + (1 - sqrt(3)) x2 has variance 1), beta = dt / T:
// Q11 = (1 - e^-2b)/2, Q12 = 1/4 - e^-2b (b/2 + 1/4), Q22 = 1/4 - e^-2b (b^2/2 + b/2 + 1/4).
struct Cascade {
  double a, ab, l11, l21, l22;
};
Cascade cascade(double beta) {
  const double e2 = std::exp(-2.0 * beta);
  const double q11 = -0.5 * std::expm1(-2.0 * beta);
  const double q12 = 0.25 - e2 * (0.5 * beta + 0.25);
  const double q22 = 0.25 - e2 * (0.5 * beta * beta + 0.5 * beta + 0.25);
  Cascade c;
  c.a = std::exp(-beta);
  c.ab = beta * c.a;
  c.l11 = std::sqrt(q11);
  c.l21 = c.l11 > 0.0 ? q12 / c.l11 : 0.0;
  c.l22 = std::sqrt(std::max(0.0, q22 - c.l21 * c.l21));
  return c;
}

double clamp_altitude(const TurbulenceConfig& c, double h) {
  return std::clamp(std::isfinite(h) ? h : c.min_altitude_m, c.min_altitude_m, c.max_altitude_m);
}

}  // namespace

DrydenScales dryden_scales(double altitude_m, double w20_m_s) {
  const double h_ft = altitude_m / kFt;
  const double k = 0.177 + 0.000823 * h_ft;
  DrydenScales s;
  s.length_w_m = altitude_m;
  s.length_u_m = s.length_v_m = h_ft / std::pow(k, 1.2) * kFt;
  s.sigma_w_m_s = 0.1 * w20_m_s;
  s.sigma_u_m_s = s.sigma_v_m_s = s.sigma_w_m_s / std::pow(k, 0.4);
  return s;
}

double dryden_sigma_p_rad_s(const DrydenScales& s, double b) {
  const double var = 0.8 * kPi * kPi * s.sigma_w_m_s * s.sigma_w_m_s / (8.0 * b * s.length_w_m) *
                     std::cbrt(kPi * s.length_w_m / (4.0 * b));
  return std::sqrt(var);
}

double dryden_psd_u(double w, double sigma, double L, double V) {
  const double x = L * w / V;
  return sigma * sigma * 2.0 * L / (kPi * V) / (1.0 + x * x);
}

double dryden_psd_vw(double w, double sigma, double L, double V) {
  const double x2 = (L * w / V) * (L * w / V);
  return sigma * sigma * L / (kPi * V) * (1.0 + 3.0 * x2) / ((1.0 + x2) * (1.0 + x2));
}

double dryden_psd_p(double w, const DrydenScales& s, double b, double V) {
  const double x = 4.0 * b * w / (kPi * V);
  return s.sigma_w_m_s * s.sigma_w_m_s / (V * s.length_w_m) * 0.8 * std::cbrt(kPi * s.length_w_m / (4.0 * b)) /
         (1.0 + x * x);
}

double dryden_psd_q(double w, const DrydenScales& s, double b, double V) {
  const double x = 4.0 * b * w / (kPi * V);
  return (w / V) * (w / V) / (1.0 + x * x) * dryden_psd_vw(w, s.sigma_w_m_s, s.length_w_m, V);
}

double dryden_psd_r(double w, const DrydenScales& s, double b, double V) {
  const double x = 3.0 * b * w / (kPi * V);
  return (w / V) * (w / V) / (1.0 + x * x) * dryden_psd_vw(w, s.sigma_v_m_s, s.length_v_m, V);
}

double shear_speed_m_s(const SteadyWindConfig& c, double altitude_m) {
  if (!c.shear) return c.speed_20ft_m_s;
  const double h = std::clamp(altitude_m, 3.0 * kFt, 1000.0 * kFt);
  return c.speed_20ft_m_s * std::log(h / c.roughness_m) / std::log(20.0 * kFt / c.roughness_m);
}

double one_minus_cosine(double x, double d, double amplitude) {
  if (!(d > 0.0) || x < 0.0 || x > 2.0 * d) return 0.0;
  return 0.5 * amplitude * (1.0 - std::cos(kPi * x / d));
}


std::string validate(const WindConfig& c) {
  const auto& s = c.steady;
  if (!std::isfinite(s.speed_20ft_m_s) || s.speed_20ft_m_s < 0.0) return "speed_20ft_m_s: must be >= 0";
  if (!(s.roughness_m > 0.0) || s.roughness_m >= 3.0 * kFt) return "roughness_m: must be in (0, 3 ft)";
  for (const auto& g : c.gusts)
    if (!std::isfinite(g.length_m) || !std::isfinite(g.start_s)) return "gusts: length_m and start_s must be finite";
  const auto& t = c.turbulence;
  if (!std::isfinite(t.w20_m_s) || t.w20_m_s < 0.0) return "turbulence.w20_m_s: must be >= 0";
  if (!(t.span_m > 0.0)) return "turbulence.span_m: must be positive";
  if (!(t.min_airspeed_m_s > 0.0)) return "turbulence.min_airspeed_m_s: must be positive";
  if (!(t.min_altitude_m > 0.0) || !(t.max_altitude_m > t.min_altitude_m))
    return "turbulence.min_altitude_m: must be positive and below max_altitude_m";
  return {};
}

void reset(const WindConfig& c, WindState& s, std::uint64_t seed, double, double) {
  s.rng.seed(helisim::random::stream_seed(seed, 0x57494E44ULL));  // "WIND"
  s.gust_distance_m.fill(0.0);
  s.time_s = 0.0;
  // Stationary start: u, p ~ N(0, 1); the cascade from the Cholesky factor of [[1/2, 1/4], [1/4, 1/4]].
  auto& x = s.turbulence.x;
  x.fill(0.0);
  s.turbulence.p = s.turbulence.q = s.turbulence.r = 0.0;
  s.turbulence.started = false;
  if (!c.turbulence.enabled) return;
  x[0] = s.rng.normal();
  for (int k : {1, 3}) {
    const double n1 = s.rng.normal(), n2 = s.rng.normal();
    x[k] = std::sqrt(0.5) * n1;
    x[k + 1] = std::sqrt(2.0) / 4.0 * n1 + std::sqrt(0.125) * n2;
  }
  s.turbulence.p = s.rng.normal();
}

WindSample step(const WindConfig& c, WindState& s, const WindInputs& in, double dt_s) {
  WindSample out;
  if (!std::isfinite(in.airspeed_m_s) || !std::isfinite(in.altitude_m)) ++s.nonfinite_inputs;
  const double airspeed = std::isfinite(in.airspeed_m_s) ? in.airspeed_m_s : 0.0;
  const double h = std::isfinite(in.altitude_m) ? in.altitude_m : c.turbulence.min_altitude_m;
  // Turbulence axes: u toward where the mean wind blows, v to its right, w down.
  const double toward = c.steady.direction_from_rad + kPi;
  const double ct = std::cos(toward), st = std::sin(toward);

  // Steady wind along the mean-wind direction plus the discrete gusts, all NED.
  const double w = shear_speed_m_s(c.steady, h);
  out.wind_ned_m_s = Eigen::Vector3d(w * ct, w * st, c.steady.vertical_m_s);
  const double t_end = in.time_s + dt_s;
  const double through_air = std::max(airspeed, c.turbulence.min_airspeed_m_s) * dt_s;
  for (int i = 0; i < kMaxGusts; ++i) {
    const auto& g = c.gusts[i];
    if (!(g.length_m > 0.0) || t_end < g.start_s) continue;
    s.gust_distance_m[i] += t_end - dt_s < g.start_s ? through_air * (t_end - g.start_s) / dt_s : through_air;
    for (int k = 0; k < 3; ++k)
      out.wind_ned_m_s[k] += one_minus_cosine(s.gust_distance_m[i], g.length_m, g.amplitude_ned_m_s[k]);
  }

  if (c.turbulence.enabled) {
    const double V = std::max(airspeed, c.turbulence.min_airspeed_m_s);
    const DrydenScales sc = dryden_scales(clamp_altitude(c.turbulence, h), c.turbulence.w20_m_s);
    auto& x = s.turbulence.x;
    // u and p: exact first-order Gauss-Markov steps, x' = a x + sqrt(1 - a^2) n.
    const double au = std::exp(-dt_s * V / sc.length_u_m);
    x[0] = au * x[0] + std::sqrt(-std::expm1(-2.0 * dt_s * V / sc.length_u_m)) * s.rng.normal();
    const double lengths[2] = {sc.length_v_m, sc.length_w_m};
    for (int j = 0; j < 2; ++j) {
      const int k = 1 + 2 * j;
      const Cascade m = cascade(dt_s * V / lengths[j]);
      const double n1 = s.rng.normal(), n2 = s.rng.normal();
      const double x1 = x[k], x2 = x[k + 1];
      x[k] = m.a * x1 + m.l11 * n1;
      x[k + 1] = m.ab * x1 + m.a * x2 + m.l21 * n1 + m.l22 * n2;
    }
    const double tp = 4.0 * c.turbulence.span_m / (kPi * V);
    s.turbulence.p = std::exp(-dt_s / tp) * s.turbulence.p + std::sqrt(-std::expm1(-2.0 * dt_s / tp)) * s.rng.normal();

    const double r3 = std::sqrt(3.0);
    out.turbulence_m_s = Eigen::Vector3d(sc.sigma_u_m_s * x[0], sc.sigma_v_m_s * (r3 * x[1] + (1.0 - r3) * x[2]),
                                         sc.sigma_w_m_s * (r3 * x[3] + (1.0 - r3) * x[4]));
    const Eigen::Vector3d ned(ct * out.turbulence_m_s[0] - st * out.turbulence_m_s[1],
                              st * out.turbulence_m_s[0] + ct * out.turbulence_m_s[1], out.turbulence_m_s[2]);
    out.gust_body_m_s = helisim::body_from_ned(in.euler_rad) * ned;
    out.gust_p_rad_s = dryden_sigma_p_rad_s(sc, c.turbulence.span_m) * s.turbulence.p;
    // q, r: exact lags of the backward-difference derivatives of w_g, v_g (the first step has no previous sample).
    auto& tb = s.turbulence;
    if (!tb.started) {
      tb.w_previous = out.turbulence_m_s[2];
      tb.v_previous = out.turbulence_m_s[1];
      tb.started = true;
    }
    const double aq = std::exp(-dt_s * kPi * V / (4.0 * c.turbulence.span_m));
    const double ar = std::exp(-dt_s * kPi * V / (3.0 * c.turbulence.span_m));
    tb.q = aq * tb.q + (1.0 - aq) * (out.turbulence_m_s[2] - tb.w_previous) / (V * dt_s);
    tb.r = ar * tb.r - (1.0 - ar) * (out.turbulence_m_s[1] - tb.v_previous) / (V * dt_s);
    tb.w_previous = out.turbulence_m_s[2];
    tb.v_previous = out.turbulence_m_s[1];
    out.gust_q_rad_s = tb.q;
    out.gust_r_rad_s = tb.r;
  }
  s.time_s = t_end;
  return out;
}

}  // namespace helisim::disturbances
