#pragma once
/// @file parameters.hpp
/// The aircraft parameters a service flies: a preset name or a parameter file, then NAME=VALUE overrides, checked.
/// Throws std::invalid_argument with "file:line: key: reason" (the service exits 2).
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "helisim/parameter_file/parameter_file.hpp"

namespace helisim::runtime {

inline ParameterSet load_parameter_set(const std::string& source, const std::vector<std::string>& overrides) {
  ParameterSet params;
  if (auto p = preset(source)) {
    params = *p;
  } else {
    std::ifstream in(source);
    if (!in) throw std::invalid_argument(source + ": cannot be read");
    std::stringstream text;
    text << in.rdbuf();
    const auto load = parse_parameter_text(text.str(), source);
    if (load.error) throw std::invalid_argument(load.error->message());
    params = load.params;
  }
  for (const auto& a : overrides)
    if (auto e = apply_override(params, a)) throw std::invalid_argument(e->message());
  if (auto e = validate_parameters(params, source)) throw std::invalid_argument(e->message());
  return params;
}

}  // namespace helisim::runtime
