#pragma once
// `helisim validate`: model validation against a flight record (libs/validation), file reading, JSON and report.
#include <ostream>
#include <stdexcept>
#include <string>

#include "helisim/flight_model/model.hpp"
#include "helisim/flight_model/parameters.hpp"

namespace helisim::cli {

struct ValidateOptions {
  std::string data;        ///< CSV flight record
  std::string params_name; ///< for the report's parameter file header
  bool json = false;
  std::string report_dir;  ///< plots and the extended parameter file
  std::string plot_script; ///< tools/helisim/plot_validate.py
};

/// Bad record: exit status 2 (message names file:line:column and the reason).
struct ValidateInputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Returns the exit status: 0 for a verdict (whatever it is), 2 for a bad record.
int validate_command(const ValidateOptions& options, const ParameterSet& params, const ModelOptions& model_options,
                     std::ostream& out, std::ostream& err);

}  // namespace helisim::cli
