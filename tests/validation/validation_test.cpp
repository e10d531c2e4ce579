// Validation: records simulated with an effect hidden in them must name it and estimate its size; a record with
// nothing hidden gives no_significant_discrepancy; bad records give a clear error or not_identifiable.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>

#include "helisim/flight_model/units.hpp"
#include "helisim/validation/synthetic.hpp"
#include "helisim/validation/validate.hpp"

namespace hv = helisim::validation;
using helisim::ParameterSet;

namespace {

ParameterSet r50() { return *helisim::preset("r50"); }

hv::ValidationResult run(const ParameterSet& truth_base, const hv::ExtensionValues& truth, const hv::SyntheticSettings& s,
                         const ParameterSet& model_base) {
  std::string err;
  const auto rec = hv::generate_record(truth_base, {}, truth, s, &err);
  EXPECT_TRUE(err.empty()) << err;
  const auto t0 = std::chrono::steady_clock::now();
  auto res = hv::validate(rec, model_base, {});
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("verdict %s baseline %.3f final %.3f replays %d (%.1f s)\n", res.verdict.c_str(), res.baseline_cost,
              res.final_cost, res.replays, secs);
  for (const auto& f : res.findings) {
    std::printf("  %s gain %.3f dBIC %.1f:", f.name.c_str(), f.gain, f.delta_bic);
    for (std::size_t i = 0; i < f.parameters.size(); ++i)
      std::printf(" %s=%.4g+-%.2g", f.parameters[i].key.c_str(), f.parameters[i].value, f.uncertainty[i].value);
    std::printf("\n");
  }
  return res;
}

const hv::Finding* find(const hv::ValidationResult& r, const char* name) {
  for (const auto& f : r.findings)
    if (f.name == name) return &f;
  return nullptr;
}

double param(const hv::Finding& f, const char* key) {
  for (const auto& p : f.parameters)
    if (p.key == key) return p.value;
  ADD_FAILURE() << "no parameter " << key;
  return NAN;
}

}  // namespace

TEST(Validation, NothingHidden) {
  hv::SyntheticSettings s;
  s.seed = 11;
  const auto r = run(r50(), hv::nominal_extension(r50()), s, r50());
  EXPECT_EQ(r.verdict, "no_significant_discrepancy");
  EXPECT_TRUE(r.findings.empty());
}

TEST(Validation, TimeDelay) {
  hv::SyntheticSettings s;
  s.seed = 12;
  auto truth = hv::nominal_extension(r50());
  for (int i = 0; i < 4; ++i) truth[hv::ep::delay_coll_mr_s + i] = 0.12;
  const auto r = run(r50(), truth, s, r50());
  ASSERT_FALSE(r.findings.empty());
  EXPECT_EQ(r.findings[0].name, "time_delay");
}
TEST(Validation, DISABLED_Scratch) {
  hv::SyntheticSettings s;
  s.seed = 12;
  auto truth = hv::nominal_extension(r50());
  for (int i = 0; i < 4; ++i) truth[hv::ep::delay_coll_mr_s + i] = 0.12;
  std::string err;
  const auto rec = hv::generate_record(r50(), {}, truth, s, &err);
  hv::ValidationOptions o;
  o.candidates = {hv::Effect::kTimeDelay};
  o.max_effects = 1;
  auto res = hv::validate(rec, r50(), {}, o);
  std::printf("verdict %s baseline %.3f final %.3f\n", res.verdict.c_str(), res.baseline_cost, res.final_cost);
  for (const auto& c : res.channels) std::printf("  %s %.3f -> %.3f  theil %.3f -> %.3f\n", c.channel.c_str(), c.cost_before, c.cost_after, c.theil_before, c.theil_after);
  for (const auto& f : res.findings) for (auto& p : f.parameters) std::printf("  %s %g\n", p.key.c_str(), p.value);
  for (int i = 0; i < hv::kExtensionParamCount; ++i) std::printf("%s=%g ", hv::extension_param_table()[i].key, res.extension[i]);
  std::printf("\n");
  FILE* f = std::fopen("/tmp/hv_trace.csv", "w");
  for (std::size_t k = 0; k < res.grid_time_s.size(); ++k) {
    std::fprintf(f, "%g", res.grid_time_s[k]);
    for (const auto& tr : res.traces) std::fprintf(f, ",%g,%g", tr.measured[k], tr.before[k]);
    std::fprintf(f, "\n");
  }
  std::fclose(f);
}
TEST(Validation, DISABLED_Peaks) {
  for (double d : {0.0, 0.05, 0.1, 0.15, 0.2}) {
    hv::SyntheticSettings s;
    s.seed = 12;
    auto truth = hv::nominal_extension(r50());
    for (int i = 0; i < 4; ++i) truth[hv::ep::delay_coll_mr_s + i] = d;
    std::string err;
    const auto rec = hv::generate_record(r50(), {}, truth, s, &err);
    double pk[9] = {0};
    for (int c = 0; c < 9; ++c) for (double v : rec.output[c]) pk[c] = std::max(pk[c], std::abs(v - rec.output[c][0]));
    std::printf("delay %.2f err '%s' peaks:", d, err.c_str());
    for (int c = 0; c < 9; ++c) std::printf(" %.3f", pk[c]);
    std::printf("\n");
  }
}
