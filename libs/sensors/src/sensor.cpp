#include "helisim/sensors/sensor.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "helisim/sensors/frames.hpp"
#include "helisim/flight_model/constants.hpp"

namespace helisim::sensors {

namespace {


bool active(const FailureEvent& f, FailureKind kind, double t) {
  return f.kind == kind && t >= f.start_s && t < f.start_s + f.duration_s;
}

template <class F>
void for_active(const TriadConfig& c, const TriadState& s, FailureKind kind, double t, F f) {
  for (const auto& e : c.failures)
    if (active(e, kind, t)) f(e);
  for (const auto& e : s.injected)
    if (active(e, kind, t)) f(e);
}

bool any_active(const TriadConfig& c, const TriadState& s, FailureKind kind, double t) {
  bool any = false;
  for_active(c, s, kind, t, [&](const FailureEvent&) { any = true; });
  return any;
}

Vec3 normal3(helisim::random::NormalRng& rng) {
  const double a = rng.normal(), b = rng.normal(), c = rng.normal();
  return Vec3(a, b, c);
}

// Scale factor and misalignment: (I + diag(s)) (I - [eps x]) x.
Vec3 distort(const TriadConfig& c, const Vec3& x) {
  const Vec3 rotated = x - c.misalignment_rad.cross(x);
  return rotated.cwiseProduct(Vec3::Ones() + c.scale_factor);
}

void push(TriadState& s, const Vec3& v, double t) {
  s.ring_head = (s.ring_head + 1) % kLatencyCapacity;
  s.ring_value[s.ring_head] = v;
  s.ring_time[s.ring_head] = t;
  s.ring_count = std::min(s.ring_count + 1, kLatencyCapacity);
}

double wrap_pi(double a) {
  a = std::remainder(a, 2.0 * kPi);
  return a <= -kPi ? a + 2.0 * kPi : a;
}

}  // namespace

std::string validate(const TriadConfig& c, double dt_s) {
  if (!(dt_s > 0.0)) return "dt_s: must be positive";
  if (!(c.sample_rate_hz > 0.0)) return "sample_rate_hz: must be positive";
  if (c.sample_rate_hz > 1.0 / dt_s * (1.0 + 1e-9))
    return "sample_rate_hz: above the simulation rate (" + std::to_string(1.0 / dt_s) + " Hz)";
  if (!(c.noise_density >= 0.0) || !(c.bias_sigma >= 0.0) || !(c.bias_random_walk >= 0.0) ||
      !(c.bias_instability >= 0.0))
    return "noise_density, bias_sigma, bias_random_walk, bias_instability: must be >= 0";
  if (!(c.bias_correlation_time_s > 0.0)) return "bias_correlation_time_s: must be positive";
  if (!(c.sample_noise_sigma.minCoeff() >= 0.0)) return "sample_noise_sigma: must be >= 0";
  if (!(c.resolution >= 0.0)) return "resolution: must be >= 0";
  if (!(c.range > 0.0)) return "range: must be positive";
  if (!(c.latency_s >= 0.0)) return "latency_s: must be >= 0";
  if (c.latency_s * c.sample_rate_hz > kLatencyCapacity - 4)
    return "latency_s: more than " + std::to_string(kLatencyCapacity - 4) + " samples of the buffer";
  if (!(c.lowpass_cutoff_hz >= 0.0) || !std::isfinite(c.lowpass_cutoff_hz))
    return "lowpass_cutoff_hz: must be a finite number >= 0 (0: none)";
  if (c.filter_enabled && !(c.filter_cutoff_hz > 0.0 && c.filter_cutoff_hz < 0.45 / dt_s))
    return "filter_cutoff_hz: must be in (0, 0.45 / dt) (" + std::to_string(0.45 / dt_s) + " Hz)";
  return {};
}

void reset_response(const TriadConfig& c, ResponseState& s, const Vec3& x0) {
  s.lowpass = distort(c, x0) + c.bias;
}

Vec3 response(const TriadConfig& c, ResponseState& s, const Vec3& x, double dt_s) {
  const Vec3 r = distort(c, x) + c.bias;
  if (!(c.lowpass_cutoff_hz > 0.0)) return s.lowpass = r;
  const double a = std::exp(-2.0 * kPi * c.lowpass_cutoff_hz * dt_s);
  s.lowpass = a * s.lowpass + (1.0 - a) * r;
  return s.lowpass;
}

void reset(const TriadConfig& c, TriadState& s, std::uint64_t seed, const Vec3& x0, double t0_s, double dt_s) {
  s.rng.seed(seed);
  s.turn_on_bias = c.bias_sigma * normal3(s.rng);
  s.walk_bias.setZero();
  s.gm_bias = c.bias_instability * normal3(s.rng);  // stationary start
  s.filter_coefficients = bessel2_lowpass(c.filter_cutoff_hz, dt_s);
  s.filter_dt_s = dt_s;
  reset_response(c, s.response, x0);
  const Vec3 m0 = s.response.lowpass + s.turn_on_bias;
  s.filter.settle(s.filter_coefficients, m0);
  s.last_input = x0;
  s.t0_s = t0_s;
  s.samples = 0;
  s.ring_head = 0;
  s.ring_count = 0;
  // The sensor ran at x0 before t0: its output is defined from the start.
  push(s, m0, t0_s - c.latency_s - 1.0 / c.sample_rate_hz);
  s.output = TriadReading{m0, true, false, s.ring_time[s.ring_head]};
  s.output_time_s = s.ring_time[s.ring_head];
  s.stuck = false;
  s.injected = {};
  s.nonfinite_inputs = s.dropped_samples = 0;
}

bool inject(TriadState& s, const FailureEvent& f) {
  for (auto& slot : s.injected)
    if (slot.kind == FailureKind::kNone) {
      slot = f;
      return true;
    }
  return false;
}

TriadReading update(const TriadConfig& c, TriadState& s, const Vec3& x_in, double t, double dt) {
  if (!c.enabled) return TriadReading{};
  Vec3 x = x_in;
  if (!x.allFinite()) {
    ++s.nonfinite_inputs;
    x = s.last_input;
  }
  s.last_input = x;
  if (dt != s.filter_dt_s) {
    s.filter_coefficients = bessel2_lowpass(c.filter_cutoff_hz, dt);
    s.filter_dt_s = dt;
  }

  // Analog part, every call: the deterministic response, then the random biases, white noise, anti-aliasing filter.
  Vec3 bias = s.turn_on_bias + s.walk_bias + s.gm_bias;
  for_active(c, s, FailureKind::kBiasJump, t, [&](const FailureEvent& e) { bias += e.bias_jump; });
  Vec3 m = response(c, s.response, x, dt) + bias;
  if (c.noise_density > 0.0) m += (c.noise_density / std::sqrt(dt)) * normal3(s.rng);
  if (c.bias_random_walk > 0.0) s.walk_bias += (c.bias_random_walk * std::sqrt(dt)) * normal3(s.rng);
  if (c.bias_instability > 0.0) {
    const double a = std::exp(-dt / c.bias_correlation_time_s);
    s.gm_bias = a * s.gm_bias + (c.bias_instability * std::sqrt(-std::expm1(-2.0 * dt / c.bias_correlation_time_s))) *
                                    normal3(s.rng);
  }
  if (c.filter_enabled) m = s.filter.filter(s.filter_coefficients, m);

  // ADC on the sample grid t0 + n / f_s (within a millionth of a step).
  const double eps = 1e-6 * dt;
  if (t + eps >= s.t0_s + static_cast<double>(s.samples) / c.sample_rate_hz) {
    Vec3 y = m;
    if (c.sample_noise_sigma.maxCoeff() > 0.0) y += c.sample_noise_sigma.cwiseProduct(normal3(s.rng));
    y = y.cwiseMax(-c.range).cwiseMin(c.range);
    if (c.resolution > 0.0)
      for (int i = 0; i < 3; ++i) y[i] = c.resolution * std::round(y[i] / c.resolution);
    push(s, y, t);
    s.samples = static_cast<long long>(std::floor((t + eps - s.t0_s) * c.sample_rate_hz)) + 1;
  }

  // Latency: the newest sample old enough to have arrived.
  double latency = c.latency_s;
  for_active(c, s, FailureKind::kLatencySpike, t, [&](const FailureEvent& e) { latency += e.extra_latency_s; });
  TriadReading out = s.output;
  out.fresh = false;
  for (int k = 0; k < s.ring_count; ++k) {
    const int i = (s.ring_head + kLatencyCapacity - k) % kLatencyCapacity;
    if (s.ring_time[i] + latency <= t + eps) {
      if (s.ring_time[i] > s.output_time_s) {
        out.value = s.ring_value[i];
        out.sample_time_s = s.ring_time[i];
        out.fresh = true;
        s.output_time_s = s.ring_time[i];
      }
      break;
    }
  }
  out.valid = x_in.allFinite();

  // Failures on the output.
  if (any_active(c, s, FailureKind::kStuck, t)) {
    if (!s.stuck) s.stuck_value = s.output.value;
    s.stuck = true;
    out.value = s.stuck_value;
  } else {
    s.stuck = false;
  }
  if (any_active(c, s, FailureKind::kDropout, t)) {
    if (out.fresh) ++s.dropped_samples;
    out.fresh = false;
    out.valid = false;
    out.value = s.output.value;  // the last value delivered before the dropout
    out.sample_time_s = s.output.sample_time_s;
  }
  s.output = out;
  return out;
}

// ---------------------------------------------------------------------------------------------------------------

SensorSuiteConfig r50_sensor_defaults() {
  constexpr double kDeg = kDegree;
  constexpr double kG = 9.80665;
  SensorSuiteConfig c;
  // Rate gyros: 1990s automotive/tactical-boundary MEMS/quartz rate sensors (Systron Donner QRS-class inside
  // Crossbow DMU-type packages): ARW 0.05 deg/s/sqrt(Hz), turn-on bias 0.1 deg/s, range +-200 deg/s, 12-bit.
  c.gyro.noise_density = 0.05 * kDeg;
  c.gyro.bias_sigma = 0.1 * kDeg;
  c.gyro.bias_random_walk = 0.002 * kDeg;
  c.gyro.scale_factor = Vec3::Constant(0.0);
  c.gyro.range = 200.0 * kDeg;
  c.gyro.resolution = 2.0 * 200.0 * kDeg / 4096.0;
  c.gyro.filter_enabled = true;
  c.gyro.filter_cutoff_hz = 10.0;
  c.gyro.sample_rate_hz = 100.0;  // the on-board 100 Hz loop (thesis Section 7.1)
  c.gyro.latency_s = 0.01;
  // Accelerometers: 250 ug/sqrt(Hz), 5 mg turn-on bias, +-4 g, 12-bit.
  c.accel.noise_density = 250e-6 * kG;
  c.accel.bias_sigma = 5e-3 * kG;
  c.accel.bias_random_walk = 1e-5 * kG;
  c.accel.range = 4.0 * kG;
  c.accel.resolution = 2.0 * 4.0 * kG / 4096.0;
  c.accel.filter_enabled = true;
  c.accel.filter_cutoff_hz = 10.0;
  c.accel.sample_rate_hz = 100.0;
  c.accel.latency_s = 0.01;
  // AHRS Euler angles: the EKF (ahrs_ekf.hpp) fed by these gyros, accelerometers, magnetometer and GPS velocity,
  // through the channel's output stage: 0.2 deg 1-sigma per sample, 100 Hz, 10 ms (docs/sensors.md: the gate's hold
  // drift, waypoints and validate's payload with it).
  c.ahrs_filter.estimator = AhrsEstimator::kEkf;
  c.ahrs.sample_noise_sigma = Vec3::Constant(0.2 * kDeg);
  c.ahrs.sample_rate_hz = 100.0;
  c.ahrs.latency_s = 0.01;
  // Magnetometer (unit field): 0.5% of the field 1-sigma, 20 Hz.
  c.mag.sample_noise_sigma = Vec3::Constant(0.005);
  c.mag.sample_rate_hz = 20.0;
  // DGPS: 2 cm (thesis, Section 1.2: "differential GPS with 2 cm accuracy"), 2 cm/s, 10 Hz, 50 ms latency.
  c.gps_position.sample_noise_sigma = Vec3::Constant(0.02);
  c.gps_position.sample_rate_hz = 10.0;
  c.gps_position.latency_s = 0.05;
  c.gps_velocity.sample_noise_sigma = Vec3::Constant(0.02);
  c.gps_velocity.sample_rate_hz = 10.0;
  c.gps_velocity.latency_s = 0.05;
  return c;
}

double filter_delay_s(const TriadConfig& c, double dt_s) {
  double delay = c.lowpass_cutoff_hz > 0.0 ? 1.0 / (2.0 * kPi * c.lowpass_cutoff_hz) : 0.0;
  if (c.filter_enabled && c.filter_cutoff_hz > 0.0) {
    const double x = kPi * c.filter_cutoff_hz * dt_s;  // bilinear, prewarped at f_c (bessel.hpp)
    delay += kBessel2CutoffRatio / (2.0 * kPi * c.filter_cutoff_hz) * (x / std::tan(x));
  }
  return delay;
}

Vec3 magnetic_field_ned(const SensorSuiteConfig& c) {
  const double ci = std::cos(c.mag_inclination_rad), si = std::sin(c.mag_inclination_rad);
  return Vec3(ci * std::cos(c.mag_declination_rad), ci * std::sin(c.mag_declination_rad), si);
}

ChannelTruth channel_truth(const SensorSuiteConfig& c, const VehicleTruthInput& x) {
  ChannelTruth t;
  t.gyro = x.rates_body_rad_s;
  t.accel = lever_arm_specific_force(x.specific_force_body_m_s2, x.rates_body_rad_s, x.angular_accel_body_rad_s2,
                                     c.imu_position_m);
  t.ahrs = x.euler_rad;
  t.mag = body_from_ned(x.euler_rad) * magnetic_field_ned(c);
  t.gps_position = lever_arm_position_ned(x.position_ned_m, x.euler_rad, c.gps_antenna_m);
  t.gps_velocity = lever_arm_velocity_ned(x.velocity_ned_m_s, x.euler_rad, x.rates_body_rad_s, c.gps_antenna_m);
  return t;
}

std::string validate(const SensorSuiteConfig& c, double dt_s) {
  const std::pair<const char*, const TriadConfig*> all[] = {{"gyro", &c.gyro},       {"accel", &c.accel},
                                                            {"ahrs", &c.ahrs},       {"mag", &c.mag},
                                                            {"gps_position", &c.gps_position},
                                                            {"gps_velocity", &c.gps_velocity}};
  for (const auto& [name, t] : all) {
    const std::string e = validate(*t, dt_s);
    if (!e.empty()) return std::string(name) + "." + e;
  }
  if (!c.imu_position_m.allFinite() || !c.gps_antenna_m.allFinite()) return "imu_position_m: must be finite";
  // An estimator's settings with that estimator not selected would be accepted and never used.
  const AhrsFilterConfig d;
  const AhrsFilterConfig& f = c.ahrs_filter;
  if (f.estimator != AhrsEstimator::kMahony) {
    const char* set = f.accel_gain_rad_s != d.accel_gain_rad_s     ? "accel_gain_rad_s"
                      : f.mag_gain_rad_s != d.mag_gain_rad_s       ? "mag_gain_rad_s"
                      : f.bias_gain_rad_s2 != d.bias_gain_rad_s2   ? "bias_gain_rad_s2"
                      : f.gps_window_s != d.gps_window_s           ? "gps_window_s"
                                                                   : nullptr;
    if (set)
      return std::string("ahrs.") + set +
             ": sets the complementary-filter AHRS estimator, which is not selected (give ahrs.estimator = \"mahony\")";
  }
  if (f.estimator != AhrsEstimator::kEkf) {
    const AhrsEkfConfig& e = f.ekf;
    const AhrsEkfConfig& de = d.ekf;
    const char* set = e.gyro_noise_density != de.gyro_noise_density         ? "ekf_gyro_noise_density"
                      : e.gyro_bias_walk != de.gyro_bias_walk                 ? "ekf_gyro_bias_walk"
                      : e.gyro_bias_sigma_rad_s != de.gyro_bias_sigma_rad_s   ? "ekf_gyro_bias_sigma_rad_s"
                      : e.accel_noise_density != de.accel_noise_density       ? "ekf_accel_noise_density"
                      : e.accel_bias_walk != de.accel_bias_walk               ? "ekf_accel_bias_walk"
                      : e.accel_bias_sigma_m_s2 != de.accel_bias_sigma_m_s2   ? "ekf_accel_bias_sigma_m_s2"
                      : e.attitude_sigma_rad != de.attitude_sigma_rad         ? "ekf_attitude_sigma_rad"
                      : e.mag_noise != de.mag_noise                           ? "ekf_mag_noise"
                      : e.gps_velocity_noise_m_s != de.gps_velocity_noise_m_s ? "ekf_gps_velocity_noise_m_s"
                      : e.gravity_noise_m_s2 != de.gravity_noise_m_s2         ? "ekf_gravity_noise_m_s2"
                                                                              : nullptr;
    if (set)
      return std::string("ahrs.") + set + ": sets the EKF AHRS estimator, which is not selected (give ahrs.estimator = \"ekf\")";
  } else if (const char* e = validate(f.ekf)) {
    return std::string("ahrs.") + e;
  }
  if (!f.enabled() && f.gps_aiding != d.gps_aiding)
    return "ahrs.gps_aiding: sets the AHRS estimator, which is off (give ahrs.estimator = \"ekf\" or \"mahony\")";
  return {};
}

void reset(const SensorSuiteConfig& c, SensorSuiteState& s, std::uint64_t seed, const VehicleTruthInput& x0,
           double t0_s, double dt_s) {
  using helisim::random::stream_seed;
  const ChannelTruth t = channel_truth(c, x0);
  reset(c.gyro, s.gyro, stream_seed(seed, 1), t.gyro, t0_s, dt_s);
  reset(c.accel, s.accel, stream_seed(seed, 2), t.accel, t0_s, dt_s);
  reset(c.ahrs, s.ahrs, stream_seed(seed, 3), t.ahrs, t0_s, dt_s);
  reset(s.ahrs_filter, x0.euler_rad);
  reset(c.ahrs_filter.ekf, s.ahrs_ekf, x0.euler_rad);
  reset(c.mag, s.mag, stream_seed(seed, 4), t.mag, t0_s, dt_s);
  reset(c.gps_position, s.gps_position, stream_seed(seed, 5), t.gps_position, t0_s, dt_s);
  reset(c.gps_velocity, s.gps_velocity, stream_seed(seed, 6), t.gps_velocity, t0_s, dt_s);
}

SensorReadings update(const SensorSuiteConfig& c, SensorSuiteState& s, const VehicleTruthInput& x, double t_s,
                      double dt_s) {
  const ChannelTruth t = channel_truth(c, x);
  SensorReadings r;
  r.gyro = update(c.gyro, s.gyro, t.gyro, t_s, dt_s);
  r.accel = update(c.accel, s.accel, t.accel, t_s, dt_s);
  r.mag = update(c.mag, s.mag, t.mag, t_s, dt_s);
  r.gps_position = update(c.gps_position, s.gps_position, t.gps_position, t_s, dt_s);
  r.gps_velocity = update(c.gps_velocity, s.gps_velocity, t.gps_velocity, t_s, dt_s);
  // Each channel draws from its own stream, so the AHRS after the others changes no channel's numbers.
  Vec3 attitude = t.ahrs;
  if (c.ahrs_filter.enabled()) {
    // The aiding dates each reading when it was true: its sample time less its filter's group delay.
    AhrsAidingInput aiding;
    aiding.gps_velocity_ned_m_s = r.gps_velocity.value;
    aiding.gps_valid = r.gps_velocity.valid;
    aiding.gps_fresh = r.gps_velocity.fresh;
    aiding.gps_sample_time_s = r.gps_velocity.sample_time_s - filter_delay_s(c.gps_velocity, dt_s);
    aiding.accel_time_s = r.accel.sample_time_s - filter_delay_s(c.accel, dt_s);
    aiding.accel_fresh = r.accel.fresh;
    if (c.ahrs_filter.estimator == AhrsEstimator::kEkf)
      attitude = update(c.ahrs_filter.ekf, s.ahrs_ekf, c.ahrs_filter.gps_aiding, r.gyro.value, r.gyro.valid,
                        r.accel.value, r.accel.valid, r.mag.value, r.mag.valid, r.mag.fresh, magnetic_field_ned(c),
                        &aiding, dt_s);
    else
      attitude = update(c.ahrs_filter, s.ahrs_filter, r.gyro.value, r.gyro.valid, r.accel.value, r.accel.valid,
                        r.mag.value, r.mag.valid, magnetic_field_ned(c), &aiding, dt_s);
  }
  r.ahrs = update(c.ahrs, s.ahrs, attitude, t_s, dt_s);
  r.ahrs.value[2] = wrap_pi(r.ahrs.value[2]);
  return r;
}

}  // namespace helisim::sensors
