#pragma once
/// @file plant_messages.hpp
/// The plant's outputs (libs/plant) as the topics' samples (idl/): the truth, the environment and the sensor sample
/// of a frame. One conversion for the services that publish them and for `helisim simulate --out`, which writes the
/// same dataset tables in-process, so that the two record the same truth.

#include <Eigen/Geometry>

#include "environment.h"
#include "helisim/cores/frame_stamp.hpp"
#include "helisim/flight_model/kinematics.hpp"
#include "helisim/plant/plant.hpp"
#include "sensors.h"
#include "vehicle_state.h"

namespace helisim::runtime {

/// truth(k) from the plant's truth at t_k: the controls it carries flew over [t_k-1, t_k) (`command_frame`'s command).
inline helisim_msg_VehicleTruth truth_message(const plant::PlantTruth& p, unsigned long long frame, double dt_s,
                                              unsigned long long command_frame, unsigned long long run_id) {
  namespace sx = helisim::sx;
  helisim_msg_VehicleTruth t{};
  t.stamp = stamp(frame, dt_s, helisim_msg_FRAME_NED);
  const Eigen::Vector3d euler = p.x.segment<3>(sx::phi), v_body = p.x.segment<3>(sx::u);
  const Eigen::Quaterniond q(helisim::body_from_ned(euler));
  for (int i = 0; i < 3; ++i) {
    t.position_ned_m[i] = p.x[sx::north + i];
    t.velocity_ned_m_s[i] = p.velocity_ned_m_s[i];
    t.velocity_body_m_s[i] = v_body[i];
    t.euler_rad[i] = euler[i];
    t.rates_body_rad_s[i] = p.x[sx::p + i];
    t.accel_body_m_s2[i] = p.specific_force_body_m_s2[i];  // aerodynamic and rotor forces
  }
  t.quaternion_wxyz[0] = q.w();
  t.quaternion_wxyz[1] = q.x();
  t.quaternion_wxyz[2] = q.y();
  t.quaternion_wxyz[3] = q.z();
  t.rotor_tilt_rad[0] = p.outputs.a1s_rad;
  t.rotor_tilt_rad[1] = p.outputs.b1s_rad;
  t.rotor_tilt_rad[2] = p.x[sx::beta_c_cr];
  t.rotor_tilt_rad[3] = p.x[sx::beta_s_cr];
  t.thrust_mr_n = p.outputs.thrust_mr_n;
  t.inflow_mr_m_s = p.outputs.inflow_mr_m_s;
  for (int i = 0; i < 4; ++i) t.controls_applied_rad[i] = p.controls_applied[i];
  t.command_frame = command_frame;
  t.ground_effect_thrust_ratio = p.ground.ratio;
  t.hub_height_agl_m = p.ground.hub_height_agl_m;
  t.run_id = run_id;
  return t;
}

/// environment(k): the air over [t_k, t_k+1) (after plant::prepare).
inline helisim_msg_EnvironmentSample environment_message(const Environment& env, unsigned long long frame,
                                                         double dt_s, unsigned long long run_id) {
  helisim_msg_EnvironmentSample e{};
  e.stamp = stamp(frame, dt_s, helisim_msg_FRAME_NED);
  for (int i = 0; i < 3; ++i) e.wind_ned_m_s[i] = env.wind_ned_m_s[i], e.gust_body_m_s[i] = env.gust_body_m_s[i];
  e.air_density_kg_m3 = env.air_density_kg_m3;
  e.run_id = run_id;
  return e;
}

/// The sensors' input from a truth sample (what plant::measure takes).
inline sensors::VehicleTruthInput sensor_input(const helisim_msg_VehicleTruth& s) {
  auto vec = [](const double* v) { return sensors::Vec3(v[0], v[1], v[2]); };
  sensors::VehicleTruthInput x;
  x.position_ned_m = vec(s.position_ned_m);
  x.velocity_ned_m_s = vec(s.velocity_ned_m_s);
  x.euler_rad = vec(s.euler_rad);
  x.rates_body_rad_s = vec(s.rates_body_rad_s);
  x.specific_force_body_m_s2 = vec(s.accel_body_m_s2);
  return x;
}

/// sensors(k) from the readings of the output equation at t_k; `gps_valid`: a new, valid position arrived now.
inline helisim_msg_SensorSample sensor_message(const sensors::SensorReadings& m, const helisim_msg_Stamp& truth_stamp,
                                               unsigned long long run_id) {
  helisim_msg_SensorSample r{};
  r.stamp = truth_stamp;
  r.stamp.frame_id = helisim_msg_FRAME_BODY;
  for (int i = 0; i < 3; ++i) {
    r.gyro_rad_s[i] = m.gyro.value[i];
    r.accel_m_s2[i] = m.accel.value[i];
    r.euler_rad[i] = m.ahrs.value[i];
    r.mag_body[i] = m.mag.value[i];
    r.gps_position_ned_m[i] = m.gps_position.value[i];
    r.gps_velocity_ned_m_s[i] = m.gps_velocity.value[i];
  }
  r.gps_valid = m.gps_position.fresh && m.gps_position.valid;
  r.run_id = run_id;
  return r;
}

}  // namespace helisim::runtime
