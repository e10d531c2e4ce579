#pragma once
/// @file ulog.hpp
/// PX4 ULog (`.ulg`) parser, written from the public format spec (PX4 docs, "ULog File Format", file format
/// version 1 and 2): a 16-byte header (magic 'U' 'L' 'o' 'g' 0x01 0x12 0x35, version, start timestamp in us), then
/// messages `{uint16 msg_size, uint8 msg_type, payload}`, little endian. Definitions: flag bits 'B', formats 'F',
/// information 'I' and 'M', parameters 'P' and defaults 'Q'. Data: subscriptions 'A', data 'D', unsubscriptions 'R',
/// strings 'L' and 'C', sync 'S', dropouts 'O'. As the spec requires, unknown message types are skipped and counted,
/// a log that ends inside a message keeps what came before (`truncated` says where), a log with an unknown
/// incompatible flag bit is refused, and appended data (DATA_APPENDED) is read as part of the data section.
/// Every error names the byte offset of the message at fault.

#include <cstddef>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace helisim::flight_log {

enum class UlogType : std::uint8_t {
  kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kInt64, kUint64, kFloat, kDouble, kBool, kChar, kNested
};

struct UlogField {
  std::string type_name;         ///< a basic type or another format's name
  UlogType type = UlogType::kUint8;
  int nested = -1;               ///< index into UlogLog::formats when type is kNested
  std::size_t array_length = 0;  ///< 0: not an array
  std::string name;
  std::size_t offset = 0;        ///< bytes from the start of the message (fields are packed, not aligned)
  std::size_t size = 0;          ///< bytes, the whole array
};

struct UlogFormat {
  std::string name;
  std::vector<UlogField> fields;
  std::size_t size = 0;              ///< bytes, padding included
  std::size_t trailing_padding = 0;  ///< bytes of a last `_padding*` field, which a data message may leave out
  std::size_t file_offset = 0;       ///< of its 'F' message
  bool resolved = false;
};

/// One subscription ('A'): its messages, each stored without the format's trailing padding
/// (`format.size - format.trailing_padding` bytes), whether the log left it out or not.
struct UlogSubscription {
  std::string name;
  int multi_id = 0;
  int format = -1;
  std::size_t file_offset = 0;
  bool removed = false;
  std::size_t timestamp_offset = 0;  ///< of its uint64_t `timestamp` field [us]
  std::vector<std::uint8_t> data;
  std::vector<std::uint64_t> timestamp_us;
  std::vector<std::size_t> message_offset;  ///< file offset of each 'D' message
};

struct UlogString {
  std::uint8_t level = 0;
  std::uint64_t timestamp_us = 0;
  std::string text;
};

struct UlogTruncation {
  std::size_t offset = 0;  ///< where the unfinished message starts
  std::string reason;
};

struct UlogLog {
  std::uint8_t version = 0;
  std::uint64_t start_us = 0;  ///< the header's timestamp: when logging started
  std::size_t file_size = 0;
  std::vector<UlogFormat> formats;
  std::map<std::string, int> format_index;
  std::map<std::string, std::string> info;                        ///< 'I': key "type name" -> value bytes
  std::map<std::string, std::vector<std::string>> info_multiple;  ///< 'M', continued parts joined
  std::map<std::string, double> parameters;                       ///< 'P': the last value of each
  std::map<std::uint16_t, UlogSubscription> subscriptions;        ///< by msg_id
  std::vector<UlogString> strings;
  std::size_t dropouts = 0, dropout_ms = 0, syncs = 0, unknown_messages = 0;
  std::optional<UlogTruncation> truncated;
};

struct UlogError {
  std::size_t offset = 0;
  std::string reason;
};

struct UlogParse {
  UlogLog log;
  std::optional<UlogError> error;
};

UlogParse parse_ulog(const std::uint8_t* bytes, std::size_t size);

/// A numeric field of one subscription, time in s since the header's start timestamp.
struct UlogSeries {
  std::vector<double> time_s;
  std::vector<double> value;
  std::vector<std::size_t> message_offset;
};

struct UlogSeriesLookup {
  UlogSeries series;
  std::optional<UlogError> error;
};

/// `path` is a field name with array indices and nested members, e.g. `xyz[2]`, `control[3]`, `esc[1].esc_rpm`.
/// Errors: the topic (name, multi_id) was never subscribed; the field does not exist, is not numeric, or its index
/// is out of range (at the offset of the topic's 'F' message).
UlogSeriesLookup field_series(const UlogLog& log, const std::string& topic, int multi_id, const std::string& path);

}  // namespace helisim::flight_log
