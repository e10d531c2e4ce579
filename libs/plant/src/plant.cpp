#include "helisim/plant/plant.hpp"

#include <algorithm>
#include <cmath>

#include "helisim/flight_model/ground_effect.hpp"
#include "helisim/flight_model/kinematics.hpp"
#include "helisim/flight_model/constants.hpp"
#include "helisim/flight_model/check.hpp"

namespace helisim::plant {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
/// Ground farther than this many rotor radii below the hub is not searched for: no ground effect (0.2 % at 10 R).
constexpr double kGroundSearchRadii = 10.0;

/// The allocation-free form of check_controls(): finite and within +-1 rad.
bool controls_valid(const ControlVector& u) {
  for (int i = 0; i < kControlCount; ++i)
    if (!std::isfinite(u[i]) || std::abs(u[i]) > 1.0) return false;
  return true;
}

std::array<double, actuators::kChannels> as_array(const ControlVector& u) { return {u[0], u[1], u[2], u[3]}; }

/// Body from NED at the state's attitude (3-2-1).
Eigen::Matrix3d attitude(const StateVector& x) { return body_from_ned(Eigen::Vector3d(x[sx::phi], x[sx::theta], x[sx::psi])); }

/// The air's speed relative to the vehicle (the mean wind's), body axes.
double airspeed_m_s(const StateVector& x, const Eigen::Matrix3d& c_bn, const Environment& env) {
  return (x.segment<3>(sx::u) - c_bn * env.wind_ned_m_s).norm();
}

/// Height for the wind's shear and turbulence scales: the hub above ground, or the CG above the origin without one.
double wind_altitude_m(const PlantState& s) {
  return std::isfinite(s.ground.hub_height_agl_m) ? s.ground.hub_height_agl_m : -s.x[sx::down];
}

/// Steady wind (MIL-F-8785C shear profile) at a height, NED: the mean of the plant's air.
Eigen::Vector3d steady_wind_ned(const disturbances::SteadyWindConfig& c, double altitude_m) {
  const double toward = c.direction_from_rad + kPi;
  const double w = disturbances::shear_speed_m_s(c, altitude_m);
  return Eigen::Vector3d(w * std::cos(toward), w * std::sin(toward), c.vertical_m_s);
}

}  // namespace

PlantModel build_plant(const VehicleConfig& config, double dt_s, const terrain::Terrain* terrain, bool bare) {
  if (!(dt_s > 0.0) || !std::isfinite(dt_s)) throw InputError("plant: the step must be positive and finite");
  PlantModel m;
  m.config = config;
  m.dt_s = dt_s;
  m.bare = bare;
  m.terrain = terrain;
  if (bare) {
    m.config.sections.actuators = actuators::ActuatorSuiteConfig{};
    m.config.sections.wind = disturbances::WindConfig{};
    m.config.sections.ground_effect.enabled = false;
    m.config.sections.rotor_speed.enabled = false;
  }
  const SimulationSections& s = m.config.sections;
  if (auto e = actuators::validate(s.actuators, dt_s); !e.empty()) throw InputError("actuators." + e);
  if (auto e = disturbances::validate(s.wind); !e.empty()) throw InputError("wind." + e);
  if (auto e = sensors::validate(s.sensors, dt_s); !e.empty()) throw InputError("sensors." + e);
  if (auto e = powertrain::validate(s.rotor_speed); !e.empty()) throw InputError("rotor_speed." + e);
  m.airframe = build_model(m.config.airframe, s.model);
  m.config.sections.rotor_speed.nominal_rad_s = m.airframe.main_rotor.omega_rad_s;
  m.still_air = default_environment(m.airframe);
  bool gusts = false;
  for (const auto& g : s.wind.gusts) gusts = gusts || g.length_m > 0.0;
  m.wind_free = s.wind.steady.speed_20ft_m_s == 0.0 && s.wind.steady.vertical_m_s == 0.0 && !gusts &&
                !s.wind.turbulence.enabled;
  // The yaw damper's sense: sign(dr'/dcoll_TR) about the origin, as validate's synthetic truth defines it.
  StateVector plus, minus;
  ControlVector up = ControlVector::Zero(), um = ControlVector::Zero();
  up[cx::coll_tr] = 1e-4;
  um[cx::coll_tr] = -1e-4;
  derivatives(m.airframe, StateVector::Zero(), up, m.still_air, plus);
  derivatives(m.airframe, StateVector::Zero(), um, m.still_air, minus);
  m.yaw_rate_feedback_sign = plus[sx::r] - minus[sx::r] >= 0.0 ? 1.0 : -1.0;
  return m;
}

