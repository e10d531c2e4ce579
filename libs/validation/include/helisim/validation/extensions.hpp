#pragma once
/// @file extensions.hpp
/// The candidate model extensions that `helisim validate` fits to flight data. Every one is a key of the vehicle's
/// configuration (parameter_file/vehicle.hpp), so that the model validate fits is the plant every command flies
/// (libs/plant) and what it finds is a parameter file that `--params` reads back. The mapping goes both ways:
/// nominal_extension() reads the values out of a configuration, apply_extension() writes them into it.
///
/// | effect          | parameters                                  | configuration keys                                   |
/// |-----------------|---------------------------------------------|------------------------------------------------------|
/// | `time_delay`    | delay_{coll_mr,b1,a1,coll_tr}_s             | [actuators] enabled, [actuators.CH] delay_s          |
/// | `actuator_lag`  | time_constant_s                             | [actuators.CH] order = 1, time_constant_s (all four) |
/// | `yaw_damper`    | gain_rad_per_rad_s                          | [actuators.yaw_damper] enabled, gain_rad_per_rad_s   |
/// | `payload`       | mass_kg, cg_shift_aft_m, cg_shift_down_m    | WT, FS_CG, WL_CG (Table 7.1's avionics box)          |
/// | `hinge_offset`  | hinge_offset_m                              | E_MR (Eq. 5.22-5.23)                                 |
/// | `flybar_mixing` | k_mr_ratio, k_beta_ratio                    | K_MR, K_BETA (Eq. 5.16-5.17)                         |
/// | `inertia`       | ix_kg_m2, iy_kg_m2, iz_kg_m2                | IX, IY, IZ                                           |
/// | `sensor_filter` | cutoff_hz                                   | [sensors.gyro] lowpass_cutoff_hz                     |
/// | `sensor_bias`   | bias_{p,q,r}_rad_s                          | [sensors.gyro] bias = [p, q, r]                      |
/// | `ground_effect` | gain_ratio (the image strength k)           | [ground_effect] enabled, image_gain                  |
/// | `wind`          | wind_north_m_s, wind_east_m_s               | [wind] speed_20ft_m_s, direction_from_rad, shear = false |
/// | `control_phase` | control_phase_deg                           | [actuators] control_phase_deg (swashplate phasing)   |
/// | `input_scale`   | input_scale_{coll_mr,b1,a1,coll_tr}         | [actuators.CH] input_scale (servo throw, gearing)    |
/// | `sensor_scale`  | scale_{p,q,r}                               | [sensors.gyro] scale_factor = [p, q, r]              |
/// | `rotor_speed`   | rotor_speed_rad_s (Omega of the main rotor) | RPM_MR, and RPM_TR geared with it (Appendix A)       |
///
/// When the base configuration has the actuators off, a found delay or lag flies on ideal servos (order 0, no rate
/// limit, limits +-1 rad, no free play), so that only the found effect is added; a yaw damper that the base lacks gets
/// the authority 1 rad (the command bound), so that it does not clip what is fitted. The plant applies the damper
/// ahead of the servo, coll_TR' = coll_TR - K sign(dr'/dcoll_TR) r, so a positive gain damps.
///
/// The delay is thesis Sec. 7.2 (Eq. 7.7: phase -w T_d; Table 7.2 found 0.31 s), the lag and the damper Sec. 7.1-7.3,
/// the ground effect Cheeseman & Bennett (1955, ARC R&M 3021), T_IGE/T_OGE = 1/(1 - k (R/4z)^2), with z the hub height
/// from the record's height channel. SI everywhere; parameter keys end in their unit.

#include <array>
#include <string>
#include <vector>

#include "helisim/parameter_file/vehicle.hpp"

namespace helisim::validation {

enum class Effect : int {
  kTimeDelay, kActuatorLag, kYawDamper, kPayload, kHingeOffset, kFlybarMixing, kInertia,
  kSensorFilter, kSensorBias, kGroundEffect, kWind, kControlPhase, kInputScale, kSensorScale, kRotorSpeed, kCount
};
inline constexpr int kEffectCount = static_cast<int>(Effect::kCount);

/// Flat index of every extension parameter (all effects together).
namespace ep {
enum : int {
  delay_coll_mr_s, delay_b1_s, delay_a1_s, delay_coll_tr_s,
  actuator_time_constant_s,
  yaw_damper_gain_rad_per_rad_s,
  payload_mass_kg, payload_cg_shift_aft_m, payload_cg_shift_down_m,
  hinge_offset_m,
  k_mr, k_beta,
  ix_kg_m2, iy_kg_m2, iz_kg_m2,
  sensor_cutoff_hz,
  bias_p_rad_s, bias_q_rad_s, bias_r_rad_s,
  ground_effect_gain,
  wind_north_m_s, wind_east_m_s,
  control_phase_deg,
  input_scale_coll_mr, input_scale_b1, input_scale_a1, input_scale_coll_tr,
  gyro_scale_p, gyro_scale_q, gyro_scale_r,
  rotor_speed_rad_s,
  kCount
};
}  // namespace ep
inline constexpr int kExtensionParamCount = ep::kCount;

/// A fitted parameter: its report key (ends in the unit), the bounds of the fit (its whole physical range: the fit's
/// starts are spread over it, whatever the base's value), and the control channel it acts through (-1: none), whose
/// excitation decides whether the record can show it.
struct ExtensionParamInfo {
  const char* key;
  double lower, upper;
  int channel = -1;
};

struct EffectInfo {
  Effect effect;
  const char* name;           ///< "time_delay", ...
  std::vector<int> params;    ///< indices into ep
  bool sensor_side;           ///< identified from kinematic consistency, not from the vehicle response
};

const std::array<ExtensionParamInfo, kExtensionParamCount>& extension_param_table();
const std::array<EffectInfo, kEffectCount>& effect_table();
const EffectInfo& effect_info(Effect e);
/// Effect by name; false when unknown.
bool find_effect(const std::string& name, Effect& out);

using ExtensionValues = std::array<double, kExtensionParamCount>;

/// The extension values a configuration already has (the "nothing added" point of a fit): its servo delays and
/// first-order time constant (0 with the actuators off), its damper gain (0 when off), payload 0, E_MR, K_MR,
/// K_BETA and the inertias in SI, the main rotor's speed RPM_MR in rad/s, the gyro low-pass (+inf: none) and bias, the ground effect's image gain (0 when
/// off), and the [wind] table's 20 ft wind as north and east components.
ExtensionValues nominal_extension(const VehicleConfig& base);

/// The configuration with the extension written into it. An effect whose values equal the base's nominal ones is not
/// written, so apply_extension(base, nominal_extension(base)) is base, key for key; nominal_extension() of the result
/// gives back every written effect's values (payload excepted: it becomes WT, FS_CG and WL_CG).
VehicleConfig apply_extension(const VehicleConfig& base, const ExtensionValues& ext);

/// Empty when the configuration's plant can be replayed against a record, else "key: reason" (turbulence is a
/// random process: no record can be compared sample by sample with it).
std::string replay_refusal(const VehicleConfig& config);

}  // namespace helisim::validation
