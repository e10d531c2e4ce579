#pragma once
/// @file waypoints.hpp
/// Waypoint sequencing for autonomous hover and low-speed flight (issue 6, beyond the thesis): an outer loop over
/// the position mode of nn_controller.hpp. Each waypoint is a NED position and a heading; it counts as reached once
/// the vehicle has stayed within the acceptance radius (3-D distance) and the heading tolerance for the hold time
/// without a break, and then the next one becomes the setpoint. After the last one the last setpoint is held.
///
///     reached(i) at the first t with  |x(tau) - x_i| <= R  and  |psi(tau) - psi_i| <= dpsi  for all tau in [t - T_hold, t]
///
/// Fixed capacity (kMaxWaypoints), no heap allocation, no I/O: waypoint_step(config, state, ...) per sample.
#include <Eigen/Core>
#include <array>
#include <string>

#include "helisim/nn_control/nn_controller.hpp"

namespace helisim {

inline constexpr int kMaxWaypoints = 32;

struct Waypoint {
  Eigen::Vector3d position_ned_m = Eigen::Vector3d::Zero();
  double heading_rad = 0.0;
};

struct WaypointConfig {
  std::array<Waypoint, kMaxWaypoints> waypoints{};
  int count = 0;
  double acceptance_radius_m = 0.5;      ///< R [m]
  double heading_tolerance_rad = 0.1;    ///< dpsi [rad]
  double hold_s = 2.0;                   ///< T_hold [s]
};

struct WaypointState {
  int active = 0;                ///< index of the waypoint being flown to; count once all are reached
  double inside_since_s = -1.0;  ///< start of the current uninterrupted stay inside; -1: outside
  double leg_start_s = 0.0;      ///< when the active waypoint became the setpoint
  std::array<double, kMaxWaypoints> reached_at_s{};    ///< time each was reached (end of its hold); -1: not yet
  std::array<double, kMaxWaypoints> first_inside_s{};  ///< first entry into the radius; -1: never
  std::array<double, kMaxWaypoints> max_hold_error_m{};  ///< largest distance during the completed hold [m]
  double hold_error_m = 0.0;     ///< largest distance of the current stay [m]
  long rejected = 0;             ///< non-finite position, heading or time: setpoint unchanged
};

/// Empty if usable, else why not (count outside [1, kMaxWaypoints], non-finite entries, non-positive radius...).
std::string check_waypoint_config(const WaypointConfig& config);

WaypointState initial_waypoint_state(const WaypointConfig& config);

/// Advances the sequence with the measured position and heading at time t_s and returns the position-mode setpoint of
/// the active waypoint (the last one once all are reached).
NnSetpoint waypoint_step(const WaypointConfig& config, WaypointState& state, const Eigen::Vector3d& position_ned_m,
                         double heading_rad, double t_s);

/// True once every waypoint has been reached.
inline bool waypoints_done(const WaypointConfig& c, const WaypointState& s) { return s.active >= c.count; }

}  // namespace helisim
