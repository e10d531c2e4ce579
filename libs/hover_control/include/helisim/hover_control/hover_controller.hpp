#pragma once
/// @file hover_controller.hpp
/// Hover and position hold by discrete LQR on the linearized model.
///
/// Split as MuJoCo splits mjModel/mjData: design_hover_controller() builds an immutable HoverControllerDesign once
/// (linearization, discretization, Riccati iteration; it allocates), and hover_control_update() advances a small
/// HoverControllerState by one sample (no heap allocation, no I/O).
///
/// **Design model.** helisim::linearize() about a hover trim gives xdot_a = F x_a + G u in the analysis states
/// x_a = (u, w, q, theta, beta_c_cr, v, p, phi, r, beta_s_cr) of the 8-DOF model (and a1s, b1s for first-order
/// flapping). It is augmented with the kinematics, linearized about the trim attitude (phi0, theta0, psi0) at zero
/// ground speed:
///
///     d/dt (north, east, down) = C_nb(phi0, theta0, psi0) (du, dv, dw)      (in hover: north' = u cos psi - v sin psi, ...)
///     psi'                     = (sin phi0 dq + cos phi0 dr) / cos theta0
///
/// and the dependence of x_a' on psi (through the wind only; zero in still air). With integral action (the default),
/// four discrete integrators of the position and heading errors follow, xi[k+1] = xi[k] + dt e[k]. The continuous
/// part is discretized with a zero-order hold, [A B; 0 I] = exp([F G; 0 0] dt), and the gain is the discrete LQR
///
///     u[k] = u_trim - K x[k],   K = (R + B'PB)^-1 B'PA,   P = Q + A'PA - A'PB (R + B'PB)^-1 B'PA,
///
/// with P from the Riccati difference equation iterated from P = Q to convergence (bounded iterations).
///
/// **Weights (Bryson's rule).** Q = diag(1/x_max^2), R = diag(1/u_max^2): each x_max is the deviation of that state
/// that is just acceptable, each u_max the control excursion that is just acceptable; the LQR then trades them
/// equally. Making a limit smaller makes the loop work harder on that quantity.
///
/// **Unmeasured rotor states.** beta_c_cr, beta_s_cr (and a1s, b1s) are not measured. The controller integrates
/// their rows of the linear model, x_r[k+1] = Phi x_r[k] + Gamma (y[k], u[k] - u_trim), driven by the measured
/// states y (in practice p, q and the airspeed terms) and its own command: an open-loop model estimate, which
/// converges at the rotor poles (-2.16 1/s for the control rotor).
///
/// **Heading.** The design is linearized about the trim heading psi0; at run time the horizontal position error
/// and its integral are rotated by psi0 - psi, so the loop is the same at any heading (the dynamics in still air do
/// not depend on heading). To first order this is the linear design itself.

#include <Eigen/Core>
#include <array>
#include <complex>
#include <optional>
#include <string>
#include <vector>

#include "helisim/analysis/analysis.hpp"

namespace helisim {

/// Bounds on the sizes, so that the per-step state and gain live on the stack.
inline constexpr int kMaxHoverDesignStates = 12 + 4 + 4;  ///< analysis states, kinematics, integrators
inline constexpr int kMaxHoverRotorStates = 4;            ///< beta_c_cr, beta_s_cr, a1s, b1s
inline constexpr int kMaxHoverEstimatorInputs = 8 + 1 + kControlCount;  ///< measured body states, psi, controls

struct HoverControllerConfig {
  double dt_s = 0.01;  ///< sample time of the discrete design and of hover_control_update() (100 Hz)

  /// @name Bryson limits on the states: the largest acceptable deviation, Q_ii = 1 / limit^2.
  ///@{
  double max_horizontal_position_m = 1.0;  ///< north, east
  double max_vertical_position_m = 0.5;    ///< down
  double max_heading_rad = 0.1;            ///< psi
  double max_horizontal_speed_m_s = 1.0;   ///< u, v
  double max_vertical_speed_m_s = 0.5;     ///< w
  double max_attitude_rad = 0.1;           ///< phi, theta
  double max_roll_pitch_rate_rad_s = 0.5;  ///< p, q
  double max_yaw_rate_rad_s = 0.5;         ///< r
  /// Rotor TPP tilts (beta_c_cr, beta_s_cr, a1s, b1s); 0 leaves them unweighted: they are estimated, not measured,
  /// and follow the body rates and cyclic within a fraction of a second.
  double max_rotor_tilt_rad = 0.0;
  ///@}

  /// @name Integral action on the position and heading errors.
  /// Without it, a loop designed on `r50` holds `r50-avionics` 0.7 m off its setpoint, and 2 m/s of wind moves it
  /// 0.9 m; with it both go to zero. The price is some overshoot after a large displacement. The ratio of a position
  /// limit to its integral limit sets the integrator's closed-loop pole, here about 1/3 1/s.
  ///@{
  bool integral_action = true;
  double max_horizontal_position_integral_m_s = 3.0;  ///< Bryson limit on the integral of the north, east error
  double max_vertical_position_integral_m_s = 1.5;    ///< ... of the down error
  double max_heading_integral_rad_s = 0.2;            ///< ... of the heading error
  ///@}

  /// @name Bryson limits on the controls: the largest acceptable excursion from trim, R_jj = 1 / limit^2.
  ///@{
  double max_collective_rad = 0.05;  ///< coll_mr
  double max_cyclic_rad = 0.05;      ///< b1, a1
  double max_tail_rotor_rad = 0.1;   ///< coll_tr
  ///@}

