#pragma once
/// @file ground_effect.hpp
/// Rotor thrust in ground effect, for Environment::ground_effect_thrust_ratio.
///
/// Cheeseman & Bennett (1955), "The effect of the ground on a helicopter rotor in forward flight", ARC R&M 3021,
/// from a rotor modelled as a source with its image below the ground, at constant power:
///   hover:    T_IGE / T_OGE = 1 / (1 - k (R / 4z)^2)
///   forward:  T_IGE / T_OGE = 1 / (1 - k (R / 4z)^2 / (1 + (V / v_i)^2))      (the washout: (v_i/V)^2 for V >> v_i)
/// (also Leishman, Principles of Helicopter Aerodynamics, 2nd ed., Sec. 5.6; Padfield, Helicopter Flight Dynamics,
/// Sec. 3.2.1). z is the height of the rotor hub above the terrain under it, R the rotor radius, V the rotor's speed
/// relative to the air parallel to the ground, v_i the induced velocity, k the strength of the image source (1: their
/// source model; `helisim validate` fits it). At z = R the hover ratio is 16/15 = 1.0667 for k = 1.
/// The source model diverges at z = R/4; below z_min = `clamp_height_ratio` R (default 0.5 R, ratio 4/3, about where
/// measurements level off, Leishman Fig. 5.31) the ratio is held at its z_min value, and k (R/4z)^2 is held below
/// 0.9 (a ratio of at most 10).

namespace helisim {

/// The parameter file's [ground_effect] table.
struct GroundEffectConfig {
  bool enabled = true;              ///< false: thrust out of ground effect at every height
  double image_gain = 1.0;          ///< k, strength of the image source [-]
  double clamp_height_ratio = 0.5;  ///< z/R below which the ratio is held [-]
  bool forward_speed_washout = true;  ///< false: the hover ratio at every speed
};

/// T_IGE / T_OGE (>= 1). Returns 1 when disabled, when the height is not finite (no terrain found below the rotor) or
/// when the radius is not positive (the effect fades smoothly: 0.7 % at z = 3R). Speeds in m/s; the washout is off
/// when induced_velocity_m_s <= 0.
double ground_effect_thrust_ratio(double height_hub_agl_m, double rotor_radius_m, double airspeed_m_s = 0.0,
                                  double induced_velocity_m_s = 0.0, const GroundEffectConfig& config = {});

}  // namespace helisim
