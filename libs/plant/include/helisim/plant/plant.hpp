#pragma once
/// @file plant.hpp
/// The vehicle, as every command flies it: the dynamics service, `helisim simulate`, trim and linearize, validate
/// (its replays and its synthetic records), the NN experiments and the benchmarks build this plant from one
/// configuration (parameter_file/vehicle.hpp) and step it with this step function. Nothing else puts the parts
/// together (docs/plant.md draws it).
///
///     command u_c(t_k) --check: finite, |u| <= 1 rad (else the last valid command, counted)-->
///       actuators: coll_TR += yaw damper(r);  servo delay, lag, rate and position limits, free play   (libs/actuators)
///         --> u_rotor over [t_k, t_k+1)
///       airframe: xdot = f(x, u_rotor, env), one RK4 step over [t_k, t_k+1)                         (libs/flight_model)
///       rotor speed ([rotor_speed]): I_R Omega' = Q_e - (P_MR + P_TR) / Omega, engine lag, PI governor; the airframe
///         flies Omega_k and the engine torque at t_k over the step, then Omega is stepped with the load at t_k
///         (libs/powertrain)
///       env over the step: steady wind (MIL-F-8785C shear) + 1-cosine gusts + Dryden turbulence at the hub's
///         height above ground (libs/disturbances); T_IGE / T_OGE of the terrain under the hub (Cheeseman-Bennett,
///         flight_model/ground_effect.hpp)
///     outputs at t_k: the truth (state, specific force, rotor), and the sensors' output equation (libs/sensors):
///       the deterministic response r = LP1((I + S)(I - E) x + b) that `validate` replays records against, and
///       the full measurement (noise, random biases, anti-aliasing, ADC, latency, failures) of the sensors service.
///
/// Split as MuJoCo splits mjModel from mjData: PlantModel is built once and never changes; PlantState holds
/// everything that changes per step. A step is prepare() (the air and the ground effect over [t_k, t_k+1), from the
/// state at t_k) then advance() (the command through the actuators, the airframe integrated to t_k+1): the dynamics
/// service publishes the truth in between. Neither allocates.
///
/// Faults inside the loop are detected, counted in PlantState::faults and replaced by a documented safe value:
/// a command that is not finite or beyond +-1 rad flies the last valid command; a ground-effect ratio that is not
/// finite or below 1 flies as 1; a measured height that is not finite is replaced by the terrain's; a step whose
/// state is not finite keeps the last finite state and sets `diverged`.

#include <Eigen/Core>
#include <cstdint>
#include <limits>

#include "helisim/actuators/actuators.hpp"
#include "helisim/analysis/analysis.hpp"
#include "helisim/disturbances/wind.hpp"
#include "helisim/flight_model/model.hpp"
#include "helisim/parameter_file/vehicle.hpp"
#include "helisim/sensors/sensor.hpp"
#include "helisim/terrain/terrain.hpp"

