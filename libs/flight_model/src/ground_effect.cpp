#include "helisim/flight_model/ground_effect.hpp"

#include <algorithm>
#include <cmath>

namespace helisim {

double ground_effect_thrust_ratio(double height_hub_agl_m, double rotor_radius_m, double airspeed_m_s,
                                  double induced_velocity_m_s, const GroundEffectConfig& config) {
  if (!config.enabled || !(config.image_gain > 0.0)) return 1.0;
  if (!std::isfinite(height_hub_agl_m) || !(rotor_radius_m > 0.0) || !std::isfinite(rotor_radius_m)) return 1.0;
  // Hold the ratio below the clamp height, where the image-source model diverges (z = R/4).
  const double z = std::max(height_hub_agl_m, std::max(config.clamp_height_ratio, 0.26) * rotor_radius_m);
  const double image = rotor_radius_m / (4.0 * z);
  // Forward-speed washout: the wake is swept back, the image source weakens by 1 / (1 + (V/v_i)^2).
  double washout = 1.0;
  if (config.forward_speed_washout && induced_velocity_m_s > 0.0 && std::isfinite(induced_velocity_m_s) &&
      std::isfinite(airspeed_m_s)) {
    const double s = airspeed_m_s / induced_velocity_m_s;
    washout = 1.0 / (1.0 + s * s);
  }
  return 1.0 / (1.0 - std::min(config.image_gain * image * image * washout, 0.9));
}

}  // namespace helisim
