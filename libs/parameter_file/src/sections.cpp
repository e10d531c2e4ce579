#include "helisim/parameter_file/sections.hpp"

#include <cmath>
#include <limits>
#include <functional>
#include <map>
#include <sstream>

#include <toml++/toml.h>
#include "helisim/flight_model/constants.hpp"

namespace helisim {

namespace {

using sensors::Vec3;

enum class Kind { kNumber, kBool, kVec3, kOrder, kFlapping, kEstimator };

struct Binding {
  Kind kind;
  void* target;
  double lo, hi;
  const char* unit;
};

using Bindings = std::map<std::string, Binding>;

constexpr double kInf = std::numeric_limits<double>::infinity();

void bind_triad(Bindings& b, const std::string& p, sensors::TriadConfig& t, const char* unit) {
  b[p + ".enabled"] = {Kind::kBool, &t.enabled, 0, 0, "-"};
  b[p + ".noise_density"] = {Kind::kNumber, &t.noise_density, 0, kInf, unit};
  b[p + ".sample_noise_sigma"] = {Kind::kVec3, &t.sample_noise_sigma, 0, kInf, unit};
  b[p + ".bias"] = {Kind::kVec3, &t.bias, -kInf, kInf, unit};
  b[p + ".bias_sigma"] = {Kind::kNumber, &t.bias_sigma, 0, kInf, unit};
  b[p + ".bias_random_walk"] = {Kind::kNumber, &t.bias_random_walk, 0, kInf, unit};
  b[p + ".bias_instability"] = {Kind::kNumber, &t.bias_instability, 0, kInf, unit};
  b[p + ".bias_correlation_time_s"] = {Kind::kNumber, &t.bias_correlation_time_s, 1e-3, 1e7, "s"};
  b[p + ".scale_factor"] = {Kind::kVec3, &t.scale_factor, -0.5, 0.5, "-"};
  b[p + ".misalignment_rad"] = {Kind::kVec3, &t.misalignment_rad, -0.2, 0.2, "rad"};
  b[p + ".range"] = {Kind::kNumber, &t.range, 0, kInf, unit};
  b[p + ".resolution"] = {Kind::kNumber, &t.resolution, 0, kInf, unit};
  b[p + ".lowpass_cutoff_hz"] = {Kind::kNumber, &t.lowpass_cutoff_hz, 0, 1e6, "Hz (0: none)"};
  b[p + ".filter_enabled"] = {Kind::kBool, &t.filter_enabled, 0, 0, "-"};
  b[p + ".filter_cutoff_hz"] = {Kind::kNumber, &t.filter_cutoff_hz, 0, kInf, "Hz"};
  b[p + ".sample_rate_hz"] = {Kind::kNumber, &t.sample_rate_hz, 0, kInf, "Hz"};
  b[p + ".latency_s"] = {Kind::kNumber, &t.latency_s, 0, kInf, "s"};
}

Bindings bindings(SimulationSections& s) {
  Bindings b;
  auto& z = s.sensors;
  bind_triad(b, "sensors.gyro", z.gyro, "rad/s (noise_density rad/s/sqrt(Hz), bias_random_walk rad/s^2/sqrt(Hz))");
  bind_triad(b, "sensors.accel", z.accel, "m/s^2 (noise_density m/s^2/sqrt(Hz), bias_random_walk m/s^3/sqrt(Hz))");
  bind_triad(b, "sensors.ahrs", z.ahrs, "rad");
  bind_triad(b, "sensors.mag", z.mag, "- (unit field)");
  bind_triad(b, "sensors.gps_position", z.gps_position, "m");
  bind_triad(b, "sensors.gps_velocity", z.gps_velocity, "m/s");
  b["sensors.ahrs.estimator"] = {Kind::kEstimator, &z.ahrs_filter.estimator, 0, 0,
                                 "- (\"ekf\", \"mahony\" or \"off\": the true attitude)"};
  b["sensors.ahrs.accel_gain_rad_s"] = {Kind::kNumber, &z.ahrs_filter.accel_gain_rad_s, 0, 100, "rad/s"};
  b["sensors.ahrs.mag_gain_rad_s"] = {Kind::kNumber, &z.ahrs_filter.mag_gain_rad_s, 0, 100, "rad/s"};
  b["sensors.ahrs.bias_gain_rad_s2"] = {Kind::kNumber, &z.ahrs_filter.bias_gain_rad_s2, 0, 100, "1/s^2"};
  b["sensors.ahrs.gps_aiding"] = {Kind::kBool, &z.ahrs_filter.gps_aiding, 0, 0, "- (false: gravity is the reference)"};
  b["sensors.ahrs.gps_window_s"] = {Kind::kNumber, &z.ahrs_filter.gps_window_s, 1e-3, 1.0, "s"};
  auto& e = z.ahrs_filter.ekf;
  b["sensors.ahrs.ekf_gyro_noise_density"] = {Kind::kNumber, &e.gyro_noise_density, 0, 1, "rad/s/sqrt(Hz)"};
  b["sensors.ahrs.ekf_gyro_bias_walk"] = {Kind::kNumber, &e.gyro_bias_walk, 0, 1, "rad/s^2/sqrt(Hz)"};
  b["sensors.ahrs.ekf_gyro_bias_sigma_rad_s"] = {Kind::kNumber, &e.gyro_bias_sigma_rad_s, 0, 1, "rad/s"};
  b["sensors.ahrs.ekf_accel_noise_density"] = {Kind::kNumber, &e.accel_noise_density, 0, 10, "m/s^2/sqrt(Hz)"};
  b["sensors.ahrs.ekf_accel_bias_walk"] = {Kind::kNumber, &e.accel_bias_walk, 0, 10, "m/s^3/sqrt(Hz)"};
  b["sensors.ahrs.ekf_accel_bias_sigma_m_s2"] = {Kind::kNumber, &e.accel_bias_sigma_m_s2, 0, 10, "m/s^2"};
  b["sensors.ahrs.ekf_attitude_sigma_rad"] = {Kind::kNumber, &e.attitude_sigma_rad, 0, kPi, "rad"};
  b["sensors.ahrs.ekf_mag_noise"] = {Kind::kNumber, &e.mag_noise, 1e-6, 1, "- (unit field)"};
  b["sensors.ahrs.ekf_gps_velocity_noise_m_s"] = {Kind::kNumber, &e.gps_velocity_noise_m_s, 1e-6, 100, "m/s"};
  b["sensors.ahrs.ekf_gravity_noise_m_s2"] = {Kind::kNumber, &e.gravity_noise_m_s2, 1e-6, 100, "m/s^2"};
  b["sensors.imu_position_m"] = {Kind::kVec3, &z.imu_position_m, -10, 10, "m"};
  b["sensors.gps_antenna_m"] = {Kind::kVec3, &z.gps_antenna_m, -10, 10, "m"};
  b["sensors.mag_declination_rad"] = {Kind::kNumber, &z.mag_declination_rad, -kPi, kPi, "rad"};
  b["sensors.mag_inclination_rad"] = {Kind::kNumber, &z.mag_inclination_rad, -kPi / 2, kPi / 2, "rad"};
  auto& a = s.actuators;
  b["actuators.enabled"] = {Kind::kBool, &a.enabled, 0, 0, "-"};
  for (int i = 0; i < actuators::kChannels; ++i) {
    const std::string p = std::string("actuators.") + actuators::kChannelNames[i];
    auto& v = a.servo[i];
    b[p + ".order"] = {Kind::kOrder, &v.order, 0, 2, "- (0 none, 1 first, 2 second)"};
    b[p + ".time_constant_s"] = {Kind::kNumber, &v.time_constant_s, 0, 10, "s"};
    b[p + ".natural_frequency_rad_s"] = {Kind::kNumber, &v.natural_frequency_rad_s, 0, kInf, "rad/s"};
    b[p + ".damping_ratio"] = {Kind::kNumber, &v.damping_ratio, 0, 100, "-"};
    b[p + ".rate_limit_rad_s"] = {Kind::kNumber, &v.rate_limit_rad_s, 0, kInf, "rad/s (0: none)"};
    b[p + ".min_rad"] = {Kind::kNumber, &v.min_rad, -1, 1, "rad"};
    b[p + ".max_rad"] = {Kind::kNumber, &v.max_rad, -1, 1, "rad"};
    b[p + ".free_play_rad"] = {Kind::kNumber, &v.free_play_rad, 0, 0.2, "rad"};
    b[p + ".delay_s"] = {Kind::kNumber, &v.delay_s, 0, 2, "s"};
    b[p + ".input_scale"] = {Kind::kNumber, &a.input_scale[i], 0.05, 20, "- (command to servo input)"};
  }
  b["actuators.control_phase_deg"] = {Kind::kNumber, &a.control_phase_deg, -180, 180, "deg (cyclic rotated)"};
  b["actuators.yaw_damper.enabled"] = {Kind::kBool, &a.yaw_damper.enabled, 0, 0, "-"};
  b["actuators.yaw_damper.gain_rad_per_rad_s"] = {Kind::kNumber, &a.yaw_damper.gain_rad_per_rad_s, -1, 1, "rad/(rad/s)"};
  b["actuators.yaw_damper.washout_time_constant_s"] = {Kind::kNumber, &a.yaw_damper.washout_time_constant_s, 0, 1000, "s (0: none)"};
  b["actuators.yaw_damper.authority_rad"] = {Kind::kNumber, &a.yaw_damper.authority_rad, 0, 1, "rad"};
  auto& w = s.wind;
  b["wind.speed_20ft_m_s"] = {Kind::kNumber, &w.steady.speed_20ft_m_s, 0, 100, "m/s"};
  b["wind.direction_from_rad"] = {Kind::kNumber, &w.steady.direction_from_rad, -kTwoPi, kTwoPi, "rad"};
  b["wind.vertical_m_s"] = {Kind::kNumber, &w.steady.vertical_m_s, -50, 50, "m/s (down)"};
  b["wind.shear"] = {Kind::kBool, &w.steady.shear, 0, 0, "-"};
  b["wind.roughness_m"] = {Kind::kNumber, &w.steady.roughness_m, 1e-6, 0.9, "m"};
  b["wind.turbulence.enabled"] = {Kind::kBool, &w.turbulence.enabled, 0, 0, "-"};
  b["wind.turbulence.w20_m_s"] = {Kind::kNumber, &w.turbulence.w20_m_s, 0, 100, "m/s"};
  b["wind.turbulence.span_m"] = {Kind::kNumber, &w.turbulence.span_m, 0.1, 100, "m (b of the rate gusts)"};
  b["wind.turbulence.min_airspeed_m_s"] = {Kind::kNumber, &w.turbulence.min_airspeed_m_s, 0.01, 100, "m/s"};
  auto& g = s.ground_effect;
  b["ground_effect.enabled"] = {Kind::kBool, &g.enabled, 0, 0, "-"};
  b["ground_effect.image_gain"] = {Kind::kNumber, &g.image_gain, 0, 3, "-"};
  b["ground_effect.clamp_height_ratio"] = {Kind::kNumber, &g.clamp_height_ratio, 0.26, 2, "- (z/R)"};
  b["ground_effect.forward_speed_washout"] = {Kind::kBool, &g.forward_speed_washout, 0, 0, "-"};
  auto& r = s.rotor_speed;
  b["rotor_speed.enabled"] = {Kind::kBool, &r.enabled, 0, 0, "-"};
  b["rotor_speed.inertia_kg_m2"] = {Kind::kNumber, &r.inertia_kg_m2, 0.01, 1000, "kg m^2 (at the main-rotor shaft)"};
  b["rotor_speed.engine_max_power_w"] = {Kind::kNumber, &r.engine_max_power_w, 100, 1e6, "W"};
  b["rotor_speed.engine_time_constant_s"] = {Kind::kNumber, &r.engine_time_constant_s, 1e-3, 10, "s"};
  b["rotor_speed.governor_kp_per_rad_s"] = {Kind::kNumber, &r.governor_kp_per_rad_s, 0, 100, "1/(rad/s)"};
  b["rotor_speed.governor_ki_per_rad"] = {Kind::kNumber, &r.governor_ki_per_rad, 0, 100, "1/rad"};
  b["rotor_speed.governor_enabled"] = {Kind::kBool, &r.governor_enabled, 0, 0, "-"};
  b["rotor_speed.governor_off_s"] = {Kind::kNumber, &r.governor_off_s, 0, kInf, "s (inf: never)"};
  b["rotor_speed.governor_failure_s"] = {Kind::kNumber, &r.governor_failure_s, 0, kInf, "s (inf: never)"};
  b["rotor_speed.failure_throttle"] = {Kind::kNumber, &r.failure_throttle, 0, 1, "- (throttle after the failure)"};
  auto& m = s.model;
  b["model.control_rotor"] = {Kind::kBool, &m.control_rotor, 0, 0, "-"};
  b["model.flapping"] = {Kind::kFlapping, &m.flapping, 0, 0, "- (\"quasi-steady\" or \"first-order\")"};
  b["model.thesis_climb_power"] = {Kind::kBool, &m.thesis_climb_power, 0, 0, "-"};
  return b;
}

std::string format_default(const Binding& b) {
  std::ostringstream o;
  o.precision(17);
  switch (b.kind) {
    case Kind::kNumber: o << *static_cast<double*>(b.target); break;
    case Kind::kBool: o << (*static_cast<bool*>(b.target) ? "true" : "false"); break;
    case Kind::kOrder: o << static_cast<int>(*static_cast<actuators::LagOrder*>(b.target)); break;
    case Kind::kFlapping:
      o << (*static_cast<FlappingModel*>(b.target) == FlappingModel::kFirstOrder ? "\"first-order\"" : "\"quasi-steady\"");
      break;
    case Kind::kEstimator: {
      const auto v = *static_cast<sensors::AhrsEstimator*>(b.target);
      o << (v == sensors::AhrsEstimator::kEkf ? "\"ekf\"" : v == sensors::AhrsEstimator::kMahony ? "\"mahony\"" : "\"off\"");
      break;
    }
    case Kind::kVec3: {
      const auto& v = *static_cast<Vec3*>(b.target);
      o << "[" << v[0] << ", " << v[1] << ", " << v[2] << "]";
    }
  }
  return o.str();
}

struct Parser {
  SimulationSections& s;
  Bindings b;
  std::string source;
  const toml::table* root = nullptr;  ///< the file's table, for the line of a key check() refuses; none for --set

