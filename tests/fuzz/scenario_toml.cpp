// A scenario file from arbitrary text onto the built-in run options: RunInputError or options, never a crash.
#include <string_view>

#include "scenario.hpp"

extern "C" int LLVMFuzzerTestOneInput(const unsigned char* data, unsigned long size) {
  helisim::cli::RunOptions options;
  try {
    helisim::cli::apply_scenario_text(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.toml", options);
  } catch (const helisim::cli::RunInputError&) {
  }
  return 0;
}