Eigen::Vector3d hub_position_ned(const Model& airframe, const StateVector& x) {
  const Eigen::Vector3d hub_body(-airframe.hub.aft_m, 0.0, -airframe.hub.above_m);
  return x.segment<3>(sx::north) + attitude(x).transpose() * hub_body;
}

namespace {

/// ground_effect() with the state's attitude already computed (one rotation per step).
GroundReading ground_reading(const PlantModel& m, const StateVector& x, const Eigen::Matrix3d& c_bn,
                             const Environment& env, double vi, double measured_cg_height_agl_m) {
  GroundReading g;
  if (m.bare) return g;  // no ground: the thesis's airframe out of ground effect
  const double radius = m.airframe.main_rotor.radius_m;
  const double search_m = kGroundSearchRadii * radius;
  const Eigen::Vector3d hub_body(-m.airframe.hub.aft_m, 0.0, -m.airframe.hub.above_m);
  const Eigen::Vector3d hub = x.segment<3>(sx::north) + c_bn.transpose() * hub_body;
  double z = kNaN;
  if (std::isfinite(measured_cg_height_agl_m)) {
    z = measured_cg_height_agl_m + (x[sx::down] - hub.z());  // the hub's height above the CG, attitude included
  } else if (m.terrain) {
    const terrain::HeightReading h = terrain::height_above_terrain(*m.terrain, hub, search_m);
    if (h.valid) z = h.height_m;
  } else {
    z = -hub.z();  // flat ground at down = 0
  }
  if (std::isfinite(z) && z <= search_m) g.hub_height_agl_m = z;
  const Eigen::Vector3d v_air = x.segment<3>(sx::u) - c_bn * env.wind_ned_m_s - env.gust_body_m_s;
  g.airspeed_m_s = std::hypot(v_air.x(), v_air.y());
  g.induced_velocity_m_s =
      vi > 0.0 ? vi
               : std::sqrt(m.airframe.mass_kg * m.airframe.gravity_m_s2 /
                           (2.0 * env.air_density_kg_m3 * m.airframe.main_rotor.disk_area_m2));
  g.ratio = ground_effect_thrust_ratio(g.hub_height_agl_m, radius, g.airspeed_m_s, g.induced_velocity_m_s,
                                       m.config.sections.ground_effect);
  return g;
}

}  // namespace

GroundReading ground_effect(const PlantModel& m, const StateVector& x, const Environment& env, double vi,
                            double measured_cg_height_agl_m) {
  return ground_reading(m, x, attitude(x), env, vi, measured_cg_height_agl_m);
}

void reset(const PlantModel& m, PlantState& s, const StateVector& x0, const ControlVector& u0, std::uint64_t seed,
           double t0_s) {
  s = PlantState();
  s.time_s = t0_s;
  s.x = x0;
  s.command = u0;
  const auto servo_in = actuators::linkage(m.config.sections.actuators, as_array(u0));
  s.rotor = ControlVector(servo_in[0], servo_in[1], servo_in[2], servo_in[3]);
  actuators::reset(m.config.sections.actuators, s.actuators, as_array(u0));
  s.env = m.still_air;
  s.ground = ground_effect(m, x0, s.env, 0.0);
  s.env.ground_effect_thrust_ratio = s.ground.ratio;
  s.env.wind_ned_m_s = steady_wind_ned(m.config.sections.wind.steady, wind_altitude_m(s));
  StateVector xdot;
  ModelOutputs out;
  derivatives(m.airframe, x0, s.rotor, s.env, xdot, &out);
  s.inflow_m_s = out.inflow_mr_m_s;
  if (m.config.sections.rotor_speed.enabled) {
    powertrain::reset(m.config.sections.rotor_speed, s.rotor_speed, out.shaft_load_torque_n_m);
    s.env.engine_torque_n_m = s.rotor_speed.engine_torque_n_m;
  }
  disturbances::reset(m.config.sections.wind, s.wind, seed, wind_altitude_m(s), airspeed_m_s(x0, attitude(x0), s.env));
  sensors::reset_response(m.config.sections.sensors.gyro, s.gyro, x0.segment<3>(sx::p));
  s.gyro_rad_s = s.gyro.lowpass;
}

