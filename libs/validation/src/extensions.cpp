#include "helisim/validation/extensions.hpp"

#include <cmath>
#include <limits>

#include "helisim/flight_model/constants.hpp"
#include "helisim/flight_model/units.hpp"

namespace helisim::validation {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// True when any of the effect's values differs from the base's.
bool differs(Effect e, const ExtensionValues& ext, const ExtensionValues& nominal) {
  for (int j : effect_info(e).params)
    if (ext[j] != nominal[j]) return true;
  return false;
}

}  // namespace

const std::array<ExtensionParamInfo, kExtensionParamCount>& extension_param_table() {
  // Bounds: what a small helicopter's avionics, servos and payloads plausibly do (Sec. 7.1-7.3 of the thesis).
  static const std::array<ExtensionParamInfo, kExtensionParamCount> t = {{
      {"delay_coll_mr_s", 0.0, 0.4, cx::coll_mr},
      {"delay_b1_s", 0.0, 0.4, cx::b1},
      {"delay_a1_s", 0.0, 0.4, cx::a1},
      {"delay_coll_tr_s", 0.0, 0.4, cx::coll_tr},
      {"time_constant_s", 0.0, 0.3},
      {"gain_rad_per_rad_s", 0.0, 1.0},
      {"mass_kg", 0.0, 30.0},
      {"cg_shift_aft_m", -0.2, 0.2},
      {"cg_shift_down_m", -0.3, 0.3},
      {"hinge_offset_m", 0.0, 0.4},
      {"k_mr_ratio", 0.0, 1.5},
      {"k_beta_ratio", 0.0, 1.5},
      {"ix_kg_m2", 0.1, 20.0},
      {"iy_kg_m2", 0.1, 20.0},
      {"iz_kg_m2", 0.1, 20.0},
      {"cutoff_hz", 0.5, 50.0},
      {"bias_p_rad_s", -0.2, 0.2},
      {"bias_q_rad_s", -0.2, 0.2},
      {"bias_r_rad_s", -0.2, 0.2},
      {"gain_ratio", 0.0, 3.0},
      {"wind_north_m_s", -10.0, 10.0},
      {"wind_east_m_s", -10.0, 10.0},
      {"control_phase_deg", -45.0, 45.0},
      {"input_scale_coll_mr", 0.5, 1.5, cx::coll_mr},
      {"input_scale_b1", 0.5, 1.5, cx::b1},
      {"input_scale_a1", 0.5, 1.5, cx::a1},
      {"input_scale_coll_tr", 0.5, 1.5, cx::coll_tr},
      {"scale_p", -0.3, 0.3},
      {"scale_q", -0.3, 0.3},
      {"scale_r", -0.3, 0.3},
      // The main rotor's speed: 70-105 rad/s (670-1000 rpm) about the R-50's 91.1 (870 rpm, Appendix A RPM_MR), a
      // governor set point or a droop of up to -23 %/+15 % (the rotor-speed state of libs/powertrain flies the same).
      {"rotor_speed_rad_s", 70.0, 105.0},
  }};
  return t;
}

const std::array<EffectInfo, kEffectCount>& effect_table() {
  static const std::array<EffectInfo, kEffectCount> t = {{
      {Effect::kTimeDelay, "time_delay", {ep::delay_coll_mr_s, ep::delay_b1_s, ep::delay_a1_s, ep::delay_coll_tr_s}, false},
      {Effect::kActuatorLag, "actuator_lag", {ep::actuator_time_constant_s}, false},
      {Effect::kYawDamper, "yaw_damper", {ep::yaw_damper_gain_rad_per_rad_s}, false},
      {Effect::kPayload, "payload", {ep::payload_mass_kg, ep::payload_cg_shift_aft_m, ep::payload_cg_shift_down_m}, false},
      {Effect::kHingeOffset, "hinge_offset", {ep::hinge_offset_m}, false},
      {Effect::kFlybarMixing, "flybar_mixing", {ep::k_mr, ep::k_beta}, false},
      {Effect::kInertia, "inertia", {ep::ix_kg_m2, ep::iy_kg_m2, ep::iz_kg_m2}, false},
      {Effect::kSensorFilter, "sensor_filter", {ep::sensor_cutoff_hz}, true},
      {Effect::kSensorBias, "sensor_bias", {ep::bias_p_rad_s, ep::bias_q_rad_s, ep::bias_r_rad_s}, true},
      {Effect::kGroundEffect, "ground_effect", {ep::ground_effect_gain}, false},
      {Effect::kWind, "wind", {ep::wind_north_m_s, ep::wind_east_m_s}, false},
      {Effect::kControlPhase, "control_phase", {ep::control_phase_deg}, false},
      {Effect::kInputScale, "input_scale",
       {ep::input_scale_coll_mr, ep::input_scale_b1, ep::input_scale_a1, ep::input_scale_coll_tr}, false},
      {Effect::kSensorScale, "sensor_scale", {ep::gyro_scale_p, ep::gyro_scale_q, ep::gyro_scale_r}, true},
      {Effect::kRotorSpeed, "rotor_speed", {ep::rotor_speed_rad_s}, false},
  }};
  return t;
}

