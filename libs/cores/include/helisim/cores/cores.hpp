#pragma once
/// @file cores.hpp
/// The per-frame logic of each role of a run (docs/runtime.md), with no DDS: built once from its configuration, then
/// one call per frame from the topic sample it answers to the sample it publishes. The services in services/ wrap
/// each core in a DDS shell; `helisim run --executor fused` calls the five in one process in the lockstep frame order.
/// Equal inputs give equal outputs bit for bit, whichever executor calls them.
#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "actuators.h"
#include "clock.h"
#include "environment.h"
#include "helisim/analysis/analysis.hpp"
#include "helisim/hover_control/hover_controller.hpp"
#include "helisim/nn_control/nn_experiment.hpp"
#include "helisim/nn_control/waypoints.hpp"
#include "helisim/plant/plant.hpp"
#include "helisim/realtime/frame_account.hpp"
#include "helisim/terrain/ranging.hpp"
#include "ranging.h"
#include "sensors.h"
#include "vehicle_state.h"

namespace helisim::cores {

/// The sensors: the plant's output equation (libs/plant measure()), seeded by the run and driven by sim time.
struct SensorsConfig {
  std::string params = "r50";
  std::vector<std::string> overrides;
  std::uint64_t seed = 1;
  double dt_s = 0.01;
};

class SensorsCore {
 public:
  explicit SensorsCore(const SensorsConfig& c);
  /// sensors(k) from truth(k), stamped with its frame.
  helisim_msg_SensorSample step(const helisim_msg_VehicleTruth& truth, unsigned long long run_id);
  /// Counters for the service summary: GPS fixes, non-finite truth, dropped samples per sensor.
  void summary(nlohmann::json& stats) const;

 private:
  plant::PlantModel plant_;
  plant::SensorOutputState state_;
  std::uint64_t seed_;
  unsigned long long gps_fixes_ = 0;
};

/// The terrain: height above ground and the 8 ultrasonic channels (libs/terrain ranging_step).
struct TerrainConfig {
  std::string spec = "builtin:flat";
  std::string backend = "embree";
  double resolution_m = 0.1;
  double rate_hz = 20.0;
  int rays = 16;
  std::uint64_t seed = 1;
  bool noiseless = false;
};

class TerrainCore {
 public:
  /// Throws terrain::TerrainInputError for a terrain that cannot be loaded.
  explicit TerrainCore(const TerrainConfig& c);
  /// ranging(k) from truth(k); a truth with a non-finite position or attitude is answered with invalid readings.
  helisim_msg_Ranging step(const helisim_msg_VehicleTruth& truth, unsigned long long run_id);
  void summary(nlohmann::json& stats) const;

