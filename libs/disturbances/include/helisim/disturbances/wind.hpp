#pragma once
/// @file wind.hpp
/// The air the helicopter flies through (thesis Fig. 6.1's "gust model"): steady wind with the MIL-F-8785C
/// low-altitude shear, discrete 1-cosine gusts (MIL-F-8785C 3.7.4) and Dryden turbulence in the MIL-F-8785C /
/// MIL-HDBK-1797 low-altitude form (MIL-F-8785C 3.7.2.3, MIL-HDBK-1797 Appendix A 4.9.2, h < 1000 ft).
///
/// Steady wind (MIL-F-8785C 3.7.2.1 wind shear), h in ft, z0 = 0.15 ft (Category C) or 2 ft (other phases):
///     u_w(h) = W20 ln(h / z0) / ln(20 / z0),   3 ft <= h <= 1000 ft (clamped outside)
///
/// Discrete gust (MIL-F-8785C 3.7.4), x the distance flown through the air since the gust began:
///     v = (V_m / 2) (1 - cos(pi x / d_m))  for 0 <= x <= 2 d_m, else 0
///
/// Dryden low altitude, h in ft, W20 the wind speed at 20 ft (light 15 kt, moderate 30 kt, severe 45 kt):
///     L_w = h,  L_u = L_v = h / (0.177 + 0.000823 h)^1.2
///     sigma_w = 0.1 W20,  sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4
/// One-sided spectra in omega [rad/s] at airspeed V (Taylor's frozen field, Omega = omega / V):
///     Phi_u(w) = sigma_u^2 (2 L_u / (pi V)) / (1 + (L_u w / V)^2)
///     Phi_v(w) = sigma_v^2 (L_v / (pi V)) (1 + 3 (L_v w / V)^2) / (1 + (L_v w / V)^2)^2      (Phi_w alike, L_w)
///     Phi_p(w) = sigma_w^2 / (V L_w) * 0.8 (pi L_w / (4 b))^(1/3) / (1 + (4 b w / (pi V))^2)
///     Phi_q(w) = (w / V)^2 / (1 + (4 b w / (pi V))^2) Phi_w(w),   Phi_r(w) = (w / V)^2 / (1 + (3 b w / (pi V))^2) Phi_v(w)
/// each integrating to the variance over [0, inf). Shaping filters: H_u = sigma_u sqrt(2 L_u/(pi V)) / (1 + T_u s),
/// H_v = sigma_v sqrt(L_v/(pi V)) (1 + sqrt(3) T_v s) / (1 + T_v s)^2, T = L / V; H_p first order, T_p = 4b/(pi V).
///
/// Discretization: each filter is stepped with its exact zero-order-hold equivalent driven by exactly discretized
/// white noise (the covariance integral of the continuous noise over the step, Van Loan), so the sampled process has
/// exactly the Dryden autocorrelation at the sample times and variance sigma^2, for any dt and for L and V changing
/// from step to step. The components are along the low-altitude turbulence axes: u along the mean wind (horizontal),
/// v horizontal to its right, w down (MIL-HDBK-1797: "aligned with the mean wind"), the axes set by
/// SteadyWindConfig::direction_from_rad even at zero wind speed.
/// The rate gusts p, q, r are about the body axes. q and r are the MIL-HDBK-1797 filters
/// H_q = +(s/V) / (1 + 4b s/(pi V)) H_w and H_r = -(s/V) / (1 + 3b s/(pi V)) H_v (the handbook's upper signs),
/// stepped as an exact first-order lag of the backward-difference derivative of the sampled w_g, v_g (so their
/// spectra follow Phi_q, Phi_r to (sin(w dt/2) / (w dt/2))^2, 0.8% at 5 Hz with dt = 10 ms, plus aliasing).
/// Noise: helisim::random::NormalRng
/// (mt19937_64 + polar method, identical on every platform), one seeded stream.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>

#include "helisim/random/normal.hpp"

