// Every key a parameter file accepts changes what the plant computes (issue 12: no accepted-and-ignored
// configuration). For each Appendix A name and each key of the tables (section_key_list()), the plant is built with
// that one value changed, trimmed and flown through doublets on every axis in wind, turbulence and ground effect, its
// sensors' output equation sampled every step; the flight or the readings must differ from the unchanged vehicle's.
// A key that matters only beside another (a second-order servo's natural frequency, a filter's cutoff) is changed
// with its prerequisite set in both flights; values that change nothing in a small-signal flight (a position limit
// never reached) are chosen where they bind. A trim that fails counts as a change too (the key refuses the flight).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>
#include <string>

#include "helisim/plant/plant.hpp"

namespace helisim::plant {
namespace {

/// The vehicle with every part on: servos and yaw damper, a sheared wind (5 m/s at 20 ft) with turbulence and a gust,
/// the hover 1.5 m above the (analytic, flat) ground.
VehicleConfig everything_on(double wind_m_s = 5.0) {
  VehicleConfig c = *preset_vehicle("r50");
  auto& s = c.sections;
  s.actuators.enabled = true;
  s.actuators.yaw_damper.enabled = true;
  s.wind.steady.speed_20ft_m_s = wind_m_s;
  s.wind.turbulence.enabled = true;
  s.wind.gusts[0] = {1.0, 5.0, {0.5, 0.2, -0.3}};
  return c;
}

constexpr double kAltitude_m = 1.5;

/// Trim, 3 s of doublets on every channel, and the sensors: every state and reading summed into a fingerprint
/// (weighted by the step, so that a change anywhere shows). Empty on a failed trim.
std::vector<double> fly(const VehicleConfig& c) {
  const PlantModel m = build_plant(c, 0.01);
  TrimTarget target;
  target.altitude_m = kAltitude_m;
  const PlantTrim t = trim(m, target);
  if (!t.trim.converged) return {};
  PlantState s;
  reset(m, s, t.trim.state, t.trim.controls, 3);
  SensorOutputState sensor_state;
  PlantTruth truth_at;
  std::vector<double> print(kStateCount + 6 * 3 + 6 + 3, 0.0);
  for (int k = 0; k < 300; ++k) {
    ControlVector u = t.trim.controls;
    for (int ch = 0; ch < kControlCount; ++ch) {
      const int start = 20 + 60 * ch;  // a 0.02 rad doublet of 0.2 s halves on each channel in turn
      if (k >= start && k < start + 20) u[ch] += 0.02;
      if (k >= start + 20 && k < start + 40) u[ch] -= 0.02;
    }
    prepare(m, s);
    truth(m, s, truth_at);
    const sensors::SensorReadings r = measure(m, sensor_state, sensor_input(truth_at), s.time_s, 11);
    const double w = 1.0 + 1e-3 * k;
    for (int i = 0; i < kStateCount; ++i) print[i] += w * s.x[i];
    // The rotors' powers and the tail rotor's thrust: outputs of the truth too (trim reports them).
    print[kStateCount + 24] += w * truth_at.outputs.power_mr_w;
    print[kStateCount + 25] += w * truth_at.outputs.power_tr_w;
    print[kStateCount + 26] += w * truth_at.outputs.thrust_tr_n;
    int at = kStateCount;
    for (const auto* channel : {&r.gyro, &r.accel, &r.ahrs, &r.mag, &r.gps_position, &r.gps_velocity}) {
      for (int i = 0; i < 3; ++i) print[at + i] += w * channel->value[i];
      print[kStateCount + 18 + (at - kStateCount) / 3] += channel->valid ? w : 0.0;
      at += 3;
    }
    advance(m, s, u);
  }
  return print;
}

double difference(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.empty() != b.empty()) return INFINITY;  // one trims, the other does not
  double d = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) d = std::max(d, std::abs(a[i] - b[i]));
  return d;
}

