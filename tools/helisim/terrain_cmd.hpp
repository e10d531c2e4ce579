#pragma once
// helisim range: height above terrain and the ultrasonic channels at one pose.
#include <CLI/CLI.hpp>
#include <limits>
#include <nlohmann/json.hpp>
#include <ostream>
#include <string>
#include <vector>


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

}  // namespace helisim::cli