  ParameterError error(const toml::node& n, const std::string& key, const std::string& why) const {
    return ParameterError{source, static_cast<int>(n.source().begin.line), key, why};
  }

  std::optional<double> number(const toml::node& n) const {
    if (const auto* f = n.as_floating_point()) return f->get();
    if (const auto* i = n.as_integer()) return static_cast<double>(i->get());
    return std::nullopt;
  }

  std::optional<ParameterError> leaf(const std::string& key, const toml::node& n) {
    const auto it = b.find(key);
    if (it == b.end()) return error(n, key, "unknown key (`helisim params --keys` lists every key)");
    const Binding& d = it->second;
    const auto in_range = [&](double v) { return std::isfinite(v) ? (v >= d.lo && v <= d.hi) : (d.hi == kInf && v == kInf); };
    const auto range_text = [&] {
      std::ostringstream o;
      o << "must be in [" << d.lo << ", " << d.hi << "] " << d.unit;
      return o.str();
    };
    switch (d.kind) {
      case Kind::kBool:
        if (!n.is_boolean()) return error(n, key, "must be true or false");
        *static_cast<bool*>(d.target) = n.as_boolean()->get();
        return std::nullopt;
      case Kind::kNumber: {
        const auto v = number(n);
        if (!v) return error(n, key, "must be a number");
        if (!in_range(*v)) return error(n, key, range_text());
        *static_cast<double*>(d.target) = *v;
        return std::nullopt;
      }
      case Kind::kFlapping: {
        const auto v = n.value<std::string>();
        if (!v || (*v != "quasi-steady" && *v != "first-order"))
          return error(n, key, "must be \"quasi-steady\" or \"first-order\"");
        *static_cast<FlappingModel*>(d.target) = *v == "first-order" ? FlappingModel::kFirstOrder : FlappingModel::kQuasiSteady;
        return std::nullopt;
      }
      case Kind::kEstimator: {
        const auto v = n.value<std::string>();
        if (!n.is_string() || !v || (*v != "ekf" && *v != "mahony" && *v != "off"))
          return error(n, key, "must be \"ekf\", \"mahony\" or \"off\"");
        *static_cast<sensors::AhrsEstimator*>(d.target) = *v == "ekf"      ? sensors::AhrsEstimator::kEkf
                                                           : *v == "mahony" ? sensors::AhrsEstimator::kMahony
                                                                            : sensors::AhrsEstimator::kOff;
        return std::nullopt;
      }
      case Kind::kOrder: {
        const auto* i = n.as_integer();
        if (!i || i->get() < 0 || i->get() > 2) return error(n, key, "must be 0 (no lag), 1 (first order) or 2 (second order)");
        *static_cast<actuators::LagOrder*>(d.target) = static_cast<actuators::LagOrder>(i->get());
        return std::nullopt;
      }
      case Kind::kVec3: {
        const auto* arr = n.as_array();
        Vec3 v;
        if (arr && arr->size() == 3) {
          for (int k = 0; k < 3; ++k) {
            const auto x = number(*arr->get(k));
            if (!x) return error(n, key, "must be an array of 3 numbers");
            if (!in_range(*x)) return error(n, key, range_text());
            v[k] = *x;
          }
        } else if (const auto x = number(n)) {  // a single number: the same on every axis
          if (!in_range(*x)) return error(n, key, range_text());
          v.setConstant(*x);
        } else {
          return error(n, key, "must be a number or an array of 3 numbers");
        }
        *static_cast<Vec3*>(d.target) = v;
        return std::nullopt;
      }
    }
    return std::nullopt;
  }

