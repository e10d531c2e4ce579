// Validation (libs/validation): records simulated with an effect hidden in them (seeded draws from the ranges of
// draw_effect, sensor noise, 10 Hz and 100 Hz sampling, doublets and sine dwells, the LQR pilot in the loop) must
// name the effect and estimate its size; nothing hidden gives no_significant_discrepancy; bad records give a clear
// error or not_identifiable; the thesis's avionics box is found as a payload.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "helisim/flight_model/units.hpp"
#include "helisim/validation/synthetic.hpp"
#include "helisim/validation/validate.hpp"

namespace hv = helisim::validation;
using helisim::VehicleConfig;
using Rng = helisim::random::NormalRng;

namespace {

VehicleConfig r50() { return *helisim::preset_vehicle("r50"); }

struct Case {
  hv::ExtensionValues truth;
  hv::ValidationResult result;
};

hv::ValidationResult validate_record(const VehicleConfig& truth_base, const hv::ExtensionValues& truth,
                                     const hv::SyntheticSettings& s, const VehicleConfig& model_base) {
  std::string err;
  const auto rec = hv::generate_record(truth_base, truth, s, &err);
  EXPECT_TRUE(err.empty()) << err;
  auto res = hv::validate(rec, model_base);
  std::printf("verdict %s baseline %.3f final %.3f replays %d\n", res.verdict.c_str(), res.baseline_cost,
              res.final_cost, res.replays);
  std::printf("  candidates:");
  for (const auto& c : res.candidates) std::printf(" %s %.3f", c.name.c_str(), c.gain);
  std::printf("\n");
  for (const auto& f : res.findings) {
    std::printf("  %s gain %.3f dBIC %.1f:", f.name.c_str(), f.gain, f.delta_bic);
    for (std::size_t i = 0; i < f.parameters.size(); ++i)
      std::printf(" %s=%.4g+-%.2g", f.parameters[i].key.c_str(), f.parameters[i].value, f.uncertainty[i].value);
    std::printf("\n");
  }
  return res;
}

/// A hidden effect drawn with `seed`, flown for 24 s at `rate_hz`, validated against r50.
Case hidden(hv::Effect e, unsigned seed, double rate_hz) {
  Rng rng(seed);
  Case c;
  c.truth = hv::draw_effect(e, r50(), rng);
  hv::SyntheticSettings s;
  s.duration_s = 24.0;
  s.sample_hz = rate_hz;
  s.seed = seed;
  hv::adapt_flight(e, s);
  c.result = validate_record(r50(), c.truth, s, r50());
  return c;
}

const hv::Finding* find(const hv::ValidationResult& r, const std::string& name) {
  for (const auto& f : r.findings)
    if (f.name == name) return &f;
  return nullptr;
}

double value(const hv::Finding& f, const std::string& key) {
  for (const auto& p : f.parameters)
    if (p.key == key) return p.value;
  ADD_FAILURE() << "no parameter " << key;
  return NAN;
}

/// The effect is named first (the most significant), and every parameter is within rel * truth + abs of it.
void expect_found(const Case& c, hv::Effect e, double rel, double abs_tol) {
  const auto& info = hv::effect_info(e);
  ASSERT_FALSE(c.result.findings.empty()) << info.name << " not found";
  EXPECT_EQ(c.result.findings[0].name, info.name);
  EXPECT_EQ(c.result.verdict, "explained");
  const hv::Finding* f = find(c.result, info.name);
  ASSERT_NE(f, nullptr);
  for (int j : info.params) {
    const char* key = hv::extension_param_table()[j].key;
    EXPECT_NEAR(value(*f, key), c.truth[j], rel * std::abs(c.truth[j]) + abs_tol) << key;
  }
  EXPECT_GT(f->gain, 0.0);
  EXPECT_LT(f->cost_after, f->cost_before);
}

}  // namespace

