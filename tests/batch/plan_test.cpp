// Batch plans (libs/batch): parsing, bad input with file:line: key: reason, expansion of grids, lists and seeded
// draws, the resolved scenario and its hash, shards.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <toml++/toml.h>

#include "helisim/batch/plan.hpp"

namespace hb = helisim::batch;

namespace {

hb::KeyCatalog catalog() {
  hb::KeyCatalog k;
  k.scenario_keys = {"run.duration_s", "run.seed", "initial.altitude_m", "terrain.spec", "wind.speed_20ft_m_s",
                     "controller.descend_to_m"};
  k.parameter_keys = {"WT", "actuators.enabled", "actuators.b1.delay_s"};
  return k;
}

std::string error_of(const std::string& text) {
  try {
    hb::parse_plan(text, "p.toml", catalog());
  } catch (const hb::PlanError& e) {
    return e.what();
  }
  return "";
}

std::vector<hb::RunSpec> runs_of(const std::string& text, const std::string& base = "") {
  return hb::expand(hb::parse_plan(text, "p.toml", catalog()), base, "base.toml", "/scen", "");
}

double number(const hb::RunSpec& r, std::size_t i) { return std::get<double>(r.swept.at(i).second); }

}  // namespace

TEST(Plan, BadInputNamesLineKeyAndReason) {
  EXPECT_EQ(error_of("[[sweep]]\nkey = \"initial.altitude_mm\"\nlist = [1]\n"),
            "p.toml:2: initial.altitude_mm: unknown key (a scenario key such as initial.altitude_m, or params.NAME)");
  EXPECT_EQ(error_of("[set]\n\"params.WTT\" = 3\n"),
            "p.toml:2: params.WTT: unknown parameter key (helisim params --keys; Appendix A names)");
  EXPECT_EQ(error_of("\n[[sweep]]\nkey = \"initial.altitude_m\"\nlist = []\n"),
            "p.toml:4: initial.altitude_m: empty sweep (list [])");
  EXPECT_EQ(error_of("[[sweep]]\nkey = \"initial.altitude_m\"\ngrid = [1, 2, 0]\n"),
            "p.toml:3: initial.altitude_m: empty sweep (grid count 0)");
  EXPECT_EQ(error_of("[random]\nruns = 3\nseed = 1\n[[sweep]]\nkey = \"params.WT\"\nweibull = [1, 2]\n"),
            "p.toml:6: params.WT.weibull: unknown distribution (grid, list, uniform, normal, lhs)");
  EXPECT_EQ(error_of("[random]\nruns = 3\nseed = 1\n[[sweep]]\nkey = \"params.WT\"\nuniform = [1, inf]\n"),
            "p.toml:6: params.WT: not finite");
  EXPECT_EQ(error_of("[random]\nruns = 3\nseed = 1\n[[sweep]]\nkey = \"params.WT\"\nuniform = [nan, 1]\n"),
            "p.toml:6: params.WT: not finite");
  EXPECT_EQ(error_of("[random]\nruns = 3\nseed = 1\n[[sweep]]\nkey = \"params.WT\"\nnormal = [1, 0]\n"),
            "p.toml:6: params.WT: normal needs [mean, sd] with sd > 0");
  EXPECT_EQ(error_of("[random]\nruns = 3\nseed = 1\n[[sweep]]\nkey = \"params.WT\"\nlhs = [2, 1]\n"),
            "p.toml:6: params.WT: lhs needs lo < hi");
  EXPECT_EQ(error_of("[[sweep]]\nkey = \"params.WT\"\nuniform = [1, 2]\n"),
            "p.toml:1: params.WT: a random sweep needs [random] runs and seed");
  EXPECT_EQ(error_of("[bogus]\nx = 1\n"), "p.toml:1: bogus: unknown table (base, set, sweep, random)");
  EXPECT_EQ(error_of("[base]\nscenery = \"x\"\n"), "p.toml:2: base.scenery: unknown key (scenario, params)");
  EXPECT_EQ(error_of("[[sweep]]\nkey = \"run.seed\"\nlist = [1]\n[[sweep]]\nkey = \"run.seed\"\nlist = [2]\n"),
            "p.toml:5: run.seed: swept twice");
  EXPECT_EQ(error_of("[[sweep]]\nkey = \"run.seed\"\n"),
            "p.toml:1: run.seed: no values: give one of grid, list, uniform, normal, lhs");
  EXPECT_NE(error_of("x = [\n").find("p.toml:"), std::string::npos);
  EXPECT_EQ(error_of("[[sweep]]\nkey = \"run.seed\"\nlist = [1]\n"), "");
  // 1000 x 1000 x 2 grid points: each sweep within its bound, the product not (2e6 runs > 1e6).
  EXPECT_EQ(error_of("[[sweep]]\nkey = \"run.seed\"\ngrid = [1, 1000, 1000]\n"
                     "[[sweep]]\nkey = \"params.WT\"\ngrid = [1, 2, 1000]\n"
                     "[[sweep]]\nkey = \"initial.altitude_m\"\nlist = [1, 2]\n"),
            "p.toml: the plan makes 2000000 runs (its sweeps' sizes times [random] runs): at most 1000000");
  EXPECT_EQ(error_of("[random]\nruns = 1000\nseed = 1\nrun_seeds = true\n"
                     "[[sweep]]\nkey = \"run.seed\"\ngrid = [1, 1000, 1000]\n"), "");
}

