#pragma once
/// @file nn_experiment.hpp
/// The Figure 8.3 experiment in-process (no DDS): the NN controller of nn_controller.hpp flying the plant (libs/plant,
/// the one vehicle every command flies, 100 Hz) through pitch-rate doublets. Its disturbances are the plant's tables
/// (nn_experiment_vehicle): sensor noise and bias in [sensors], servo lag and delay in [actuators], Dryden turbulence
/// in [wind], a payload in Appendix A's WT, IX, IY, IZ, IXZ. The controller knows the nominal airframe only
/// (nn_nominal_hover), and its inversion model is deliberately wrong (thesis Sec. 8.2: diagonal elements only,
/// all x 5). Deterministic: the plant's turbulence and sensors are seeded with `seed` (helisim::random, the same on
/// every platform). Pure: no I/O.

#include <Eigen/Core>
#include <cstdint>
#include <functional>

#include "helisim/nn_control/nn_controller.hpp"
#include "helisim/parameter_file/vehicle.hpp"
#include "helisim/plant/plant.hpp"

namespace helisim {

struct NnExperimentOptions {
  bool nn_enabled = true;
  bool pch = true;                 ///< false: the controller's actuator model is 'none' (no hedge for lag/delay)
  bool diagonal_only = true;       ///< inversion model error of Fig. 8.3
  double model_scale = 5.0;        ///< ... every entry multiplied by this
  bool quasi_steady_rotor = false; ///< inversion model with the flybar residualized (inversion_model_from_linear)
  double duration_s = 60.0;
  double dt_s = 0.01;              ///< the plant's step and the controller's sample
  /// Doublets in the pitch-rate command: +amp for half_width, -amp for half_width, then rest, repeating from start_s.
  double doublet_amplitude_rad_s = 0.2;
  double doublet_half_width_s = 2.0;
  double doublet_period_s = 8.0;
  double doublet_start_s = 5.0;
  /// @name Sensors ([sensors]): white noise of this 1 sigma per sample (sample_noise_sigma) and a fixed bias (bias),
  /// every channel sampled at every step, with no filter, no latency and no quantization; accelerometers and
  /// magnetometer off (the controller uses neither).
  ///@{
  double gyro_noise_rad_s = 0.01;
  Eigen::Vector3d gyro_bias_rad_s = Eigen::Vector3d(0.004, -0.003, 0.002);
  double attitude_noise_rad = 0.003;  ///< AHRS
  Eigen::Vector3d attitude_bias_rad = Eigen::Vector3d(0.005, -0.005, 0.0);
  double velocity_noise_m_s = 0.05;   ///< GPS velocity, NED (rotated into body axes with the AHRS attitude)
  double position_noise_m = 0.05;     ///< GPS position, NED
  /// kMahony / kEkf: the attitude is the AHRS's complementary filter (sensors/ahrs.hpp, the R-50's gains) or EKF
  /// (sensors/ahrs_ekf.hpp, the R-50's noise parameters, velocity_noise_m_s for the GPS) on this gyro and the R-50's
  /// accelerometer and magnetometer (r50_sensor_defaults(), sampled every step); attitude_noise_rad and
  /// attitude_bias_rad are then unused (the filter's errors replace them). kOff: the true attitude plus them.
  sensors::AhrsEstimator ahrs_estimator = sensors::AhrsEstimator::kOff;
  bool ahrs_gps_aiding = true;  ///< with ahrs_estimator: the accelerometer reference from the GPS velocity (ahrs.hpp)
  /// A gyro failure: its bias jumps by this at gyro_bias_jump_s and stays ([[sensors.gyro.failures]] bias_jump).
  Eigen::Vector3d gyro_bias_jump_rad_s = Eigen::Vector3d::Zero();
  double gyro_bias_jump_s = 30.0;
  ///@}
  /// @name Servos ([actuators], all four channels alike): first-order lag and pure delay, with the R-50 servo's rate
  /// limit (3 rad/s) and position limits (+-0.5 rad), no free play, no yaw damper. Both 0: ideal actuators (the
  /// plant passes the command through). The controller's PCH model uses the same numbers times `pch_model_error`
  /// unless pch is off.
  ///@{
  double actuator_time_constant_s = 0.05;
  double actuator_delay_s = 0.02;
  double pch_model_error = 1.0;
  ///@}
  /// Dryden turbulence ([wind.turbulence], MIL-F-8785C low altitude, no mean wind) of this rms: W20 is chosen so that
  /// the mean of the three components' variances at the hub's hover height is rms^2. 0: still air.
  double turbulence_rms_m_s = 0.5;
  double payload_mass_ratio = 1.0; ///< WT, IX, IY, IZ, IXZ x this (the controller keeps the nominal model)
  std::uint64_t seed = 1;          ///< turbulence and sensors
};

struct NnExperimentResult {
  bool finite = true;
  double diverged_at_s = -1.0;
  Eigen::Vector3d tracking_rms_rad_s = Eigen::Vector3d::Zero();  ///< RMS(omega_c - omega_true) over the doublets
  Eigen::Vector3d peak_error_rad_s = Eigen::Vector3d::Zero();
  Eigen::Vector3d rate_rms_rad_s = Eigen::Vector3d::Zero();      ///< RMS(omega_true): off-axis responses p, r
  double max_roll_deviation_rad = 0.0;   ///< |phi - phi_trim| over the run (the flown plant's trim)
  double max_height_deviation_m = 0.0;
  double max_w_norm = 0.0, max_v_norm = 0.0, final_w_norm = 0.0, final_v_norm = 0.0;
  Eigen::Vector3d last_minute_tracking_rms_rad_s = Eigen::Vector3d::Zero();
  /// The controller's attitude (the AHRS output) against the truth over the whole run: RMS and largest |error| of
  /// phi, theta, psi [rad].
  Eigen::Vector3d attitude_error_rms_rad = Eigen::Vector3d::Zero();
  Eigen::Vector3d attitude_error_max_rad = Eigen::Vector3d::Zero();
  long saturated_steps = 0, weight_clamps = 0, rejected = 0;
  Eigen::Vector3d turbulence_rms_m_s = Eigen::Vector3d::Zero();  ///< RMS of the Dryden velocity, body axes, over the run
  long servo_rate_limited_steps = 0;     ///< steps with a servo at its rate limit
  unsigned long long plant_rejected_commands = 0;  ///< commands the plant refused (non-finite or beyond +-1 rad)
};

/// The controller's knowledge of the aircraft: `vehicle`'s bare airframe (the thesis's: no actuators, still air, no
/// ground effect) trimmed in hover at altitude_m (CG above the ground) and linearized there (plant::trim,
/// plant::linearize), and the controller configured from them. Throws InputError without a hover trim.
struct NnNominalHover {
  TrimResult trim;
  LinearModel linear;
  NnControllerConfig config;
};
NnNominalHover nn_nominal_hover(const VehicleConfig& vehicle, double altitude_m = 10.0, double dt_s = 0.01);

/// The experiment's vehicle: `nominal` with the options' sensors, servos, turbulence and payload in its tables and
/// Appendix A values; its [model] and [ground_effect] kept. `altitude_m`: the hover height of the CG above the ground,
/// where the turbulence's rms is matched (at the hub, level attitude).
VehicleConfig nn_experiment_vehicle(const VehicleConfig& nominal, const NnExperimentOptions& options,
                                    double altitude_m);

/// A controller's loop around the plant, as the dynamics and sensors services fly it. Per sample: measure() (the air
/// over [t_k, t_k+1) prepared, the truth at t_k, what the sensors read of it), then step(u) (plant::step).
struct NnPlantLoop {
  plant::PlantModel model;
  plant::PlantTrim trim;              ///< the plant's own hover (its payload, its air and ground effect)
  plant::PlantState state;
  plant::SensorOutputState sensors;
  plant::PlantTruth truth;            ///< at t_k, after measure()
  std::uint64_t seed = 1;

