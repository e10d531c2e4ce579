#pragma once
/// @file model.hpp
/// The R-50 flight model: Heffley & Mnich's minimum-complexity helicopter model as modified in the thesis (Ch. 5).
///
/// Split as MuJoCo splits mjModel/mjData: `Model` is built once from a ParameterSet and never changes; the state
/// vector, controls and environment live apart; `derivatives()` is the one pure xdot = f(x, u, model, environment)
/// that integration, trim, linearization and identification all call. Everything inside is SI
/// (m, kg, s, N, rad); English units exist only in parameters.hpp and at the command line.
///
/// Frames: body axes x forward, y right, z down, origin at the CG; earth frame NED, flat earth.

#include <Eigen/Core>
#include <array>
#include <limits>
#include <string>

#include "helisim/flight_model/parameters.hpp"

namespace helisim {

/// Main-rotor flapping representation.
enum class FlappingModel {
  kQuasiSteady,  ///< TPP tilt solved from Eq. 5.24-5.27 at every call (the thesis's 8-DOF model)
  kFirstOrder,   ///< TPP tilt as two states, Eq. 5.18-5.19 (the 10-DOF variant)
};

struct ModelOptions {
  bool control_rotor = true;  ///< false: k_MR = 1, k_beta = 0, control-rotor states dropped (Section 5.7)
  FlappingModel flapping = FlappingModel::kQuasiSteady;
  /// Adds m g zdot_E (z down) to the main-rotor power as Eq. 5.33 reads with NED axes. This cancels the climb power
  /// already in T (v_i - w_r), and is what the thesis's tables contain (their N_u, N_w); off by default (physics).
  bool thesis_climb_power = false;
};

/// Index of each entry of the state vector.
namespace sx {
enum : int {
  u, v, w,            ///< body velocity relative to the earth [m/s]
  p, q, r,            ///< body angular rate [rad/s]
  phi, theta, psi,    ///< Euler angles, 3-2-1 [rad]
  north, east, down,  ///< position, NED [m]
  beta_c_cr,          ///< control-rotor TPP tilt relative to the hub plane, longitudinal [rad] (Eq. 5.58)
  beta_s_cr,          ///< control-rotor TPP tilt, lateral [rad] (Eq. 5.57)
  a1s,                ///< main-rotor TPP tilt, longitudinal, positive aft [rad] (first-order flapping only)
  b1s,                ///< main-rotor TPP tilt, lateral, positive right [rad] (first-order flapping only)
  kCount
};
}  // namespace sx

inline constexpr int kStateCount = sx::kCount;
using StateVector = Eigen::Matrix<double, kStateCount, 1>;

/// Index of each control input (all in rad, blade or swashplate angles).
namespace cx {
enum : int {
  coll_mr,  ///< main-rotor collective blade pitch [rad]
  b1,       ///< longitudinal swashplate tilt B1,SP, positive forward (nose down) [rad]
  a1,       ///< lateral swashplate tilt A1,SP, positive right [rad]
  coll_tr,  ///< tail-rotor collective blade pitch [rad] (helisim's zero: geometric blade pitch, see docs/model.md)
  kCount
};
}  // namespace cx

inline constexpr int kControlCount = cx::kCount;
using ControlVector = Eigen::Matrix<double, kControlCount, 1>;

/// What the world supplies at each call. Designed for turbulence, gusts and ground effect to plug in.
struct Environment {
  double air_density_kg_m3 = 1.225;
  Eigen::Vector3d wind_ned_m_s = Eigen::Vector3d::Zero();     ///< steady wind, earth frame
  Eigen::Vector3d gust_body_m_s = Eigen::Vector3d::Zero();     ///< additional air velocity, body frame
  /// The air's own angular velocity (rotational gusts), body axes [rad/s]. The aerodynamic terms see the body's rate
  /// relative to the air, (p, q, r) - this: the horizontal tail (q), tail rotor (p, r, and q in its edgewise flow),
  /// fin (p, r) and the control rotor's aerodynamic cross-rate terms (c / Omega) p, q (Eq. 5.57-5.58). The main
  /// rotor's and the control rotor's -q, -p flap terms are the hub's inertial rotation and keep the body's rates
  /// (docs/model.md, "Rotational gusts").
  Eigen::Vector3d gust_rates_body_rad_s = Eigen::Vector3d::Zero();
  /// The air's own angular velocity (rotational gusts), body axes [rad/s]. The aerodynamic terms see the body's rate
  /// relative to the air, (p, q, r) - this: the horizontal tail (q), tail rotor (p, r, and q in its edgewise flow),
  /// fin (p, r) and the control rotor's aerodynamic cross-rate terms (c / Omega) p, q (Eq. 5.57-5.58). The main
  /// rotor's and the control rotor's -q, -p flap terms are the hub's inertial rotation and keep the body's rates
  /// (docs/model.md, "Rotational gusts").
  double ground_effect_thrust_ratio = 1.0;                     ///< T_IGE/T_OGE, 1 out of ground effect
  /// Rotor speed over its nominal value, n = Omega / Omega_0 (Appendix A RPM_MR); the tail rotor is geared to the main
  /// rotor, Omega_TR = n Omega_TR,0. Everything the rotor speed sets scales with it: tip speeds and thrust slopes (n),
  /// the flap frequencies (n), hub stiffness and cyclic moment (n^2), control-rotor rate c (n), profile power, and
  /// Q = P / Omega. 1: the thesis's constant rotor speed.
  double rotor_speed_ratio = 1.0;
  /// The engine's torque at the main-rotor shaft [N m] when the rotor speed is a state (libs/powertrain). The
  /// drivetrain is mounted on the fuselage, so the fuselage reacts the torque it delivers to the main rotor,
  /// Q_e - P_TR / Omega (the tail rotor's share taken off at the gearbox), instead of the rotor's aerodynamic torque;
  /// the two differ by I_R dOmega/dt. NaN: a rigid drive (constant speed), the fuselage reacts P_MR / Omega (Eq. 5.39).
  double engine_torque_n_m = std::numeric_limits<double>::quiet_NaN();
};

/// Immutable SI model derived once from a ParameterSet (the thesis's and Heffley's constants).
struct Model {
  ModelOptions options;
  double direction = -1.0;  ///< lambda: -1 clockwise seen from above (R-50), +1 counter-clockwise
  double mass_kg = 0, gravity_m_s2 = 0, default_air_density_kg_m3 = 0;
  double ix = 0, iy = 0, iz = 0, ixz = 0;  ///< [kg m^2]

