#include "helisim/terrain/rotor_ground_effect.hpp"

#include <cmath>

#include "helisim/terrain/ranging.hpp"

namespace helisim::terrain {

Eigen::Vector3d hub_position_ned(const Model& model, const StateVector& x) {
  const Eigen::Matrix3d ned_from_body = ned_from_body_euler(x[sx::phi], x[sx::theta], x[sx::psi]);
  const Eigen::Vector3d hub_body(-model.hub.aft_m, 0.0, -model.hub.above_m);
  return Eigen::Vector3d(x[sx::north], x[sx::east], x[sx::down]) + ned_from_body * hub_body;
}

RotorGroundEffect terrain_ground_effect_ratio(const Model& model, const Environment& env, const Terrain& terrain,
                                              const StateVector& x, double vi, const GroundEffectConfig& options) {
  RotorGroundEffect out;
  const double radius = model.main_rotor.radius_m;
  const HeightReading h = height_above_terrain(terrain, hub_position_ned(model, x), 10.0 * radius);
  if (h.valid) out.hub_height_agl_m = h.height_m;
  const Eigen::Matrix3d body_from_ned = ned_from_body_euler(x[sx::phi], x[sx::theta], x[sx::psi]).transpose();
  const Eigen::Vector3d v_air =
      Eigen::Vector3d(x[sx::u], x[sx::v], x[sx::w]) - body_from_ned * env.wind_ned_m_s - env.gust_body_m_s;
  out.airspeed_m_s = std::hypot(v_air.x(), v_air.y());
  // Hover induced velocity from momentum theory when no previous value is known.
  out.induced_velocity_m_s =
      vi > 0.0 ? vi
               : std::sqrt(model.mass_kg * model.gravity_m_s2 / (2.0 * env.air_density_kg_m3 * model.main_rotor.disk_area_m2));
  out.ratio = ground_effect_thrust_ratio(out.hub_height_agl_m, radius, out.airspeed_m_s, out.induced_velocity_m_s, options);
  return out;
}

GroundEffectTrim trim_in_ground_effect(const Model& model, const Environment& env, TrimTarget target,
                                       const Terrain& terrain, double height_agl_m, const GroundEffectConfig& options) {
  GroundEffectTrim out;
  // The terrain under the target position (the trim state sits at north = east = 0).
  const Eigen::Vector3d probe(0.0, 0.0, terrain.bounds().min_ned_m.z() - 1.0);
  const HeightReading below = height_above_terrain(terrain, probe, terrain.bounds().max_ned_m.z() - probe.z() + 1.0);
  if (!below.valid || !std::isfinite(height_agl_m) || height_agl_m <= 0.0) {
    out.trim.message = !below.valid ? "no terrain below the trim position (0, 0)" : "height above ground must be positive";
    return out;
  }
  out.terrain_height_up_m = -(probe.z() + below.height_m);
  target.altitude_m = out.terrain_height_up_m + height_agl_m;
  Environment e = env;
  e.ground_effect_thrust_ratio = 1.0;
  double vi = 0.0;
  StateVector x = StateVector::Zero();
  x[sx::down] = -target.altitude_m;
  x[sx::u] = target.forward_m_s;  // first estimate of V; the trim replaces it
  for (out.passes = 1; out.passes <= 10; ++out.passes) {
    out.ground_effect = terrain_ground_effect_ratio(model, e, terrain, x, vi, options);
    const double change = std::abs(out.ground_effect.ratio - e.ground_effect_thrust_ratio);
    e.ground_effect_thrust_ratio = out.ground_effect.ratio;
    out.trim = trim(model, e, target);
    if (!out.trim.converged) return out;
    x = out.trim.state;
    vi = out.trim.outputs.inflow_mr_m_s;
    if (change < 1e-9 && out.passes > 1) break;
  }
  out.ground_effect = terrain_ground_effect_ratio(model, e, terrain, x, vi, options);
  return out;
}

}  // namespace helisim::terrain