void set(VehicleConfig& c, const std::string& assignment) {
  const auto e = apply_vehicle_override(c, assignment);
  ASSERT_FALSE(e) << e->message();
}

/// The channel's table of a key "actuators.b1.natural_frequency_rad_s" -> "actuators.b1".
std::string table_of(const std::string& key) { return key.substr(0, key.rfind('.')); }

TEST(EveryKey, OfTheTablesChangesWhatThePlantComputes) {
  const VehicleConfig base = everything_on();
  const std::vector<double> reference = fly(base);
  ASSERT_FALSE(reference.empty()) << "the base vehicle trims";
  const PlantTrim trimmed = trim(build_plant(base, 0.01), TrimTarget{0, 0, 0, 0, kAltitude_m});
  std::map<std::string, int> controls = {{"coll_mr", 0}, {"b1", 1}, {"a1", 2}, {"coll_tr", 3}};
  int tested = 0;
  for (const SectionKey& key : section_key_list()) {
    const std::string& name = key.name;
    const std::string leaf = name.substr(name.rfind('.') + 1), table = table_of(name);
    std::vector<std::string> prerequisites;
    std::string value = key.other_value;
    // Where the generic value changes nothing in this flight: a value that binds.
    if (leaf == "natural_frequency_rad_s" || leaf == "damping_ratio") prerequisites.push_back(table + ".order=2");
    if (leaf == "filter_cutoff_hz") prerequisites.push_back(table + ".filter_enabled=true");
    if (leaf == "bias_correlation_time_s") prerequisites.push_back(table + ".bias_instability=0.01");
    if (table == "rotor_speed" && leaf != "enabled") prerequisites.push_back("rotor_speed.enabled=true");
    if (leaf == "failure_throttle") prerequisites.push_back("rotor_speed.governor_failure_s=1");
    if (table == "sensors.ahrs" && leaf.rfind("ekf_", 0) == 0) prerequisites.push_back("sensors.ahrs.estimator=\"ekf\"");
    if (table == "sensors.ahrs" && (leaf.find("_gain_") != std::string::npos || leaf.rfind("gps_", 0) == 0))
      prerequisites.push_back("sensors.ahrs.estimator=\"mahony\"");
    // Fixes every 0.1 s: a window below 0.1 s differences the same pairs.
    if (name == "sensors.ahrs.gps_window_s") value = "0.3";
    if (leaf == "rate_limit_rad_s") value = "0.05";
    if (leaf == "range") value = "0.001";
    if (leaf == "latency_s") value = "0.03";
    if (leaf == "authority_rad") value = "0.00001";
    if (name == "wind.turbulence.min_airspeed_m_s") value = "10";
    // Its default walks 1.7e-4 m/s^2 in the 3 s flight, a hundredth of the ADC's LSB (8 g / 4096): one LSB's worth.
    if (name == "sensors.accel.bias_random_walk") value = "0.02";
    if (name == "ground_effect.clamp_height_ratio") value = "1.5";
    if (leaf == "min_rad" || leaf == "max_rad") {  // half the doublet's amplitude from the trim
      const auto ch = controls.find(table.substr(table.find('.') + 1));
      ASSERT_NE(ch, controls.end()) << name;
      value = std::to_string(trimmed.trim.controls[ch->second] + (leaf == "max_rad" ? 0.01 : -0.01));
    }
    VehicleConfig with_prerequisites = base;
    for (const auto& p : prerequisites) set(with_prerequisites, p);
    const std::vector<double> before = prerequisites.empty() ? reference : fly(with_prerequisites);
    // A switch: whichever of its values the base does not have.
    const bool flag = value == "true" || value == "false";
    double d = 0.0;
    for (const std::string& v : flag ? std::vector<std::string>{"true", "false"} : std::vector<std::string>{value}) {
      VehicleConfig changed = with_prerequisites;
      const auto e = apply_vehicle_override(changed, name + "=" + v);
      ASSERT_FALSE(e) << name << "=" << v << ": " << e->message();
      d = std::max(d, difference(before, fly(changed)));
    }
    EXPECT_GT(d, 0.0) << name << " = " << value << " (default " << key.default_value << ") changes nothing";
    ++tested;
  }
  EXPECT_GT(tested, 160);  // 6 triads x 17 keys, 4 servos x 9, the damper, wind, ground effect, model, rotor speed
}