// Every effect is a key of the configuration, both ways: written into a parameter file and read back, its values
// come out of nominal_extension() again (to the 17 digits the file keeps), and nothing written changes nothing.
TEST(Validation, EffectsAreConfigurationKeysBothWays) {
  for (const bool actuators_on : {false, true}) {
    VehicleConfig base = r50();
    base.sections.actuators.enabled = actuators_on;
    const hv::ExtensionValues nominal = hv::nominal_extension(base);
    EXPECT_EQ(helisim::to_vehicle_text(hv::apply_extension(base, nominal), ""), helisim::to_vehicle_text(base, ""));
    EXPECT_EQ(nominal[hv::ep::ground_effect_gain], 1.0);  // [ground_effect] is on by default with k = 1
    Rng rng(5);
    for (const auto& info : hv::effect_table()) {
      const hv::ExtensionValues ext = hv::draw_effect(info.effect, base, rng);
      const VehicleConfig applied = hv::apply_extension(base, ext);
      const auto load = helisim::parse_vehicle_text(helisim::to_vehicle_text(applied, info.name), info.name);
      ASSERT_FALSE(load.error) << info.name << ": " << load.error->message();
      const hv::ExtensionValues back = hv::nominal_extension(load.config);
      if (info.effect == hv::Effect::kPayload) {
        // A payload is the airframe's weight and CG: WT, FS_CG, WL_CG.
        EXPECT_GT(load.config.airframe[helisim::Param::WT], base.airframe[helisim::Param::WT]) << actuators_on;
        EXPECT_EQ(load.config.airframe[helisim::Param::WL_CG], applied.airframe[helisim::Param::WL_CG]);
        continue;
      }
      // Equal to rounding (the wind goes through its speed and direction); +inf (no gyro low-pass) exactly.
      auto same = [](double a, double b) { return a == b || std::abs(a - b) <= 1e-12 * std::abs(b); };
      for (int j : info.params) EXPECT_TRUE(same(back[j], ext[j])) << info.name << " " << j << ": " << back[j];
      // Nothing else moved.
      for (const auto& other : hv::effect_table()) {
        if (other.effect == info.effect || other.effect == hv::Effect::kPayload) continue;
        for (int j : other.params) EXPECT_TRUE(same(back[j], nominal[j])) << info.name << " " << j << ": " << back[j];
      }
    }
    // A delay on a vehicle without actuators flies on ideal servos: only the delay is added.
    hv::ExtensionValues delay = nominal;
    delay[hv::ep::delay_b1_s] = 0.1;
    const VehicleConfig delayed = hv::apply_extension(base, delay);
    const auto& servo = delayed.sections.actuators.servo[helisim::cx::b1];
    EXPECT_EQ(servo.delay_s, 0.1);
    if (!actuators_on) {
      EXPECT_EQ(servo.order, helisim::actuators::LagOrder::kNone);
      EXPECT_EQ(servo.rate_limit_rad_s, 0.0);
      EXPECT_EQ(servo.min_rad, -1.0);
      EXPECT_EQ(servo.max_rad, 1.0);
    } else {
      EXPECT_EQ(servo.order, base.sections.actuators.servo[helisim::cx::b1].order);  // the base's servo, delayed
      EXPECT_EQ(servo.time_constant_s, base.sections.actuators.servo[helisim::cx::b1].time_constant_s);
    }
  }
}

// Turbulence is a random process: no record can be compared sample by sample with it, so validate refuses it.
TEST(Validation, TurbulenceCannotBeReplayed) {
  VehicleConfig base = r50();
  EXPECT_EQ(hv::replay_refusal(base), "");
  base.sections.wind.turbulence.enabled = true;
  EXPECT_EQ(hv::replay_refusal(base).rfind("wind.turbulence.enabled: ", 0), 0u) << hv::replay_refusal(base);
  hv::FlightRecord rec;
  EXPECT_THROW(hv::validate(rec, base), helisim::InputError);
}

// The midpoint test of a 10 Hz record's inputs against its analytic values: white noise 1 (E[(u_k - (u_k-1 +
// u_k+1)/2)^2] = 1.5 sigma^2), a sine (1 - cos w h)^2 / 1.5, a straight line 0, an input that never moves 0.
TEST(Validation, InputInterpolationShareAtAnalyticPoints) {
  const double h = 0.1, w = 2 * M_PI * 1.0;
  const int n = 20000;
  hv::FlightRecord rec;
  std::srand(7);
  for (int k = 0; k < n; ++k) {
    const double t = k * h;
    rec.time_s.push_back(t);
    // Uniform on [-1, 1]: any white sequence gives 1; 12 summed uniforms are near-Gaussian.
    double white = 0;
    for (int j = 0; j < 12; ++j) white += 2.0 * std::rand() / RAND_MAX - 1.0;
    rec.input_rad[0].push_back(0.01 * white);
    rec.input_rad[1].push_back(0.02 * std::sin(w * t));
    rec.input_rad[2].push_back(0.001 * t);
    rec.input_rad[3].push_back(0.05);
  }
  // The start mean over the first 100 s (1001 samples), the share over the 1900 s after.
  const auto s = hv::input_interpolation_share(rec, 100.0);
  // 19000 samples: the ratio of two means of squares of a white sequence scatters by about sqrt(2 / n) ~ 1 %.
  EXPECT_NEAR(s[0], 1.0, 0.05);
  const double sine = std::pow(1.0 - std::cos(w * h), 2) / 1.5;  // 0.0243 at 1 Hz, 10 Hz
  EXPECT_NEAR(s[1], sine, 0.02 * sine);  // the sine's mean square over a whole number of periods: 2 %
  EXPECT_NEAR(s[2], 0.0, 1e-9);
  EXPECT_EQ(s[3], 0.0);
}

