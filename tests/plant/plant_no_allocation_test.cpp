// The plant's step allocates nothing (house rule: no heap allocation in a 100 Hz step), with every part switched on
// that `helisim validate` fits and replays records against: servo delay and first-order lag on all four channels,
// the yaw damper, steady wind, ground effect from a measured height, the gyros' bias and low-pass, and the rotor speed
// with its governor switched off mid-run. It runs at 100 Hz
// in the dynamics service, in `helisim simulate`, in the synthetic records and twice per grid step in every replay.
// Every operator new of this binary is counted.
#include <gtest/gtest.h>

#include <cmath>

#include "helisim/plant/plant.hpp"

#include "allocation_counter.hpp"

namespace helisim::plant {
namespace {

TEST(PlantNoAllocation, CountingWorks) {
  const long before = test::allocations();
  int* volatile p = new int(3);
  delete p;
  EXPECT_EQ(test::allocations() - before, 1);  // the counter sees allocations, so zero below means zero
}

void every_part_allocates_nothing(sensors::AhrsEstimator estimator) {
  VehicleConfig c = *preset_vehicle("r50");
  auto& a = c.sections.actuators;
  a.enabled = true;
  for (auto& s : a.servo) {
    s.order = actuators::LagOrder::kFirst;
    s.time_constant_s = 0.05;
    s.delay_s = 0.1;
  }
  a.yaw_damper.enabled = true;
  a.yaw_damper.gain_rad_per_rad_s = 0.1;
  c.sections.wind.steady.speed_20ft_m_s = 3.0;
  c.sections.wind.steady.shear = false;
  c.sections.ground_effect.image_gain = 1.5;
  c.sections.sensors.gyro.lowpass_cutoff_hz = 5.0;
  c.sections.sensors.gyro.bias = sensors::Vec3(0.01, -0.02, 0.015);
  c.sections.sensors.ahrs_filter.estimator = estimator;  // the AHRS estimator, GPS-velocity aided
  c.sections.sensors.ahrs_filter.gps_aiding = true;
  c.sections.rotor_speed.enabled = true;
  c.sections.rotor_speed.governor_off_s = 3.0;
  const PlantModel m = build_plant(c, 0.01);
  TrimTarget target;
  target.altitude_m = 1.0;  // in ground effect
  const PlantTrim t = trim(m, target);
  ASSERT_TRUE(t.trim.converged) << t.trim.message;
  PlantState s;
  reset(m, s, t.trim.state, t.trim.controls, 1);
  const long before = test::allocations();
  ControlVector cmd = t.trim.controls;
  for (int k = 0; k < 500; ++k) {
    cmd[cx::a1] = t.trim.controls[cx::a1] + (k > 100 && k < 150 ? 0.01 : 0.0);
    step(m, s, cmd, 1.0 + 0.001 * k);  // a record's CG height above ground
  }
  EXPECT_EQ(test::allocations() - before, 0);
  // The delayed doublet reached the vehicle and the gyros: the roll rate moved (and stayed finite).
  EXPECT_TRUE(s.x.allFinite());
  EXPECT_FALSE(s.diverged);
  EXPECT_GT(std::abs(s.gyro_rad_s[0] - c.sections.sensors.gyro.bias[0]), 1e-4);
  EXPECT_GT(s.ground.ratio, 1.0);
  EXPECT_NE(s.rotor_speed.omega_rad_s, m.config.sections.rotor_speed.nominal_rad_s);  // the drive was flown
  EXPECT_FALSE(s.rotor_speed.governor_active);
}

TEST(PlantNoAllocation, ReplayStepWithEveryPartAllocatesNothing) {
  every_part_allocates_nothing(sensors::AhrsEstimator::kMahony);
}

TEST(PlantNoAllocation, ReplayStepWithTheEkfAllocatesNothing) { every_part_allocates_nothing(sensors::AhrsEstimator::kEkf); }

}  // namespace
}  // namespace helisim::plant