const EffectInfo& effect_info(Effect e) { return effect_table()[static_cast<int>(e)]; }

bool find_effect(const std::string& name, Effect& out) {
  for (const auto& info : effect_table())
    if (name == info.name) {
      out = info.effect;
      return true;
    }
  return false;
}

ExtensionValues nominal_extension(const VehicleConfig& base) {
  using namespace units;
  ExtensionValues v{};
  const auto& a = base.sections.actuators;
  if (a.enabled) {
    double lag = 0.0;
    for (int i = 0; i < kControlCount; ++i) {
      v[ep::delay_coll_mr_s + i] = a.servo[i].delay_s;
      if (a.servo[i].order == actuators::LagOrder::kFirst) lag += a.servo[i].time_constant_s / kControlCount;
    }
    v[ep::actuator_time_constant_s] = lag;
  }
  v[ep::control_phase_deg] = a.control_phase_deg;
  for (int i = 0; i < kControlCount; ++i) v[ep::input_scale_coll_mr + i] = a.input_scale[i];
  v[ep::yaw_damper_gain_rad_per_rad_s] = a.yaw_damper.enabled ? a.yaw_damper.gain_rad_per_rad_s : 0.0;
  const ParameterSet& p = base.airframe;
  v[ep::hinge_offset_m] = p[Param::E_MR] * kFoot;
  v[ep::k_mr] = p[Param::K_MR];
  v[ep::k_beta] = p[Param::K_BETA];
  v[ep::ix_kg_m2] = p[Param::IX] * kSlugFoot2;
  v[ep::iy_kg_m2] = p[Param::IY] * kSlugFoot2;
  v[ep::iz_kg_m2] = p[Param::IZ] * kSlugFoot2;
  v[ep::rotor_speed_rad_s] = p[Param::RPM_MR] * kPi / 30.0;
  const auto& gyro = base.sections.sensors.gyro;
  v[ep::sensor_cutoff_hz] = gyro.lowpass_cutoff_hz > 0.0 ? gyro.lowpass_cutoff_hz : kInf;
  for (int i = 0; i < 3; ++i) v[ep::bias_p_rad_s + i] = gyro.bias[i];
  for (int i = 0; i < 3; ++i) v[ep::gyro_scale_p + i] = gyro.scale_factor[i];
  const auto& ge = base.sections.ground_effect;
  v[ep::ground_effect_gain] = ge.enabled ? ge.image_gain : 0.0;
  // The wind blows toward direction_from + pi.
  const auto& w = base.sections.wind.steady;
  v[ep::wind_north_m_s] = w.speed_20ft_m_s * std::cos(w.direction_from_rad + kPi);
  v[ep::wind_east_m_s] = w.speed_20ft_m_s * std::sin(w.direction_from_rad + kPi);
  return v;
}

