// Benchmarks of the flight model's hot path and of the analyses (Google Benchmark; report medians with
// --benchmark_repetitions=5 --benchmark_report_aggregates_only=true on this shared machine).
#include <benchmark/benchmark.h>

#include "helisim/analysis/analysis.hpp"
#include "helisim/plant/plant.hpp"
#include "helisim/terrain/mesh.hpp"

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

/// One 10 ms step of the plant (libs/plant) as the commands fly it: bare (the airframe's RK4 step and the plant's
/// bookkeeping), and the whole plant over builtin:flat (Embree) with servos, yaw damper, sheared wind, Dryden turbulence
/// and ground effect. BM_Step10ms beside them is the airframe alone.
void plant_step(benchmark::State& state, bool bare) {
  helisim::VehicleConfig c = *helisim::preset_vehicle("r50");
  c.sections.actuators.enabled = true;
  c.sections.actuators.yaw_damper.enabled = true;
  c.sections.wind.steady.speed_20ft_m_s = 3.0;
  c.sections.wind.turbulence.enabled = true;
  helisim::terrain::BuiltinTerrain b;
  helisim::terrain::parse_builtin("builtin:flat", b);
  const auto flat = helisim::terrain::make_embree_terrain(helisim::terrain::builtin_mesh(b));
  const helisim::plant::PlantModel m = helisim::plant::build_plant(c, 0.01, flat.get(), bare);
  helisim::TrimTarget target;
  target.altitude_m = 3.0;
  const helisim::plant::PlantTrim t = helisim::plant::trim(m, target);
  helisim::plant::PlantState s;
  helisim::plant::reset(m, s, t.trim.state, t.trim.controls, 1);
  helisim::ControlVector u = t.trim.controls;
  long k = 0;
  for (auto _ : state) {
    u[helisim::cx::b1] = t.trim.controls[helisim::cx::b1] + 0.002 * std::sin(0.01 * static_cast<double>(k++));
    helisim::plant::step(m, s, u);
    benchmark::DoNotOptimize(s.x);
    if (s.diverged || std::abs(s.x[helisim::sx::phi]) > 1.0) helisim::plant::reset(m, s, t.trim.state, t.trim.controls, 1);
  }
  state.counters["real_time_factor"] = benchmark::Counter(0.01, benchmark::Counter::kIsIterationInvariantRate);
}
void BM_PlantStepBare(benchmark::State& state) { plant_step(state, true); }
void BM_PlantStepWhole(benchmark::State& state) { plant_step(state, false); }
BENCHMARK(BM_PlantStepBare);
BENCHMARK(BM_PlantStepWhole);

}  // namespace
