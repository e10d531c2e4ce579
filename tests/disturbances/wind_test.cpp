// Steady wind with the MIL-F-8785C shear and the discrete 1-cosine gust.
#include <gtest/gtest.h>

#include <cmath>

#include "helisim/disturbances/wind.hpp"

namespace helisim::disturbances {
namespace {

TEST(SteadyWind, ShearProfile) {
  SteadyWindConfig c;
  c.speed_20ft_m_s = 8.0;
  EXPECT_NEAR(shear_speed_m_s(c, 20.0 * kFt), 8.0, 1e-12);  // W20 at 20 ft by definition
  // Log law: the ratio of two heights is ln(h1/z0) / ln(h2/z0), z0 = 0.15 ft: at 200 ft, ln(1333.3) / ln(133.33) = 7.1955 / 4.8929 = 1.4706.
  EXPECT_NEAR(shear_speed_m_s(c, 200.0 * kFt) / 8.0, std::log(200.0 / 0.15) / std::log(20.0 / 0.15), 1e-12);
  EXPECT_NEAR(shear_speed_m_s(c, 200.0 * kFt) / 8.0, 1.4706, 1e-4);
  EXPECT_DOUBLE_EQ(shear_speed_m_s(c, 0.0), shear_speed_m_s(c, 3.0 * kFt));  // clamped below 3 ft
  c.shear = false;
  EXPECT_DOUBLE_EQ(shear_speed_m_s(c, 300.0), 8.0);
}

TEST(SteadyWind, DirectionIsWhereItComesFrom) {
  WindConfig c;
  c.steady.speed_20ft_m_s = 5.0;
  c.steady.shear = false;
  c.steady.direction_from_rad = M_PI / 2;  // from the east: blows toward the west (-E)
  WindState s;
  reset(c, s, 1);
  const auto w = step(c, s, WindInputs{}, 0.01);
  EXPECT_NEAR(w.wind_ned_m_s[0], 0.0, 1e-12);
  EXPECT_NEAR(w.wind_ned_m_s[1], -5.0, 1e-12);
}

TEST(DiscreteGust, OneMinusCosineShape) {
  EXPECT_DOUBLE_EQ(one_minus_cosine(0.0, 10.0, 3.0), 0.0);
  EXPECT_NEAR(one_minus_cosine(10.0, 10.0, 3.0), 3.0, 1e-15);      // peak V_m at x = d_m
  EXPECT_NEAR(one_minus_cosine(5.0, 10.0, 3.0), 1.5, 1e-15);       // half way up the ramp
  EXPECT_NEAR(one_minus_cosine(20.0, 10.0, 3.0), 0.0, 1e-15);      // over at 2 d_m
  EXPECT_DOUBLE_EQ(one_minus_cosine(20.1, 10.0, 3.0), 0.0);
}

TEST(DiscreteGust, FlownThroughAtTheAirspeed) {
  WindConfig c;
  c.gusts[0].start_s = 1.0;
  c.gusts[0].length_m = 15.0;
  c.gusts[0].amplitude_ned_m_s = {0.0, 0.0, -2.0};  // an up-gust
  WindState s;
  reset(c, s, 1);
  WindInputs in;
  in.airspeed_m_s = 10.0;
  const double dt = 0.01;
  double peak = 0.0, t_peak = 0.0, t_end = 0.0;
  for (int k = 0; k < 600; ++k) {
    in.time_s = k * dt;
    const auto w = step(c, s, in, dt);
    if (-w.wind_ned_m_s[2] > peak) peak = -w.wind_ned_m_s[2], t_peak = in.time_s + dt;
    if (w.wind_ned_m_s[2] != 0.0) t_end = in.time_s + dt;
  }
  EXPECT_NEAR(peak, 2.0, 1e-12);
  EXPECT_NEAR(t_peak, 1.0 + 15.0 / 10.0, 1e-9);      // d_m / V after the start
  EXPECT_NEAR(t_end, 1.0 + 2 * 15.0 / 10.0, 1.5 * dt);  // gone after 2 d_m / V (to the step, and rounding)
}

TEST(Wind, ValidateNamesTheKey) {
  WindConfig c;
  EXPECT_TRUE(validate(c).empty());
  c.turbulence.w20_m_s = -1.0;
  EXPECT_EQ(validate(c).rfind("turbulence.w20_m_s", 0), 0u);
}

}  // namespace
}  // namespace helisim::disturbances
