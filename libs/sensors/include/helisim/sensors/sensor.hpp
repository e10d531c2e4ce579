#pragma once
/// @file sensor.hpp
/// A three-axis sensor channel and the R-50's sensor suite (thesis Section 1 / 6.1: "a 3-axis gyro and accelerometer
/// package, differential GPS with 2 cm accuracy, 3-axis magnetometer", an AHRS, 100 Hz on-board processing).
///
/// Every channel runs the same chain, called once per simulation step dt at sim time t with the true value x:
///
///     response: r = LP1((I + diag(s)) (I - [eps x]) x + b_fixed)   (the deterministic part: response() below)
///               LP1 a first-order low-pass at lowpass_cutoff_hz (exact zero-order-hold step; none when 0)
///     analog:   m = r + b + n,     n ~ N(0, N^2 / dt)   (white, density N)
///               b = b_turn-on + b_walk + b_gm,  b_walk(t + dt) = b_walk(t) + K sqrt(dt) N(0, 1)
///               b_gm(t + dt) = a b_gm(t) + sigma_b sqrt(1 - a^2) N(0, 1),  a = exp(-dt / T_c)   (bias instability)
///               m_f = Bessel2(m)                                            (anti-aliasing, bessel.hpp)
///     ADC:      at t_n = t_0 + n / f_s:  y_n = quantize(clamp(m_f + e_n, -range, range), LSB),  e_n ~ N(0, sigma_s^2)
///     latency:  output at t: the newest y_n with t_n + latency <= t  (ring buffer, no allocation)
///     failures: stuck (output frozen), dropout (no fresh sample, valid = false), bias jump (b += delta),
///               latency spike (latency += extra), each over [start, start + duration)
///
/// with N the white-noise density (angle random walk for a gyro: the Allan deviation at tau = 1 s equals N,
/// sigma_A(tau) = N / sqrt(tau); IEEE Std 952-1997 Annex C), K the bias random walk (rate random walk,
/// sigma_A(tau) = K sqrt(tau / 3)), b_gm a first-order Gauss-Markov bias (the bias-instability model of
/// IEEE Std 952 Annex C, correlation time T_c: sigma_A^2(tau) = (2 sigma_b^2 T_c / tau)
/// [1 - (T_c / (2 tau)) (3 - 4 e^(-tau/T_c) + e^(-2 tau/T_c))], a bump near tau ~ 2 T_c), eps the small-angle
/// misalignment of the triad and s the scale-factor error.
/// Non-finite truth is counted and the last good sample is held. Random numbers: helisim::random::NormalRng,
/// one stream per channel from the run seed; identical on every platform.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <limits>
#include <string>

#include "helisim/random/normal.hpp"
#include "helisim/sensors/ahrs.hpp"
#include "helisim/sensors/bessel.hpp"

