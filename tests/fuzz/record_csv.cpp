// A CSV flight record from arbitrary text: parse_record_csv then check_record.
#include <string_view>

#include "helisim/validation/record.hpp"

extern "C" int LLVMFuzzerTestOneInput(const unsigned char* data, unsigned long size) {
  const auto parse = helisim::validation::parse_record_csv(std::string_view(reinterpret_cast<const char*>(data), size));
  if (!parse.error) (void)helisim::validation::check_record(parse.record);
  return 0;
}
