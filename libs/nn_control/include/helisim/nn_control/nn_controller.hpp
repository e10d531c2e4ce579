#pragma once
/// @file nn_controller.hpp
/// Neural-network-augmented approximate model inversion (thesis Ch. 8, Figure 8.1; Calise & Rysdyk 1998, Kim & Calise
/// 1997), rate command / attitude hold in roll, pitch and yaw, with a collective height loop and simple velocity and
/// position outer loops for hover and low-speed waypoints.
///
/// **Inversion model (Eq. 8.1).** omega_dot = A1 x1 + A2 omega + B delta, omega = (p, q, r), delta = (a1, b1, coll_tr)
/// as deviations from the hover trim. A2 and B are the rate rows of helisim::linearize() about the hover trim
/// (inversion_model_from_linear()), optionally reduced to their diagonals and scaled (the Figure 8.3 model error).
/// As in the thesis x1 is not used (x1 = 0 in Eq. 8.5); the flybar states are therefore unmodelled, too.
///
/// **Inner loop, per axis.**
///   - first-order command filter (reference model): omega_c_dot = (omega_cmd - omega_c) / tau - nu_h,
///   - PI on the rate error omega~ = omega_c - omega (Eq. 8.3): U_c = Kp omega~ + Ki int omega~,
///   - pseudo-control (Eq. 8.2): U = omega_c_dot + U_c - U_ad (omega_c_dot without the hedge, see PCH),
///   - approximate inverse (Eq. 8.5): delta = B^-1 (U - A2 omega),
///   which leaves the error dynamics of Eq. 8.7, omega~_dot + Kp omega~ + Ki int omega~ = U_ad - Delta, with Delta
///   the inversion error (Eq. 8.6).
///
/// **Adaptive element (Fig. 8.2, Eq. 8.8).** U_ad = W^T sigma(V^T xbar), xbar = (bias, p, q, r, phi, theta, u, v, w,
/// U_p, U_q, U_r) scaled by NnControllerConfig::input_scale, sigma(z) = 1/(1 + exp(-a z)) with a bias entry on top.
/// Weights follow the Lyapunov-based law of Kim & Calise (J. Guidance 20(1), 1997, Eq. 33-34) with e-modification
/// (Narendra & Annaswamy 1987), integrated by forward Euler:
///
///     W_dot = -Gamma_W [ (sigma - sigma' V^T xbar) zeta^T + kappa |e| W ]
///     V_dot = -Gamma_V [ xbar zeta^T W^T sigma'         + kappa |e| V ]
///
/// where e = (int omega~, omega~) per axis, zeta_i = e_i^T P_i b, b = (0, 1), and P_i solves A_i^T P + P A_i = -I for
/// the error dynamics A_i = [0 1; -Ki -Kp]. The e-modification term keeps W and V bounded (uniformly ultimately
/// bounded errors and weights); a norm clamp backs it up and is counted.
///
/// **Pseudo-control hedging (Johnson & Calise 2000).** The controller carries a model of the actuators (authority
/// limit, pure delay, first-order lag) and the part of the pseudo-control they do not deliver, nu_h = B (delta_cmd -
/// delta_hat), is subtracted from the reference model, so that the NN is not taught to make up for limits and lag.
///
/// update: nn_control_update(config, state, measurement, setpoint, dt). No heap allocation, no I/O.

#include <Eigen/Core>
#include <array>
#include <string>

#include "helisim/analysis/analysis.hpp"
#include "helisim/sensors/sensor.hpp"

