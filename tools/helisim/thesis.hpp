#pragma once
#include <string>

namespace helisim::cli {

/// `helisim thesis --out DIR`: computes every table and figure of Chapters 5, 7 and 8 the model can produce
/// (thesis_data.json), then tools/helisim/thesis_report.py writes their CSV, PNG, report.md and report.csv beside the
/// printed values. Returns the exit status.
int run_thesis(const std::string& out_dir);

}  // namespace helisim::cli