TEST(Validation, NothingHiddenIsNoSignificantDiscrepancy) {
  for (double rate : {100.0, 10.0}) {
    hv::SyntheticSettings s;
    s.duration_s = 24.0;
    s.sample_hz = rate;
    s.seed = 11;
    const auto r = validate_record(r50(), hv::nominal_extension(r50()), s, r50());
    EXPECT_EQ(r.verdict, "no_significant_discrepancy") << rate << " Hz";
    EXPECT_TRUE(r.findings.empty());
    // No gyro pickup without one. At 100 Hz the statistic is an exponential of mean 1 per frequency (about
    // ln(frequencies) at its largest), below the detection's 25. At 10 Hz the trapezoid's error on the sine dwells
    // is a line in e, but the attitude holds the dwell itself, several times larger.
    EXPECT_FALSE(r.gyro_pickup.detected) << rate << " Hz";
    const auto& line = r.gyro_pickup.strongest;
    for (int a = 0; a < 2; ++a) {
      std::printf("pickup statistic %.1f motion ratio %.2f at %.3f Hz\n", line.statistic[a], line.motion_ratio[a],
                  line.frequency_hz);
      if (rate == 100.0) {
        EXPECT_LT(line.statistic[a], 25.0);
      }
      if (line.statistic[a] >= 25.0) {
        EXPECT_GT(line.motion_ratio[a], 2.0) << rate << " Hz";
      }
    }
    // The selection stopped at its first round on a test the best candidate failed, and says which.
    const auto& stop = r.selection_stop;
    EXPECT_TRUE(stop.reason == "bic" || stop.reason == "gain" || stop.reason == "wald") << stop.reason;
    ASSERT_FALSE(r.candidates.empty());
    EXPECT_EQ(stop.effect, r.candidates.front().name) << stop.detail;
    // The nominal model replays its own record to within a few times the noise level (1 = white noise only; the
    // rest is the noise in the re-initialised states).
    EXPECT_LT(r.baseline_cost, 4.0);
  }
}

// A vibration pickup on the gyros (sines added to the recorded p and q, which the attitudes do not show) is outside
// the vocabulary: found by kinematic consistency, taken out of the segment starts, and the record is `unexplained`
// with no finding, vehicle or sensor (before, segment starts on the pickup's rates made an inertia finding on the
// independent generator's record 7504). Two lines: 2.7 Hz on p and q, 6.1 Hz on q alone (a second rotor harmonic).
// Tolerances: frequency within the search's grid spacing, a quarter of 1/duration (the refinement lands inside it);
// amplitude within four times the estimate's scatter from the attitude noise, sigma sqrt(2 / N) over the line's
// amplitude in the attitude, A / (2 pi f): 0.002 rad, N = 1200 points, A = 0.06 rad/s: 2.3 % at 2.7 Hz, 5.2 % at 6.1 Hz.
TEST(Validation, GyroPickupIsNotTheVehicle) {
  hv::SyntheticSettings s;
  s.duration_s = 24.0;
  s.seed = 11;
  std::string err;
  auto rec = hv::generate_record(r50(), hv::nominal_extension(r50()), s, &err);
  ASSERT_TRUE(err.empty()) << err;
  const double f1_hz = 2.7, f2_hz = 6.1, amp_rad_s = 0.06;
  for (std::size_t k = 0; k < rec.time_s.size(); ++k) {
    const double t = rec.time_s[k];
    rec.output[hv::ch::p][k] += amp_rad_s * std::sin(2 * M_PI * f1_hz * t + 0.4);
    rec.output[hv::ch::q][k] += amp_rad_s * std::sin(2 * M_PI * f1_hz * t + 2.1) +
                                amp_rad_s * std::sin(2 * M_PI * f2_hz * t + 1.0);
  }
  const auto r = hv::validate(rec, r50());
  ASSERT_TRUE(r.gyro_pickup.detected);
  ASSERT_EQ(r.gyro_pickup.lines.size(), 2u);
  const double df = 0.25 / (s.duration_s - 0.01);
  const auto& l1 = r.gyro_pickup.lines[0];
  const auto& l2 = r.gyro_pickup.lines[1];
  EXPECT_NEAR(l1.frequency_hz, f1_hz, df);
  EXPECT_NEAR(l1.amplitude_rad_s[0], amp_rad_s, 4 * 0.023 * amp_rad_s);
  EXPECT_NEAR(l1.amplitude_rad_s[1], amp_rad_s, 4 * 0.023 * amp_rad_s);
  EXPECT_NEAR(l2.frequency_hz, f2_hz, df);
  EXPECT_EQ(l2.amplitude_rad_s[0], 0.0);  // p does not hold the second line
  EXPECT_NEAR(l2.amplitude_rad_s[1], amp_rad_s, 4 * 0.052 * amp_rad_s);
  EXPECT_EQ(r.verdict, "unexplained") << r.message;
  for (const auto& f : r.findings) ADD_FAILURE() << "finding " << f.name;
  EXPECT_NE(r.residual.text.find("a sensor pickup"), std::string::npos) << r.residual.text;
  // The residual's band holds the stronger line (it stays in the compared rates).
  EXPECT_LE(r.residual.band_low_hz, f1_hz);
  EXPECT_GE(r.residual.band_high_hz, f1_hz);
}

