// Benchmarks of the flight model's hot path and of the analyses (Google Benchmark; report medians with
// --benchmark_repetitions=5 --benchmark_report_aggregates_only=true on this shared machine).
#include <benchmark/benchmark.h>

#include "helisim/analysis/analysis.hpp"

namespace {

struct Setup {
  helisim::Model model = helisim::build_model(*helisim::preset("r50"));
  helisim::Environment env = helisim::default_environment(model);
  helisim::TrimResult trim = helisim::trim(model, env, helisim::TrimTarget{});
};

void BM_Derivatives(benchmark::State& state) {
  const Setup s;
  helisim::StateVector x = s.trim.state, xdot;
  x[helisim::sx::p] += 0.05;
  for (auto _ : state) {
    helisim::derivatives(s.model, x, s.trim.controls, s.env, xdot);
    benchmark::DoNotOptimize(xdot);
  }
}
BENCHMARK(BM_Derivatives);

/// One 10 ms model step (RK4, four derivative evaluations): the unit of the 100 Hz loop.
void BM_Step10ms(benchmark::State& state) {
  const Setup s;
  helisim::StateVector x = s.trim.state;
  x[helisim::sx::p] += 0.05;
  for (auto _ : state) {
    helisim::step_rk4(s.model, s.trim.controls, s.env, 0.01, 1, x);
    benchmark::DoNotOptimize(x);
    if (!x.allFinite() || std::abs(x[helisim::sx::phi]) > 1.0) x = s.trim.state;  // keep it near hover
  }
  state.counters["real_time_factor"] = benchmark::Counter(0.01, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_Step10ms);

void BM_TrimHover(benchmark::State& state) {
  const Setup s;
  for (auto _ : state) benchmark::DoNotOptimize(helisim::trim(s.model, s.env, helisim::TrimTarget{}));
}
BENCHMARK(BM_TrimHover)->Unit(benchmark::kMicrosecond);

void BM_TrimForward20fps(benchmark::State& state) {
  const Setup s;
  for (auto _ : state) benchmark::DoNotOptimize(helisim::trim(s.model, s.env, helisim::TrimTarget{6.096}));
}
BENCHMARK(BM_TrimForward20fps)->Unit(benchmark::kMicrosecond);

void BM_Linearize(benchmark::State& state) {
  const Setup s;
  for (auto _ : state) benchmark::DoNotOptimize(helisim::linearize(s.model, s.env, s.trim.state, s.trim.controls));
}
BENCHMARK(BM_Linearize)->Unit(benchmark::kMicrosecond);

void BM_Modes(benchmark::State& state) {
  const Setup s;
  const auto lin = helisim::linearize(s.model, s.env, s.trim.state, s.trim.controls);
  for (auto _ : state) benchmark::DoNotOptimize(helisim::modes(lin));
}
BENCHMARK(BM_Modes)->Unit(benchmark::kMicrosecond);

}  // namespace
