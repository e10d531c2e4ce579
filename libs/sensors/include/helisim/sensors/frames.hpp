#pragma once
/// @file frames.hpp
/// Frame transformations of the sensor models.
///
/// Thesis Eq. 7.1: the transformation L_bv between the vehicle-carried north-east-down frame v and the body frame b
/// for 3-2-1 Euler angles (phi, theta, psi); Eq. 7.2: body velocities from the GPS's NED velocity,
///     [u v w]^T = L_bv [xdot_N ydot_E zdot_D]^T + b_v        (b_v: bias measured on the ground, where u = v = w = 0)
/// The thesis's sensors are taken at the CG; a sensor at r (body axes, from the CG) on a rigid body sees
///     specific force  f_s = f_cg + omega_dot x r + omega x (omega x r)       (rigid-body kinematics)
///     velocity        v_s = v_cg + L_vb (omega x r),   position  p_s = p_cg + L_vb r     (L_vb = L_bv^T)
/// while the angular rate and attitude are the same everywhere on the body.

#include <Eigen/Core>

#include "helisim/flight_model/kinematics.hpp"  // L_bv of Eq. 7.1: helisim::body_from_ned

namespace helisim::sensors {

/// Eq. 7.2: body-axes velocity from the NED velocity, minus nothing, plus the bias b_v.
Eigen::Vector3d body_velocity_from_ned(const Eigen::Vector3d& euler_rad, const Eigen::Vector3d& velocity_ned_m_s,
                                       const Eigen::Vector3d& bias_m_s = Eigen::Vector3d::Zero());

/// Specific force at a point r from the CG.
Eigen::Vector3d lever_arm_specific_force(const Eigen::Vector3d& specific_force_cg_m_s2,
                                         const Eigen::Vector3d& rates_rad_s,
                                         const Eigen::Vector3d& angular_accel_rad_s2, const Eigen::Vector3d& r_m);

/// NED position and velocity of a point r from the CG.
Eigen::Vector3d lever_arm_position_ned(const Eigen::Vector3d& position_ned_m, const Eigen::Vector3d& euler_rad,
                                       const Eigen::Vector3d& r_m);
Eigen::Vector3d lever_arm_velocity_ned(const Eigen::Vector3d& velocity_ned_m_s, const Eigen::Vector3d& euler_rad,
                                       const Eigen::Vector3d& rates_rad_s, const Eigen::Vector3d& r_m);

}  // namespace helisim::sensors
