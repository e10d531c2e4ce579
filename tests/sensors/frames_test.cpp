// Frame transformations: Eq. 7.1 (L_bv) against Eigen's rotation composition, Eq. 7.2, lever arms at analytic points.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "helisim/sensors/frames.hpp"

namespace helisim::sensors {
namespace {

TEST(Frames, Eq71IsTheThreeTwoOneRotation) {
  const Eigen::Vector3d e(0.3, -0.2, 2.5);
  // Independent: NED-from-body = Rz(psi) Ry(theta) Rx(phi) (active rotations composed by Eigen).
  const Eigen::Matrix3d ned_from_body = (Eigen::AngleAxisd(e[2], Eigen::Vector3d::UnitZ()) *
                                         Eigen::AngleAxisd(e[1], Eigen::Vector3d::UnitY()) *
                                         Eigen::AngleAxisd(e[0], Eigen::Vector3d::UnitX()))
                                            .toRotationMatrix();
  EXPECT_LT((body_from_ned(e) - ned_from_body.transpose()).norm(), 1e-15 * 10);  // rounding
}

TEST(Frames, Eq72BodyVelocityFromGps) {
  // Flying north at 5 m/s with a heading of 90 deg (east): the body sees the velocity on its left (-y).
  const Eigen::Vector3d v = body_velocity_from_ned(Eigen::Vector3d(0, 0, M_PI / 2), Eigen::Vector3d(5, 0, 0),
                                                   Eigen::Vector3d(0.1, 0, 0));
  EXPECT_NEAR(v[0], 0.1, 1e-12);  // + b_v
  EXPECT_NEAR(v[1], -5.0, 1e-12);
  EXPECT_NEAR(v[2], 0.0, 1e-12);
}

TEST(Frames, LeverArmCentripetalAndTangential) {
  const Eigen::Vector3d f(0, 0, -9.81), r(0.5, 0, 0);
  // Yaw rate 2 rad/s: a sensor 0.5 m ahead sees -r^2 x = -2 m/s^2 along x.
  const auto a = lever_arm_specific_force(f, Eigen::Vector3d(0, 0, 2), Eigen::Vector3d::Zero(), r);
  EXPECT_NEAR(a[0], -2.0, 1e-12);
  EXPECT_NEAR(a[2], -9.81, 1e-12);
  // Yaw acceleration 3 rad/s^2: tangential rdot x = 1.5 m/s^2 along +y.
  const auto b = lever_arm_specific_force(f, Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 3), r);
  EXPECT_NEAR(b[1], 1.5, 1e-12);
}

TEST(Frames, LeverArmPositionAndVelocity) {
  // Antenna 1 m above the CG (z = -1 body), rolled 90 deg right while heading north: the top points east.
  const Eigen::Vector3d e(M_PI / 2, 0, 0), r(0, 0, -1);
  const auto p = lever_arm_position_ned(Eigen::Vector3d(10, 20, -30), e, r);
  EXPECT_NEAR(p[0], 10.0, 1e-12);
  EXPECT_NEAR(p[1], 21.0, 1e-12);
  EXPECT_NEAR(p[2], -30.0, 1e-12);
  // Level, pitching nose up at 1 rad/s, antenna 1 m above: its top swings aft (south) at 1 m/s.
  const auto v = lever_arm_velocity_ned(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 1, 0), r);
  EXPECT_NEAR(v[0], -1.0, 1e-12);
}

}  // namespace
}  // namespace helisim::sensors