  std::optional<ParameterError> failures(const std::string& key, const toml::node& n, sensors::TriadConfig& t) {
    const auto* arr = n.as_array();
    if (!arr || !arr->is_array_of_tables()) return error(n, key, "must be an array of tables ([[" + key + "]])");
    if (arr->size() > static_cast<std::size_t>(sensors::kMaxFailures))
      return error(n, key, "at most " + std::to_string(sensors::kMaxFailures) + " failures per channel");
    int slot = 0;
    for (const auto& item : *arr) {
      const auto& tbl = *item.as_table();
      sensors::FailureEvent f;
      for (const auto& [k, v] : tbl) {
        const std::string name(k.str()), full = key + "." + name;
        if (name == "kind") {
          const auto kind = v.value<std::string>();
          static const std::map<std::string, sensors::FailureKind> kinds = {
              {"stuck", sensors::FailureKind::kStuck}, {"dropout", sensors::FailureKind::kDropout},
              {"bias_jump", sensors::FailureKind::kBiasJump}, {"latency_spike", sensors::FailureKind::kLatencySpike}};
          if (!kind || !kinds.count(*kind)) return error(v, full, "must be one of stuck, dropout, bias_jump, latency_spike");
          f.kind = kinds.at(*kind);
        } else if (name == "start_s" || name == "duration_s" || name == "extra_latency_s") {
          const auto x = number(v);
          if (!x || !(*x >= 0.0)) return error(v, full, "must be a number >= 0 [s]");
          (name == "start_s" ? f.start_s : name == "duration_s" ? f.duration_s : f.extra_latency_s) = *x;
        } else if (name == "bias_jump") {
          const auto* a3 = v.as_array();
          if (!a3 || a3->size() != 3 || !number(*a3->get(0)) || !number(*a3->get(1)) || !number(*a3->get(2)))
            return error(v, full, "must be an array of 3 numbers [channel unit]");
          f.bias_jump = Vec3(*number(*a3->get(0)), *number(*a3->get(1)), *number(*a3->get(2)));
        } else {
          return error(v, full, "unknown key (kind, start_s, duration_s, bias_jump, extra_latency_s)");
        }
      }
      if (f.kind == sensors::FailureKind::kNone) return error(item, key + ".kind", "missing");
      t.failures[slot++] = f;
    }
    return std::nullopt;
  }

