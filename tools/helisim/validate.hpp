#pragma once
// `helisim validate`: model validation against a flight record (libs/validation), file reading, JSON and report.
#include <ostream>
#include <stdexcept>
#include <string>
#include <vector>


namespace helisim::cli {

struct ValidateOptions {
  std::string data;        ///< CSV flight record
  std::string params_name = "r50";  ///< the vehicle: a preset or a parameter file (Appendix A and the tables)
  std::vector<std::string> overrides;  ///< NAME=VALUE and table.key=VALUE, in order
  bool no_control_rotor = false;       ///< [model] control_rotor = false
  std::string flapping;                ///< [model] flapping; empty: the configuration's
  bool json = false;
  std::string report_dir;  ///< plots and the extended parameter file
  std::string plot_script; ///< tools/helisim/plot_validate.py
};

/// Bad record: exit status 2 (message names file:line:column and the reason).
struct ValidateInputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Loads the vehicle (libs/config_io), reads the record, validates. Returns the exit status: 0 for a verdict (whatever
/// it is). Throws ValidateInputError for a bad record, a bad configuration, or one whose plant cannot be replayed
/// ("PARAMS: key: reason"): exit status 2.
int validate_command(const ValidateOptions& options, std::ostream& out, std::ostream& err);

}  // namespace helisim::cli