TEST(EveryKey, OfAppendixAChangesWhatThePlantComputesOrIsRefused) {
  // The lifting surfaces' unstalled coefficients act in forward flight: for them the wind is 15 m/s (the hover
  // into it is 15 m/s of air speed); in the 5 m/s flight the tail sits in the rotor's wake, stalled.
  const VehicleConfig slow = everything_on(), fast = everything_on(15.0);
  const std::vector<double> reference_slow = fly(slow), reference_fast = fly(fast);
  ASSERT_FALSE(reference_slow.empty());
  ASSERT_FALSE(reference_fast.empty());
  const auto& table = parameter_table();
  int refused = 0;
  for (int i = 0; i < kParamCount; ++i) {
    const Param p = static_cast<Param>(i);
    const std::string name(table[i].name);
    const bool surface = name.rfind("ZUU_", 0) == 0 || name.rfind("ZUW_", 0) == 0 || name.rfind("YUU_", 0) == 0 ||
                         name.rfind("YUV_", 0) == 0;
    VehicleConfig with = surface ? fast : slow;
    // A wing of its own, so that its geometry is flown (the R-50 has none).
    const bool wing = name.find("_WN") != std::string::npos;
    if (wing) {
      with.airframe[Param::ZUW_WN] = -2.0;
      with.airframe[Param::ZUU_WN] = -0.2;
      with.airframe[Param::ZMAX_WN] = -1.0;
    }
    const double v = with.airframe[p];
    // 10 % away, or 2 % where the bounds are tight (G); a sign flips (DIR, TR_INDUCED_SIGN); 0 moves to a value.
    double other = v != 0.0 ? v * 1.1 : 0.05 * std::max(1.0, std::abs(table[i].max_value));
    for (double f : {0.9, 1.02, 0.98})
      if (!check_parameter_value(p, other).empty()) other = v != 0.0 ? v * f : -0.05;
    if (name == "DIR" || name == "TR_INDUCED_SIGN") other = -v;
    VehicleConfig changed = with;
    std::ostringstream assignment;
    assignment.precision(17);
    assignment << name << "=" << other;
    if (auto why = apply_vehicle_override(changed, assignment.str())) {  // refused with a reason: not ignored
      std::printf("refused: %s\n", why->message().c_str());
      ++refused;
      continue;
    }
    const std::vector<double> before = wing ? fly(with) : surface ? reference_fast : reference_slow;
    EXPECT_GT(difference(before, fly(changed)), 0.0) << name << " = " << other << " (was " << v << ") changes nothing";
  }
  EXPECT_EQ(refused, 1) << "only SOL_TR (derived from B_TR, C_TR, R_TR) is refused";
  VehicleConfig c = slow;
  const auto e = apply_vehicle_override(c, "SOL_TR=0.12");
  ASSERT_TRUE(e);
  EXPECT_NE(e->reason.find("derived"), std::string::npos) << e->message();
}

TEST(EveryKey, FailuresAndGustsChangeWhatThePlantComputes) {
  const VehicleConfig base = everything_on();
  const std::vector<double> reference = fly(base);
  VehicleConfig failing = base;
  failing.sections.sensors.ahrs.failures[0] = {sensors::FailureKind::kStuck, 1.0, 1.0, {}, 0.0};
  EXPECT_GT(difference(reference, fly(failing)), 0.0) << "a sensor failure";
  VehicleConfig second_gust = base;
  second_gust.sections.wind.gusts[1] = {2.0, 4.0, {0.0, -0.5, 0.0}};
  EXPECT_GT(difference(reference, fly(second_gust)), 0.0) << "a second gust";
}

}  // namespace
}  // namespace helisim::plant
