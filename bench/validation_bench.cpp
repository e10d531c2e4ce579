// Time to validate a 60 s, 100 Hz record (issue 5's goal: under 30 s), a hidden time delay in it.
#include <benchmark/benchmark.h>

#include "helisim/validation/synthetic.hpp"
#include "helisim/validation/validate.hpp"

namespace hv = helisim::validation;

static void BM_Validate60s100Hz(benchmark::State& state) {
  const auto base = *helisim::preset_vehicle("r50");
  helisim::random::NormalRng rng(5);
  const auto ext = hv::draw_effect(hv::Effect::kTimeDelay, base, rng);
  hv::SyntheticSettings s;
  s.duration_s = 60.0;
  s.sample_hz = 100.0;
  s.seed = 5;
  const auto rec = hv::generate_record(base, ext, s);
  for (auto _ : state) {
    auto r = hv::validate(rec, base);
    benchmark::DoNotOptimize(r.final_cost);
  }
}
BENCHMARK(BM_Validate60s100Hz)->Unit(benchmark::kSecond)->Iterations(1)->Repetitions(3)->ReportAggregatesOnly(true);
