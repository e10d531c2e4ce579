#pragma once
/// @file constants.hpp
/// The mathematical constants of the project, defined once.

namespace helisim {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kTwoPi = 2.0 * kPi;
inline constexpr double kDegree = kPi / 180.0;  ///< rad per degree

}  // namespace helisim
