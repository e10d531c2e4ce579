#include "helisim/flightgear/net_fdm.hpp"

#include <cmath>
#include <cstring>

namespace helisim::flightgear {
namespace {

constexpr double kWgs84A_m = 6378137.0;
constexpr double kWgs84E2 = 6.69437999014e-3;  // first eccentricity squared
constexpr double kFeetPerMetre = 1.0 / 0.3048;
constexpr double kKnotsPerMetrePerSecond = 3600.0 / 1852.0;

/// Writes big-endian fields at their offsets in the struct's layout, in order.
class Writer {
 public:
  explicit Writer(Packet& p) : p_(p) {}
  void u32(std::uint32_t v) {
    align(4);
    for (int i = 3; i >= 0; --i) p_[at_++] = static_cast<std::uint8_t>(v >> (8 * i));
  }
  void i32(std::int32_t v) { u32(static_cast<std::uint32_t>(v)); }
  void f32(double v) {
    const float f = static_cast<float>(v);
    std::uint32_t bits;
    std::memcpy(&bits, &f, sizeof bits);
    u32(bits);
  }
  void f64(double v) {
    align(8);
    std::uint64_t bits;
    std::memcpy(&bits, &v, sizeof bits);
    for (int i = 7; i >= 0; --i) p_[at_++] = static_cast<std::uint8_t>(bits >> (8 * i));
  }
  void f32s(int n, double v = 0.0) {
    for (int i = 0; i < n; ++i) f32(v);
  }
  void u32s(int n, std::uint32_t v = 0) {
    for (int i = 0; i < n; ++i) u32(v);
  }
  std::size_t size() const { return at_; }

 private:
  void align(std::size_t a) { at_ = (at_ + a - 1) / a * a; }
  Packet& p_;
  std::size_t at_ = 0;
};

}  // namespace

void geodetic(const Origin& origin, double north_m, double east_m, double& latitude_rad, double& longitude_rad) {
  const double s = std::sin(origin.latitude_rad);
  const double w = 1.0 - kWgs84E2 * s * s;
  const double meridian = kWgs84A_m * (1.0 - kWgs84E2) / (w * std::sqrt(w));
  const double prime_vertical = kWgs84A_m / std::sqrt(w);
  latitude_rad = origin.latitude_rad + north_m / meridian;
  longitude_rad = origin.longitude_rad + east_m / (prime_vertical * std::cos(origin.latitude_rad));
}

void euler_rates(const double e[3], const double w[3], double out[3]) {
  const double sp = std::sin(e[0]), cp = std::cos(e[0]);
  const double qr = w[1] * sp + w[2] * cp;
  out[0] = w[0] + qr * std::tan(e[1]);
  out[1] = w[1] * cp - w[2] * sp;
  out[2] = qr / std::cos(e[1]);
}

Packet encode(const State& s, const Origin& origin) {
  Packet p{};
  Writer w(p);
  double lat = 0.0, lon = 0.0, rates[3];
  geodetic(origin, s.position_ned_m[0], s.position_ned_m[1], lat, lon);
  euler_rates(s.euler_rad, s.rates_body_rad_s, rates);
  const double* v = s.velocity_body_m_s;
  const double speed = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  w.u32(kNetFdmVersion);
  w.u32(0);  // padding
  w.f64(lon);
  w.f64(lat);
  w.f64(origin.altitude_m - s.position_ned_m[2]);
  w.f32(-s.position_ned_m[2]);  // agl
  for (const double a : s.euler_rad) w.f32(a);
  w.f32(std::atan2(v[2], v[0]));                                     // alpha
  w.f32(speed > 0.0 ? std::asin(std::fmin(1.0, std::fmax(-1.0, v[1] / speed))) : 0.0);  // beta
  for (const double r : rates) w.f32(r);
  w.f32(speed * kKnotsPerMetrePerSecond);                            // vcas
  w.f32(-s.velocity_ned_m_s[2] * kFeetPerMetre);                     // climb_rate
  for (const double x : s.velocity_ned_m_s) w.f32(x * kFeetPerMetre);
  for (const double x : s.velocity_body_m_s) w.f32(x * kFeetPerMetre);  // v_wind_body_*: still air
  for (const double a : s.accel_body_m_s2) w.f32(a * kFeetPerMetre);    // A_X/Y/Z_pilot
  w.f32(0.0);  // stall_warning
  w.f32(0.0);  // slip_deg
  w.u32(1);    // num_engines
  w.u32(2);    // eng_state[0]: running
  w.u32s(3);
  w.f32(s.rotor_rpm);
  w.f32s(3);
  w.f32s(8 * 4);  // fuel_flow, fuel_px, egt, cht, mp_osi, tit, oil_temp, oil_px
  w.u32(0);       // num_tanks
  w.f32s(4);
  w.u32(0);  // num_wheels
  w.u32s(3);
  w.f32s(3 * 3);  // gear_pos, gear_steer, gear_compression
  w.u32(static_cast<std::uint32_t>(s.unix_time_s));
  w.i32(0);          // warp
  w.f32(20000.0);    // visibility [m]
  w.f32s(10);        // elevator .. spoilers
  return p;
}

}  // namespace helisim::flightgear
