#pragma once
/// @file extensions.hpp
/// The library of candidate model extensions that `helisim validate` fits to flight data, and the "plant": the
/// nominal flight model wrapped by those extensions. The same plant serves the replay of a record (validation) and
/// the synthetic records of the tests, so that an effect hidden in a record is exactly an effect the tool can name.
///
/// Every extension is a wrapper around the unchanged derivatives()/step_rk4() of libs/flight_model:
///
/// - `time_delay`:    u_applied,i(t) = u_cmd,i(t - T_d,i), one pure delay per input channel (thesis Sec. 7.2, Eq. 7.7:
///                    phase -w T_d; Table 7.2 found 0.31 s).
/// - `actuator_lag`:  tau du_applied/dt = u_cmd - u_applied on all four channels (servo as first-order system, Sec. 7.1).
/// - `yaw_damper`:    coll_tr = coll_tr,cmd + s K_r r, the tail gyro of the real R-50 (Sec. 7.3), s chosen so that K_r > 0
///                    damps (s = -sign(N_coll_tr)).
/// - `payload`:       WT += m, FS_CG += dx, WL_CG -= dz (Table 7.1's avionics box: 25 lbm, 3 in aft, 7 in down).
/// - `hinge_offset`:  E_MR (effective flap hinge offset, Eq. 5.22-5.23).
/// - `flybar_mixing`: K_MR, K_BETA (Eq. 5.16-5.17).
/// - `inertia`:       IX, IY, IZ.
/// - `sensor_filter`: first-order low-pass on the rate gyros, p_m' = 2 pi f_c (p - p_m) (the anti-aliasing filter the
///                    thesis found, Sec. 7.2).
/// - `sensor_bias`:   p_m = p + b_p, q_m = q + b_q, r_m = r + b_r.
/// - `ground_effect`: T_IGE / T_OGE = 1 / (1 - k (R / 4z)^2), Cheeseman & Bennett (1955, ARC R&M 3021) with a fitted
///                    image strength k (k = 1 is their source model, 0 no ground), z the hub height above ground from
///                    the record's height channel (PlantState::height_agl_m plus the hub above the CG). Below z = R/2
///                    the ratio is held (flight_model/ground_effect.hpp). A function of height, so that it is told apart
///                    from a collective trim offset by the height excursions near the ground.
/// - `wind`:          steady wind, north and east components.
///
/// SI everywhere; parameter keys end in their unit.

#include <array>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "helisim/flight_model/model.hpp"
#include "helisim/flight_model/parameters.hpp"

namespace helisim::validation {

enum class Effect : int {
  kTimeDelay, kActuatorLag, kYawDamper, kPayload, kHingeOffset, kFlybarMixing, kInertia,
  kSensorFilter, kSensorBias, kGroundEffect, kWind, kCount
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
  kCount
};
}  // namespace ep
inline constexpr int kExtensionParamCount = ep::kCount;

struct ExtensionParamInfo {
  const char* key;   ///< JSON key, ends in the unit
  double lower, upper;
  /// true: the nominal value comes from the model (E_MR, K_MR, inertias); false: `nominal` is the "effect absent" value
  bool from_model;
  double nominal;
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

/// The values meaning "nothing added" for a base parameter set (E_MR, K_MR, K_BETA, IX, IY, IZ taken from it;
/// sensor_cutoff_hz = +inf meaning no filter).
ExtensionValues nominal_extension(const ParameterSet& base);

/// The parameter set with the parameter-level effects (payload, hinge_offset, flybar_mixing, inertia) applied, in
/// Appendix A units.
ParameterSet apply_to_parameters(const ParameterSet& base, const ExtensionValues& ext);

/// Immutable plant: the extended Model, its environment, and the wrapper constants. Built once per parameter vector.
struct PlantConfig {
  Model model;
  Environment env;
  double dt_s = 0.02;           ///< step of plant_step()
  std::array<double, kControlCount> delay_s{};
  double actuator_time_constant_s = 0.0;
  double yaw_damper_gain = 0.0; ///< rad of coll_tr per rad/s of r, already signed for damping
  double sensor_time_constant_s = 0.0;  ///< 1/(2 pi f_c), 0 without filter
  Eigen::Vector3d rate_bias_rad_s = Eigen::Vector3d::Zero();
  double ground_effect_gain = 0.0;  ///< k of T_IGE/T_OGE = 1/(1 - k (R/4z)^2); 0 without ground effect
  double rotor_radius_m = 0.0;      ///< main rotor R
  double hub_above_cg_m = 0.0;      ///< z = height_agl_m + this
};

/// T_IGE / T_OGE of the plant at a CG height above ground: 1 / (1 - k (R / 4z)^2), z = height_agl_m + hub above CG;
/// 1 when the height is not finite or k = 0.
double plant_ground_effect_ratio(const PlantConfig& config, double height_agl_m);

/// Sign of the yaw-rate response to tail-rotor collective of a model at a state: sign(dr'/dcoll_tr).
double yaw_control_sign(const Model& model, const Environment& env, const StateVector& x, const ControlVector& u);

PlantConfig build_plant(const ParameterSet& base, const ModelOptions& options, const ExtensionValues& ext, double dt_s);

/// Commands older than kDelayCapacity steps are forgotten: the longest delay is kDelayCapacity * dt_s.
inline constexpr int kDelayCapacity = 64;

/// Per-step state of the plant: the vehicle state, the command history (delay line), the actuator and sensor lags.
struct PlantState {
  StateVector x = StateVector::Zero();
  std::array<ControlVector, kDelayCapacity> history{};  ///< ring buffer of commands, one per step
  int head = 0;                                         ///< index of the newest command
  ControlVector actuator = ControlVector::Zero();        ///< applied controls after the lag [rad]
  Eigen::Vector3d filtered_rates = Eigen::Vector3d::Zero();  ///< rate-gyro filter state [rad/s]
  ControlVector last_applied = ControlVector::Zero();   ///< what the rotor saw in the last step
  /// CG height above ground [m] for the ground effect, set by the caller before each step (measured in a replay,
  /// true in a simulation); +inf: out of ground effect.
  double height_agl_m = std::numeric_limits<double>::infinity();
};

/// Steady state: every history entry and the actuator hold `command`, the filter holds the rates of x.
void reset_plant(const PlantConfig& config, PlantState& state, const StateVector& x, const ControlVector& command);

/// One step of dt_s: command -> delay line -> actuator lag -> yaw damper -> step_rk4 -> rate-gyro filter.
/// No heap allocation.
void plant_step(const PlantConfig& config, PlantState& state, const ControlVector& command);

/// Measured body rates: the filter state plus the bias (no noise).
Eigen::Vector3d measured_rates(const PlantConfig& config, const PlantState& state);

}  // namespace helisim::validation
