#include "helisim/nn_control/waypoints.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include "helisim/flight_model/constants.hpp"

namespace helisim {

std::string check_waypoint_config(const WaypointConfig& c) {
  std::ostringstream why;
  if (c.count < 1 || c.count > kMaxWaypoints) why << "between 1 and " << kMaxWaypoints << " waypoints needed; ";
  for (int i = 0; i < std::clamp(c.count, 0, kMaxWaypoints); ++i)
    if (!c.waypoints[i].position_ned_m.allFinite() || !std::isfinite(c.waypoints[i].heading_rad))
      why << "waypoint " << i << " not finite; ";
  if (!(c.acceptance_radius_m > 0.0)) why << "acceptance radius must be > 0; ";
  if (!(c.heading_tolerance_rad > 0.0)) why << "heading tolerance must be > 0; ";
  if (!(c.hold_s >= 0.0)) why << "hold time must be >= 0; ";
  return why.str();
}

WaypointState initial_waypoint_state(const WaypointConfig&) {
  WaypointState s;
  s.reached_at_s.fill(-1.0);
  s.first_inside_s.fill(-1.0);
  s.max_hold_error_m.fill(0.0);
  return s;
}

NnSetpoint waypoint_step(const WaypointConfig& c, WaypointState& s, const Eigen::Vector3d& position_ned_m,
                         double heading_rad, double t_s) {
  NnSetpoint sp;
  sp.mode = NnMode::kPosition;
  const Waypoint& target = c.waypoints[std::min(s.active, c.count - 1)];
  sp.position_ned_m = target.position_ned_m;
  sp.heading_rad = target.heading_rad;
  if (!position_ned_m.allFinite() || !std::isfinite(heading_rad) || !std::isfinite(t_s)) {
    ++s.rejected;
    return sp;
  }
  if (waypoints_done(c, s)) return sp;

  const double distance = (position_ned_m - target.position_ned_m).norm();
  const double heading_error = std::abs(std::remainder(heading_rad - target.heading_rad, kTwoPi));
  if (distance <= c.acceptance_radius_m && heading_error <= c.heading_tolerance_rad) {
    if (s.inside_since_s < 0.0) s.inside_since_s = t_s, s.hold_error_m = 0.0;
    if (s.first_inside_s[s.active] < 0.0) s.first_inside_s[s.active] = t_s;
    s.hold_error_m = std::max(s.hold_error_m, distance);
    if (t_s - s.inside_since_s >= c.hold_s) {
      // Held long enough: this one is reached, the next becomes the setpoint.
      s.reached_at_s[s.active] = t_s;
      s.max_hold_error_m[s.active] = s.hold_error_m;
      ++s.active;
      s.inside_since_s = -1.0;
      s.leg_start_s = t_s;
      const Waypoint& next = c.waypoints[std::min(s.active, c.count - 1)];
      sp.position_ned_m = next.position_ned_m;
      sp.heading_rad = next.heading_rad;
    }
  } else {
    s.inside_since_s = -1.0;  // the hold must be uninterrupted
  }
  return sp;
}

}  // namespace helisim
