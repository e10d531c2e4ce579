// A parameter file (Appendix A names and the tables) from arbitrary text: an error or a configuration, never a crash.
#include <string_view>

#include "helisim/parameter_file/vehicle.hpp"

extern "C" int LLVMFuzzerTestOneInput(const unsigned char* data, unsigned long size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const auto load = helisim::parse_vehicle_text(text, "fuzz.toml");
  if (!load.error) (void)helisim::to_vehicle_text(load.config, "fuzz");
  return 0;
}