 private:
  TerrainConfig config_;
  std::unique_ptr<terrain::Terrain> terrain_;
  terrain::RangingModel model_;
  terrain::RangingState state_;
  long invalid_height_ = 0, bad_truth_ = 0;
};

/// The controller: LQR hover / position hold, the NN-augmented inversion, or open loop, with scripted inputs on top.
struct ControllerConfig {
  std::string params = "r50";
  std::vector<std::string> overrides;
  std::string wind_from;  ///< open loop: a scenario file whose [wind] table replaces the parameter file's
  double altitude_m = 10.0, dt_s = 0.01;
  std::string law = "hover";  ///< hover, nn, inversion, open-loop
  std::string terrain = "builtin:flat", terrain_backend = "embree";  ///< open loop: the ground the plant is trimmed over
  double descend_to_m = -1.0, descent_rate_m_s = 0.5, descent_start_s = 2.0;
  std::string inversion_error = "none";  ///< none, fig8.3
  double output_filter_s = -1.0, pch_delay_s = -1.0, pch_lag_s = -1.0;  ///< -1: from the parameter file
  bool pitch_doublets = false;
  std::string waypoints;  ///< "north,east,altitude,heading;..." [m, m, m, rad]
  double waypoint_radius_m = 0.5, waypoint_hold_s = 2.0, heading_tolerance_rad = -1.0;  ///< -1: the library's
  std::vector<std::string> inputs;  ///< step|doublet|sine|chirp specs (helisim simulate --input)
};

class ControllerCore {
 public:
  /// Throws std::invalid_argument (a bad input, waypoint or combination) or InputError (no trim).
  explicit ControllerCore(const ControllerConfig& c);
  ~ControllerCore();
  /// actuators(k) from sensors(k).
  helisim_msg_ActuatorCommand step(const helisim_msg_SensorSample& s, unsigned long long run_id);
  /// The law's counters, and for nn/inversion the tracking, NN and waypoint figures.
  void summary(nlohmann::json& stats) const;
  /// The hover trim's controls of the controller's model (coll_mr, b1, a1, coll_tr) [rad]: the centre of a pilot's
  /// sticks (libs/pilot_input).
  ControlVector hover_trim() const;
  /// While a pilot flies: the law's hold moves to the vehicle's measured position, height and heading, and the hover
  /// law's integrators are emptied, so that handed back it holds where the pilot left it instead of flying back to
  /// the start with wound-up integrators. A measurement that is not finite is ignored.
  void hold_at(const helisim_msg_SensorSample& s);
  /// Whether the law flies rate commands: nn or inversion without waypoints, the rate command / attitude hold of
  /// Figure 8.1 (its own command 0, or the Figure 8.3 doublets).
  bool rate_mode() const;
  /// The pilot's command for the next step() only (the rate-command augmentation, docs/pilot.md): the rate mode's
  /// setpoint becomes w omega_pilot + (1 - w) omega_law [rad/s], and the height reference climbs at w climb_m_s
  /// [m/s]; the attitude reference integrates the blended rate, so that handed back (w -> 0) the law holds the
  /// attitude and height the pilot left. Throws std::logic_error unless rate_mode().
  void pilot_rate_command(const Eigen::Vector3d& rate_rad_s, double climb_m_s, double weight);

 private:
  struct State;
  std::unique_ptr<State> s_;
};

/// "north,east,altitude,heading;..." into `config.waypoints`; returns the count. Throws std::invalid_argument naming
/// the waypoint and why.
int parse_waypoints(const std::string& text, WaypointConfig& config);

/// The dynamics: the plant (airframe, actuators, wind, ground effect over the terrain) trimmed in hover at the start.
struct DynamicsConfig {
  std::string params = "r50";
  std::vector<std::string> overrides;
  std::string wind_from;
  double dt_s = 0.01, altitude_m = 10.0;
  std::string terrain = "builtin:flat", terrain_backend = "embree";
  std::uint64_t seed = 1;  ///< the turbulence's
};

class DynamicsCore {
 public:
  /// Throws InputError (no trim, a bad terrain).
  explicit DynamicsCore(const DynamicsConfig& c);
  /// The hover trim's controls: flown over a frame without a valid command.
  const ControlVector& safe_command() const { return safe_; }
  /// truth(k): the air and ground effect over [t_k, t_k+1) are prepared, then the state at t_k is sampled.
  helisim_msg_VehicleTruth truth(unsigned long long k, unsigned long long command_frame, unsigned long long run_id);
  /// environment(k), after truth(k).
  helisim_msg_EnvironmentSample environment(unsigned long long k, unsigned long long run_id) const;
  /// Integrates over [t_k, t_k+1) with `applied`; false when the state is no longer finite.
  bool advance(const ControlVector& applied);
  const plant::PlantState& state() const { return state_; }

 private:
  double dt_s_;
  std::unique_ptr<terrain::Terrain> terrain_;
  plant::PlantModel plant_;
  ControlVector safe_;
  plant::PlantState state_;
  plant::PlantTruth truth_;
};

/// What is wrong with a command of a run with period `dt_s` (Refusal::none: nothing): a value not finite or beyond
/// the plant's limits (+-1 rad), or a stamp that is not its frame's (frame_id not FRAME_NONE, sim_time_s more than
/// half a period from frame * dt_s). docs/contract.md, "Refused".
realtime::Refusal command_refusal(const helisim_msg_ActuatorCommand& c, double dt_s);

}  // namespace helisim::cores