// Tolerances: at 100 Hz a delay is resolved to 1.5 samples (0.015 s); at 10 Hz the commands between samples are
// lost and 0.4 of a sample interval (0.04 s) is what the seeded batch shows. The others: 20 % of the hidden size
// unless stated, the spread the seeded batch (docs/validation.md) shows at the 90th percentile.
TEST(Validation, TimeDelayPerChannel) { expect_found(hidden(hv::Effect::kTimeDelay, 21, 100.0), hv::Effect::kTimeDelay, 0.0, 0.015); }
TEST(Validation, TimeDelayAt10Hz) { expect_found(hidden(hv::Effect::kTimeDelay, 22, 10.0), hv::Effect::kTimeDelay, 0.0, 0.04); }
TEST(Validation, ActuatorLag) { expect_found(hidden(hv::Effect::kActuatorLag, 23, 100.0), hv::Effect::kActuatorLag, 0.2, 0.01); }
TEST(Validation, YawDamper) { expect_found(hidden(hv::Effect::kYawDamper, 24, 100.0), hv::Effect::kYawDamper, 0.2, 0.01); }
TEST(Validation, Payload) {
  const Case c = hidden(hv::Effect::kPayload, 25, 10.0);
  ASSERT_FALSE(c.result.findings.empty());
  EXPECT_EQ(c.result.findings[0].name, "payload");
  const hv::Finding& f = c.result.findings[0];
  // Mass and the aft CG shift show in the trim (collective, pitch attitude): 20 % + 0.02. The vertical shift is seen
  // only through the pendulum moment of the hub height: 0.04 m (the seeded batch's 90th percentile, docs/validation.md).
  EXPECT_NEAR(value(f, "mass_kg"), c.truth[hv::ep::payload_mass_kg], 0.2 * c.truth[hv::ep::payload_mass_kg] + 0.02);
  EXPECT_NEAR(value(f, "cg_shift_aft_m"), c.truth[hv::ep::payload_cg_shift_aft_m],
              0.2 * c.truth[hv::ep::payload_cg_shift_aft_m] + 0.02);
  EXPECT_NEAR(value(f, "cg_shift_down_m"), c.truth[hv::ep::payload_cg_shift_down_m], 0.04);
}
TEST(Validation, HingeOffset) { expect_found(hidden(hv::Effect::kHingeOffset, 26, 100.0), hv::Effect::kHingeOffset, 0.2, 0.0); }
TEST(Validation, FlybarMixing) { expect_found(hidden(hv::Effect::kFlybarMixing, 27, 100.0), hv::Effect::kFlybarMixing, 0.2, 0.0); }
TEST(Validation, Inertia) { expect_found(hidden(hv::Effect::kInertia, 28, 100.0), hv::Effect::kInertia, 0.25, 0.0); }
TEST(Validation, SensorBias) { expect_found(hidden(hv::Effect::kSensorBias, 29, 100.0), hv::Effect::kSensorBias, 0.0, 0.003); }
TEST(Validation, SensorFilter) { expect_found(hidden(hv::Effect::kSensorFilter, 30, 100.0), hv::Effect::kSensorFilter, 0.3, 0.0); }  // 30 %: the kinematic fit's slopes come from +-0.08 s windows
// Ground effect in a low hover (adapt_flight: CG 0.6 m up, collective doublets): the image gain k to 25 %, the
// seeded batch's 90th percentile (docs/validation.md): k is seen through +-0.1 m of height, a few % of thrust.
TEST(Validation, GroundEffect) { expect_found(hidden(hv::Effect::kGroundEffect, 31, 100.0), hv::Effect::kGroundEffect, 0.25, 0.0); }
// Ground effect is a function of the height above ground: without h_agl, or hovering far above the ground, the tool
// must say it cannot identify it, not fit it (a thrust ratio at constant height is a collective trim offset).
TEST(Validation, GroundEffectNeedsHeightNearTheGround) {
  Rng rng(33);
  const auto truth = hv::draw_effect(hv::Effect::kGroundEffect, r50(), rng);
  hv::SyntheticSettings s;
  s.duration_s = 12.0;
  s.seed = 33;
  hv::ValidationOptions o;
  o.candidates = {hv::Effect::kGroundEffect};
  o.max_effects = 1;
  auto reason = [](const hv::ValidationResult& r) {
    for (const auto& u : r.not_identifiable_effects)
      if (u.name == "ground_effect") return u.reason;
    return std::string();
  };
  // At 10 m the hub is 7 rotor radii up: T_IGE/T_OGE - 1 < 0.2 % for any gain in the bounds.
  const auto high = hv::generate_record(r50(), truth, s);
  const auto r_high = hv::validate(high, r50(), o);
  EXPECT_NE(reason(r_high).find("near the ground"), std::string::npos) << reason(r_high);
  EXPECT_TRUE(r_high.findings.empty());
  // Low, but without a height channel.
  hv::adapt_flight(hv::Effect::kGroundEffect, s);
  hv::FlightRecord low = hv::generate_record(r50(), truth, s);
  low.present[hv::ch::h_agl] = false;
  low.output[hv::ch::h_agl].clear();
  const auto r_low = hv::validate(low, r50(), o);
  EXPECT_NE(reason(r_low).find("h_agl"), std::string::npos) << reason(r_low);
  EXPECT_TRUE(r_low.findings.empty());
}
TEST(Validation, Wind) { expect_found(hidden(hv::Effect::kWind, 32, 100.0), hv::Effect::kWind, 0.0, 0.5); }

