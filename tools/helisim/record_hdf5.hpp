#pragma once
// Reads the recorder's HDF5 dataset (services/recorder) as a flight record: the table whose name contains "truth",
// its sim_time_s, velocity_body_m_s, rates_body_rad_s, euler_rad and controls_applied_rad (the inputs as applied).
#include <string>

#include "helisim/validation/record.hpp"

namespace helisim::cli {

/// Throws std::runtime_error naming the file, table or field and the reason.
validation::FlightRecord read_record_hdf5(const std::string& path);

}  // namespace helisim::cli
