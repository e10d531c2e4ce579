#pragma once
/// @file errors.hpp
/// The one input-error type of the services and their exit statuses (docs/contract.md, "Exit status").
#include <stdexcept>

#include "helisim/parameter_file/vehicle.hpp"

namespace helisim::runtime {

/// Bad input: an option, a file or a configuration a service refuses ("file:line: key: reason"). service_main
/// reports it and exits kExitBadInput; nothing has run. The one input-error type of helisim (the libraries'
/// helisim::InputError); std::invalid_argument, which some libraries' checks throw, counts as bad input too.
using InputError = helisim::InputError;

/// The exit statuses of every service (docs/contract.md, "Exit status").
inline constexpr int kExitOk = 0;
inline constexpr int kExitBadInput = 2;   ///< bad options, files or configuration: nothing ran
inline constexpr int kExitDds = 3;        ///< a DDS call failed
/// The run failed: it did not complete (a frame not finished in time, a role missing at start-up, a refused contract
/// version, a state no longer finite), or an unexpected error.
inline constexpr int kExitRunFailed = 4;

}  // namespace helisim::runtime