  /// Built from `vehicle` (bare: the thesis's airframe), at rest in its trim at `target`, seeded with `seed`. Throws
  /// InputError when the plant has no trim there or its tables do not fit dt_s.
  NnPlantLoop(const VehicleConfig& vehicle, const TrimTarget& target, double dt_s, std::uint64_t seed,
              bool bare = false);
  /// Starts again at (x0, u0) at t = 0 (the sensors reseeded at the next measure()).
  void reset(const StateVector& x0, const ControlVector& u0);
  /// The sensors' reading of the truth at t_k; `perfect`: the true state itself (the sensors are not run).
  NnMeasurement measure(bool perfect = false);
  void step(const ControlVector& u);
};

/// Flies the experiment on nn_experiment_vehicle(vehicle, options, the nominal trim's height), started in the flown
/// plant's own trim at the nominal trim's height and heading. `config` (usually nominal.config) is copied and given
/// the wrong inversion model (from nominal.linear), the run's PCH actuator model and nn_enabled.
NnExperimentResult run_nn_experiment(const VehicleConfig& vehicle, const NnNominalHover& nominal,
                                     const NnControllerConfig& config, const NnExperimentOptions& options,
                                     const std::function<void(double t_s, const StateVector& truth,
                                                              const NnControllerState& controller)>& trace = {});

/// The pitch-rate command of the experiment at t.
double nn_experiment_pitch_command(const NnExperimentOptions& o, double t_s);

}  // namespace helisim
