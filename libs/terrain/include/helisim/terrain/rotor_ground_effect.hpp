#pragma once
/// @file rotor_ground_effect.hpp
/// Ground effect of the terrain under the main rotor: the glue between the terrain query, the flight model's state and
/// helisim::ground_effect_thrust_ratio (Cheeseman-Bennett with forward-speed washout, flight_model/ground_effect.hpp).
/// For the dynamics service (call terrain_ground_effect_ratio each step, put the result into
/// Environment::ground_effect_thrust_ratio) and for trim in ground effect.

#include "helisim/analysis/analysis.hpp"
#include "helisim/flight_model/ground_effect.hpp"
#include "helisim/flight_model/model.hpp"
#include "helisim/terrain/terrain.hpp"

namespace helisim::terrain {

/// What the ratio was computed from, for recording.
struct RotorGroundEffect {
  double ratio = 1.0;                  ///< T_IGE / T_OGE
  double hub_height_agl_m = std::numeric_limits<double>::quiet_NaN();  ///< NaN: no terrain below within the range
  double airspeed_m_s = 0.0;           ///< horizontal air speed at the rotor, body axes
  double induced_velocity_m_s = 0.0;
};

/// Hub position (model.hub: aft, above the CG) in NED from the state's position and Euler angles.
Eigen::Vector3d hub_position_ned(const Model& model, const StateVector& x);

/// The ratio at state x: z = height of the hub above the terrain straight down (searched to 10 R, beyond that the
/// ratio is 1), V = |(u_a, v_a)| the air velocity in the body x-y plane (wind and gust from env), v_i = the last
/// induced velocity (ModelOutputs::inflow_mr_m_s of the previous step; <= 0 uses the hover value sqrt(W / 2 rho A)).
/// No heap allocation.
RotorGroundEffect terrain_ground_effect_ratio(const Model& model, const Environment& env, const Terrain& terrain,
                                              const StateVector& x, double induced_velocity_m_s,
                                              const GroundEffectConfig& options = {});

struct GroundEffectTrim {
  TrimResult trim;
  RotorGroundEffect ground_effect;
  double terrain_height_up_m = 0.0;  ///< terrain under the CG (up)
  int passes = 0;
};

/// Trim with the CG `height_agl_m` above the terrain below the target's position (target.altitude_m is replaced):
/// the ratio depends on the trim (hub height through the attitude, V, v_i), so trim and ratio are iterated to a fixed
/// point (|change of ratio| < 1e-9, at most 10 passes). Fails (converged = false, message) when the terrain has no
/// surface below the origin.
GroundEffectTrim trim_in_ground_effect(const Model& model, const Environment& env, TrimTarget target,
                                       const Terrain& terrain, double height_agl_m,
                                       const GroundEffectConfig& options = {});

}  // namespace helisim::terrain