TEST(Plan, GridTimesListFirstSweepSlowest) {
  const auto runs = runs_of(
      "[[sweep]]\nkey = \"initial.altitude_m\"\ngrid = [1, 3, 3]\n"
      "[[sweep]]\nkey = \"terrain.spec\"\nlist = [\"builtin:flat\", \"builtin:hills\"]\n");
  ASSERT_EQ(runs.size(), 6u);
  const double expect[] = {1, 1, 2, 2, 3, 3};
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(runs[i].index, i);
    EXPECT_EQ(number(runs[i], 0), expect[i]);
    EXPECT_EQ(std::get<std::string>(runs[i].swept[1].second), i % 2 ? "builtin:hills" : "builtin:flat");
  }
  EXPECT_EQ(runs[5].id, "run-0005");
  // The resolved scenario is TOML with the swept values in their tables.
  const toml::table t = toml::parse(runs[3].config);
  EXPECT_EQ(t["initial"]["altitude_m"].value<double>().value(), 2.0);
  EXPECT_EQ(t["terrain"]["spec"].value<std::string>().value(), "builtin:hills");
}

TEST(Plan, ParameterKeysBecomeOverridesAfterTheBase) {
  const auto runs = runs_of("[base]\nparams = \"r50-avionics\"\n[set]\n\"params.actuators.enabled\" = true\n"
                            "[[sweep]]\nkey = \"params.WT\"\nlist = [120.5, 0.1]\n",
                            "[aircraft]\nparams = \"r50\"\nset = [\"E_MR=0.19\"]\n[services]\nconfig = \"lab.xml\"\n");
  ASSERT_EQ(runs.size(), 2u);
  const toml::table t = toml::parse(runs[1].config);
  const auto* set = t["aircraft"]["set"].as_array();
  ASSERT_TRUE(set);
  ASSERT_EQ(set->size(), 3u);
  EXPECT_EQ(set->get(0)->value<std::string>().value(), "E_MR=0.19");
  EXPECT_EQ(set->get(1)->value<std::string>().value(), "actuators.enabled=true");
  // 0.1 to 17 digits: the override reads back the same double.
  const std::string wt = set->get(2)->value<std::string>().value();
  EXPECT_EQ(std::stod(wt.substr(3)), 0.1);
  EXPECT_EQ(t["aircraft"]["params"].value<std::string>().value(), "r50-avionics");
  EXPECT_EQ(t["services"]["config"].value<std::string>().value(), "/scen/lab.xml");
}

TEST(Plan, DrawsAreSeededDeterministicAndInTheirDistribution) {
  const std::string plan =
      "[random]\nruns = 400\nseed = 7\n"
      "[[sweep]]\nkey = \"params.WT\"\nuniform = [110, 130]\n"
      "[[sweep]]\nkey = \"wind.speed_20ft_m_s\"\nnormal = [3, 0.5]\n"
      "[[sweep]]\nkey = \"initial.altitude_m\"\nlhs = [0.3, 10]\n";
  const auto a = runs_of(plan), b = runs_of(plan);
  ASSERT_EQ(a.size(), 400u);
  double sum_u = 0, sum_n = 0, sum_n2 = 0;
  std::vector<int> strata(400, 0);
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].config, b[i].config);
    EXPECT_EQ(a[i].hash, b[i].hash);
    const double u = number(a[i], 0), n = number(a[i], 1), h = number(a[i], 2);
    EXPECT_GE(u, 110.0);
    EXPECT_LT(u, 130.0);
    sum_u += u, sum_n += n, sum_n2 += n * n;
    ++strata.at(static_cast<std::size_t>((h - 0.3) / 9.7 * 400));
  }
  // Mean of 400 uniforms on [110, 130]: sd 20/sqrt(12)/sqrt(400) = 0.29; 4 sd.
  EXPECT_NEAR(sum_u / 400, 120.0, 4 * 0.29);
  // Normal: mean 3 within 4 sd/sqrt(400) = 0.1; sd 0.5 within 4 * 0.5/sqrt(2*400) = 0.071.
  EXPECT_NEAR(sum_n / 400, 3.0, 0.1);
  EXPECT_NEAR(std::sqrt(sum_n2 / 400 - (sum_n / 400) * (sum_n / 400)), 0.5, 0.071);
  // Latin hypercube: exactly one draw in each of the 400 strata.
  EXPECT_TRUE(std::all_of(strata.begin(), strata.end(), [](int c) { return c == 1; }));
  // Another seed, other draws.
  std::string other = plan;
  other.replace(other.find("seed = 7"), 8, "seed = 8");
  EXPECT_NE(runs_of(other)[0].config, a[0].config);
}