// Issue 13: the model at Appendix A's literal E_MR = 0 (the listing's 0*2.25/12), the data from e = 2.25 in (r50).
// A start at a multiple of a zero base never moves; the starts cover the whole range, so the hinge offset is found.
// 20 % as the other single effects.
TEST(Validation, ZeroBaseHingeOffsetIsFound) {
  VehicleConfig model = r50();
  model.airframe[helisim::Param::E_MR] = 0.0;
  hv::SyntheticSettings s;
  s.duration_s = 24.0;
  s.sample_hz = 100.0;
  s.seed = 41;
  const auto r = validate_record(r50(), hv::nominal_extension(r50()), s, model);
  ASSERT_FALSE(r.findings.empty());
  EXPECT_EQ(r.findings[0].name, "hinge_offset");
  EXPECT_EQ(r.verdict, "explained");
  const double e = 2.25 * helisim::units::kInch;
  EXPECT_NEAR(value(r.findings[0], "hinge_offset_m"), e, 0.2 * e);
}

// Issue 13: sine dwells in one cyclic axis (b1), the collective held: its delay cannot show, so it is null with the
// reason, never the bound (0.4 s). No reported value lies at a bound of its range.
TEST(Validation, DelayOfAnUnmovedChannelIsNull) {
  hv::ExtensionValues truth = hv::nominal_extension(r50());
  for (int i = 0; i < helisim::kControlCount; ++i) truth[hv::ep::delay_coll_mr_s + i] = 0.1;
  hv::SyntheticSettings s;
  s.duration_s = 24.0;
  s.sample_hz = 100.0;
  s.seed = 42;
  s.doublets = false;
  s.excited = {{false, true, false, false}};
  s.held[helisim::cx::coll_mr] = true;
  const auto r = validate_record(r50(), truth, s, r50());
  const hv::Finding* f = find(r, "time_delay");
  ASSERT_NE(f, nullptr);
  EXPECT_TRUE(std::isnan(value(*f, "delay_coll_mr_s")));
  bool listed = false;
  for (const auto& u : f->not_identifiable)
    if (u.parameter == "delay_coll_mr_s") listed = u.reason.find("never moves") != std::string::npos;
  EXPECT_TRUE(listed);
  EXPECT_NEAR(value(*f, "delay_b1_s"), 0.1, 0.015);  // the excited axis: 1.5 samples at 100 Hz
  for (const auto& finding : r.findings)
    for (const auto& p : finding.parameters) {
      if (std::isnan(p.value)) continue;
      for (const auto& info : hv::extension_param_table())
        if (p.key == info.key) {
          EXPECT_GT(p.value, info.lower) << p.key;
          EXPECT_LT(p.value, info.upper) << p.key;
        }
    }
}

// Issue 13: a rigging error, the swashplate mixing rotated by 20 deg, is named control_phase with its angle (within
// 2 deg: 10 %, as the other single effects' 20 % halved for a parameter that the cyclic responses show directly).
TEST(Validation, ControlPhaseIsNamedWithItsAngle) {
  hv::ExtensionValues truth = hv::nominal_extension(r50());
  truth[hv::ep::control_phase_deg] = 20.0;
  hv::SyntheticSettings s;
  s.duration_s = 24.0;
  s.sample_hz = 100.0;
  s.seed = 43;
  const auto r = validate_record(r50(), truth, s, r50());
  ASSERT_FALSE(r.findings.empty());
  EXPECT_EQ(r.findings[0].name, "control_phase");
  EXPECT_EQ(r.verdict, "explained");
  EXPECT_NEAR(value(r.findings[0], "control_phase_deg"), 20.0, 2.0);
}

