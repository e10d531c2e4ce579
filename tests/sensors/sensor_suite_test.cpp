// The R-50 sensor suite: DGPS noise and rate, magnetometer field, lever arm through the suite, AHRS wrap,
// reproducibility by seed, validation, no allocation.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "allocation_counter.hpp"
#include "helisim/sensors/frames.hpp"
#include "helisim/sensors/sensor.hpp"

namespace helisim::sensors {
namespace {

TEST(SensorSuite, DefaultsAreValidAt100Hz) { EXPECT_EQ(validate(r50_sensor_defaults(), 0.01), ""); }

TEST(SensorSuite, GpsNoiseIsTwoCentimetresAtTheConfiguredRate) {
  const auto c = r50_sensor_defaults();
  SensorSuiteState s;
  VehicleTruthInput x;
  x.position_ned_m = Vec3(1, 2, -3);
  const double dt = 0.01;
  reset(c, s, 5, x, 0.0, dt);
  std::vector<double> err;
  int fresh = 0;
  for (int k = 0; k < 100000; ++k) {  // 1000 s
    const auto r = update(c, s, x, k * dt, dt);
    if (!r.gps_position.fresh) continue;
    ++fresh;
    for (int i = 0; i < 3; ++i) err.push_back(r.gps_position.value[i] - x.position_ned_m[i]);
  }
  // 10 Hz: samples n / 10 from t = 0, delivered by the last call (999.99 s) if n / 10 + 0.05 <= 999.99.
  EXPECT_EQ(fresh, static_cast<int>(std::floor((999.99 - 0.05) * 10.0 + 1e-9)) + 1);
  double m2 = 0;
  for (double e : err) m2 += e * e;
  const double sigma = std::sqrt(m2 / err.size());
  // 30000 samples: relative std of the estimated sigma 1 / sqrt(2 N) = 0.4%; 2% is 5 sigma.
  EXPECT_NEAR(sigma / 0.02, 1.0, 0.02);
  std::printf("DGPS position noise: %.5f m over %zu samples (configured 0.02 m)\n", sigma, err.size());
}

TEST(SensorSuite, MagnetometerSeesTheFieldInBodyAxes) {
  auto c = r50_sensor_defaults();
  c.mag.sample_noise_sigma.setZero();
  c.mag_declination_rad = 0.0;
  c.mag_inclination_rad = 1.0;
  SensorSuiteState s;
  VehicleTruthInput x;
  x.euler_rad = Vec3(0, 0, M_PI / 2);  // heading east: magnetic north on the left
  reset(c, s, 1, x, 0.0, 0.01);
  const auto r = update(c, s, x, 0.0, 0.01);
  EXPECT_NEAR(r.mag.value[0], 0.0, 1e-12);
  EXPECT_NEAR(r.mag.value[1], -std::cos(1.0), 1e-12);
  EXPECT_NEAR(r.mag.value[2], std::sin(1.0), 1e-12);
}

TEST(SensorSuite, AccelerometerOffsetSeesTheLeverArm) {
  SensorSuiteConfig c;  // all channels noise-free
  c.imu_position_m = Vec3(0.3, 0.0, 0.0);
  SensorSuiteState s;
  VehicleTruthInput x;
  x.rates_body_rad_s = Vec3(0, 0, 1.0);
  x.specific_force_body_m_s2 = Vec3(0, 0, -9.81);
  reset(c, s, 1, x, 0.0, 0.01);
  const auto r = update(c, s, x, 0.0, 0.01);
  EXPECT_NEAR(r.accel.value[0], -0.3, 1e-12);  // -r^2 x
  EXPECT_NEAR(r.gyro.value[2], 1.0, 1e-12);    // the rate is the same everywhere
}

TEST(SensorSuite, AhrsYawWrapped) {
  SensorSuiteConfig c;
  SensorSuiteState s;
  VehicleTruthInput x;
  x.euler_rad = Vec3(0, 0, 3.5);
  reset(c, s, 1, x, 0.0, 0.01);
  EXPECT_NEAR(update(c, s, x, 0.0, 0.01).ahrs.value[2], 3.5 - 2 * M_PI, 1e-12);
}

std::vector<double> run(std::uint64_t seed) {
  const auto c = r50_sensor_defaults();
  SensorSuiteState s;
  VehicleTruthInput x;
  reset(c, s, seed, x, 0.0, 0.01);
  std::vector<double> out;
  for (int k = 0; k < 500; ++k) {
    x.rates_body_rad_s = Vec3(std::sin(0.01 * k), 0, 0);
    const auto r = update(c, s, x, 0.01 * k, 0.01);
    for (const auto* t : {&r.gyro, &r.accel, &r.ahrs, &r.mag, &r.gps_position, &r.gps_velocity})
      for (int i = 0; i < 3; ++i) out.push_back(t->value[i]);
  }
  return out;
}

TEST(SensorSuite, SameSeedSameSamples) {
  EXPECT_EQ(run(9), run(9));
  EXPECT_NE(run(9), run(10));
}

TEST(SensorSuite, ValidateNamesTheChannel) {
  auto c = r50_sensor_defaults();
  c.gps_position.sample_rate_hz = 500.0;
  EXPECT_EQ(validate(c, 0.01).rfind("gps_position.sample_rate_hz", 0), 0u);
}

TEST(SensorSuite, UpdateAllocatesNothing) {
  auto c = r50_sensor_defaults();
  c.ahrs_filter.estimator = AhrsEstimator::kMahony;  // the estimator with its GPS-velocity aiding
  c.ahrs_filter.gps_aiding = true;
  SensorSuiteState s;
  VehicleTruthInput x;
  x.specific_force_body_m_s2 = Vec3(0.0, 0.0, -9.80665);  // at rest (in free fall the aiding is left out)
  reset(c, s, 1, x, 0.0, 0.01);
  const long before = helisim::test::allocations();
  double sum = 0;
  for (int k = 0; k < 10000; ++k) sum += update(c, s, x, 0.01 * k, 0.01).gyro.value[0];
  EXPECT_EQ(helisim::test::allocations() - before, 0);
  EXPECT_GT(s.ahrs_filter.aided_intervals, 900u);  // the aiding ran: an interval per 10 Hz fix
  EXPECT_TRUE(std::isfinite(sum));
}

TEST(SensorSuite, EkfUpdateAllocatesNothing) {
  auto c = r50_sensor_defaults();
  c.ahrs_filter.estimator = AhrsEstimator::kEkf;  // the EKF with the GPS velocity
  c.ahrs_filter.gps_aiding = true;
  SensorSuiteState s;
  VehicleTruthInput x;
  x.specific_force_body_m_s2 = Vec3(0.0, 0.0, -9.80665);
  reset(c, s, 1, x, 0.0, 0.01);
  const long before = helisim::test::allocations();
  double sum = 0;
  for (int k = 0; k < 10000; ++k) sum += update(c, s, x, 0.01 * k, 0.01).ahrs.value[0];
  EXPECT_EQ(helisim::test::allocations() - before, 0);
  EXPECT_GT(s.ahrs_ekf.gps_updates, 900u);   // a velocity update per 10 Hz fix
  EXPECT_GT(s.ahrs_ekf.mag_updates, 1900u);  // and per 20 Hz magnetometer sample
  EXPECT_TRUE(std::isfinite(sum));
}

}  // namespace
}  // namespace helisim::sensors
