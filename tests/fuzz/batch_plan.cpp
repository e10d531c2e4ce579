// A batch plan from arbitrary text (libs/batch parse_plan), expanded over the default scenario when it is small:
// PlanError or runs, never a crash. The key catalog is `helisim batch`'s: the scenario's tables and every parameter key.
#include <string>
#include <string_view>

#include "helisim/batch/plan.hpp"
#include "helisim/flight_model/parameters.hpp"
#include "helisim/parameter_file/sections.hpp"
#include "scenario.hpp"

namespace {

const helisim::batch::KeyCatalog& catalog() {
  static const helisim::batch::KeyCatalog k = [] {
    helisim::batch::KeyCatalog c;
    for (const auto& [table, keys] : helisim::cli::scenario_tables())
      for (const auto& key : keys) c.scenario_keys.insert(table + "." + key);
    for (const auto& line : helisim::section_keys()) c.parameter_keys.insert(line.substr(0, line.find(' ')));
    for (const auto& p : helisim::parameter_table()) c.parameter_keys.insert(std::string(p.name));
    return c;
  }();
  return k;
}

constexpr std::string_view kBase = "[run]\nduration_s = 10\nseed = 1\n\n[initial]\naltitude_m = 10\n";

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const unsigned char* data, unsigned long size) {
  try {
    const auto plan = helisim::batch::parse_plan(std::string_view(reinterpret_cast<const char*>(data), size),
                                                 "fuzz.toml", catalog());
    double runs = plan.random_runs;
    for (const auto& s : plan.sweeps)
      if (!s.random()) runs *= static_cast<double>(s.values.size());
    if (runs <= 1000) helisim::batch::expand(plan, kBase, "base.toml", "/base", "fused");
  } catch (const helisim::batch::PlanError&) {
  }
  return 0;
}