  std::optional<ParameterError> gusts(const std::string& key, const toml::node& n) {
    const auto* arr = n.as_array();
    if (!arr || !arr->is_array_of_tables()) return error(n, key, "must be an array of tables ([[wind.gusts]])");
    if (arr->size() > static_cast<std::size_t>(disturbances::kMaxGusts))
      return error(n, key, "at most " + std::to_string(disturbances::kMaxGusts) + " gusts");
    int slot = 0;
    for (const auto& item : *arr) {
      disturbances::DiscreteGustConfig g;
      for (const auto& [k, v] : *item.as_table()) {
        const std::string name(k.str()), full = key + "." + name;
        if (name == "start_s" || name == "length_m") {
          const auto x = number(v);
          if (!x || !std::isfinite(*x) || *x < 0.0) return error(v, full, "must be a finite number >= 0");
          (name == "start_s" ? g.start_s : g.length_m) = *x;
        } else if (name == "amplitude_ned_m_s") {
          const auto* a3 = v.as_array();
          if (!a3 || a3->size() != 3 || !number(*a3->get(0)) || !number(*a3->get(1)) || !number(*a3->get(2)))
            return error(v, full, "must be an array of 3 numbers [m/s]");
          g.amplitude_ned_m_s = {*number(*a3->get(0)), *number(*a3->get(1)), *number(*a3->get(2))};
        } else {
          return error(v, full, "unknown key (start_s, length_m, amplitude_ned_m_s)");
        }
      }
      if (!(g.length_m > 0.0)) return error(item, key + ".length_m", "missing or zero");
      s.wind.gusts[slot++] = g;
    }
    return std::nullopt;
  }

