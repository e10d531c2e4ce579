#pragma once
/// @file parameter_file.hpp
/// Parameter files: TOML (parsed by toml++) with the thesis's Appendix A names verbatim, in Appendix A's units:
///
///     base = "r50"          # optional: preset the file starts from (default r50)
///     WT = 122.85           # lb
///     E_MR = 0.1875         # ft
///
/// and NAME=VALUE overrides (--set). Every error names the source, line, key and reason. No file I/O here: the caller
/// reads the file and passes its text.

#include <optional>
#include <string>
#include <string_view>

#include "helisim/flight_model/parameters.hpp"

namespace helisim {

struct ParameterError {
  std::string source;  ///< file name, "--set", or a preset name
  int line = 0;        ///< 1-based; 0 when not applicable
  std::string key;
  std::string reason;
  /// "source:line: key: reason"
  std::string message() const;
};

struct ParameterLoad {
  ParameterSet params;
  std::optional<ParameterError> error;
};

/// Parses a parameter file's text on top of its base preset.
ParameterLoad parse_parameter_text(std::string_view text, const std::string& source_name);

/// Applies one NAME=VALUE override.
std::optional<ParameterError> apply_override(ParameterSet& params, std::string_view assignment);

/// Checks every value against its bounds and the cross-parameter constraints (hinge offset inside the radius, ...).
std::optional<ParameterError> validate_parameters(const ParameterSet& params, const std::string& source_name);

/// The set as a parameter file that parse_parameter_text() reads back to the same values.
std::string to_parameter_text(const ParameterSet& params, const std::string& header_comment);

}  // namespace helisim