void prepare(const PlantModel& m, PlantState& s, double measured_cg_height_agl_m) {
  if (s.prepared) return;
  s.prepared = true;
  if (m.bare) return;  // still air, no ground: the environment of reset() throughout
  const Eigen::Matrix3d c_bn = attitude(s.x);
  // The ground effect from the state at t_k and the inflow of the last step's start, in the last step's air.
  double height = measured_cg_height_agl_m;
  if (!std::isnan(height) && !std::isfinite(height)) {
    ++s.faults.invalid_heights;
    height = kNaN;
  }
  s.ground = ground_reading(m, s.x, c_bn, s.env, s.inflow_m_s, height);
  if (!(std::isfinite(s.ground.ratio) && s.ground.ratio >= 1.0)) {
    ++s.faults.invalid_ground_effect;
    s.ground.ratio = 1.0;
  }
  s.env.ground_effect_thrust_ratio = s.ground.ratio;
  if (const auto& rs = m.config.sections.rotor_speed; rs.enabled) {
    powertrain::apply_events(rs, s.rotor_speed, s.time_s);
    s.env.rotor_speed_ratio = s.rotor_speed.omega_rad_s / rs.nominal_rad_s;
    s.env.engine_torque_n_m = s.rotor_speed.engine_torque_n_m;
  }
  if (m.wind_free) return;  // still air: nothing to step
  // The air over [t_k, t_k+1): steady wind, gusts and turbulence at the hub's height.
  disturbances::WindInputs in;
  in.time_s = s.time_s;
  in.altitude_m = wind_altitude_m(s);
  in.euler_rad = Eigen::Vector3d(s.x[sx::phi], s.x[sx::theta], s.x[sx::psi]);
  in.airspeed_m_s = airspeed_m_s(s.x, c_bn, s.env);
  s.air = disturbances::step(m.config.sections.wind, s.wind, in, m.dt_s);
  s.env.wind_ned_m_s = s.air.wind_ned_m_s;
  s.env.gust_body_m_s = s.air.gust_body_m_s;
  if (!m.config.sections.wind.turbulence.enabled) return;
  // The rate gusts are the frozen field's gradients along the path through the air (wind.hpp): p = dw/dy, the air's
  // roll rate, and q = dw/dx, r = -dv/dx. A rigid rotation Omega of the air has dw/dx = -Omega_y and
  // dv/dx = Omega_z, so the air's angular velocity about the path axes (x along the path, z down) is (p, -q, -r).
  // The path: the horizontal velocity relative to the mean air; below the turbulence's floor speed, the heading.
  const Eigen::Vector3d v_rel = c_bn.transpose() * s.x.segment<3>(sx::u) - s.env.wind_ned_m_s;
  const double chi = std::hypot(v_rel.x(), v_rel.y()) > m.config.sections.wind.turbulence.min_airspeed_m_s
                         ? std::atan2(v_rel.y(), v_rel.x())
                         : s.x[sx::psi];
  const double cc = std::cos(chi), sc = std::sin(chi), qa = -s.air.gust_q_rad_s, ra = -s.air.gust_r_rad_s;
  const Eigen::Vector3d air_rates_ned(cc * s.air.gust_p_rad_s - sc * qa, sc * s.air.gust_p_rad_s + cc * qa, ra);
  s.env.gust_rates_body_rad_s = c_bn * air_rates_ned;
}

void advance(const PlantModel& m, PlantState& s, const ControlVector& command) {
  HELISIM_CHECK(m.dt_s > 0.0 && m.rk4_substeps >= 1, "plant::advance: a plant from build_plant()");
  prepare(m, s);
  if (controls_valid(command)) {
    s.command = command;
  } else {
    ++s.faults.rejected_commands;
  }
  const auto u = actuators::step(m.config.sections.actuators, s.actuators, as_array(s.command),
                                 m.yaw_rate_feedback_sign * s.x[sx::r], m.dt_s);
  const ControlVector rotor(u[0], u[1], u[2], u[3]);
  const StateVector before = s.x;
  ModelOutputs first;
  step_rk4(m.airframe, rotor, s.env, m.dt_s, m.rk4_substeps, s.x, &first);
  if (s.x.allFinite()) {
    s.inflow_m_s = first.inflow_mr_m_s;
    if (m.config.sections.rotor_speed.enabled)
      powertrain::step(m.config.sections.rotor_speed, s.rotor_speed, first.shaft_load_torque_n_m, m.dt_s);
  } else {
    ++s.faults.nonfinite_states;
    s.x = before;
    s.diverged = true;
  }
  s.rotor = rotor;
  ++s.step;
  s.time_s += m.dt_s;
  s.prepared = false;
  s.gyro_rad_s = sensors::response(m.config.sections.sensors.gyro, s.gyro, s.x.segment<3>(sx::p), m.dt_s);
}

void step(const PlantModel& m, PlantState& s, const ControlVector& command, double measured_cg_height_agl_m) {
  prepare(m, s, measured_cg_height_agl_m);
  advance(m, s, command);
}