namespace helisim {

inline constexpr int kNnInputs = 12;   ///< bias, p, q, r, phi, theta, u, v, w, U_p, U_q, U_r
inline constexpr int kNnHidden = 10;   ///< sigmoidal hidden neurons
inline constexpr int kNnMaxDelaySteps = 32;  ///< longest actuator delay of the PCH model [samples]

using NnInputVector = Eigen::Matrix<double, kNnInputs, 1>;
using NnInnerWeights = Eigen::Matrix<double, kNnInputs, kNnHidden>;   ///< V
using NnOuterWeights = Eigen::Matrix<double, kNnHidden + 1, 3>;       ///< W (first row: output bias)

/// A2, B of Eq. 8.1: rows (p_dot, q_dot, r_dot); A2 columns (p, q, r), B columns (a1, b1, coll_tr) [SI, per rad].
struct InversionModel {
  Eigen::Matrix3d a2 = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d b = Eigen::Matrix3d::Identity();
};

/// The rate rows of a hover linearization (helisim::linearize). `diagonal_only` zeroes the off-diagonal entries and
/// `scale` multiplies every entry: the deliberately wrong model of Figure 8.3 is (true, 5). Requires p, q, r among the
/// analysis states.
///
/// `quasi_steady_rotor` residualizes the rotor states x_r (control rotor, and first-order flapping if present) instead
/// of dropping them: x_r_dot = 0 gives x_r = -F_rr^-1 (F_rw omega + G_r delta), so that
///     A2 = F_ww - F_wr F_rr^-1 F_rw,   B = G_w - F_wr F_rr^-1 G_r
/// (singular perturbation; the R-50's flybar pole is -2.16 1/s, docs/model.md). For the pitch axis this raises the
/// control power from the hub's direct -29.7 to about -132 1/s^2 per rad: the flybar carries most of it.
InversionModel inversion_model_from_linear(const LinearModel& hover, bool diagonal_only = false, double scale = 1.0,
                                           bool quasi_steady_rotor = false);

/// How the outer loops are used.
enum class NnMode {
  kRate,      ///< rate command / attitude hold (RCAH, Fig. 8.1): setpoint.rate_rad_s, height held at setpoint.down_m
  kVelocity,  ///< NED velocity and heading hold
  kPosition,  ///< NED position (waypoint) and heading hold, speed limited
};

struct NnControllerConfig {
  ControlVector trim_controls = ControlVector::Zero();  ///< the hover trim the inversion is about [rad]
  InversionModel model;                                 ///< A2-hat, B-hat (Eq. 8.5)

  /// @name Inner loop (Eq. 8.2, 8.3), per axis p, q, r.
  ///@{
  /// tau of the first-order command filter. Yaw 0.1 s: its reference model must pull back harder than the x5 yaw
  /// hedge (5x the tail rotor's undelivered acceleration) pushes; the excursion it allows is about tau x nu_h.
  Eigen::Vector3d command_filter_s = Eigen::Vector3d(0.3, 0.3, 0.1);
  Eigen::Vector3d kp_1_s = Eigen::Vector3d(6.0, 6.0, 3.0);           ///< Kp of Eq. 8.3 [1/s]
  Eigen::Vector3d ki_1_s2 = Eigen::Vector3d(6.0, 6.0, 2.0);          ///< Ki of Eq. 8.3 [1/s^2]
  /// Attitude hold: omega_cmd += k (attitude_ref - attitude) with attitude_ref integrating the rate command [1/s].
  Eigen::Vector3d attitude_gain_1_s = Eigen::Vector3d(0.3, 0.3, 0.3);
  /// Off-axis hold of the rate mode while the pilot commands no roll rate: the roll reference comes from a lateral
  /// ground-velocity hold (heading frame, velocity_gain_rad_m_s and velocity_ki_rad_m, clamped to max_tilt_rad),
  /// flown at tilt_gain_1_s, so that the hover does not drift sideways into the sideslip that yaws the R-50 through
  /// its tail rotor and fin (N_v). false: the plain attitude hold of the pilot's integrated rate.
  bool rate_mode_lateral_velocity_hold = false;
  /// Longitudinal drift hold of the rate mode: theta_ref += -clamp(k (0 - v_x), max_tilt_rad), v_x the forward
  /// ground velocity in the heading frame, flown at attitude_gain_1_s[1] on top of the pilot's pitch command
  /// [rad per m/s; 0: off]. Why: the RCAH integrates the Figure 8.3 doublets (+-0.2 rad/s for 2 s) into +-0.4 rad of
  /// pitch, i.e. about 8 m/s of velocity per doublet that only drag (X_u = -0.05 1/s) takes away; in rearward flight
  /// the R-50 is directionally divergent (helisim linearize --speed -7: N_v = 2.0 1/(m s), real eigenvalue +2.1 1/s;
  /// hover N_v = 0.96, stable), and with the x5 inversion the yaw loop keeps 1/5 of its gain: the heading swings
  /// +-0.9 rad and the hedged yaw reference swings with it (docs/nn_control.md, "Yaw off-axis").
  double rate_mode_longitudinal_velocity_gain_rad_m_s = 0.1;
  ///@}