namespace helisim::disturbances {

inline constexpr double kFt = 0.3048;         ///< m per ft
inline constexpr double kKnot = 1852.0 / 3600.0;  ///< m/s per knot

struct SteadyWindConfig {
  double speed_20ft_m_s = 0.0;     ///< W20, horizontal wind speed at 20 ft above ground [m/s]
  double direction_from_rad = 0.0; ///< meteorological: where the wind comes from, clockwise from north [rad]
  double vertical_m_s = 0.0;       ///< constant vertical air velocity, positive down [m/s]
  bool shear = true;               ///< log profile of MIL-F-8785C; false: W20 at every height
  double roughness_m = 0.15 * kFt; ///< z0; 0.15 ft Category C (take-off, approach, landing), 2 ft otherwise
};

inline constexpr int kMaxGusts = 4;

struct DiscreteGustConfig {
  double start_s = 0.0;   ///< sim time the vehicle enters the gust [s]
  double length_m = 0.0;  ///< d_m, half the gust's length (the ramp to the peak) [m]; <= 0: gust unused
  std::array<double, 3> amplitude_ned_m_s{0.0, 0.0, 0.0};  ///< V_m per NED axis [m/s]
};

struct TurbulenceConfig {
  bool enabled = false;
  double w20_m_s = 15.0 * kKnot;  ///< wind speed at 20 ft setting the intensity; MIL-F-8785C light = 15 kt
  /// b of Phi_p: for a helicopter the rotor diameter (R-50: 2 R_MR = 2 x 5.05 ft = 3.08 m).
  double span_m = 3.08;
  double min_airspeed_m_s = 0.5;   ///< floor on V in the frozen-field time scale (hover without wind)
  double min_altitude_m = 10.0 * kFt;  ///< the low-altitude form is used for h >= 10 ft (clamped below)
  double max_altitude_m = 1000.0 * kFt;  ///< and up to 1000 ft (the values at 1000 ft above)
};

struct WindConfig {
  SteadyWindConfig steady;
  std::array<DiscreteGustConfig, kMaxGusts> gusts{};
  TurbulenceConfig turbulence;
};

/// Scales and intensities of the low-altitude Dryden form at height h.
struct DrydenScales {
  double length_u_m, length_v_m, length_w_m;
  double sigma_u_m_s, sigma_v_m_s, sigma_w_m_s;
};
DrydenScales dryden_scales(double altitude_m, double w20_m_s);

/// Variance of the roll-rate gust p: sigma_p^2 = int_0^inf Phi_p = 0.8 pi^2 sigma_w^2 / (8 b L_w) (pi L_w/(4b))^(1/3).
double dryden_sigma_p_rad_s(const DrydenScales& s, double span_m);

/// The analytic one-sided PSDs above [(m/s)^2 / (rad/s)], [(rad/s)^2/(rad/s)].
double dryden_psd_u(double omega_rad_s, double sigma, double length_m, double airspeed_m_s);
double dryden_psd_vw(double omega_rad_s, double sigma, double length_m, double airspeed_m_s);
double dryden_psd_p(double omega_rad_s, const DrydenScales& s, double span_m, double airspeed_m_s);
double dryden_psd_q(double omega_rad_s, const DrydenScales& s, double span_m, double airspeed_m_s);
double dryden_psd_r(double omega_rad_s, const DrydenScales& s, double span_m, double airspeed_m_s);

/// MIL-F-8785C shear profile: horizontal wind speed at height h.
double shear_speed_m_s(const SteadyWindConfig& c, double altitude_m);

/// 1-cosine gust at distance x into it.
double one_minus_cosine(double distance_m, double length_m, double amplitude);

struct TurbulenceState {
  std::array<double, 5> x{};  ///< u; v cascade (2); w cascade (2) -- unit-variance-scaled filter states
  double p = 0.0;
  double q = 0.0, r = 0.0;                  ///< rate-gust lag states [rad/s]
  double w_previous = 0.0, v_previous = 0.0;  ///< w_g, v_g of the previous step [m/s]
  bool started = false;
};

struct WindState {
  helisim::random::NormalRng rng;
  TurbulenceState turbulence;
  std::array<double, kMaxGusts> gust_distance_m{};
  double time_s = 0.0;
  unsigned long long nonfinite_inputs = 0;  ///< steps with a non-finite air speed or height: 0 m/s, the lowest height used
};

/// Where the vehicle is, as the wind needs it.
struct WindInputs {
  double time_s = 0.0;          ///< sim time at the start of the step [s]
  double altitude_m = 10.0;     ///< height above ground [m]
  double airspeed_m_s = 0.0;    ///< |velocity relative to the mean air| [m/s]
  Eigen::Vector3d euler_rad = Eigen::Vector3d::Zero();  ///< phi, theta, psi (body from NED, 3-2-1)
};

struct WindSample {
  Eigen::Vector3d wind_ned_m_s = Eigen::Vector3d::Zero();     ///< steady wind + discrete gusts, NED
  Eigen::Vector3d turbulence_m_s = Eigen::Vector3d::Zero();   ///< Dryden u, v, w along the turbulence axes
  Eigen::Vector3d gust_body_m_s = Eigen::Vector3d::Zero();    ///< the Dryden velocity in body axes
  double gust_p_rad_s = 0.0;                                  ///< Dryden roll-rate gust
  double gust_q_rad_s = 0.0;                                  ///< Dryden pitch-rate gust
  double gust_r_rad_s = 0.0;                                  ///< Dryden yaw-rate gust
};

/// Empty if usable, else "key: reason".
std::string validate(const WindConfig& c);

/// Seeds the stream and starts turbulence at its stationary distribution (no start-up transient).
void reset(const WindConfig& c, WindState& s, std::uint64_t seed, double altitude_m = 10.0, double airspeed_m_s = 0.0);

/// Advances the turbulence by dt_s and returns the air at the end of the step. No heap allocation.
WindSample step(const WindConfig& c, WindState& s, const WindInputs& in, double dt_s);


}  // namespace helisim::disturbances