  sensors::TriadConfig* channel(const std::string& prefix) {
    auto& z = s.sensors;
    static const char* names[] = {"gyro", "accel", "ahrs", "mag", "gps_position", "gps_velocity"};
    sensors::TriadConfig* ptrs[] = {&z.gyro, &z.accel, &z.ahrs, &z.mag, &z.gps_position, &z.gps_velocity};
    for (int i = 0; i < 6; ++i)
      if (prefix == std::string("sensors.") + names[i]) return ptrs[i];
    return nullptr;
  }

  std::optional<ParameterError> walk(const std::string& prefix, const toml::table& t) {
    for (const auto& [k, v] : t) {
      const std::string key = prefix + "." + std::string(k.str());
      if (std::string(k.str()) == "failures") {
        if (auto* c = channel(prefix)) {
          if (auto e = failures(key, v, *c)) return e;
          continue;
        }
      }
      if (key == "wind.gusts") {
        if (auto e = gusts(key, v)) return e;
        continue;
      }
      if (const auto* sub = v.as_table(); sub && !b.count(key)) {
        if (auto e = walk(key, *sub)) return e;
        continue;
      }
      if (auto e = leaf(key, v)) return e;
    }
    return std::nullopt;
  }

  /// A servo key while the servos are not flown (actuators.enabled false) would be accepted and change nothing.
  std::optional<ParameterError> check_servos_flown() const {
    if (s.actuators.enabled) return std::nullopt;
    const actuators::ActuatorSuiteConfig d;
    for (int i = 0; i < actuators::kChannels; ++i) {
      const actuators::ServoConfig &v = s.actuators.servo[i], &w = d.servo[i];
      const char* set = v.order != w.order                                       ? "order"
                        : v.time_constant_s != w.time_constant_s                 ? "time_constant_s"
                        : v.natural_frequency_rad_s != w.natural_frequency_rad_s ? "natural_frequency_rad_s"
                        : v.damping_ratio != w.damping_ratio                     ? "damping_ratio"
                        : v.rate_limit_rad_s != w.rate_limit_rad_s               ? "rate_limit_rad_s"
                        : v.min_rad != w.min_rad                                 ? "min_rad"
                        : v.max_rad != w.max_rad                                 ? "max_rad"
                        : v.free_play_rad != w.free_play_rad                     ? "free_play_rad"
                        : v.delay_s != w.delay_s                                 ? "delay_s"
                                                                                 : nullptr;
      if (!set) continue;
      const std::string channel = actuators::kChannelNames[i];
      int line = 0;
      if (root)
        if (const toml::node* n = (*root)["actuators"][channel][set].node()) line = static_cast<int>(n->source().begin.line);
      return ParameterError{source, line, "actuators." + channel + "." + set,
                            "sets a servo, but actuators.enabled is false: the servos are not flown and the key would "
                            "change nothing (give actuators.enabled = true first)"};
    }
    return std::nullopt;
  }

