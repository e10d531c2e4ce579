// One update of the NN-augmented model-inversion controller (inversion + NN forward pass + weight update + PCH),
// the unit of its 100 Hz loop (Google Benchmark; report medians with --benchmark_repetitions=5).
#include <benchmark/benchmark.h>

#include <cmath>

#include "helisim/nn_control/nn_experiment.hpp"

namespace {

void run(benchmark::State& state, bool nn) {
  // Configured about the plant's hover trim and linearization (the bare R-50 airframe), as the experiment is.
  const helisim::NnNominalHover s = helisim::nn_nominal_hover(*helisim::preset_vehicle("r50"), 10.0);
  helisim::NnControllerConfig c = s.config;
  c.actuator_delay_s = 0.02, c.actuator_time_constant_s = 0.05;
  helisim::NnControllerState st = helisim::initial_nn_controller_state(c);
  helisim::nn_set_enabled(st, nn);
  helisim::NnMeasurement m = helisim::nn_measurement_from_state(s.trim.state);
  helisim::NnSetpoint sp;
  sp.position_ned_m = m.position_ned_m;
  long k = 0;
  for (auto _ : state) {
    m.rate_rad_s[1] = 0.05 * std::sin(0.01 * static_cast<double>(++k));  // a moving error keeps the NN adapting
    helisim::ControlVector u = helisim::nn_control_update(c, st, m, sp, 0.01);
    benchmark::DoNotOptimize(u);
    if (k % 10000 == 0) st = helisim::initial_nn_controller_state(c), helisim::nn_set_enabled(st, nn);
  }
}

void BM_NnControllerUpdate(benchmark::State& state) { run(state, true); }
void BM_InversionOnlyUpdate(benchmark::State& state) { run(state, false); }
BENCHMARK(BM_NnControllerUpdate);
BENCHMARK(BM_InversionOnlyUpdate);

}  // namespace