  /// @name Neural network (Fig. 8.2) and its update law.
  ///@{
  double gamma_w = 70.0;       ///< Gamma_W (scalar times identity, times axis_learning_rate per output)
  double gamma_v = 2.0;       ///< Gamma_V
  double kappa = 0.02;        ///< e-modification gain
  double activation = 1.0;    ///< a in sigma(z) = 1 / (1 + exp(-a z))
  double bias_v = 1.0;        ///< bias input of the hidden layer
  double bias_w = 1.0;        ///< bias entry of the output layer
  /// Per-axis learning rates: the error signal zeta_i of axis p, q, r is multiplied by these (Gamma_W and Gamma_V
  /// diagonal per NN output; 1 = the scalar law).
  Eigen::Vector3d axis_learning_rate = Eigen::Vector3d(0.5, 1.0, 3.0);
  /// Dead zone of the adaptation (Lavretsky & Wise 2013, Sec. 11.2): no weight update while |omega~| [rad/s] is below
  /// this, so that sensor noise alone does not train the NN. 0: none.
  double adaptation_dead_zone_rad_s = 0.0;
  /// Whether the pseudo-control U is among the NN inputs (Calise's fixed-point form). With U an input the loop
  /// U_k = a - U_ad(U_k-1) contracts only while the true/assumed control-power ratio g is in (0, 2) (Calise & Rysdyk
  /// 1998); false: states and bias only.
  bool pseudo_control_input = false;
  double max_weight_norm = 50.0;     ///< backstop: |W|, |V| (Frobenius) clamped to this, and counted
  double initial_v_spread = 0.1;     ///< V starts uniform in +- this (deterministic, breaks the symmetry); W at 0
  unsigned initial_v_seed = 1;
  /// xbar entries are divided by these (bias, rates [rad/s], phi, theta [rad], u, v, w [m/s], U [rad/s^2]).
  NnInputVector input_scale = (NnInputVector() << 1, 1, 1, 1, 0.3, 0.3, 5, 5, 5, 5, 5, 5).finished();
  ///@}

  /// @name Pseudo-control hedging: the controller's model of its actuators.
  ///@{
  double control_authority_rad = 0.3;  ///< each command clamped to trim +- this (also the PCH position limit)
  double actuator_delay_s = 0.0;       ///< pure delay, rounded to samples, at most kNnMaxDelaySteps
  double actuator_time_constant_s = 0.0;  ///< first-order lag; 0: none
  /// First-order roll-off of the moment commands inside the controller (its lag is part of the PCH model); 0: none.
  /// With ideal actuators and no lag anywhere the NN's U-input loop rings at high frequency: 0.05 s (a servo's lag)
  /// gives it the roll-off that real actuators provide.
  double output_filter_s = 0.0;
  ///@}

  /// @name Height (collective): delta_coll = trim + k_z e_z + k_vz e_vz + k_iz int e_z, z down.
  ///@{
  double height_kp_rad_m = 0.01;
  double height_kd_rad_m_s = 0.02;
  double height_ki_rad_m_s = 0.002;
  ///@}

  /// @name Outer loops (beyond the thesis): position -> velocity -> attitude -> rate.
  ///@{
  double position_gain_1_s = 0.5;         ///< velocity command per metre of position error
  double max_speed_m_s = 3.0;             ///< horizontal speed limit of position mode
  double max_climb_m_s = 1.0;             ///< vertical speed limit of position mode
  double velocity_gain_rad_m_s = 0.08;    ///< attitude command per m/s of velocity error (heading frame)
  double velocity_ki_rad_m = 0.01;        ///< integral of the velocity error, for wind and trim errors
  double max_tilt_rad = 0.2;              ///< attitude commands clamped to trim +- this
  /// Rate command per rad of attitude error in velocity and position modes (faster than the RCAH attitude hold, whose
  /// gain only trims the drift of the pilot's rate command: the outer loops need the attitude loop well inside them).
  double tilt_gain_1_s = 2.0;
  double heading_gain_1_s = 1.0;          ///< yaw-rate command per rad of heading error
  double max_rate_cmd_rad_s = 1.0;        ///< every rate command clamped to +- this
  Eigen::Vector2d trim_attitude_rad = Eigen::Vector2d::Zero();  ///< phi, theta of the hover trim
  ///@}
};

/// A config from a converged hover trim and its linearization (the same model the inversion is taken from unless the
/// caller then replaces config.model).
NnControllerConfig make_nn_controller_config(const TrimResult& hover_trim, const LinearModel& hover);

/// SI: body velocity relative to the earth, body rates, Euler angles (3-2-1), NED position of the CG.
struct NnMeasurement {
  Eigen::Vector3d velocity_body_m_s = Eigen::Vector3d::Zero();
  Eigen::Vector3d rate_rad_s = Eigen::Vector3d::Zero();
  Eigen::Vector3d euler_rad = Eigen::Vector3d::Zero();
  Eigen::Vector3d position_ned_m = Eigen::Vector3d::Zero();
};

/// Perfect sensors, for simulation.
NnMeasurement nn_measurement_from_state(const StateVector& x);

/// What the sensors read (libs/sensors, plant::measure): the gyros' rates, the AHRS's Euler angles, the GPS position,
/// and the GPS NED velocity rotated into body axes with the AHRS's attitude (as the controller service does).
NnMeasurement nn_measurement_from_readings(const sensors::SensorReadings& readings);

struct NnSetpoint {
  NnMode mode = NnMode::kRate;
  Eigen::Vector3d rate_rad_s = Eigen::Vector3d::Zero();        ///< kRate: pilot rate command p, q, r
  Eigen::Vector3d velocity_ned_m_s = Eigen::Vector3d::Zero();  ///< kVelocity
  Eigen::Vector3d position_ned_m = Eigen::Vector3d::Zero();    ///< kPosition; its down also the height of kRate
  double heading_rad = 0.0;                                    ///< kVelocity, kPosition
};

/// Everything that changes from sample to sample. Build with initial_nn_controller_state().
struct NnControllerState {
  bool nn_enabled = true;    ///< adaptive element on (U_ad and adaptation); off: pure inversion + PI
  bool initialized = false;  ///< first update latches the attitude and height references

