// The parameter file's [sensors], [actuators] and [wind] tables: values land in the configs, errors name the
// source, line and key, and the flight-model parser reads the same file.
#include <gtest/gtest.h>

#include "helisim/parameter_file/parameter_file.hpp"
#include "helisim/parameter_file/sections.hpp"

namespace helisim {
namespace {

constexpr const char* kFile = R"(WT = 122.85
[sensors]
imu_position_m = [0.1, 0.0, -0.2]
[sensors.gyro]
noise_density = 1e-3
latency_s = 0.02
sample_noise_sigma = 0.001
[[sensors.gyro.failures]]
kind = "stuck"
start_s = 10.0
duration_s = 2.0
[[sensors.gps_position.failures]]
kind = "bias_jump"
start_s = 3
bias_jump = [1.0, 0.0, 0.0]
[actuators]
enabled = true
[actuators.coll_tr]
order = 2
delay_s = 0.05
[actuators.yaw_damper]
enabled = true
[wind]
speed_20ft_m_s = 5.0
[wind.turbulence]
enabled = true
[[wind.gusts]]
start_s = 5.0
length_m = 20.0
amplitude_ned_m_s = [0.0, 0.0, -2.0]
[ground_effect]
image_gain = 1.5
[model]
flapping = "first-order"
)";

TEST(Sections, ValuesLandInTheConfigs) {
  const auto load = parse_sections(kFile, "test.toml");
  ASSERT_FALSE(load.error) << load.error->message();
  const auto& s = load.sections;
  EXPECT_DOUBLE_EQ(s.sensors.gyro.noise_density, 1e-3);
  EXPECT_DOUBLE_EQ(s.sensors.gyro.latency_s, 0.02);
  EXPECT_DOUBLE_EQ(s.sensors.gyro.sample_noise_sigma[2], 0.001);  // a scalar fills every axis
  EXPECT_DOUBLE_EQ(s.sensors.imu_position_m[2], -0.2);
  EXPECT_EQ(s.sensors.gyro.failures[0].kind, sensors::FailureKind::kStuck);
  EXPECT_DOUBLE_EQ(s.sensors.gyro.failures[0].duration_s, 2.0);
  EXPECT_DOUBLE_EQ(s.sensors.gps_position.failures[0].bias_jump[0], 1.0);
  EXPECT_TRUE(s.actuators.enabled);
  EXPECT_EQ(s.actuators.servo[3].order, actuators::LagOrder::kSecond);
  EXPECT_DOUBLE_EQ(s.actuators.servo[3].delay_s, 0.05);
  EXPECT_TRUE(s.actuators.yaw_damper.enabled);
  EXPECT_TRUE(s.wind.turbulence.enabled);
  EXPECT_DOUBLE_EQ(s.wind.gusts[0].amplitude_ned_m_s[2], -2.0);
  EXPECT_DOUBLE_EQ(s.ground_effect.image_gain, 1.5);
  EXPECT_EQ(s.model.flapping, FlappingModel::kFirstOrder);
  // Untouched keys keep the R-50 defaults.
  EXPECT_DOUBLE_EQ(s.sensors.accel.noise_density, sensors::r50_sensor_defaults().accel.noise_density);
}

TEST(Sections, TheFlightModelParserSkipsThem) {
  const auto load = parse_parameter_text(kFile, "test.toml");
  EXPECT_FALSE(load.error) << load.error->message();
  EXPECT_DOUBLE_EQ(load.params[Param::WT], 122.85);
}

void expect_error(const std::string& text, int line, const std::string& key, const std::string& reason_part) {
  const auto load = parse_sections(text, "bad.toml");
  ASSERT_TRUE(load.error) << text;
  EXPECT_EQ(load.error->source, "bad.toml");
  EXPECT_EQ(load.error->line, line) << load.error->message();
  EXPECT_EQ(load.error->key, key) << load.error->message();
  EXPECT_NE(load.error->reason.find(reason_part), std::string::npos) << load.error->message();
}

TEST(Sections, ErrorsNameFileLineKeyReason) {
  expect_error("[sensors.gyro]\nlatency = 0.1\n", 2, "sensors.gyro.latency", "unknown key");
  expect_error("[sensors.gyro]\nlatency_s = \"soon\"\n", 2, "sensors.gyro.latency_s", "must be a number");
  expect_error("[sensors.gyro]\nlatency_s = -1\n", 2, "sensors.gyro.latency_s", "must be in");
  expect_error("[actuators.b1]\norder = 3\n", 2, "actuators.b1.order", "must be 0");
  expect_error("[wind]\nshear = 1\n", 2, "wind.shear", "true or false");
  expect_error("sensors = 3\n", 1, "sensors", "must be a table");
  expect_error("[[sensors.mag.failures]]\nkind = \"melted\"\n", 2, "sensors.mag.failures.kind", "stuck");
  expect_error("[sensors.imu_position_m]\n", 1, "sensors.imu_position_m", "must be a number or an array");
  expect_error("[sensors.gps_position]\nsample_rate_hz = 500\n", 0, "sensors.gps_position.sample_rate_hz",
               "above the simulation rate");
  expect_error("[wind\n", 1, "", "not valid TOML");
  expect_error("[model]\nflapping = \"wobbly\"\n", 2, "model.flapping", "quasi-steady");
  expect_error("[ground_effect]\nimage_gain = 4\n", 2, "ground_effect.image_gain", "must be in");
  expect_error("[rotor_speed]\nfailure_throttle = 1.5\n", 2, "rotor_speed.failure_throttle", "must be in");
  expect_error("[rotor_speed]\nnominal_rad_s = 90\n", 2, "rotor_speed.nominal_rad_s", "unknown key");
  // The estimator's settings without the estimator: refused, never accepted and ignored.
  // (The R-50's default is the EKF: the complementary filter's keys need it selected.)
  expect_error("[sensors.ahrs]\naccel_gain_rad_s = 1.0\n", 0, "sensors.ahrs.accel_gain_rad_s", "which is not selected");
  expect_error("[sensors.ahrs]\nestimator = \"off\"\ngps_aiding = false\n", 0, "sensors.ahrs.gps_aiding",
               "estimator, which is off");
  EXPECT_FALSE(parse_sections("[sensors.ahrs]\nestimator = \"mahony\"\naccel_gain_rad_s = 1.0\n", "t.toml").error);
  // Each estimator's keys refused with the other selected; the estimator's name checked.
  expect_error("[sensors.ahrs]\nestimator = \"ekf\"\naccel_gain_rad_s = 1.0\n", 0, "sensors.ahrs.accel_gain_rad_s",
               "not selected");
  expect_error("[sensors.ahrs]\nestimator = \"mahony\"\nekf_mag_noise = 0.01\n", 0, "sensors.ahrs.ekf_mag_noise",
               "not selected");
  expect_error("[sensors.ahrs]\nestimator = \"off\"\nekf_mag_noise = 0.01\n", 0, "sensors.ahrs.ekf_mag_noise",
               "not selected");
  expect_error("[sensors.ahrs]\nestimator = true\n", 2, "sensors.ahrs.estimator", "\"ekf\", \"mahony\" or \"off\"");
  expect_error("[sensors.ahrs]\nestimator = \"kalman\"\n", 2, "sensors.ahrs.estimator", "\"ekf\", \"mahony\" or \"off\"");
  EXPECT_FALSE(parse_sections("[sensors.ahrs]\nestimator = \"ekf\"\nekf_mag_noise = 0.01\ngps_aiding = false\n", "t.toml").error);
  // A servo's key with the servos not flown (actuators.enabled false, the R-50's default): refused at its line. The
  // linkage (input_scale, control_phase_deg) and the yaw damper act without the servos: accepted.
  expect_error("[actuators.b1]\ndelay_s = 0.1\n", 2, "actuators.b1.delay_s", "actuators.enabled is false");
  expect_error("[actuators]\nenabled = false\n[actuators.coll_tr]\ntime_constant_s = 0.1\n", 4,
               "actuators.coll_tr.time_constant_s", "the servos are not flown");
  EXPECT_FALSE(parse_sections("[actuators]\nenabled = true\n[actuators.b1]\ndelay_s = 0.1\n", "t.toml").error);
  EXPECT_FALSE(parse_sections("[actuators.b1]\ninput_scale = 1.1\n[actuators]\ncontrol_phase_deg = 5\n", "t.toml").error);
}

TEST(Sections, TheWrittenTablesReadBackToTheSameValues) {
  const auto load = parse_sections(kFile, "test.toml");
  ASSERT_FALSE(load.error) << load.error->message();
  const std::string text = to_sections_text(load.sections);
  const auto again = parse_sections(text, "written.toml");
  ASSERT_FALSE(again.error) << again.error->message() << "\n" << text;
  EXPECT_EQ(to_sections_text(again.sections), text);
  EXPECT_DOUBLE_EQ(again.sections.actuators.servo[3].delay_s, 0.05);
  EXPECT_EQ(again.sections.sensors.gyro.failures[0].kind, sensors::FailureKind::kStuck);
  EXPECT_DOUBLE_EQ(again.sections.wind.gusts[0].amplitude_ned_m_s[2], -2.0);
  EXPECT_EQ(again.sections.model.flapping, FlappingModel::kFirstOrder);
  // The defaults write nothing.
  EXPECT_EQ(to_sections_text(SimulationSections{}), "");
}

TEST(Sections, DottedOverrides) {
  SimulationSections s;
  EXPECT_FALSE(apply_section_override(s, "sensors.gyro.latency_s=0.03"));
  EXPECT_DOUBLE_EQ(s.sensors.gyro.latency_s, 0.03);
  EXPECT_FALSE(apply_section_override(s, "wind.turbulence.enabled = true"));
  EXPECT_TRUE(s.wind.turbulence.enabled);
  EXPECT_FALSE(apply_section_override(s, "sensors.gps_antenna_m=[0, 0, -0.3]"));
  EXPECT_DOUBLE_EQ(s.sensors.gps_antenna_m[2], -0.3);
  const auto e = apply_section_override(s, "sensors.gyro.latency_s=abc");
  ASSERT_TRUE(e);
  EXPECT_EQ(e->key, "sensors.gyro.latency_s");
  EXPECT_TRUE(apply_section_override(s, "WT=3"));  // not a section key
  EXPECT_FALSE(apply_section_override(s, "rotor_speed.governor_off_s=5"));
  EXPECT_DOUBLE_EQ(s.rotor_speed.governor_off_s, 5.0);
}

TEST(Sections, EveryKeyIsListed) {
  const auto keys = section_keys();
  EXPECT_GT(keys.size(), 100u);  // 6 channels x 14 keys + actuators + wind
  bool found = false;
  for (const auto& k : keys) found |= k.rfind("sensors.gyro.latency_s", 0) == 0;
  EXPECT_TRUE(found);
}

}  // namespace
}  // namespace helisim