VehicleConfig apply_extension(const VehicleConfig& base, const ExtensionValues& ext) {
  using namespace units;
  const ExtensionValues nominal = nominal_extension(base);
  VehicleConfig c = base;
  auto& a = c.sections.actuators;
  const bool delay = differs(Effect::kTimeDelay, ext, nominal), lag = differs(Effect::kActuatorLag, ext, nominal);
  if ((delay || lag) && !a.enabled) {
    a.enabled = true;
    for (auto& s : a.servo) {
      s.order = actuators::LagOrder::kNone;
      s.rate_limit_rad_s = 0.0;
      s.min_rad = -1.0;
      s.max_rad = 1.0;
      s.free_play_rad = 0.0;
      s.delay_s = 0.0;
    }
  }
  for (int i = 0; i < kControlCount; ++i) {
    auto& s = a.servo[i];
    if (delay) s.delay_s = ext[ep::delay_coll_mr_s + i];
    if (lag) {
      const double tau = ext[ep::actuator_time_constant_s];
      s.order = tau > 0.0 ? actuators::LagOrder::kFirst : actuators::LagOrder::kNone;
      if (tau > 0.0) s.time_constant_s = tau;
    }
  }
  if (differs(Effect::kControlPhase, ext, nominal)) a.control_phase_deg = ext[ep::control_phase_deg];
  if (differs(Effect::kInputScale, ext, nominal))
    for (int i = 0; i < kControlCount; ++i) a.input_scale[i] = ext[ep::input_scale_coll_mr + i];
  if (differs(Effect::kYawDamper, ext, nominal)) {
    if (!a.yaw_damper.enabled) {
      a.yaw_damper.enabled = true;
      a.yaw_damper.authority_rad = 1.0;
      a.yaw_damper.washout_time_constant_s = 0.0;
    }
    a.yaw_damper.gain_rad_per_rad_s = ext[ep::yaw_damper_gain_rad_per_rad_s];
  }
  ParameterSet& p = c.airframe;
  if (differs(Effect::kPayload, ext, nominal)) {
    // The combined weight and the shifted CG (Table 7.1), stations in inches, waterlines positive up.
    p[Param::WT] += ext[ep::payload_mass_kg] * p[Param::G] * kFoot / kPound;
    p[Param::FS_CG] += ext[ep::payload_cg_shift_aft_m] / kInch;
    p[Param::WL_CG] -= ext[ep::payload_cg_shift_down_m] / kInch;
  }
  if (differs(Effect::kHingeOffset, ext, nominal)) p[Param::E_MR] = ext[ep::hinge_offset_m] / kFoot;
  if (differs(Effect::kFlybarMixing, ext, nominal)) {
    p[Param::K_MR] = ext[ep::k_mr];
    p[Param::K_BETA] = ext[ep::k_beta];
  }
  if (differs(Effect::kInertia, ext, nominal)) {
    p[Param::IX] = ext[ep::ix_kg_m2] / kSlugFoot2;
    p[Param::IY] = ext[ep::iy_kg_m2] / kSlugFoot2;
    p[Param::IZ] = ext[ep::iz_kg_m2] / kSlugFoot2;
  }
  if (differs(Effect::kRotorSpeed, ext, nominal)) {
    // The tail rotor is geared to the main rotor: its speed moves with it.
    const double rpm = ext[ep::rotor_speed_rad_s] * 30.0 / kPi;
    p[Param::RPM_TR] *= rpm / p[Param::RPM_MR];
    p[Param::RPM_MR] = rpm;
  }
  auto& gyro = c.sections.sensors.gyro;
  if (differs(Effect::kSensorFilter, ext, nominal)) {
    const double fc = ext[ep::sensor_cutoff_hz];
    gyro.lowpass_cutoff_hz = std::isfinite(fc) && fc > 0.0 ? fc : 0.0;
  }
  if (differs(Effect::kSensorBias, ext, nominal))
    for (int i = 0; i < 3; ++i) gyro.bias[i] = ext[ep::bias_p_rad_s + i];
  if (differs(Effect::kSensorScale, ext, nominal))
    for (int i = 0; i < 3; ++i) gyro.scale_factor[i] = ext[ep::gyro_scale_p + i];
  if (differs(Effect::kGroundEffect, ext, nominal)) {
    const double k = ext[ep::ground_effect_gain];
    c.sections.ground_effect.enabled = k > 0.0;
    if (k > 0.0) c.sections.ground_effect.image_gain = k;
  }
  if (differs(Effect::kWind, ext, nominal)) {
    // validate's wind is uniform: the same at every height.
    auto& w = c.sections.wind.steady;
    const double north = ext[ep::wind_north_m_s], east = ext[ep::wind_east_m_s];
    w.speed_20ft_m_s = std::hypot(north, east);
    w.direction_from_rad = w.speed_20ft_m_s > 0.0 ? std::atan2(east, north) + kPi : 0.0;
    w.shear = false;
  }
  return c;
}

std::string replay_refusal(const VehicleConfig& config) {
  if (config.sections.wind.turbulence.enabled)
    return "wind.turbulence.enabled: Dryden turbulence is a random process, so a record cannot be replayed against "
           "it sample by sample; validate needs a deterministic plant (set it to false)";
  return {};
}

}  // namespace helisim::validation
