#pragma once
/// @file nn_experiment.hpp
/// The Figure 8.3 experiment in-process (no DDS): the NN controller of nn_controller.hpp flying the nonlinear model
/// (helisim::step_rk4, 100 Hz) through pitch-rate doublets, with sensor noise and bias, actuator lag and pure delay,
/// body-axis gusts, and a deliberately wrong inversion model (thesis Sec. 8.2: diagonal elements only, all x 5).
/// Deterministic: every random draw comes from one std::mt19937 seeded with `seed`. Pure: no I/O.

#include <Eigen/Core>
#include <functional>

#include "helisim/nn_control/nn_controller.hpp"

namespace helisim {

struct NnExperimentOptions {
  bool nn_enabled = true;
  bool pch = true;                 ///< false: the controller's actuator model is 'none' (no hedge for lag/delay)
  bool diagonal_only = true;       ///< inversion model error of Fig. 8.3
  double model_scale = 5.0;        ///< ... every entry multiplied by this
  bool quasi_steady_rotor = false; ///< inversion model with the flybar residualized (inversion_model_from_linear)
  double duration_s = 60.0;
  double dt_s = 0.01;
  /// Doublets in the pitch-rate command: +amp for half_width, -amp for half_width, then rest, repeating from start_s.
  double doublet_amplitude_rad_s = 0.2;
  double doublet_half_width_s = 2.0;
  double doublet_period_s = 8.0;
  double doublet_start_s = 5.0;
  /// @name Sensors: white noise (1 sigma per sample) and constant bias.
  ///@{
  double gyro_noise_rad_s = 0.01;
  Eigen::Vector3d gyro_bias_rad_s = Eigen::Vector3d(0.004, -0.003, 0.002);
  double attitude_noise_rad = 0.003;
  Eigen::Vector3d attitude_bias_rad = Eigen::Vector3d(0.005, -0.005, 0.0);
  double velocity_noise_m_s = 0.05;
  double position_noise_m = 0.05;
  ///@}
  /// @name Actuators of the plant (servo lag, transport delay); the controller's PCH model uses the same numbers
  /// times `pch_model_error` unless pch is off.
  ///@{
  double actuator_time_constant_s = 0.05;
  double actuator_delay_s = 0.02;
  double pch_model_error = 1.0;
  ///@}
  double gust_rms_m_s = 0.5;       ///< first-order Gauss-Markov body-axis gust, each axis
  double gust_time_constant_s = 1.0;
  double payload_mass_ratio = 1.0; ///< plant mass and inertias x this (the controller keeps the nominal model)
  unsigned seed = 1;
};

struct NnExperimentResult {
  bool finite = true;
  double diverged_at_s = -1.0;
  Eigen::Vector3d tracking_rms_rad_s = Eigen::Vector3d::Zero();  ///< RMS(omega_c - omega_true) over the doublets
  Eigen::Vector3d peak_error_rad_s = Eigen::Vector3d::Zero();
  Eigen::Vector3d rate_rms_rad_s = Eigen::Vector3d::Zero();      ///< RMS(omega_true): off-axis responses p, r
  double max_roll_deviation_rad = 0.0;   ///< |phi - phi_trim| over the run
  double max_height_deviation_m = 0.0;
  double max_w_norm = 0.0, max_v_norm = 0.0, final_w_norm = 0.0, final_v_norm = 0.0;
  Eigen::Vector3d last_minute_tracking_rms_rad_s = Eigen::Vector3d::Zero();
  long saturated_steps = 0, weight_clamps = 0, rejected = 0;
};

/// Flies the experiment. `config` (from make_nn_controller_config on the nominal r50) is copied and given the wrong
/// inversion model, the run's PCH actuator model and nn_enabled.
NnExperimentResult run_nn_experiment(const Model& nominal, const Environment& env, const TrimResult& hover_trim,
                                     const LinearModel& hover, const NnControllerConfig& config,
                                     const NnExperimentOptions& options,
                                     const std::function<void(double t_s, const StateVector& truth,
                                                              const NnControllerState& controller)>& trace = {});

/// The pitch-rate command of the experiment at t.
double nn_experiment_pitch_command(const NnExperimentOptions& o, double t_s);

}  // namespace helisim
