#pragma once
/// @file parameters.hpp
/// The aircraft parameters a service flies: a preset name or a parameter file, then NAME=VALUE overrides, checked.
/// Throws InputError with "file:line: key: reason" (the service exits 2).
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "errors.hpp"
#include "helisim/parameter_file/parameter_file.hpp"
#include "helisim/parameter_file/sections.hpp"

namespace helisim::runtime {

inline ParameterSet load_parameter_set(const std::string& source, const std::vector<std::string>& overrides) {
  ParameterSet params;
  if (auto p = preset(source)) {
    params = *p;
  } else {
    std::ifstream in(source);
    if (!in) throw InputError(source + ": cannot be read");
    std::stringstream text;
    text << in.rdbuf();
    const auto load = parse_parameter_text(text.str(), source);
    if (load.error) throw InputError(load.error->message());
    params = load.params;
  }
  for (const auto& a : overrides) {
    // sensors./actuators./wind./rotor_speed. keys belong to the parameter file's other tables (load_sections).
    const auto dot = a.find('.'), eq = a.find('=');
    if (dot != std::string::npos && dot < eq && is_section_name(std::string_view(a).substr(0, dot))) continue;
    if (auto e = apply_override(params, a)) throw InputError(e->message());
  }
  if (auto e = validate_parameters(params, source)) throw InputError(e->message());
  return params;
}

/// The parameter file's [sensors], [actuators], [wind] and [rotor_speed] tables (defaults for a preset), then the
/// dotted overrides among `overrides` ("wind.turbulence.enabled=true"). Throws like load_parameter_set.
inline SimulationSections load_sections(const std::string& source, const std::vector<std::string>& overrides,
                                        double dt_s) {
  SimulationSections sections;
  if (!preset(source)) {
    std::ifstream in(source);
    if (!in) throw InputError(source + ": cannot be read");
    std::stringstream text;
    text << in.rdbuf();
    auto load = parse_sections(text.str(), source, dt_s);
    if (load.error) throw InputError(load.error->message());
    sections = load.sections;
  }
  for (const auto& a : overrides) {
    const auto dot = a.find('.'), eq = a.find('=');
    if (dot == std::string::npos || dot > eq || !is_section_name(std::string_view(a).substr(0, dot))) continue;
    if (auto e = apply_section_override(sections, a, dt_s)) throw InputError(e->message());
  }
  return sections;
}

}  // namespace helisim::runtime