  /// Component positions relative to the CG: "aft" positive aft, "above" positive up [m], as Heffley writes them.
  struct Position { double aft_m = 0, above_m = 0; };
  Position hub, fuselage, wing, horizontal_tail, vertical_tail, tail_rotor_hub;

  struct Rotor {
    double radius_m = 0, omega_rad_s = 0, tip_speed_m_s = 0, disk_area_m2 = 0;
    double lift_slope = 0, blades = 0, chord_m = 0, twist_rad = 0, cd0 = 0, solidity = 0;
    double thrust_slope_per_density = 0;  ///< dT/d(w_blade - v_i) / rho = Omega R * R * a * B * c / 4  [m^3/s]
  } main_rotor, tail_rotor;

  double tail_rotor_induced_sign = 1.0;  ///< +1 momentum theory; -1 the thesis's tail rotor (docs/model.md)
  double shaft_tilt_rad = 0;
  double hinge_offset_ratio = 0;            ///< e/R
  double lock_number_per_density = 0;       ///< gamma / rho = a c R^4 / I_b  (Eq. 5.12)
  double hub_stiffness_n_m_rad = 0;         ///< dM/da1s = dL/db1s = 3/4 B I_b Omega^2 e/R  (Eq. 5.23)
  double hub_cyclic_moment_per_density = 0; ///< dM/dB1 = dL/dA1 = B/12 a c R^2 (Omega R)^2 e/R, /rho  (Eq. 5.22)
  double pitch_flap_k1 = 0;                 ///< tan(delta-3), Eq. 5.9
  double vtrans_m_s = 0;