namespace helisim::plant {

/// The immutable plant.
struct PlantModel {
  VehicleConfig config;    ///< what it was built from (bare: with actuators, wind and ground effect switched off)
  Model airframe;          ///< SI flight model of config.airframe and config.sections.model
  double dt_s = 0.01;      ///< the step
  int rk4_substeps = 1;    ///< RK4 sub-steps per step (the actuators and the air step once per step)
  bool bare = false;       ///< the thesis's bare airframe
  /// Terrain under the vehicle for the ground effect (not owned; must outlive the plant). nullptr: flat ground at
  /// NED down = 0.
  const terrain::Terrain* terrain = nullptr;
  /// sign(dr'/dcoll_TR) of the airframe: the yaw damper is fed sign * r, so that its gain damps whatever the rotor's
  /// direction of rotation (+1 for the R-50, Appendix D: N_coll_TR = +156.2 1/s^2).
  double yaw_rate_feedback_sign = 1.0;
  Environment still_air;   ///< the airframe's air density, no wind
  bool wind_free = true;   ///< the [wind] table is still air: the step skips the wind model
};

/// Builds the plant. `bare`: the thesis's bare airframe (actuators pass the command through, still air, no ground
/// effect), whatever the tables say. Throws InputError when the tables do not fit the step (a sensor sampling faster
/// than 1/dt, a delay beyond the servo's buffer).
PlantModel build_plant(const VehicleConfig& config, double dt_s, const terrain::Terrain* terrain = nullptr,
                       bool bare = false);

/// The ground under the rotor, as the ground effect needs it.
struct GroundReading {
  double ratio = 1.0;  ///< T_IGE / T_OGE
  double hub_height_agl_m = std::numeric_limits<double>::quiet_NaN();  ///< NaN: no ground within 10 R below the hub
  double airspeed_m_s = 0.0;          ///< air speed at the hub parallel to the body x-y plane
  double induced_velocity_m_s = 0.0;  ///< v_i the washout used
};

/// Hub position in NED (model.hub: aft of and above the CG), from the state's position and Euler angles.
Eigen::Vector3d hub_position_ned(const Model& airframe, const StateVector& x);

/// T_IGE / T_OGE at state x in air `env`. z is the hub's height above the terrain straight down (searched to 10 R;
/// beyond, no ground effect), or, when `measured_cg_height_agl_m` is finite (a record's height channel), that height
/// plus the hub's height above the CG. v_i: `induced_velocity_m_s`, or the hover value sqrt(W / 2 rho A) when <= 0.
GroundReading ground_effect(const PlantModel& model, const StateVector& x, const Environment& env,
                            double induced_velocity_m_s,
                            double measured_cg_height_agl_m = std::numeric_limits<double>::quiet_NaN());

/// Faults the plant met, by kind.
struct PlantFaults {
  unsigned long long rejected_commands = 0;   ///< not finite or beyond +-1 rad: the last valid command flew
  unsigned long long nonfinite_states = 0;    ///< the step left a non-finite state: the last finite one was kept
  unsigned long long invalid_ground_effect = 0;  ///< a ratio not finite or below 1: flown as 1
  unsigned long long invalid_heights = 0;     ///< a measured height not finite: the terrain's was used
};

/// Everything that changes per step.
struct PlantState {
  double time_s = 0.0;
  long long step = 0;
  StateVector x = StateVector::Zero();
  ControlVector command = ControlVector::Zero();  ///< the last valid command
  ControlVector rotor = ControlVector::Zero();    ///< the controls at the rotor over [t_k-1, t_k)
  actuators::ActuatorSuiteState actuators;
  disturbances::WindState wind;
  disturbances::WindSample air;  ///< the air over [t_k, t_k+1) (after prepare)
  Environment env;               ///< what the airframe sees over [t_k, t_k+1) (after prepare)
  GroundReading ground;          ///< the ground effect over [t_k, t_k+1) (after prepare)
  double inflow_m_s = 0.0;       ///< main-rotor induced velocity at the start of the last step (for the washout)
  /// Rotor speed, engine torque and governor ([rotor_speed] enabled): Omega at t_k. Stepped after the airframe with
  /// the rotors' load torque at t_k; the airframe flies Omega_k and the engine torque at t_k over [t_k, t_k+1).
  powertrain::RotorSpeedState rotor_speed;
  sensors::ResponseState gyro;   ///< the rate gyros' deterministic response
  Eigen::Vector3d gyro_rad_s = Eigen::Vector3d::Zero();  ///< its output at t_k [rad/s]
  PlantFaults faults;
  bool prepared = false;
  bool diverged = false;
};

/// At rest at (x0, u0) at time t0: servos settled at u0, the turbulence seeded with `seed` and started at its
/// stationary distribution, the gyros' response settled.
void reset(const PlantModel& model, PlantState& state, const StateVector& x0, const ControlVector& u0,
           std::uint64_t seed, double t0_s = 0.0);

/// The air and the ground effect over [t_k, t_k+1) from the state at t_k (done once per step; advance() calls it when
/// the caller has not). `measured_cg_height_agl_m`: a record's height above ground for the ground effect (NaN: the
/// terrain).
void prepare(const PlantModel& model, PlantState& state,
             double measured_cg_height_agl_m = std::numeric_limits<double>::quiet_NaN());

/// The command through the actuators, the airframe integrated to t_k+1, the gyros' response at t_k+1.
void advance(const PlantModel& model, PlantState& state, const ControlVector& command);

/// prepare() then advance().
void step(const PlantModel& model, PlantState& state, const ControlVector& command,
          double measured_cg_height_agl_m = std::numeric_limits<double>::quiet_NaN());

/// The truth at t_k (after prepare): the state, the controls at the rotor over [t_k-1, t_k), the airframe's outputs and
/// the specific force at (x_k, those controls, the air over [t_k, t_k+1)).
struct PlantTruth {
  double time_s = 0.0;
  long long step = 0;
  StateVector x = StateVector::Zero();
  ControlVector controls_applied = ControlVector::Zero();
  ModelOutputs outputs;
  Eigen::Vector3d specific_force_body_m_s2 = Eigen::Vector3d::Zero();
  Eigen::Vector3d velocity_ned_m_s = Eigen::Vector3d::Zero();
  Environment env;
  GroundReading ground;
};
void truth(const PlantModel& model, const PlantState& state, PlantTruth& out);

/// What the sensors see of a truth.
sensors::VehicleTruthInput sensor_input(const PlantTruth& truth);

/// The sensors' output equation over successive truths: libs/sensors' suite with the plant's [sensors] table, the
/// angular acceleration for the lever arms by a backward difference of the rates, the frame step from the times.
/// Seeded at the first call; shared by the sensors service and `helisim simulate`.
struct SensorOutputState {
  sensors::SensorSuiteState suite;
  bool started = false;
  double previous_time_s = 0.0;
  sensors::Vec3 previous_rates = sensors::Vec3::Zero();
  unsigned long long nonfinite_truth = 0;  ///< truths with non-finite rates (the suite holds its last good sample)
};
sensors::SensorReadings measure(const PlantModel& model, SensorOutputState& state,
                                const sensors::VehicleTruthInput& truth, double time_s, std::uint64_t seed);

/// The plant in steady flight at a target.
struct PlantTrim {
  TrimResult trim;        ///< the airframe's trim; its controls are the commands (through the actuators' linkage)
  ControlVector rotor_controls = ControlVector::Zero();  ///< the controls at the rotor (the airframe's trim)
  GroundReading ground;   ///< the ground effect at the trim
  Environment env;        ///< the air the trim is in: the steady wind at the hub's height, the ground effect
  int passes = 0;         ///< trim / ground-effect fixed-point passes
};

/// The airframe trimmed in the steady part of the plant's air: the [wind] table's steady wind at the hub's height
/// above ground (gusts and turbulence have zero mean and are left out), in the ground effect of the terrain under the
/// hub, iterated to a fixed point of trim and ratio (|change| < 1e-9, at most 10 passes). The actuators are at rest:
/// a settled servo outputs its command, and the yaw damper adds nothing at r = 0; a trim control beyond a servo's
/// position limit fails the trim. trim.controls are the commands, L^-1 of the rotor's (actuators::linkage_inverse). target.altitude_m is the CG's height above the NED origin.
PlantTrim trim(const PlantModel& model, const TrimTarget& target);

/// xdot of the plant's airframe in its steady air as the state moves: the ground effect of the state's own hub height
/// (v_i for the washout held at `induced_velocity_m_s`) and the steady wind at that height; gusts and turbulence,
/// zero-mean, are left out. `u_rotor` are the controls at the rotor.
void steady_derivatives(const PlantModel& model, const StateVector& x, const ControlVector& u_rotor,
                        double induced_velocity_m_s, StateVector& xdot);

/// The airframe's states of the plant's linear model about a trim: analysis_states(), and `down` in ground effect.
StateSelection airframe_states(const PlantModel& model, const PlantTrim& trim);

/// The plant linearized about a trim, by central differences (Eq. 2.2) of steady_derivatives(), so the ground effect's
/// dependence on attitude and the wind's shear are in F; with the hub within 4 R of the ground the height (`down`) is
/// a state too, with the heave stiffness dT/dz of the ratio. With the actuators on, the commands reach the
/// airframe through their linear chain, appended as states (index -1 in `states`):
///   a pure delay T > 0 as its first-order Pade approximant e^{-sT} ~ (1 - sT/2) / (1 + sT/2)   ("delay_CH"),
///   a first-order servo 1 / (1 + tau s) ("servo_CH"), a second-order one wn^2 / (s^2 + 2 zeta wn s + wn^2)
///   ("servo_CH", "servo_rate_CH"), and the yaw damper's feedback -K sign r_hp into coll_TR with its washout state
///   ("damper_washout").
/// Rate and position limits, the damper's authority and free play are nonlinear and left out (small signals inside the
/// limits; a linkage's dead band passes nothing to a small signal, so it is taken as centred on the trim). G is per rad
/// of command. Without actuators F, G are the airframe's.
LinearModel linearize(const PlantModel& model, const PlantTrim& trim);

/// Frequency response of an airframe state (its position in airframe_states()) to a command channel, with the
/// actuators' exact transfer functions (e^{-jwT} times the servo's lag) and the yaw damper's loop closed, about a
/// trim, plus `extra_delay_s`. The airframe part is linearize()'s without the actuator states.
FrequencyResponse frequency_response(const PlantModel& model, const PlantTrim& trim, int control, int state_position,
                                     const std::vector<double>& freq_rad_s, double extra_delay_s = 0.0);

}  // namespace helisim::plant