  /// @name Run-time limits.
  ///@{
  double control_authority_rad = 0.5;  ///< every command is clamped to trim +- this
  /// Setpoint handling: the position and heading errors seen by the loop are clamped to these, so that a far setpoint
  /// gives a bounded approach instead of saturated cyclic. The integrators hold while an error or a command is clamped.
  double max_position_error_m = 2.0;
  double max_heading_error_rad = 0.2;
  ///@}

  /// @name Riccati iteration.
  ///@{
  int max_riccati_iterations = 200000;
  double riccati_tolerance = 1e-11;  ///< max |P[k+1] - P[k]| relative to max |P[k]|
  ///@}
};

/// The immutable result of design_hover_controller(). Build once, never change; share between controllers.
struct HoverControllerDesign {
  using Gain = Eigen::Matrix<double, kControlCount, Eigen::Dynamic, 0, kControlCount, kMaxHoverDesignStates>;
  using RotorMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxHoverRotorStates,
                                    kMaxHoverRotorStates>;
  using RotorInputMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxHoverRotorStates,
                                         kMaxHoverEstimatorInputs>;

  HoverControllerConfig config;
  ModelOptions model_options;
  StateVector trim_state = StateVector::Zero();
  ControlVector trim_controls = ControlVector::Zero();

  /// Design state order: the analysis states, then "north", "east", "down", "psi" (errors, the horizontal ones in the
  /// trim-heading frame), then "int_north", "int_east", "int_down", "int_psi" with integral action.
  std::vector<std::string> state_names;
  std::array<int, 12> analysis_index{};  ///< sx index of each analysis state (design rows 0..analysis_count-1)
  int analysis_count = 0;
  int state_count = 0;  ///< rows of A

  Eigen::MatrixXd F, G;      ///< continuous augmented model (without the integrators)
  Eigen::MatrixXd A, B;      ///< discrete augmented model at dt, with the integrators
  Eigen::MatrixXd Q, R, P;   ///< weights and the Riccati solution
  Gain K;                    ///< u = u_trim - K x
  int riccati_iterations = 0;
  Eigen::VectorXcd closed_loop_eigenvalues;  ///< of A - B K, sorted by decreasing modulus

  /// The open-loop estimator of the unmeasured rotor states.
  int rotor_count = 0;
  std::array<int, kMaxHoverRotorStates> rotor_index{};           ///< sx index of each
  std::array<int, kMaxHoverRotorStates> rotor_design_row{};      ///< its row in the design state
  std::array<int, kMaxHoverEstimatorInputs - kControlCount> measured_index{};  ///< sx index of each measured input
  int measured_count = 0;  ///< measured analysis states, then psi
  RotorMatrix Phi;         ///< x_r[k+1] = Phi x_r[k] + Gamma (y[k], du[k]), deviations from trim
  RotorInputMatrix Gamma;
};

/// Designs the controller about a converged hover trim (zero ground speed, any altitude and heading). nullopt, with
/// the reason in *error (if given), when the trim is not a converged hover, the config is invalid, the Riccati
/// iteration does not converge, or the loop it gives is not stable.
std::optional<HoverControllerDesign> design_hover_controller(const Model& model, const Environment& env,
                                                             const TrimResult& hover_trim,
                                                             const HoverControllerConfig& config,
                                                             std::string* error = nullptr);

/// What changes from sample to sample.
struct HoverControllerState {
  using RotorVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxHoverRotorStates, 1>;
  RotorVector rotor_estimate;                          ///< absolute, in design.rotor_index order [rad]
  Eigen::Vector4d integral = Eigen::Vector4d::Zero();  ///< of the north, east, down (NED) and heading errors [m s, rad s]
  ControlVector last_command = ControlVector::Zero();  ///< absolute [rad]
  /// Last accepted measured deviations from trim (design.measured_index order), for the estimate while rejecting.
  Eigen::Matrix<double, kMaxHoverEstimatorInputs - kControlCount, 1> last_measured =
      Eigen::Matrix<double, kMaxHoverEstimatorInputs - kControlCount, 1>::Zero();
  long steps = 0;
  long rejected_measurements = 0;  ///< samples with a non-finite measurement or setpoint: last command held
  long saturated_steps = 0;        ///< samples with a command clamped to the authority
};

/// The state at trim: rotor estimates at their trim values, integrators empty, command = trim controls.
HoverControllerState initial_hover_controller_state(const HoverControllerDesign& design);

/// SI: body velocities relative to the earth, body rates, Euler angles (3-2-1), NED position of the CG.
struct HoverMeasurement {
  double u = 0, v = 0, w = 0;
  double p = 0, q = 0, r = 0;
  double phi = 0, theta = 0, psi = 0;
  double north = 0, east = 0, down = 0;
};

/// Takes the measured quantities out of a full model state (perfect sensors, for simulation).
HoverMeasurement measurement_from_state(const StateVector& x);

struct HoverSetpoint {
  double north_m = 0, east_m = 0, down_m = 0, psi_rad = 0;
};

/// One sample: the absolute controls to apply until the next call (dt later). Clamped to trim +- the authority.
/// A non-finite measurement or setpoint is rejected: the last command is held and counted, the integrators hold and
/// the rotor estimate runs on with the last accepted measurement. No heap allocation.
ControlVector hover_control_update(const HoverControllerDesign& design, HoverControllerState& state,
                                   const HoverMeasurement& measurement, const HoverSetpoint& setpoint);

}  // namespace helisim