namespace helisim::sensors {

using Vec3 = Eigen::Vector3d;

enum class FailureKind { kNone, kStuck, kDropout, kBiasJump, kLatencySpike };

struct FailureEvent {
  FailureKind kind = FailureKind::kNone;
  double start_s = 0.0;
  double duration_s = std::numeric_limits<double>::infinity();
  Vec3 bias_jump = Vec3::Zero();  ///< kBiasJump: added to the bias [unit]
  double extra_latency_s = 0.0;   ///< kLatencySpike: added to the latency [s]
};

inline constexpr int kMaxFailures = 4;
/// Output samples kept for the latency: 64 samples (0.64 s at 100 Hz).
inline constexpr int kLatencyCapacity = 64;

struct TriadConfig {
  bool enabled = true;                         ///< false: the channel outputs nothing (valid = false)
  double noise_density = 0.0;                  ///< N [unit / sqrt(Hz)], white, before the filter
  Vec3 sample_noise_sigma = Vec3::Zero();      ///< sigma_s per output sample [unit]
  Vec3 bias = Vec3::Zero();                    ///< fixed bias [unit]
  double bias_sigma = 0.0;                     ///< 1-sigma turn-on bias per axis, drawn at reset [unit]
  double bias_random_walk = 0.0;               ///< K [unit / s / sqrt(Hz)]
  double bias_instability = 0.0;               ///< sigma_b of the Gauss-Markov bias [unit]
  double bias_correlation_time_s = 100.0;      ///< T_c of the Gauss-Markov bias [s]
  Vec3 scale_factor = Vec3::Zero();            ///< s [-]
  Vec3 misalignment_rad = Vec3::Zero();        ///< eps [rad]
  double range = std::numeric_limits<double>::infinity();  ///< full scale, +- [unit]
  double resolution = 0.0;                     ///< LSB [unit]; 0: no quantization
  double lowpass_cutoff_hz = 0.0;              ///< first-order low-pass of the response [Hz]; 0: none
  bool filter_enabled = false;                 ///< 2nd-order Bessel anti-aliasing
  double filter_cutoff_hz = 10.0;              ///< its -3 dB frequency [Hz]
  double sample_rate_hz = 100.0;               ///< f_s [Hz] (at most the rate update() is called at)
  double latency_s = 0.0;                      ///< [s]
  std::array<FailureEvent, kMaxFailures> failures{};  ///< scheduled failures (kind kNone: unused)
};

struct TriadReading {
  Vec3 value = Vec3::Zero();
  bool valid = false;   ///< false during a dropout, before the first sample, or after non-finite truth
  bool fresh = false;   ///< a new sample reached the output at this call
  double sample_time_s = 0.0;  ///< when the output value was sampled
};

/// State of a channel's deterministic response (the low-pass).
struct ResponseState {
  Vec3 lowpass = Vec3::Zero();
};

struct TriadState {
  helisim::random::NormalRng rng;
  ResponseState response;
  Vec3 turn_on_bias = Vec3::Zero();
  Vec3 walk_bias = Vec3::Zero();
  Vec3 gm_bias = Vec3::Zero();
  BiquadState3 filter;
  Biquad filter_coefficients;
  double filter_dt_s = 0.0;  ///< step the coefficients were made for
  Vec3 last_input = Vec3::Zero();
  double t0_s = 0.0;
  long long samples = 0;  ///< ADC samples taken
  std::array<Vec3, kLatencyCapacity> ring_value{};
  std::array<double, kLatencyCapacity> ring_time{};
  int ring_head = 0, ring_count = 0;
  double output_time_s = -std::numeric_limits<double>::infinity();
  TriadReading output;
  Vec3 stuck_value = Vec3::Zero();
  bool stuck = false;
  std::array<FailureEvent, kMaxFailures> injected{};  ///< failures injected at run time
  unsigned long long nonfinite_inputs = 0, dropped_samples = 0;
};

/// Empty if usable when called every dt_s, else "key: reason".
std::string validate(const TriadConfig& c, double dt_s);

/// The channel's deterministic response at rest at x0 (the low-pass settled).
void reset_response(const TriadConfig& c, ResponseState& s, const Vec3& x0);

/// One step of the deterministic response r = LP1((I + diag(s)) (I - [eps x]) x + b_fixed): what a noise-free,
/// unsampled channel reads. update() runs it first; `helisim validate` replays records against it. No allocation.
Vec3 response(const TriadConfig& c, ResponseState& s, const Vec3& x, double dt_s);

/// Seeds the channel's stream, draws the turn-on bias, settles the filter at x0 and takes the first sample at t0.
void reset(const TriadConfig& c, TriadState& s, std::uint64_t seed, const Vec3& x0, double t0_s, double dt_s);

/// One simulation step: the true value x at time t; returns what the sensor outputs at t. No allocation.
TriadReading update(const TriadConfig& c, TriadState& s, const Vec3& x, double t_s, double dt_s);

/// Injects a failure at run time (false if all kMaxFailures slots are in use).
bool inject(TriadState& s, const FailureEvent& f);

// ---------------------------------------------------------------------------------------------------------------
// The suite.

struct SensorSuiteConfig {
  TriadConfig gyro, accel, ahrs, mag, gps_position, gps_velocity;
  Vec3 imu_position_m = Vec3::Zero();   ///< gyro/accelerometer package from the CG, body axes [m]
  Vec3 gps_antenna_m = Vec3::Zero();    ///< GPS antenna from the CG, body axes [m]
  double mag_declination_rad = 0.0;     ///< magnetic north east of true north [rad]
  double mag_inclination_rad = 1.05;    ///< field below the horizontal [rad] (~60 deg, mid-latitude N. America)
  /// The AHRS's estimator (ahrs.hpp: the complementary filter; ahrs_ekf.hpp: the EKF), fed by this suite's gyro,
  /// accelerometer, magnetometer and GPS velocity outputs; its estimate is what the `ahrs` channel's chain reads
  /// instead of the true attitude (`sensors.ahrs.estimator = "ekf" | "mahony" | "off"`; docs/sensors.md).
  AhrsFilterConfig ahrs_filter;
};

/// The R-50 defaults (docs/sensors.md gives each value's source).
SensorSuiteConfig r50_sensor_defaults();

struct VehicleTruthInput {
  Vec3 position_ned_m = Vec3::Zero();
  Vec3 velocity_ned_m_s = Vec3::Zero();
  Vec3 euler_rad = Vec3::Zero();
  Vec3 rates_body_rad_s = Vec3::Zero();
  Vec3 angular_accel_body_rad_s2 = Vec3::Zero();
  Vec3 specific_force_body_m_s2 = Vec3::Zero();  ///< at the CG
};

struct SensorSuiteState {
  TriadState gyro, accel, ahrs, mag, gps_position, gps_velocity;
  AhrsFilterState ahrs_filter;
  AhrsEkfState ahrs_ekf;
};

struct SensorReadings {
  TriadReading gyro, accel, ahrs, mag, gps_position, gps_velocity;
};

/// The DC group delay of the channel's filters at step dt_s: the first-order low-pass's 1 / (2 pi f_lp) plus the
/// discrete Bessel's (1.36165 / (2 pi f_c)) (pi f_c dt) / tan(pi f_c dt) (bessel.hpp) [s].
double filter_delay_s(const TriadConfig& c, double dt_s);

/// Unit magnetic field in NED from declination and inclination.
Vec3 magnetic_field_ned(const SensorSuiteConfig& c);

/// The true values each channel senses: lever arms applied, the magnetic field rotated into body axes.
struct ChannelTruth {
  Vec3 gyro, accel, ahrs, mag, gps_position, gps_velocity;
};
ChannelTruth channel_truth(const SensorSuiteConfig& c, const VehicleTruthInput& x);

std::string validate(const SensorSuiteConfig& c, double dt_s);
void reset(const SensorSuiteConfig& c, SensorSuiteState& s, std::uint64_t seed, const VehicleTruthInput& x0,
           double t0_s, double dt_s);
/// AHRS yaw is wrapped to (-pi, pi]. No allocation.
SensorReadings update(const SensorSuiteConfig& c, SensorSuiteState& s, const VehicleTruthInput& x, double t_s,
                      double dt_s);

}  // namespace helisim::sensors
