#pragma once
// Scenario files for `helisim run` (TOML):
//
//   [run]       duration_s = 30.0, mode = "lockstep" | "realtime", seed = 3
//   [aircraft]  params = "r50" (preset or parameter file), set = ["E_MR=0.19", ...]
//   [initial]   altitude_m = 10.0            (hover trim at that height)
//   [inputs]    signals = ["doublet:b1:0.02:2:1", ...]   (on top of the controller)
//   [controller] law = "hover" | "nn" | "inversion" | "open-loop", descent and waypoints
//   [wind]      the parameter file's [wind] keys: the scenario's weather replaces the vehicle's [wind] table
//   [services]  without = ["terrain", ...]   (roles left to outside DDS participants)
//
// Unknown tables or keys, wrong types and bad values are errors naming file, line and key (exit status 2).
#include <map>
#include <set>
#include <string>
#include <string_view>

#include "run.hpp"

namespace helisim::cli {

/// The scenario's tables and their keys ([wind] takes the parameter file's [wind] keys).
const std::map<std::string, std::set<std::string>>& scenario_tables();

/// Applies the scenario's text onto `options` (the built-in defaults, or what the command line set already).
/// Throws RunInputError with "file:line: key: reason".
void apply_scenario_text(std::string_view text, const std::string& source, RunOptions& options);

}  // namespace helisim::cli
