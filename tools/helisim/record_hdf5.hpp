#pragma once
// Reads the recorder's HDF5 dataset (services/recorder) as a flight record: the table whose name contains "truth",
// its sim_time_s, velocity_body_m_s, rates_body_rad_s, euler_rad and controls_applied_rad (the inputs as applied),
// and, when the table has it and it is finite throughout, hub_height_agl_m as h_agl (minus the hub above the CG).
#include <string>

#include "helisim/validation/record.hpp"

namespace helisim::cli {

/// Throws std::runtime_error naming the file, table or field and the reason.
validation::FlightRecord read_record_hdf5(const std::string& path, double hub_above_cg_m = 0.0);

}  // namespace helisim::cli
