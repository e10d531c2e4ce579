#pragma once
/// @file ulog_record.hpp
/// A ULog as a flight record for libs/validation. A mapping (TOML, parse_ulog_map) names, for each of the record's
/// inputs (coll_mr, b1, a1, coll_tr: required) and outputs (u ... h_agl: any), where its value comes from:
///   - a numeric field of a topic: `topic`, `field` (e.g. "xyz[0]", "control[3]"), `multi_id`;
///   - `euler = "roll" | "pitch" | "yaw"`: the Z-Y-X Euler angle of the `[attitude]` quaternion q = (w, x, y, z),
///     body to NED (PX4's vehicle_attitude.q): phi = atan2(2(wx + yz), 1 - 2(x^2 + y^2)),
///     theta = asin(2(wy - xz)), psi = atan2(2(wz + xy), 1 - 2(y^2 + z^2)), unwrapped over the record;
///   - `ned = [N, E, D]` of a topic and `body_axis = "x" | "y" | "z"`: that NED vector in body axes, R(q)^T v.
/// Each value is `sign * scale * unit * raw + offset` (unit a named factor to SI for the channel's dimension) and is
/// resampled onto a uniform grid (`[grid] rate_hz`, from the latest first sample to the earliest last sample of the
/// topics used, within `start_s`/`end_s`), linearly or by holding the previous sample (`interpolation`). Time is s
/// since the header's start timestamp. A topic silent for longer than `max_gap_s` inside the grid is an error.

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "helisim/flight_log/ulog.hpp"
#include "helisim/validation/record.hpp"

namespace helisim::flight_log {

struct UlogChannelMap {
  enum class Kind { kField, kEuler, kBody };
  std::string channel;  ///< a control name (cx order) or a validation channel name
  Kind kind = Kind::kField;
  std::string topic;
  int multi_id = 0;
  std::string field;               ///< kField
  std::array<std::string, 3> ned;  ///< kBody: the N, E, D components' fields
  int axis = 0;                    ///< kEuler: roll, pitch, yaw; kBody: x, y, z
  double factor = 1.0;             ///< sign * scale * unit
  double offset = 0.0;             ///< SI, added after the factor
  bool hold = false;               ///< interpolation = "previous"
  int line = 0;
};

struct UlogMap {
  double rate_hz = 0.0;
  std::optional<double> start_s, end_s;
  double max_gap_s = 0.5;
  bool accept_truncated = false;
  std::string attitude_topic, attitude_field;
  int attitude_multi_id = 0;
  std::vector<UlogChannelMap> channels;
};

struct UlogMapError {
  int line = 0;
  std::string key;  ///< dotted, empty when the file as a whole is at fault
  std::string reason;
};

struct UlogMapParse {
  UlogMap map;
  std::optional<UlogMapError> error;
};

/// Every key is checked: unknown keys and tables, wrong types, units of another dimension, a missing input, a
/// channel given two sources are errors with the line.
UlogMapParse parse_ulog_map(std::string_view text, const std::string& source);

struct UlogRecord {
  validation::FlightRecord record;
  std::optional<UlogError> error;  ///< at the offset of the message (or format) at fault
};

UlogRecord ulog_to_record(const UlogLog& log, const UlogMap& map);

}  // namespace helisim::flight_log
