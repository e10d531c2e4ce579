#pragma once
/// @file parameters.hpp
/// The aircraft parameter set at the edge of the model: the names and units of the thesis's Appendix A
/// (English units, stations and waterlines in inches), plus named keys for what Appendix A lacks.
/// build_model() converts a ParameterSet once into the SI Model; nothing inside the model sees these units.

#include <array>
#include <optional>
#include <string>
#include <string_view>

namespace helisim {

// One row per parameter: NAME, unit (as in Appendix A), lower bound, upper bound, description.
// Bounds are physical plausibility limits for a small helicopter, used to reject bad input.
#define HELISIM_PARAMETER_TABLE(X)                                                                              \
  X(FS_CG, "in", -1e3, 1e3, "fuselage station of the CG (positive aft)")                                       \
  X(WL_CG, "in", -1e3, 1e3, "waterline of the CG (positive up)")                                               \
  X(WT, "lb", 1.0, 2000.0, "gross weight")                                                                     \
  X(IX, "slug*ft^2", 1e-3, 1e3, "roll moment of inertia")                                                      \
  X(IY, "slug*ft^2", 1e-3, 1e3, "pitch moment of inertia")                                                     \
  X(IZ, "slug*ft^2", 1e-3, 1e3, "yaw moment of inertia")                                                       \
  X(IXZ, "slug*ft^2", -1e2, 1e2, "roll-yaw product of inertia")                                                \
  X(FS_HUB, "in", -1e3, 1e3, "fuselage station of the main-rotor hub")                                         \
  X(WL_HUB, "in", -1e3, 1e3, "waterline of the main-rotor hub")                                                \
  X(IS, "rad", -0.3, 0.3, "main-rotor shaft tilt, positive backward")                                          \
  X(E_MR, "ft", 0.0, 2.0, "effective flapping hinge offset")                                                   \
  X(I_B, "slug*ft^2", 1e-3, 1e2, "flapping inertia of one blade about the hinge")                              \
  X(R_MR, "ft", 0.5, 30.0, "main-rotor radius")                                                                \
  X(A_MR, "1/rad", 1.0, 7.0, "main-rotor blade lift-curve slope")                                              \
  X(RPM_MR, "rev/min", 100.0, 5000.0, "main-rotor speed")                                                      \
  X(CDO, "-", 0.0, 0.1, "main-rotor blade profile drag coefficient")                                           \
  X(B_MR, "-", 1.0, 8.0, "number of main-rotor blades")                                                        \
  X(C_MR, "ft", 0.01, 3.0, "main-rotor blade chord")                                                           \
  X(TWST_MR, "rad", -0.5, 0.5, "main-rotor linear blade twist")                                                \
  X(K1, "-", -2.0, 2.0, "tan(delta-3), pitch-flap coupling")                                                   \
  X(DIR, "-", -1.0, 1.0, "rotation direction lambda: -1 clockwise, +1 counter-clockwise seen from above")      \
  X(FS_FUS, "in", -1e3, 1e3, "fuselage station of the fuselage centre of pressure")                            \
  X(WL_FUS, "in", -1e3, 1e3, "waterline of the fuselage centre of pressure")                                   \
  X(XUU_FUS, "ft^2", -100.0, 0.0, "fuselage frontal drag area (negative)")                                     \
  X(YVV_FUS, "ft^2", -100.0, 0.0, "fuselage side drag area (negative)")                                        \
  X(ZWW_FUS, "ft^2", -100.0, 0.0, "fuselage plan-view drag area (negative)")                                   \
  X(FS_WN, "in", -1e3, 1e3, "fuselage station of the wing aerodynamic centre")                                 \
  X(WL_WN, "in", -1e3, 1e3, "waterline of the wing aerodynamic centre")                                        \
  X(ZUU_WN, "ft^2", -100.0, 100.0, "wing lift per dynamic pressure at zero incidence")                         \
  X(ZUW_WN, "ft^2", -100.0, 0.0, "wing lift-curve slope times area (negative)")                                \
  X(ZMAX_WN, "ft^2", -100.0, 0.0, "wing stalled force per dynamic pressure (negative)")                        \
  X(B_WN, "ft", 1e-3, 100.0, "wing span")                                                                      \
  X(FS_HT, "in", -1e3, 1e3, "fuselage station of the horizontal-tail aerodynamic centre")                      \
  X(WL_HT, "in", -1e3, 1e3, "waterline of the horizontal-tail aerodynamic centre")                             \
  X(ZUU_HT, "ft^2", -100.0, 100.0, "horizontal-tail lift per dynamic pressure at zero incidence")              \
  X(ZUW_HT, "ft^2", -100.0, 0.0, "horizontal-tail lift-curve slope times area (negative)")                     \
  X(ZMAX_HT, "ft^2", -100.0, 0.0, "horizontal-tail stalled force per dynamic pressure (negative)")             \
  X(FS_VT, "in", -1e3, 1e3, "fuselage station of the vertical-fin aerodynamic centre")                         \
  X(WL_VT, "in", -1e3, 1e3, "waterline of the vertical-fin aerodynamic centre")                                \
  X(YUU_VT, "ft^2", -100.0, 100.0, "fin side force per dynamic pressure at zero sideslip")                     \
  X(YUV_VT, "ft^2", -100.0, 0.0, "fin lift-curve slope times area (negative)")                                 \
  X(YMAX_VT, "ft^2", -100.0, 0.0, "fin stalled side force per dynamic pressure (negative)")                    \
  X(FS_TR, "in", -1e3, 1e3, "fuselage station of the tail-rotor hub")                                          \
  X(WL_TR, "in", -1e3, 1e3, "waterline of the tail-rotor hub")                                                 \
  X(R_TR, "ft", 0.05, 10.0, "tail-rotor radius")                                                               \
  X(A_TR, "1/rad", 0.5, 7.0, "tail-rotor blade lift-curve slope")                                              \
  X(SOL_TR, "-", 0.0, 0.5, "tail-rotor solidity (derived: B_TR*C_TR/(pi*R_TR); a value given must agree)")                 \
  X(RPM_TR, "rev/min", 100.0, 20000.0, "tail-rotor speed")                                                     \
  X(TWST_TR, "rad", -0.5, 0.5, "tail-rotor linear blade twist")                                                \
  X(B_TR, "-", 1.0, 8.0, "number of tail-rotor blades")                                                        \
  X(C_TR, "ft", 0.005, 2.0, "tail-rotor blade chord")                                                          \
  X(CDO_TR, "-", 0.0, 0.1, "tail-rotor profile drag coefficient (the tail-rotor power; not in Appendix A)")                \
  X(TR_INDUCED_SIGN, "-", -1.0, 1.0, "+1: momentum theory; -1: the thesis's tail rotor (induced flow adds, docs)") \
  X(R_CR, "ft", 0.05, 10.0, "control-rotor (flybar) radius")                                                   \
  X(LB_CR, "ft", 0.01, 10.0, "control-rotor paddle length")                                                    \
  X(A_CR, "1/rad", 0.1, 7.0, "control-rotor paddle lift-curve slope")                                          \
  X(C_CR, "ft", 0.01, 3.0, "control-rotor paddle chord")                                                       \
  X(I_B_CR, "slug*ft^2", 1e-5, 10.0, "control-rotor blade inertia")                                            \
  X(K_MR, "-", 0.0, 2.0, "swashplate-to-main-rotor direct mixing k_MR (Eq. 5.16-5.17)")                        \
  X(K_BETA, "-", 0.0, 2.0, "control-rotor-tilt-to-main-rotor mixing k_beta (Eq. 5.16-5.17)")                   \
  X(K_CR, "-", 0.0, 5.0, "swashplate-to-control-rotor gearing k_CR (Eq. 5.59)")                                \
  X(THETA0_CR, "rad", -1.0, 1.0, "control-rotor paddle pitch in the gust terms (Eq. 5.55-5.56)")               \
  X(VTRANS, "ft/s", 1.0, 500.0, "speed of the wake-function transition of the dihedral effect")                \
  X(RHO, "slug/ft^3", 1e-4, 0.005, "air density")                                                              \
  X(G, "ft/s^2", 30.0, 34.0, "gravitational acceleration")

enum class Param : int {
#define HELISIM_PARAM_ENUM(name, unit, lo, hi, text) name,
  HELISIM_PARAMETER_TABLE(HELISIM_PARAM_ENUM)
#undef HELISIM_PARAM_ENUM
      kCount
};

inline constexpr int kParamCount = static_cast<int>(Param::kCount);

/// Static description of one parameter.
struct ParamInfo {
  std::string_view name;
  std::string_view unit;
  double min_value;
  double max_value;
  std::string_view description;
};

/// Description of every parameter, indexed by Param.
const std::array<ParamInfo, kParamCount>& parameter_table();
/// Looks a parameter up by its Appendix A name (case-sensitive); nullopt when unknown.
std::optional<Param> find_parameter(std::string_view name);

/// A complete set of aircraft parameters in Appendix A units. Plain value type.
struct ParameterSet {
  std::array<double, kParamCount> values{};
  double& operator[](Param p) { return values[static_cast<int>(p)]; }
  double operator[](Param p) const { return values[static_cast<int>(p)]; }
};

/// Built-in presets: "r50" (Appendix A as the Chapter 5 tables were computed, see docs/model.md),
/// "r50-appendix-a" (Appendix A verbatim), "r50-avionics" (r50 plus the 25 lbm avionics box of Table 7.1).
std::optional<ParameterSet> preset(std::string_view name);
/// Names accepted by preset().
std::array<std::string_view, 3> preset_names();

/// Checks a value against the parameter's bounds; returns an empty string when valid, else the reason.
std::string check_parameter_value(Param p, double value);

}  // namespace helisim
