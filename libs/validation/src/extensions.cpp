#include "helisim/validation/extensions.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "helisim/flight_model/ground_effect.hpp"
#include "helisim/flight_model/units.hpp"

namespace helisim::validation {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kTwoPi = 6.283185307179586;
}  // namespace

const std::array<ExtensionParamInfo, kExtensionParamCount>& extension_param_table() {
  // Bounds: what a small helicopter's avionics, servos and payloads plausibly do (Sec. 7.1-7.3 of the thesis).
  static const std::array<ExtensionParamInfo, kExtensionParamCount> t = {{
      {"delay_coll_mr_s", 0.0, 0.4, false, 0.0},
      {"delay_b1_s", 0.0, 0.4, false, 0.0},
      {"delay_a1_s", 0.0, 0.4, false, 0.0},
      {"delay_coll_tr_s", 0.0, 0.4, false, 0.0},
      {"time_constant_s", 0.0, 0.3, false, 0.0},
      {"gain_rad_per_rad_s", 0.0, 1.0, false, 0.0},
      {"mass_kg", 0.0, 30.0, false, 0.0},
      {"cg_shift_aft_m", -0.2, 0.2, false, 0.0},
      {"cg_shift_down_m", -0.3, 0.3, false, 0.0},
      {"hinge_offset_m", 0.0, 0.4, true, 0.0},
      {"k_mr_ratio", 0.0, 1.5, true, 0.0},
      {"k_beta_ratio", 0.0, 1.5, true, 0.0},
      {"ix_kg_m2", 0.1, 20.0, true, 0.0},
      {"iy_kg_m2", 0.1, 20.0, true, 0.0},
      {"iz_kg_m2", 0.1, 20.0, true, 0.0},
      {"cutoff_hz", 0.5, 50.0, false, kInf},
      {"bias_p_rad_s", -0.2, 0.2, false, 0.0},
      {"bias_q_rad_s", -0.2, 0.2, false, 0.0},
      {"bias_r_rad_s", -0.2, 0.2, false, 0.0},
      {"gain_ratio", 0.0, 3.0, false, 0.0},
      {"wind_north_m_s", -10.0, 10.0, false, 0.0},
      {"wind_east_m_s", -10.0, 10.0, false, 0.0},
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

ExtensionValues nominal_extension(const ParameterSet& base) {
  ExtensionValues v{};
  const auto& t = extension_param_table();
  for (int i = 0; i < kExtensionParamCount; ++i) v[i] = t[i].nominal;
  v[ep::hinge_offset_m] = base[Param::E_MR] * units::kFoot;
  v[ep::k_mr] = base[Param::K_MR];
  v[ep::k_beta] = base[Param::K_BETA];
  v[ep::ix_kg_m2] = base[Param::IX] * units::kSlugFoot2;
  v[ep::iy_kg_m2] = base[Param::IY] * units::kSlugFoot2;
  v[ep::iz_kg_m2] = base[Param::IZ] * units::kSlugFoot2;
  return v;
}

ParameterSet apply_to_parameters(const ParameterSet& base, const ExtensionValues& ext) {
  using namespace units;
  ParameterSet p = base;
  // Payload: the combined weight and the shifted CG (Table 7.1), stations in inches, waterlines positive up.
  p[Param::WT] = base[Param::WT] + ext[ep::payload_mass_kg] * base[Param::G] * kFoot / kPound;
  p[Param::FS_CG] = base[Param::FS_CG] + ext[ep::payload_cg_shift_aft_m] / kInch;
  p[Param::WL_CG] = base[Param::WL_CG] - ext[ep::payload_cg_shift_down_m] / kInch;
  p[Param::E_MR] = ext[ep::hinge_offset_m] / kFoot;
  p[Param::K_MR] = ext[ep::k_mr];
  p[Param::K_BETA] = ext[ep::k_beta];
  p[Param::IX] = ext[ep::ix_kg_m2] / kSlugFoot2;
  p[Param::IY] = ext[ep::iy_kg_m2] / kSlugFoot2;
  p[Param::IZ] = ext[ep::iz_kg_m2] / kSlugFoot2;
  return p;
}

double yaw_control_sign(const Model& model, const Environment& env, const StateVector& x, const ControlVector& u) {
  StateVector f_plus, f_minus;
  ControlVector up = u, um = u;
  up[cx::coll_tr] += 1e-4;
  um[cx::coll_tr] -= 1e-4;
  derivatives(model, x, up, env, f_plus);
  derivatives(model, x, um, env, f_minus);
  return f_plus[sx::r] - f_minus[sx::r] >= 0.0 ? 1.0 : -1.0;
}

PlantConfig build_plant(const ParameterSet& base, const ModelOptions& options, const ExtensionValues& ext, double dt_s) {
  PlantConfig c;
  c.model = build_model(apply_to_parameters(base, ext), options);
  c.env = default_environment(c.model);
  c.ground_effect_gain = ext[ep::ground_effect_gain];
  c.rotor_radius_m = c.model.main_rotor.radius_m;
  c.hub_above_cg_m = c.model.hub.above_m;
  c.env.wind_ned_m_s = Eigen::Vector3d(ext[ep::wind_north_m_s], ext[ep::wind_east_m_s], 0.0);
  c.dt_s = dt_s;
  c.delay_s = {ext[ep::delay_coll_mr_s], ext[ep::delay_b1_s], ext[ep::delay_a1_s], ext[ep::delay_coll_tr_s]};
  c.actuator_time_constant_s = ext[ep::actuator_time_constant_s];
  // The damper opposes the yaw rate whatever the rotor's direction: its sign is that of -dr'/dcoll_tr.
  const double sign = yaw_control_sign(c.model, c.env, StateVector::Zero(), ControlVector::Zero());
  c.yaw_damper_gain = -sign * ext[ep::yaw_damper_gain_rad_per_rad_s];
  const double fc = ext[ep::sensor_cutoff_hz];
  c.sensor_time_constant_s = std::isfinite(fc) && fc > 0.0 ? 1.0 / (kTwoPi * fc) : 0.0;
  c.rate_bias_rad_s = Eigen::Vector3d(ext[ep::bias_p_rad_s], ext[ep::bias_q_rad_s], ext[ep::bias_r_rad_s]);
  return c;
}

double plant_ground_effect_ratio(const PlantConfig& c, double height_agl_m) {
  if (!(c.ground_effect_gain > 0.0) || !std::isfinite(height_agl_m)) return 1.0;
  // The image-source term (R/4z)^2 of Cheeseman-Bennett, from the flight model's hover ratio 1/(1 - (R/4z)^2).
  const double image2 = 1.0 - 1.0 / ground_effect_thrust_ratio(height_agl_m + c.hub_above_cg_m, c.rotor_radius_m);
  return 1.0 / (1.0 - std::min(c.ground_effect_gain * image2, 0.9));
}

void reset_plant(const PlantConfig&, PlantState& s, const StateVector& x, const ControlVector& command) {
  s.x = x;
  for (auto& h : s.history) h = command;
  s.head = 0;
  s.actuator = command;
  s.last_applied = command;
  s.filtered_rates = x.segment<3>(sx::p);
}

void plant_step(const PlantConfig& c, PlantState& s, const ControlVector& command) {
  s.head = (s.head + 1) % kDelayCapacity;
  s.history[s.head] = command;
  // Delay line: linear interpolation between the stored commands around t - T_d.
  ControlVector delayed;
  for (int i = 0; i < kControlCount; ++i) {
    const double lag_steps = std::min(c.delay_s[i] / c.dt_s, static_cast<double>(kDelayCapacity - 2));
    const int whole = static_cast<int>(std::floor(lag_steps));
    const double frac = lag_steps - whole;
    const auto& newer = s.history[(s.head - whole + kDelayCapacity) % kDelayCapacity];
    const auto& older = s.history[(s.head - whole - 1 + 2 * kDelayCapacity) % kDelayCapacity];
    delayed[i] = (1.0 - frac) * newer[i] + frac * older[i];
  }
  // First-order actuator, exact discretisation for a command held over the step.
  if (c.actuator_time_constant_s > 1e-6) {
    const double a = std::exp(-c.dt_s / c.actuator_time_constant_s);
    s.actuator = a * s.actuator + (1.0 - a) * delayed;
  } else {
    s.actuator = delayed;
  }
  ControlVector applied = s.actuator;
  applied[cx::coll_tr] += c.yaw_damper_gain * s.x[sx::r];
  s.last_applied = applied;
  if (c.ground_effect_gain > 0.0 && std::isfinite(s.height_agl_m)) {
    Environment env = c.env;
    env.ground_effect_thrust_ratio = plant_ground_effect_ratio(c, s.height_agl_m);
    step_rk4(c.model, applied, env, c.dt_s, 1, s.x);
  } else {
    step_rk4(c.model, applied, c.env, c.dt_s, 1, s.x);
  }
  const Eigen::Vector3d rates = s.x.segment<3>(sx::p);
  if (c.sensor_time_constant_s > 1e-6) {
    const double a = std::exp(-c.dt_s / c.sensor_time_constant_s);
    s.filtered_rates = a * s.filtered_rates + (1.0 - a) * rates;
  } else {
    s.filtered_rates = rates;
  }
}

Eigen::Vector3d measured_rates(const PlantConfig& c, const PlantState& s) { return s.filtered_rates + c.rate_bias_rad_s; }

}  // namespace helisim::validation
