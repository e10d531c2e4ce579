#include "helisim/parameter_file/parameter_file.hpp"
#include "helisim/parameter_file/sections.hpp"

#include <charconv>
#include <cmath>
#include <iomanip>
#include <sstream>

#include <toml++/toml.h>
#include "helisim/flight_model/constants.hpp"

namespace helisim {

std::string ParameterError::message() const {
  std::ostringstream s;
  s << source;
  if (line > 0) s << ":" << line;
  s << ": ";
  if (!key.empty()) s << key << ": ";
  s << reason;
  return s.str();
}

namespace {

std::string known_presets() {
  std::string out;
  for (auto name : preset_names()) out += (out.empty() ? "" : ", ") + std::string(name);
  return out;
}

std::optional<ParameterError> set_checked(ParameterSet& params, Param p, double value, const std::string& source,
                                          int line, std::string_view key) {
  const std::string why = check_parameter_value(p, value);
  if (!why.empty()) return ParameterError{source, line, std::string(key), why};
  params[p] = value;
  return std::nullopt;
}

/// SOL_TR is Appendix A's, but the model derives the tail rotor's solidity from B_TR, C_TR and R_TR: a value given
/// explicitly is checked against them (within 1 %: Appendix A's own values differ by 0.7 %, rounding), not ignored.
std::optional<ParameterError> check_tail_rotor_solidity(const ParameterSet& p, double given, const std::string& source,
                                                        int line) {
  const double derived = p[Param::B_TR] * p[Param::C_TR] / (kPi * p[Param::R_TR]);
  if (std::abs(given - derived) <= 0.01 * derived) return std::nullopt;
  std::ostringstream why;
  why << "the tail rotor's solidity is derived, B_TR*C_TR/(pi*R_TR) = " << derived
      << " here: set the blades' number, chord and radius instead (or leave SOL_TR out)";
  return ParameterError{source, line, "SOL_TR", why.str()};
}

std::string type_name(const toml::node& node) {
  std::ostringstream s;
  s << "a " << node.type();
  return s.str();
}

}  // namespace

ParameterLoad parse_parameter_text(std::string_view text, const std::string& source) {
  ParameterLoad load;
  load.params = *preset("r50");
  toml::table table;
  try {
    table = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    load.error = ParameterError{source, static_cast<int>(e.source().begin.line), "",
                                "not valid TOML: " + std::string(e.description())};
    return load;
  }
  // The base preset first, wherever it stands in the file.
  if (const toml::node* base = table.get("base")) {
    const int line = static_cast<int>(base->source().begin.line);
    const auto name = base->value<std::string>();
    if (!name) {
      load.error = ParameterError{source, line, "base", "must be a string naming a preset (" + known_presets() + ")"};
      return load;
    }
    const auto chosen = preset(*name);
    if (!chosen) {
      load.error = ParameterError{source, line, "base", "unknown preset '" + *name + "' (" + known_presets() + ")"};
      return load;
    }
    load.params = *chosen;
  }
  for (const auto& [key, node] : table) {
    const std::string name(key.str());
    const int line = static_cast<int>(node.source().begin.line);
    if (name == "base") continue;
    if (is_section_name(name)) continue;  // [sensors], [actuators], [wind]: sections.hpp
    const auto param = find_parameter(name);
    if (!param) {
      load.error = ParameterError{source, line, name, "unknown parameter name (Appendix A names, e.g. WT, E_MR)"};
      return load;
    }
    double value = 0.0;
    if (const auto* f = node.as_floating_point()) {
      value = f->get();
    } else if (const auto* i = node.as_integer()) {
      value = static_cast<double>(i->get());
    } else {
      load.error = ParameterError{source, line, name, "must be a number, not " + type_name(node)};
      return load;
    }
    if (auto e = set_checked(load.params, *param, value, source, line, name)) {
      load.error = e;
      return load;
    }
  }
  load.error = validate_parameters(load.params, source);
  if (!load.error) {
    if (const toml::node* sol = table.get("SOL_TR"))
      load.error = check_tail_rotor_solidity(load.params, load.params[Param::SOL_TR], source,
                                             static_cast<int>(sol->source().begin.line));
  }
  return load;
}

std::optional<ParameterError> apply_override(ParameterSet& params, std::string_view assignment) {
  const std::string source = "--set";
  const auto eq = assignment.find('=');
  if (eq == std::string_view::npos)
    return ParameterError{source, 0, std::string(assignment), "expected NAME=VALUE"};
  std::string name(assignment.substr(0, eq));
  std::string text(assignment.substr(eq + 1));
  while (!name.empty() && name.back() == ' ') name.pop_back();
  while (!text.empty() && text.front() == ' ') text.erase(text.begin());
  const auto param = find_parameter(name);
  if (!param) return ParameterError{source, 0, name, "unknown parameter name (Appendix A names, e.g. WT, E_MR)"};
  double value = 0.0;
  const char* begin = text.data();
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(begin, end, value);
  if (text.empty() || ec != std::errc() || ptr != end)
    return ParameterError{source, 0, name, "value '" + text + "' is not a number"};
  if (*param == Param::SOL_TR)
    if (auto e = check_tail_rotor_solidity(params, value, source, 0)) return e;
  return set_checked(params, *param, value, source, 0, name);
}

std::optional<ParameterError> validate_parameters(const ParameterSet& p, const std::string& source) {
  const auto& table = parameter_table();
  for (int i = 0; i < kParamCount; ++i) {
    const std::string why = check_parameter_value(static_cast<Param>(i), p.values[i]);
    if (!why.empty()) return ParameterError{source, 0, std::string(table[i].name), why};
  }
  if (p[Param::E_MR] >= 0.5 * p[Param::R_MR])
    return ParameterError{source, 0, "E_MR", "hinge offset must be less than half the rotor radius R_MR"};
  if (p[Param::LB_CR] >= p[Param::R_CR])
    return ParameterError{source, 0, "LB_CR", "paddle length must be less than the control-rotor radius R_CR"};
  return std::nullopt;
}

std::string to_parameter_text(const ParameterSet& p, const std::string& header_comment) {
  std::ostringstream s;
  if (!header_comment.empty()) s << "# " << header_comment << "\n";
  const auto& table = parameter_table();
  for (int i = 0; i < kParamCount; ++i) {
    if (static_cast<Param>(i) == Param::SOL_TR) s << "# ";  // derived from B_TR, C_TR, R_TR: for the reader only
    s << table[i].name << " = " << std::setprecision(17) << p.values[i];
    // TOML needs a decimal point or exponent for floats; integers read back as numbers too.
    s << "  # " << table[i].unit << ", " << table[i].description << "\n";
  }
  return s.str();
}

}  // namespace helisim