  struct Fuselage { double xuu_m2 = 0, yvv_m2 = 0, zww_m2 = 0; } fus;
  struct Surface { double uu_m2 = 0, uw_m2 = 0, max_m2 = 0; };
  Surface wing_aero, horizontal_tail_aero, vertical_tail_aero;
  double wing_span_m = 1.0;

  struct ControlRotor {
    double lock_number_per_density = 0;  ///< gamma_CR / rho
    double limited_extension = 0;        ///< xi = 1 - (1 - lb/R)^4 (Eq. 5.48)
    double radius_m = 0;
    double k_mr = 0, k_beta = 0, k_cr = 0;  ///< mixing, Eq. 5.16, 5.17, 5.59
    double theta0_rad = 0;
  } cr;
};

/// Everything derivatives() computes on the way, for reporting (forces, rotor states, power).
struct ModelOutputs {
  double thrust_mr_n = 0, inflow_mr_m_s = 0, a1s_rad = 0, b1s_rad = 0;
  double thrust_tr_n = 0, inflow_tr_m_s = 0;
  double power_mr_w = 0, power_tr_w = 0, torque_mr_n_m = 0;
  double rotor_speed_rad_s = 0;       ///< main-rotor speed flown, n Omega_0
  double shaft_load_torque_n_m = 0;   ///< (P_MR + P_TR) / Omega: the rotors' load at the main shaft (the powertrain's)
  double a1_mr_rad = 0, b1_mr_rad = 0;  ///< main-rotor cyclic blade pitch after mixing (Eq. 5.16-5.17)
  /// The environment's ground-effect ratio was not finite or not positive and was flown as 1 (the caller counts it:
  /// the plant's PlantFaults::invalid_ground_effect, before it ever reaches here).
  bool ground_effect_ratio_replaced = false;
  Eigen::Vector3d force_body_n = Eigen::Vector3d::Zero();   ///< aerodynamic + rotor forces (no gravity)
  Eigen::Vector3d moment_body_n_m = Eigen::Vector3d::Zero();
};

/// Builds the SI model once; the ParameterSet must have passed check_parameter_value for every entry.
Model build_model(const ParameterSet& params, const ModelOptions& options = {});

/// Default environment for a model: its air density, no wind.
Environment default_environment(const Model& model);

/// xdot = f(x, u, model, environment). Pure: no state outside its arguments, no heap allocation.
/// States that the options switch off (control rotor, first-order flapping) get a zero derivative.
void derivatives(const Model& model, const StateVector& x, const ControlVector& u, const Environment& env,
                 StateVector& xdot, ModelOutputs* outputs = nullptr);

/// One fixed step of classic RK4 of length dt_s (split into `substeps` equal parts). `first_stage`, when given,
/// receives the outputs of the first evaluation, f(x(t), u): the forces and rotor states at the step's start.
/// No heap allocation.
void step_rk4(const Model& model, const ControlVector& u, const Environment& env, double dt_s, int substeps,
              StateVector& x, ModelOutputs* first_stage = nullptr);

/// Which states are dynamic under the model's options, in the thesis's table order
/// (u, w, q, theta, beta_c_cr, v, p, phi, r, beta_s_cr), then a1s, b1s for first-order flapping.
/// A linear model's states may continue past the airframe's with states of its own (a plant's servo lags and delay
/// approximations, libs/plant): those have index -1.
struct StateSelection {
  static constexpr int kCapacity = 32;
  int count = 0;
  std::array<int, kCapacity> index{};          ///< position in StateVector, -1 for a state outside it
  std::array<const char*, kCapacity> name{};
};
StateSelection analysis_states(const ModelOptions& options);

/// Names of the controls in cx order.
const std::array<const char*, kControlCount>& control_names();

/// Empty when the controls are usable; otherwise why not (non-finite, or beyond +-1 rad).
std::string check_controls(const ControlVector& u);

}  // namespace helisim