TEST(Validation, InputScale) { expect_found(hidden(hv::Effect::kInputScale, 44, 100.0), hv::Effect::kInputScale, 0.1, 0.0); }
// A gyro scale factor is found on the sensor side, from the kinematics (the attitudes are measured apart from the
// gyros), never as a vehicle effect. r's scale is fixed by the heading's large yaw motion: within 0.02, a quarter of
// the smallest drawn error (0.08), so a zero estimate fails. p's and q's only by the hover's small roll and pitch
// motion against the attitude noise (one sigma about 0.02 on the independent batches): within 0.04, half the smallest
// drawn error, so the estimate is nearer the truth than the base's zero.
TEST(Validation, SensorScale) {
  const Case c = hidden(hv::Effect::kSensorScale, 45, 100.0);
  const hv::Finding* f = find(c.result, "sensor_scale");
  ASSERT_NE(f, nullptr);
  EXPECT_EQ(c.result.verdict, "explained");
  EXPECT_EQ(f->evidence.rfind("data compatibility", 0), 0u) << f->evidence;
  EXPECT_NEAR(value(*f, "scale_p"), c.truth[hv::ep::gyro_scale_p], 0.04);
  EXPECT_NEAR(value(*f, "scale_q"), c.truth[hv::ep::gyro_scale_q], 0.04);
  EXPECT_NEAR(value(*f, "scale_r"), c.truth[hv::ep::gyro_scale_r], 0.02);
  for (const auto& other : c.result.findings) EXPECT_EQ(other.name, "sensor_scale");
  EXPECT_TRUE(c.result.tentative.empty());
}

// Without a heading channel r's scale cannot be told from the attitudes (it enters them only through the small-angle
// coupling): it is held, never reported as a number, and listed with its reason.
TEST(Validation, SensorScaleOfRNeedsTheHeading) {
  Rng rng(45);
  const hv::ExtensionValues truth = hv::draw_effect(hv::Effect::kSensorScale, r50(), rng);
  hv::SyntheticSettings s;
  s.duration_s = 24.0;
  s.seed = 45;
  hv::adapt_flight(hv::Effect::kSensorScale, s);
  std::string err;
  hv::FlightRecord rec = hv::generate_record(r50(), truth, s, &err);
  ASSERT_TRUE(err.empty()) << err;
  rec.present[hv::ch::psi] = false;
  rec.output[hv::ch::psi].clear();
  const auto r = hv::validate(rec, r50());
  ASSERT_TRUE(r.compatibility.valid);
  EXPECT_FALSE(r.compatibility.scale_identifiable[2]);
  EXPECT_TRUE(r.compatibility.scale_identifiable[0] && r.compatibility.scale_identifiable[1]);
  for (const auto* list : {&r.findings, &r.tentative})
    for (const auto& f : *list) {
      if (f.name != "sensor_scale") continue;
      EXPECT_TRUE(std::isnan(value(f, "scale_r")));
      ASSERT_EQ(f.not_identifiable.size(), 1u);
      EXPECT_EQ(f.not_identifiable[0].parameter, "scale_r");
      EXPECT_NE(f.not_identifiable[0].reason.find("heading"), std::string::npos);
    }
}
// Issue 13: the rotor speed off nominal (RPM_MR, drawn 4-10 % away): within 1 % of Omega, a quarter of the smallest
// drawn offset, so the found speed cannot be the nominal one.
TEST(Validation, RotorSpeed) { expect_found(hidden(hv::Effect::kRotorSpeed, 46, 100.0), hv::Effect::kRotorSpeed, 0.01, 0.0); }