  std::optional<ParameterError> check(double dt_s) const {
    if (auto e = check_servos_flown()) return e;
    if (auto e = sensors::validate(s.sensors, dt_s); !e.empty())
      return ParameterError{source, 0, "sensors." + e.substr(0, e.find(':')), e.substr(e.find(':') + 2)};
    if (auto e = actuators::validate(s.actuators, dt_s); !e.empty())
      return ParameterError{source, 0, "actuators." + e.substr(0, e.find(':')), e.substr(e.find(':') + 2)};
    if (auto e = disturbances::validate(s.wind); !e.empty())
      return ParameterError{source, 0, "wind." + e.substr(0, e.find(':')), e.substr(e.find(':') + 2)};
    if (auto e = powertrain::validate(s.rotor_speed); !e.empty())
      return ParameterError{source, 0, "rotor_speed." + e.substr(0, e.find(':')), e.substr(e.find(':') + 2)};
    return std::nullopt;
  }
};

}  // namespace

bool is_section_name(std::string_view name) {
  return name == "model" || name == "sensors" || name == "actuators" || name == "wind" || name == "ground_effect" ||
         name == "rotor_speed";
}

SectionLoad parse_sections(std::string_view text, const std::string& source, double dt_s) {
  SectionLoad load;
  toml::table table;
  try {
    table = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    load.error = ParameterError{source, static_cast<int>(e.source().begin.line), "",
                                "not valid TOML: " + std::string(e.description())};
    return load;
  }
  Parser p{load.sections, bindings(load.sections), source, &table};
  for (const auto& [k, v] : table) {
    const std::string name(k.str());
    if (!is_section_name(name)) continue;
    const auto* t = v.as_table();
    if (!t) {
      load.error = p.error(v, name, "must be a table ([" + name + "])");
      return load;
    }
    if (auto e = p.walk(name, *t)) {
      load.error = e;
      return load;
    }
  }
  load.error = p.check(dt_s);
  return load;
}

std::optional<ParameterError> apply_section_override(SimulationSections& s, std::string_view assignment, double dt_s) {
  const auto eq = assignment.find('=');
  if (eq == std::string_view::npos) return ParameterError{"--set", 0, std::string(assignment), "expected KEY=VALUE"};
  std::string key(assignment.substr(0, eq));
  while (!key.empty() && key.back() == ' ') key.pop_back();
  // The value as TOML (numbers, true/false, [x, y, z]) under a dotted key.
  toml::table t;
  try {
    const std::string text = key + " = " + std::string(assignment.substr(eq + 1));
    t = toml::parse(std::string_view(text), std::string_view("--set"));
  } catch (const toml::parse_error& e) {
    return ParameterError{"--set", 0, key, "not a valid value: " + std::string(e.description())};
  }
  Parser p{s, bindings(s), "--set"};
  const std::string top = key.substr(0, key.find('.'));
  if (!is_section_name(top) || !t[top].as_table())
    return ParameterError{"--set", 0, key, "not a model., sensors., actuators., wind., ground_effect. or rotor_speed. key"};
  if (auto e = p.walk(top, *t[top].as_table())) {
    e->line = 0;
    return e;
  }
  return p.check(dt_s);
}

std::vector<std::string> section_keys() {
  SimulationSections s;
  const Bindings b = bindings(s);
  std::vector<std::string> out;
  for (const auto& [k, v] : b) out.push_back(k + "  [" + v.unit + "]  default " + format_default(v));
  out.push_back("sensors.<channel>.failures  [[array of tables]]  kind, start_s, duration_s, bias_jump, extra_latency_s");
  out.push_back("wind.gusts  [[array of tables]]  start_s, length_m, amplitude_ned_m_s");
  return out;
}

namespace {

std::string toml_number(double v) {
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  std::ostringstream o;
  o.precision(17);
  o << v;
  std::string t = o.str();
  if (t.find_first_of(".eEn") == std::string::npos) t += ".0";
  return t;
}

std::string toml_vec3(const Vec3& v) {
  return "[" + toml_number(v[0]) + ", " + toml_number(v[1]) + ", " + toml_number(v[2]) + "]";
}

std::string value_text(const Binding& b) {
  switch (b.kind) {
    case Kind::kNumber: return toml_number(*static_cast<double*>(b.target));
    case Kind::kVec3: return toml_vec3(*static_cast<Vec3*>(b.target));
    default: return format_default(b);
  }
}

bool same_value(const Binding& a, const Binding& b) { return value_text(a) == value_text(b); }

}  // namespace

std::string to_sections_text(const SimulationSections& given) {
  SimulationSections s = given, defaults;
  const Bindings now = bindings(s), before = bindings(defaults);
  // Table name -> "leaf = value" lines, tables sorted so that a table precedes its sub-tables.
  std::map<std::string, std::vector<std::string>> tables;
  for (const auto& [key, binding] : now) {
    if (same_value(binding, before.at(key))) continue;
    const auto dot = key.rfind('.');
    tables[key.substr(0, dot)].push_back(key.substr(dot + 1) + " = " + value_text(binding));
  }
  std::ostringstream o;
  for (const auto& [table, lines] : tables) {
    o << "\n[" << table << "]\n";
    for (const auto& l : lines) o << l << "\n";
  }
  static const char* kinds[] = {"", "stuck", "dropout", "bias_jump", "latency_spike"};
  const std::pair<const char*, const sensors::TriadConfig*> channels[] = {
      {"gyro", &s.sensors.gyro}, {"accel", &s.sensors.accel}, {"ahrs", &s.sensors.ahrs},
      {"mag", &s.sensors.mag}, {"gps_position", &s.sensors.gps_position}, {"gps_velocity", &s.sensors.gps_velocity}};
  for (const auto& [name, triad] : channels)
    for (const auto& f : triad->failures) {
      if (f.kind == sensors::FailureKind::kNone) continue;
      o << "\n[[sensors." << name << ".failures]]\nkind = \"" << kinds[static_cast<int>(f.kind)] << "\"\n"
        << "start_s = " << toml_number(f.start_s) << "\nduration_s = " << toml_number(f.duration_s) << "\n";
      if (f.kind == sensors::FailureKind::kBiasJump) o << "bias_jump = " << toml_vec3(f.bias_jump) << "\n";
      if (f.kind == sensors::FailureKind::kLatencySpike) o << "extra_latency_s = " << toml_number(f.extra_latency_s) << "\n";
    }
  for (const auto& g : s.wind.gusts) {
    if (!(g.length_m > 0.0)) continue;
    o << "\n[[wind.gusts]]\nstart_s = " << toml_number(g.start_s) << "\nlength_m = " << toml_number(g.length_m)
      << "\namplitude_ned_m_s = "
      << toml_vec3(Vec3(g.amplitude_ned_m_s[0], g.amplitude_ned_m_s[1], g.amplitude_ned_m_s[2])) << "\n";
  }
  return o.str();
}

std::vector<SectionKey> section_key_list() {
  SimulationSections s;
  const Bindings b = bindings(s);
  std::vector<SectionKey> out;
  for (const auto& [key, d] : b) {
    SectionKey k{key, value_text(d), ""};
    switch (d.kind) {
      case Kind::kBool: k.other_value = *static_cast<bool*>(d.target) ? "false" : "true"; break;
      case Kind::kOrder: k.other_value = *static_cast<actuators::LagOrder*>(d.target) == actuators::LagOrder::kSecond ? "1" : "2"; break;
      case Kind::kFlapping: k.other_value = "\"first-order\""; break;
      case Kind::kEstimator:
        k.other_value = *static_cast<sensors::AhrsEstimator*>(d.target) == sensors::AhrsEstimator::kEkf ? "\"mahony\"" : "\"ekf\"";
        break;
      case Kind::kNumber: {
        const double v = *static_cast<double*>(d.target);
        // Inside the bounds, away from the default: a tenth of the way from the default to a bound.
        double other = std::isfinite(v) ? (v != 0.0 ? v * 0.8 : 0.1 * std::min(d.hi, 1.0)) : 1.0;
        if (other < d.lo || other > d.hi) other = std::isfinite(d.hi) ? 0.5 * (v + d.hi) : v + 1.0;
        k.other_value = toml_number(other);
        break;
      }
      case Kind::kVec3: {
        const Vec3 v = *static_cast<Vec3*>(d.target);
        const double lo = std::isfinite(d.lo) ? d.lo : -1.0, hi = std::isfinite(d.hi) ? d.hi : 1.0;
        Vec3 other = v + Vec3(0.1, -0.05, 0.07) * std::min(1.0, hi - lo);
        other = other.cwiseMax(lo).cwiseMin(hi);
        k.other_value = toml_vec3(other);
        break;
      }
    }
    out.push_back(k);
  }
  return out;
}

}  // namespace helisim
