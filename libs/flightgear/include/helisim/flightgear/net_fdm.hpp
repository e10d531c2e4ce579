#pragma once
/// @file net_fdm.hpp
/// FlightGear's native-FDM packet (`FGNetFDM`, version 24, FlightGear src/Network/net_fdm.hxx): the vehicle's state
/// as FlightGear shows it with `--native-fdm=socket,in,...  --fdm=null` (docs/flightgear.md). 408 bytes, every field
/// in network byte order (big-endian IEEE 754 for float and double), laid out as the C struct with no packing
/// beyond its natural alignment. No sockets here: the viewer service sends what this encodes.
#include <array>
#include <cstddef>
#include <cstdint>

namespace helisim::flightgear {

inline constexpr std::uint32_t kNetFdmVersion = 24;
inline constexpr std::size_t kNetFdmSize = 408;
using Packet = std::array<std::uint8_t, kNetFdmSize>;

/// Where the simulation's NED origin (the start point on the ground) lies on the WGS-84 ellipsoid.
struct Origin {
  double latitude_rad = 0.0;
  double longitude_rad = 0.0;
  double altitude_m = 0.0;  ///< of the ground at the origin, above sea level
};

/// The vehicle's state at one instant, SI and NED as on helisim/truth.
struct State {
  double position_ned_m[3] = {0, 0, 0};
  double velocity_ned_m_s[3] = {0, 0, 0};
  double velocity_body_m_s[3] = {0, 0, 0};  ///< u, v, w over ground (in still air, through the air)
  double euler_rad[3] = {0, 0, 0};          ///< roll, pitch, yaw (3-2-1)
  double rates_body_rad_s[3] = {0, 0, 0};   ///< p, q, r
  double accel_body_m_s2[3] = {0, 0, 0};    ///< specific force, body axes
  double rotor_rpm = 0.0;                   ///< main rotor [rev/min]
  double unix_time_s = 0.0;                 ///< wall clock, for FlightGear's time of day
};

/// Latitude and longitude of a point `north_m`, `east_m` from `origin` on the tangent plane: the flat-earth offsets
/// over the WGS-84 meridian radius M = a(1-e^2)/(1-e^2 sin^2 phi)^1.5 and prime-vertical radius
/// N = a/sqrt(1-e^2 sin^2 phi) at the origin's latitude (Torge, Geodesy, eq. 4.17/4.18):
/// lat = lat0 + north/M, lon = lon0 + east/(N cos lat0). Good to 1 mm within a few km of the origin.
void geodetic(const Origin& origin, double north_m, double east_m, double& latitude_rad, double& longitude_rad);

/// Euler angle rates from body rates (3-2-1): phi' = p + (q sin phi + r cos phi) tan theta,
/// theta' = q cos phi - r sin phi, psi' = (q sin phi + r cos phi) / cos theta (Stevens & Lewis, eq. 1.3-22).
void euler_rates(const double euler_rad[3], const double rates_body_rad_s[3], double out[3]);

/// The packet of `s`: position from `origin` (altitude = origin altitude - down; agl = -down over the origin's
/// ground), attitude, Euler rates, angle of attack and sideslip from the body velocity, calibrated airspeed as the
/// ground speed (knots; still air), velocities in ft/s, specific force in ft/s^2, one engine running at the rotor
/// rpm, no tanks or wheels, visibility 20 km, control surfaces zero.
Packet encode(const State& s, const Origin& origin);

}  // namespace helisim::flightgear
