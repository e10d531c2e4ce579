#pragma once
/// @file units.hpp
/// Conversion factors from the thesis's English units to SI (exact definitions).

namespace helisim::units {
inline constexpr double kFoot = 0.3048;                      ///< m per ft
inline constexpr double kInch = 0.0254;                      ///< m per in
inline constexpr double kFoot2 = kFoot * kFoot;              ///< m^2 per ft^2
inline constexpr double kPound = 4.4482216152605;            ///< N per lbf
inline constexpr double kSlug = kPound / kFoot;              ///< kg per slug (lbf s^2/ft)
inline constexpr double kSlugFoot2 = kSlug * kFoot2;         ///< kg m^2 per slug ft^2
inline constexpr double kSlugPerCubicFoot = kSlug / (kFoot * kFoot * kFoot);  ///< kg/m^3 per slug/ft^3
}  // namespace helisim::units
