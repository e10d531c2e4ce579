// Waypoint sequencing (libs/nn_control/waypoints.hpp): the hold logic on scripted positions, and the NN controller's
// position mode flying a square through it on the plant (libs/plant) with sensor noise and turbulence.
#include <gtest/gtest.h>

#include "hover_fixture.hpp"

#include <cmath>
#include <limits>

#include "helisim/nn_control/waypoints.hpp"

namespace helisim {
namespace {

using test::Hover;
using test::hover;

TEST(Waypoints, SequencingNeedsAnUninterruptedHoldInsideTheRadius) {
  WaypointConfig c;
  c.count = 2;
  c.waypoints[0].position_ned_m = Eigen::Vector3d(10, 0, -10);
  c.waypoints[1].position_ned_m = Eigen::Vector3d(10, 10, -10);
  c.waypoints[1].heading_rad = 1.0;
  c.acceptance_radius_m = 0.5, c.hold_s = 1.0, c.heading_tolerance_rad = 0.1;
  ASSERT_EQ(check_waypoint_config(c), "");
  WaypointState s = initial_waypoint_state(c);
  const double dt = 0.01;
  double t = 0.0;
  auto fly = [&](const Eigen::Vector3d& x, double psi, double seconds) {
    NnSetpoint sp;
    for (int k = 0; k < std::lround(seconds / dt); ++k, t += dt) sp = waypoint_step(c, s, x, psi, t);
    return sp;
  };
  EXPECT_EQ(fly(Eigen::Vector3d(0, 0, -10), 0.0, 1.0).position_ned_m, c.waypoints[0].position_ned_m);
  // Inside for 0.6 s, out, inside again: the hold restarts, so the waypoint is reached 1 s after the second entry.
  fly(Eigen::Vector3d(10.3, 0, -10), 0.0, 0.6);
  fly(Eigen::Vector3d(11, 0, -10), 0.0, 0.5);
  EXPECT_EQ(s.active, 0);
  const double entry = t;
  const NnSetpoint next = fly(Eigen::Vector3d(10, 0.2, -10), 0.0, 1.5);
  EXPECT_EQ(s.active, 1);
  EXPECT_NEAR(s.reached_at_s[0], entry + c.hold_s, 1.5 * dt);  // the hold, to a sample either way
  EXPECT_NEAR(s.max_hold_error_m[0], 0.2, 1e-12);
  EXPECT_EQ(next.mode, NnMode::kPosition);
  EXPECT_EQ(next.position_ned_m, c.waypoints[1].position_ned_m);
  // In position but with the heading 0.3 rad off: not reached; at the heading: reached, then held.
  fly(c.waypoints[1].position_ned_m, 0.7, 2.0);
  EXPECT_EQ(s.active, 1);
  fly(c.waypoints[1].position_ned_m, 1.0, 1.2);
  EXPECT_TRUE(waypoints_done(c, s));
  EXPECT_EQ(fly(Eigen::Vector3d(0, 0, 0), 0.0, 0.1).position_ned_m, c.waypoints[1].position_ned_m);
  // Bad input.
  const long rejected = s.rejected;
  waypoint_step(c, s, Eigen::Vector3d(std::numeric_limits<double>::quiet_NaN(), 0, 0), 0.0, t);
  EXPECT_EQ(s.rejected, rejected + 1);
  WaypointConfig bad = c;
  bad.count = 0;
  EXPECT_NE(check_waypoint_config(bad), "");
  bad = c;
  bad.acceptance_radius_m = 0.0;
  EXPECT_NE(check_waypoint_config(bad), "");
}

TEST(Waypoints, TheNonlinearModelFliesASquareWithinTheRadius) {
  // Four waypoints 6 m apart at 10 m, each with a new heading, flown on the plant with the true inversion model, the
  // Figure 8.3 experiment's sensor noise (no bias) and turbulence (seeded), ideal actuators. Each must be reached
  // (0.5 m, 0.1 rad, held 2 s).
  const Hover& h = hover();
  WaypointConfig c;
  const Eigen::Vector3d start = h.trim_result.state.segment<3>(sx::north);
  const double legs[4][4] = {{6, 0, 0, 0.0}, {6, 6, -1, M_PI / 2}, {0, 6, -1, M_PI}, {0, 0, 0, -M_PI / 2}};
  c.count = 4;
  for (int i = 0; i < 4; ++i) {
    c.waypoints[i].position_ned_m = start + Eigen::Vector3d(legs[i][0], legs[i][1], legs[i][2]);
    c.waypoints[i].heading_rad = legs[i][3];
  }
  NnExperimentOptions o;
  o.gyro_bias_rad_s.setZero(), o.attitude_bias_rad.setZero();
  o.actuator_time_constant_s = 0.0, o.actuator_delay_s = 0.0;
  TrimTarget target;
  target.altitude_m = 10.0;
  NnPlantLoop loop(nn_experiment_vehicle(h.vehicle, o, target.altitude_m), target, o.dt_s, 11);
  WaypointState w = initial_waypoint_state(c);
  NnControllerState s = initial_nn_controller_state(h.config);
  const double dt = o.dt_s;
  double t = 0.0;
  for (; t < 120.0 && !waypoints_done(c, w); t += dt) {
    const NnMeasurement m = loop.measure();
    const NnSetpoint sp = waypoint_step(c, w, m.position_ned_m, m.euler_rad[2], t);
    loop.step(nn_control_update(h.config, s, m, sp, dt));
    ASSERT_FALSE(loop.state.diverged) << "at " << t << " s";
  }
  for (int i = 0; i < c.count; ++i)
    std::printf("waypoint %d: first inside %.2f s, reached %.2f s, max error in hold %.3f m\n", i, w.first_inside_s[i],
                w.reached_at_s[i], w.max_hold_error_m[i]);
  ASSERT_TRUE(waypoints_done(c, w)) << "at waypoint " << w.active;
  // Speed limit 3 m/s, 6-8.5 m legs: each leg is at least 2-3 s; a 120 s budget is ten times the leg times plus holds.
  for (int i = 0; i < c.count; ++i) EXPECT_LE(w.max_hold_error_m[i], c.acceptance_radius_m);
}

}  // namespace
}  // namespace helisim
