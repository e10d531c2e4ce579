// One sensor update (the whole R-50 suite and one gyro triad), one turbulence step, one actuator step.
#include <benchmark/benchmark.h>

#include <cmath>

#include "helisim/actuators/actuators.hpp"
#include "helisim/disturbances/wind.hpp"
#include "helisim/sensors/sensor.hpp"

namespace {

void BM_SensorSuiteUpdate(benchmark::State& st) {
  const auto c = helisim::sensors::r50_sensor_defaults();
  helisim::sensors::SensorSuiteState s;
  helisim::sensors::VehicleTruthInput x;
  helisim::sensors::reset(c, s, 1, x, 0.0, 0.01);
  double t = 0.0;
  for (auto _ : st) {
    t += 0.01;
    x.rates_body_rad_s[0] = std::sin(t);
    auto r = helisim::sensors::update(c, s, x, t, 0.01);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_SensorSuiteUpdate);

void BM_GyroUpdate(benchmark::State& st) {
  const auto c = helisim::sensors::r50_sensor_defaults().gyro;
  helisim::sensors::TriadState s;
  helisim::sensors::reset(c, s, 1, helisim::sensors::Vec3::Zero(), 0.0, 0.01);
  double t = 0.0;
  for (auto _ : st) {
    t += 0.01;
    auto r = helisim::sensors::update(c, s, helisim::sensors::Vec3(std::sin(t), 0, 0), t, 0.01);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_GyroUpdate);

void BM_TurbulenceStep(benchmark::State& st) {
  helisim::disturbances::WindConfig c;
  c.turbulence.enabled = true;
  c.steady.speed_20ft_m_s = 5.0;
  helisim::disturbances::WindState s;
  helisim::disturbances::reset(c, s, 1);
  helisim::disturbances::WindInputs in;
  in.airspeed_m_s = 5.0;
  in.altitude_m = 10.0;
  for (auto _ : st) {
    in.time_s += 0.01;
    auto w = helisim::disturbances::step(c, s, in, 0.01);
    benchmark::DoNotOptimize(w);
  }
}
BENCHMARK(BM_TurbulenceStep);

void BM_ActuatorStep(benchmark::State& st) {
  helisim::actuators::ActuatorSuiteConfig c;
  c.enabled = true;
  c.yaw_damper.enabled = true;
  helisim::actuators::ActuatorSuiteState s;
  helisim::actuators::reset(c, s, {0.1, 0.0, 0.0, 0.05});
  double t = 0.0;
  for (auto _ : st) {
    t += 0.01;
    auto u = helisim::actuators::step(c, s, {0.1, 0.01 * std::sin(t), 0.0, 0.05}, 0.1, 0.01);
    benchmark::DoNotOptimize(u);
  }
}
BENCHMARK(BM_ActuatorStep);

}  // namespace