  Eigen::Vector3d rate_ref_rad_s = Eigen::Vector3d::Zero();      ///< omega_c, the filtered (hedged) command
  Eigen::Vector3d rate_ref_dot_rad_s2 = Eigen::Vector3d::Zero(); ///< omega_c_dot of the last sample
  Eigen::Vector3d rate_error_rad_s = Eigen::Vector3d::Zero();    ///< omega~ of the last sample
  Eigen::Vector3d rate_error_integral_rad = Eigen::Vector3d::Zero();
  Eigen::Vector3d attitude_ref_rad = Eigen::Vector3d::Zero();    ///< RCAH reference phi, theta, psi
  Eigen::Vector3d pseudo_control = Eigen::Vector3d::Zero();      ///< U of the last sample [rad/s^2]
  Eigen::Vector3d u_ad = Eigen::Vector3d::Zero();                ///< NN output of the last sample [rad/s^2]
  Eigen::Vector3d hedge = Eigen::Vector3d::Zero();               ///< nu_h of the last sample [rad/s^2]

  NnInnerWeights v = NnInnerWeights::Zero();
  NnOuterWeights w = NnOuterWeights::Zero();

  /// PCH actuator model: commanded moment controls, delayed (ring buffer), lagged.
  std::array<Eigen::Vector3d, kNnMaxDelaySteps> delay_line{};
  int delay_head = 0;
  Eigen::Vector3d actuator_estimate = Eigen::Vector3d::Zero();  ///< delta-hat, deviation from trim
  Eigen::Vector3d output_filtered = Eigen::Vector3d::Zero();    ///< roll-off filter state, deviation from trim

  double height_ref_down_m = 0.0;
  double height_integral_m_s = 0.0;
  Eigen::Vector2d velocity_integral_m = Eigen::Vector2d::Zero();  ///< heading frame

  ControlVector last_command = ControlVector::Zero();
  long steps = 0;
  long rejected_measurements = 0;  ///< non-finite measurement or setpoint: last command held, nothing updated
  long saturated_steps = 0;        ///< a moment control clamped to the authority
  long weight_clamps = 0;          ///< the norm backstop acted
};

/// Command = trim, references empty, V at its deterministic small initial values, W = 0, NN enabled.
NnControllerState initial_nn_controller_state(const NnControllerConfig& config);

/// Switches the adaptive element on or off at run time; the weights are kept (off: U_ad = 0, no adaptation).
void nn_set_enabled(NnControllerState& state, bool enabled);
/// Forgets what the NN learnt: W = 0, V to its initial values. References and integrators are kept.
void nn_reset_weights(const NnControllerConfig& config, NnControllerState& state);

/// One sample of length dt_s: the absolute controls (cx order) to apply until the next call. Non-finite input is
/// rejected (last command held, counted). No heap allocation.
ControlVector nn_control_update(const NnControllerConfig& config, NnControllerState& state,
                                const NnMeasurement& measurement, const NnSetpoint& setpoint, double dt_s);

/// Empty when the config is usable, otherwise why not (non-finite entries, singular B, non-positive gains...).
std::string check_nn_controller_config(const NnControllerConfig& config);

}  // namespace helisim
