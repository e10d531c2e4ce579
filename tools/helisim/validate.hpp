#pragma once
// `helisim validate`: model validation against a flight record (libs/validation), file reading, JSON and report.
#include <ostream>
#include <stdexcept>
#include <string>
#include <vector>

#include "helisim/parameter_file/vehicle.hpp"


namespace helisim::cli {

struct ValidateOptions {
  std::string data;        ///< flight record: CSV, the recorder's HDF5, or a PX4 ULog (.ulg)
  std::string default_ulog_map;  ///< deploy/ulog/px4.toml, when no --ulog-map is given
  std::string ulog_map;    ///< the ULog's topics and fields as the record's channels (libs/flight_log/ulog_record.hpp)
  std::string params_name; ///< where the configuration came from: error messages and the report's header
  bool json = false;
  std::string report_dir;  ///< plots and the extended parameter file
  std::string plot_script; ///< tools/helisim/plot_validate.py
  /// Print, after the verdict, the `--input` line of `helisim simulate` that separates the first finding (a finding
  /// or a tentative one) from each of its alternatives (or why there is none).
  bool suggest_test = false;
  /// A validate --json output of an earlier record: replay this one (the test flight --suggest-test named) with each
  /// of its findings, tentative findings and alternatives, fitting nothing, and name the one that predicts it best
  /// in the channels the earlier model fitted (not misfit, noise resolved) and this record resolves.
  std::string compare;
};

/// Bad record: exit status 2 (message names file:line:column and the reason).
struct ValidateInputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Reads the record and validates the vehicle's configuration against it. Returns the exit status: 0 for a verdict
/// (whatever it is). Throws ValidateInputError for a bad record or a configuration whose plant cannot be replayed
/// ("PARAMS: key: reason"): exit status 2.
int validate_command(const ValidateOptions& options, const VehicleConfig& vehicle, std::ostream& out,
                     std::ostream& err);

}  // namespace helisim::cli
