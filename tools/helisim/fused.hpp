#pragma once
// `helisim run --executor fused`: the run's five roles and its recorder in one process, no DDS (fused.cpp).
#include <ostream>

#include "run.hpp"

namespace helisim::cli {

/// Throws RunInputError for an option the fused executor cannot honour (real time, outside participants, DDS
/// settings, restarts, the stall probe).
void check_fused_options(const RunOptions& o);

/// Runs the checked options' scenario in lockstep in this process and writes the dataset the recorder would; returns
/// 0 when every frame was flown, 1 otherwise. Throws RunInputError for bad input.
int run_fused(const RunOptions& o, unsigned long long run_id, std::ostream& out, std::ostream& err);

}  // namespace helisim::cli
