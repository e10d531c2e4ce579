#pragma once
// helisim range, and trim over terrain (--altitude-agl): the terrain side of the command line.
#include <CLI/CLI.hpp>
#include <limits>
#include <nlohmann/json.hpp>
#include <ostream>
#include <string>
#include <vector>

#include "helisim/analysis/analysis.hpp"

namespace helisim::cli {

struct RangeOptions {
  std::string terrain = "builtin:flat";
  std::vector<double> position_ned_m{0.0, 0.0, -2.0};
  std::vector<double> attitude_rad{0.0, 0.0, 0.0};
  std::string backend = "embree";
  double resolution_m = 0.1;
  bool json = false;
};
CLI::App* add_range_command(CLI::App& app, RangeOptions& o);
/// Prints {"h_agl", "channels": [{"name", "range_m", "valid"}]}; returns the exit status (2 on bad input).
int run_range_command(const RangeOptions& o, std::ostream& out, std::ostream& err);

struct TrimTerrainOptions {
  double altitude_agl_m = std::numeric_limits<double>::quiet_NaN();
  std::string terrain = "builtin:flat";
  std::string backend = "embree";
  double resolution_m = 0.1;
};
void add_trim_terrain_options(CLI::App* trim_cmd, TrimTerrainOptions& o);
/// Trim with the CG altitude_agl_m above the terrain, in ground effect. Throws std::runtime_error (bad terrain input,
/// exit 2); `ground_effect` receives the ratio and heights.
TrimResult trim_over_terrain(const Model& model, const Environment& env, const TrimTarget& target,
                             const TrimTerrainOptions& o, nlohmann::json& ground_effect);

}  // namespace helisim::cli
