// A ULog from arbitrary bytes: parse_ulog, then the default PX4 mapping (deploy/ulog/px4.toml) onto a record.
#include <fstream>
#include <sstream>

#include "helisim/flight_log/ulog_record.hpp"

namespace fl = helisim::flight_log;

namespace {
fl::UlogMap default_map() {
  std::ifstream in(HELISIM_FUZZ_ULOG_MAP);
  std::stringstream text;
  text << in.rdbuf();
  auto m = fl::parse_ulog_map(text.str(), HELISIM_FUZZ_ULOG_MAP);
  if (m.error) __builtin_trap();
  m.map.accept_truncated = true;
  return m.map;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const unsigned char* data, unsigned long size) {
  static const fl::UlogMap map = default_map();
  const auto p = fl::parse_ulog(data, size);
  if (p.error) return 0;
  for (const auto& [id, s] : p.log.subscriptions)
    for (const auto& f : p.log.formats[std::size_t(s.format)].fields)
      (void)fl::field_series(p.log, s.name, s.multi_id, f.array_length ? f.name + "[0]" : f.name);
  (void)fl::ulog_to_record(p.log, map);
  return 0;
}