TEST(Validation, TwoEffectsDelayAndPayload) {
  Rng rng(41);
  hv::ExtensionValues truth = hv::draw_effect(hv::Effect::kTimeDelay, r50(), rng);
  const auto p = hv::draw_effect(hv::Effect::kPayload, r50(), rng);
  for (int j : hv::effect_info(hv::Effect::kPayload).params) truth[j] = p[j];
  hv::SyntheticSettings s;
  s.duration_s = 24.0;
  s.seed = 41;
  const auto r = validate_record(r50(), truth, s, r50());
  ASSERT_NE(find(r, "payload"), nullptr);
  // Beside a payload, a first-order lag mimics the delays well enough to be taken first by the greedy selection; the
  // swap step (each accepted effect replaced by each runner-up, the set of lowest BIC kept) must recover the delays.
  ASSERT_NE(find(r, "time_delay"), nullptr);
  EXPECT_EQ(find(r, "actuator_lag"), nullptr);
  EXPECT_EQ(r.verdict, "explained");
  EXPECT_NEAR(value(*find(r, "payload"), "mass_kg"), truth[hv::ep::payload_mass_kg], 0.2 * truth[hv::ep::payload_mass_kg]);
  // With a payload beside it the per-channel delays trade against each other; their mean is within 0.03 s.
  double mean_est = 0, mean_truth = 0;
  for (const char* k : {"delay_coll_mr_s", "delay_b1_s", "delay_a1_s", "delay_coll_tr_s"})
    mean_est += value(*find(r, "time_delay"), k) / 4;
  for (int i = 0; i < 4; ++i) mean_truth += truth[hv::ep::delay_coll_mr_s + i] / 4;
  EXPECT_NEAR(mean_est, mean_truth, 0.03);
}

TEST(Validation, TwoEffectsYawDamperAndSensorBias) {
  Rng rng(42);
  hv::ExtensionValues truth = hv::draw_effect(hv::Effect::kYawDamper, r50(), rng);
  const auto b = hv::draw_effect(hv::Effect::kSensorBias, r50(), rng);
  for (int j : hv::effect_info(hv::Effect::kSensorBias).params) truth[j] = b[j];
  hv::SyntheticSettings s;
  s.duration_s = 24.0;
  s.seed = 42;
  const auto r = validate_record(r50(), truth, s, r50());
  ASSERT_NE(find(r, "yaw_damper"), nullptr);
  ASSERT_NE(find(r, "sensor_bias"), nullptr);
  EXPECT_NEAR(value(*find(r, "yaw_damper"), "gain_rad_per_rad_s"), truth[hv::ep::yaw_damper_gain_rad_per_rad_s],
              0.2 * truth[hv::ep::yaw_damper_gain_rad_per_rad_s]);
  EXPECT_NEAR(value(*find(r, "sensor_bias"), "bias_q_rad_s"), truth[hv::ep::bias_q_rad_s], 0.003);
}

// The thesis's finding (Table 7.1): the model is r50, the aircraft carries the 25 lbm avionics box, 3 in aft and 7 in
// down of the CG (the r50-avionics preset). Tolerances 10 % of the mass, 0.5 in aft, 2.5 in down: the vertical CG is
// seen only through the pendulum moments of the hub height, the weakest of the three, and at 10 Hz.
TEST(Validation, ThesisAvionicsBoxIsAPayload) {
  using namespace helisim::units;
  hv::SyntheticSettings s;
  s.duration_s = 24.0;
  s.sample_hz = 10.0;  // the thesis logged at 10 Hz
  s.seed = 7;
  const VehicleConfig avionics = *helisim::preset_vehicle("r50-avionics");
  const auto r = validate_record(avionics, hv::nominal_extension(avionics), s, r50());
  ASSERT_FALSE(r.findings.empty());
  EXPECT_EQ(r.findings[0].name, "payload");
  const hv::Finding& f = r.findings[0];
  const double mass_kg = 25.0 * kPound / (32.174 * kFoot);  // 25 lbm
  EXPECT_NEAR(value(f, "mass_kg"), mass_kg, 0.1 * mass_kg);
  EXPECT_NEAR(value(f, "cg_shift_aft_m"), 3.0 * kInch, 0.5 * kInch);
  EXPECT_NEAR(value(f, "cg_shift_down_m"), 7.0 * kInch, 2.5 * kInch);
  // The extended parameters are the avionics preset's weight and CG.
  EXPECT_NEAR(r.extended.airframe[helisim::Param::WT], avionics.airframe[helisim::Param::WT], 2.5);  // lb: 10 %
}

// ------------------------------------------------------------------------------------------------- bad records

TEST(Validation, CsvErrorsNameLineAndColumn) {
  auto err = [](const std::string& text) {
    const auto p = hv::parse_record_csv(text);
    return p.error ? std::to_string(p.error->line) + ":" + std::to_string(p.error->column) + " " + p.error->reason
                   : std::string("ok");
  };
  EXPECT_EQ(err("t,coll_mr,b1,a1,p,q,r\n0,0,0,0,0,0,0\n"), "1:0 missing input column 'coll_tr'");
  EXPECT_EQ(err("t,coll_mr,b1,a1,coll_tr,p\n0,0,0,0,0,0\n1,0,0,0,0,nan\n"), "3:6 value is not finite");
  EXPECT_EQ(err("t,coll_mr,b1,a1,coll_tr,p\n0,0,0,0,0,0\n0,0,0,0,0,0\n"), "3:1 time does not increase");
  EXPECT_EQ(err("t,coll_mr,b1,a1,coll_tr,p\n0,0,0,0,0,x\n"), "2:6 'x' is not a number");
  EXPECT_EQ(err("t,coll_mr,b1,a1,coll_tr,p\n0,0,0\n"), "2:4 expected 6 fields, found 3");
  EXPECT_EQ(err("t,coll_mr,b1,a1,coll_tr,speed\n"), "1:6 unknown column 'speed'");
  EXPECT_EQ(err("# units: metric\n"), "1:0 units must be 'si' or 'english', not 'metric'");
  // English units: ft/s become m/s.
  const auto p = hv::parse_record_csv("# units: english\nt,coll_mr,b1,a1,coll_tr,u,p\n0,0,0,0,0,10,0.5\n");
  ASSERT_FALSE(p.error);
  EXPECT_DOUBLE_EQ(p.record.output[hv::ch::u][0], 10 * helisim::units::kFoot);
  EXPECT_DOUBLE_EQ(p.record.output[hv::ch::p][0], 0.5);  // rates are not lengths
}