void truth(const PlantModel& m, const PlantState& s, PlantTruth& out) {
  out.time_s = s.time_s;
  out.step = s.step;
  out.x = s.x;
  out.controls_applied = s.rotor;
  out.env = s.env;
  out.ground = s.ground;
  StateVector xdot;
  derivatives(m.airframe, s.x, s.rotor, s.env, xdot, &out.outputs);
  out.specific_force_body_m_s2 = out.outputs.force_body_n / m.airframe.mass_kg;
  out.velocity_ned_m_s = attitude(s.x).transpose() * s.x.segment<3>(sx::u);
}

sensors::VehicleTruthInput sensor_input(const PlantTruth& t) {
  sensors::VehicleTruthInput in;
  in.position_ned_m = t.x.segment<3>(sx::north);
  in.velocity_ned_m_s = t.velocity_ned_m_s;
  in.euler_rad = t.x.segment<3>(sx::phi);
  in.rates_body_rad_s = t.x.segment<3>(sx::p);
  in.specific_force_body_m_s2 = t.specific_force_body_m_s2;
  return in;
}

sensors::SensorReadings measure(const PlantModel& m, SensorOutputState& s, const sensors::VehicleTruthInput& truth_in,
                                double time_s, std::uint64_t seed) {
  sensors::VehicleTruthInput x = truth_in;
  // The frame step from the times (frames may be skipped in real time); the angular acceleration for the lever arms
  // by a backward difference of the rates.
  const double dt = s.started && time_s > s.previous_time_s ? time_s - s.previous_time_s : m.dt_s;
  x.angular_accel_body_rad_s2 =
      s.started ? ((x.rates_body_rad_s - s.previous_rates) / dt).eval() : sensors::Vec3::Zero().eval();
  if (!x.rates_body_rad_s.allFinite()) ++s.nonfinite_truth;
  if (!s.started) {
    sensors::reset(m.config.sections.sensors, s.suite, seed, x, time_s, dt);
    s.started = true;
  }
  const sensors::SensorReadings readings = sensors::update(m.config.sections.sensors, s.suite, x, time_s, dt);
  s.previous_time_s = time_s;
  if (x.rates_body_rad_s.allFinite()) s.previous_rates = x.rates_body_rad_s;
  return readings;
}

PlantTrim trim(const PlantModel& m, const TrimTarget& target) {
  PlantTrim out;
  Environment env = m.still_air;
  StateVector x = StateVector::Zero();
  x[sx::down] = -target.altitude_m;
  x[sx::psi] = target.heading_rad;
  x[sx::u] = target.forward_m_s;  // the first estimate of the air speed; the trim replaces it
  x[sx::v] = target.sideward_m_s;
  double vi = 0.0;
  for (out.passes = 1; out.passes <= 10; ++out.passes) {
    out.ground = ground_effect(m, x, env, vi);
    const double altitude = std::isfinite(out.ground.hub_height_agl_m) ? out.ground.hub_height_agl_m : target.altitude_m;
    const Eigen::Vector3d wind = steady_wind_ned(m.config.sections.wind.steady, altitude);
    const double change = std::max(std::abs(out.ground.ratio - env.ground_effect_thrust_ratio),
                                   (wind - env.wind_ned_m_s).cwiseAbs().maxCoeff());
    env.ground_effect_thrust_ratio = out.ground.ratio;
    env.wind_ned_m_s = wind;
    out.trim = helisim::trim(m.airframe, env, target);
    if (!out.trim.converged) break;
    x = out.trim.state;
    vi = out.trim.outputs.inflow_mr_m_s;
    if (change < 1e-9 && out.passes > 1) break;
  }
  out.passes = std::min(out.passes, 10);
  out.env = env;
  if (out.trim.converged) out.ground = ground_effect(m, out.trim.state, env, out.trim.outputs.inflow_mr_m_s);
  if (out.trim.converged) {
    // The airframe's trim is at the rotor; the command that holds it goes back through the linkage.
    out.rotor_controls = out.trim.controls;
    const auto command = actuators::linkage_inverse(m.config.sections.actuators, as_array(out.trim.controls));
    out.trim.controls = ControlVector(command[0], command[1], command[2], command[3]);
  }
  if (out.trim.converged && m.config.sections.actuators.enabled) {
    for (int i = 0; i < kControlCount; ++i) {
      const auto& servo = m.config.sections.actuators.servo[i];
      const double u = out.rotor_controls[i];
      if (u < servo.min_rad || u > servo.max_rad) {
        out.trim.converged = false;
        out.trim.message = std::string("trim control ") + control_names()[i] + " = " + std::to_string(u) +
                           " rad is beyond its servo's limits [" + std::to_string(servo.min_rad) + ", " +
                           std::to_string(servo.max_rad) + "] rad";
      }
    }
  }
  return out;
}

}  // namespace helisim::plant
