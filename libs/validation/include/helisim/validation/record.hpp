#pragma once
/// @file record.hpp
/// A flight record: time, the four recorded control inputs, and any subset of the measured outputs, in SI.
/// parse_record_csv() reads the CSV form from text (the caller reads the file): columns `t, coll_mr, b1, a1, coll_tr`
/// and any of `u, v, w, p, q, r, phi, theta, psi, ax, ay, az, x, y, z, h_agl`; `#` comment lines; a
/// `# units: english` line makes lengths ft (velocities ft/s, accelerations ft/s^2). Every error names the line and
/// column and the reason.

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "helisim/flight_model/model.hpp"

namespace helisim::validation {

/// Measured channels a record may hold (SI: m/s, rad/s, rad, m/s^2, m).
namespace ch {
enum : int { u, v, w, p, q, r, phi, theta, psi, ax, ay, az, x, y, z, h_agl, kCount };
}
inline constexpr int kChannelCount = ch::kCount;
const std::array<const char*, kChannelCount>& channel_names();

struct FlightRecord {
  std::vector<double> time_s;
  std::array<std::vector<double>, kControlCount> input_rad;  ///< absolute recorded controls (cx order)
  std::array<std::vector<double>, kChannelCount> output;     ///< empty when absent
  std::array<bool, kChannelCount> present{};
  std::size_t size() const { return time_s.size(); }
};

struct RecordError {
  int line = 0;    ///< 1-based, 0 when the record as a whole is at fault
  int column = 0;  ///< 1-based field number, 0 when not applicable
  std::string reason;
};

struct RecordParse {
  FlightRecord record;
  std::optional<RecordError> error;
};

RecordParse parse_record_csv(std::string_view text);

/// Checks what every analysis needs: >= 3 s long, time strictly increasing and finite, finite values, body rates
/// and attitudes present. Empty when usable, else why not.
std::string check_record(const FlightRecord& record);

}  // namespace helisim::validation