TEST(Validation, UnusableRecordsAreNotIdentifiable) {
  hv::SyntheticSettings s;
  s.duration_s = 24.0;
  s.sample_hz = 10.0;
  s.seed = 3;
  const auto rec = hv::generate_record(r50(), hv::nominal_extension(r50()), s);
  // Too short.
  hv::FlightRecord short_rec = rec;
  short_rec.time_s.resize(20);
  for (auto& v : short_rec.input_rad) v.resize(20);
  for (auto& v : short_rec.output) if (!v.empty()) v.resize(20);
  EXPECT_EQ(hv::validate(short_rec, r50()).verdict, "not_identifiable");
  // A required channel missing.
  hv::FlightRecord no_q = rec;
  no_q.present[hv::ch::q] = false;
  no_q.output[hv::ch::q].clear();
  const auto r_no_q = hv::validate(no_q, r50());
  EXPECT_EQ(r_no_q.verdict, "not_identifiable");
  EXPECT_NE(r_no_q.message.find("q"), std::string::npos);
  // NaN in a channel.
  hv::FlightRecord nan_rec = rec;
  nan_rec.output[hv::ch::p][50] = NAN;
  EXPECT_EQ(hv::validate(nan_rec, r50()).verdict, "not_identifiable");
  // No excitation: the inputs held at their start.
  hv::FlightRecord still = rec;
  for (auto& v : still.input_rad) std::fill(v.begin(), v.end(), v.front());
  const auto r_still = hv::validate(still, r50());
  EXPECT_EQ(r_still.verdict, "not_identifiable");
  EXPECT_TRUE(r_still.findings.empty());
}

// The record's noise levels against the synthetic generator's white noise (rates 0.005 rad/s, angles 0.002 rad,
// velocities 0.03 m/s). At 100 Hz the third differences hold the noise alone: each channel's estimate within 10 %
// (the estimator's relative scatter over 2400 samples is about 2 %) and resolved. At 10 Hz, as the thesis logged,
// the hover's yaw motion leaks into r's third differences: r is listed as not resolved, its estimate well above the
// true level (by more than half), so its cost is only a lower bound on its misfit.
TEST(Validation, NoiseLevelsAndWhetherTheRecordResolvesThem) {
  const double truth[] = {0.03, 0.03, 0.03, 0.005, 0.005, 0.005, 0.002, 0.002};  // u v w p q r phi theta
  for (double hz : {100.0, 10.0}) {
    hv::SyntheticSettings s;
    s.duration_s = 24.0;
    s.sample_hz = hz;
    s.seed = 34;
    const auto r = hv::validate(hv::generate_record(r50(), hv::nominal_extension(r50()), s), r50());
    ASSERT_EQ(r.channels.size(), 8u);
    for (std::size_t c = 0; c < r.channels.size(); ++c) {
      const auto& ch = r.channels[c];
      std::printf("%g Hz %s: noise %.4g, ratio %.3g, %s\n", hz, ch.channel.c_str(), ch.noise_sigma, ch.noise_ratio,
                  ch.noise_resolved ? "resolved" : "not resolved");
      if (hz == 100.0) {
        EXPECT_NEAR(ch.noise_sigma, truth[c], 0.1 * truth[c]) << ch.channel;
        EXPECT_TRUE(ch.noise_resolved) << ch.channel;
      }
    }
    const bool r_unresolved = std::find(r.unresolved_noise_channels.begin(), r.unresolved_noise_channels.end(), "r") !=
                              r.unresolved_noise_channels.end();
    if (hz == 100.0) {
      EXPECT_TRUE(r.unresolved_noise_channels.empty());
    } else {
      EXPECT_TRUE(r_unresolved);
      EXPECT_GT(r.channels[5].noise_sigma, 1.5 * truth[5]);
    }
  }
}