TEST(Plan, GridWithDrawsAndRunSeeds) {
  const auto runs = runs_of(
      "[random]\nruns = 3\nseed = 1\nrun_seeds = true\n"
      "[[sweep]]\nkey = \"terrain.spec\"\nlist = [\"builtin:flat\", \"builtin:slope\"]\n"
      "[[sweep]]\nkey = \"params.WT\"\nuniform = [110, 130]\n");
  ASSERT_EQ(runs.size(), 6u);
  // The same three draws at each grid point; each draw its own run seed.
  std::set<long> seeds;
  for (int j = 0; j < 3; ++j) {
    EXPECT_EQ(number(runs[j], 1), number(runs[3 + j], 1));
    EXPECT_EQ(runs[j].seed, runs[3 + j].seed);
    seeds.insert(runs[j].seed);
    const toml::table t = toml::parse(runs[j].config);
    EXPECT_EQ(t["run"]["seed"].value<std::int64_t>().value(), runs[j].seed);
  }
  EXPECT_EQ(seeds.size(), 3u);
}

TEST(Plan, HashIsTheConfigurationsNotThePosition) {
  const auto a = runs_of("[[sweep]]\nkey = \"run.seed\"\nlist = [1, 2, 3]\n");
  const auto b = runs_of("[[sweep]]\nkey = \"run.seed\"\nlist = [3, 1]\n");
  EXPECT_EQ(a[0].hash, b[1].hash);
  EXPECT_EQ(a[2].hash, b[0].hash);
  EXPECT_NE(a[0].hash, a[1].hash);
  EXPECT_EQ(a[1].seed, 2);
  // The executor is part of the configuration.
  const auto plan = hb::parse_plan("[[sweep]]\nkey = \"run.seed\"\nlist = [1]\n", "p.toml", catalog());
  EXPECT_EQ(hb::expand(plan, "", "b", "", "")[0].hash, hb::expand(plan, "", "b", "", "dds")[0].hash);
  EXPECT_NE(hb::expand(plan, "", "b", "", "fused")[0].hash, hb::expand(plan, "", "b", "", "dds")[0].hash);
  // So is the storage, except gzip 1 (the default; the hashes of batches made before the option stay).
  EXPECT_EQ(hb::expand(plan, "", "b", "", "dds", "1")[0].hash, hb::expand(plan, "", "b", "", "dds")[0].hash);
  EXPECT_NE(hb::expand(plan, "", "b", "", "dds", "lz4")[0].hash, hb::expand(plan, "", "b", "", "dds")[0].hash);
  EXPECT_NE(hb::expand(plan, "", "b", "", "dds", "lz4")[0].hash, hb::expand(plan, "", "b", "", "dds", "0")[0].hash);
  // FNV-1a 64 test vectors (Noll's reference: "" and "a").
  EXPECT_EQ(hb::fnv1a64_hex(""), "cbf29ce484222325");
  EXPECT_EQ(hb::fnv1a64_hex("a"), "af63dc4c8601ec8c");
}

TEST(Plan, ShardsPartitionTheRuns) {
  const auto runs = runs_of("[[sweep]]\nkey = \"run.seed\"\ngrid = [1, 10, 10]\n");
  std::vector<int> seen(10, 0);
  for (int s = 0; s < 4; ++s)
    for (const auto& r : hb::shard_of(runs, s, 4)) {
      EXPECT_EQ(r.index % 4, s);
      ++seen.at(r.index);
    }
  EXPECT_TRUE(std::all_of(seen.begin(), seen.end(), [](int c) { return c == 1; }));
}
