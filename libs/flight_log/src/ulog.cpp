#include "helisim/flight_log/ulog.hpp"

#include <cstring>
#include <string_view>

namespace helisim::flight_log {

namespace {

constexpr std::uint8_t kMagic[7] = {'U', 'L', 'o', 'g', 0x01, 0x12, 0x35};
constexpr std::size_t kHeaderSize = 16;
constexpr std::size_t kMessageHeaderSize = 3;
constexpr std::size_t kMaxFormatSize = 65535;  // a data message's payload is at most 65535 - 2 bytes
constexpr int kMaxNesting = 32;

template <typename T>
T load(const std::uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof v);  // the host is little endian, as the format
  return v;
}

struct Basic {
  const char* name;
  UlogType type;
  std::size_t size;
};
constexpr Basic kBasics[] = {{"int8_t", UlogType::kInt8, 1},     {"uint8_t", UlogType::kUint8, 1},
                             {"int16_t", UlogType::kInt16, 2},   {"uint16_t", UlogType::kUint16, 2},
                             {"int32_t", UlogType::kInt32, 4},   {"uint32_t", UlogType::kUint32, 4},
                             {"int64_t", UlogType::kInt64, 8},   {"uint64_t", UlogType::kUint64, 8},
                             {"float", UlogType::kFloat, 4},     {"double", UlogType::kDouble, 8},
                             {"bool", UlogType::kBool, 1},       {"char", UlogType::kChar, 1}};

const Basic* basic(std::string_view name) {
  for (const auto& b : kBasics)
    if (name == b.name) return &b;
  return nullptr;
}

bool name_chars(std::string_view s, bool allow_slash_dash) {
  if (s.empty()) return false;
  for (char c : s) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
                    (allow_slash_dash && (c == '-' || c == '/'));
    if (!ok) return false;
  }
  return true;
}

/// `type name` or `type[n] name` -> field (type unresolved). Empty string on success, else why not.
std::string parse_field(std::string_view text, UlogField& f) {
  const std::size_t space = text.find(' ');
  if (space == std::string_view::npos) return "field '" + std::string(text) + "' is not 'type name'";
  std::string_view type = text.substr(0, space), name = text.substr(space + 1);
  if (const std::size_t open = type.find('['); open != std::string_view::npos) {
    if (type.back() != ']') return "field '" + std::string(text) + "': array type without ']'";
    const std::string_view count = type.substr(open + 1, type.size() - open - 2);
    if (count.empty() || count.size() > 5) return "field '" + std::string(text) + "': bad array length";
    std::size_t n = 0;
    for (char c : count) {
      if (c < '0' || c > '9') return "field '" + std::string(text) + "': bad array length";
      n = n * 10 + std::size_t(c - '0');
    }
    if (n == 0 || n > kMaxFormatSize) return "field '" + std::string(text) + "': array length " + std::to_string(n);
    f.array_length = n;
    type = type.substr(0, open);
  }
  if (!name_chars(type, true)) return "field '" + std::string(text) + "': bad type name";
  if (!name_chars(name, false)) return "field '" + std::string(text) + "': bad field name";
  f.type_name = std::string(type);
  f.name = std::string(name);
  return {};
}

class Parser {
 public:
  Parser(const std::uint8_t* b, std::size_t n) : bytes_(b), size_(n) {}

  UlogParse run() {
    out_.log.file_size = size_;
    if (size_ < kHeaderSize) return fail(0, "file of " + std::to_string(size_) + " bytes is shorter than the 16-byte ULog header");
    if (std::memcmp(bytes_, kMagic, sizeof kMagic) != 0) return fail(0, "not a ULog file (wrong magic)");
    out_.log.version = bytes_[7];
    out_.log.start_us = load<std::uint64_t>(bytes_ + 8);
    std::vector<std::size_t> region_ends;  // appended data: each region ends where the next begins
    std::size_t pos = kHeaderSize, end = size_;
    bool first = true;
    while (pos < size_) {
      if (pos >= end) {  // the message at the end of a region was cut off by appended data
        pos = end;
        end = next_region_end(region_ends);
        continue;
      }
      if (end - pos < kMessageHeaderSize || end - pos < kMessageHeaderSize + load<std::uint16_t>(bytes_ + pos)) {
        const std::size_t at = pos;
        if (end == size_) {
          out_.log.truncated = UlogTruncation{at, "the log ends inside a message (" + std::to_string(size_ - at) +
                                                      " bytes left)"};
          break;
        }
        pos = end;
        end = next_region_end(region_ends);
        continue;
      }
      const std::size_t msg_size = load<std::uint16_t>(bytes_ + pos);
      const char type = char(bytes_[pos + 2]);
      const std::uint8_t* p = bytes_ + pos + kMessageHeaderSize;
      if (type == 'B') {
        if (!first) return fail(pos, "flag bits message 'B' is not the first message");
        if (!flag_bits(pos, p, msg_size, region_ends)) return out_;
        if (!region_ends.empty()) end = region_ends.front(), region_ends.erase(region_ends.begin());
      } else if (!message(pos, type, p, msg_size)) {
        return out_;
      }
      first = false;
      pos += kMessageHeaderSize + msg_size;
    }
    if (!definitions_done_ && !resolve_all()) return out_;
    return std::move(out_);
  }

 private:
  UlogParse fail(std::size_t offset, std::string why) {
    out_.error = UlogError{offset, std::move(why)};
    failed_ = true;
    return out_;
  }
  bool failed(std::size_t offset, std::string why) {
    fail(offset, std::move(why));
    return false;
  }

  std::size_t next_region_end(std::vector<std::size_t>& ends) {
    if (ends.empty()) return size_;
    const std::size_t e = ends.front();
    ends.erase(ends.begin());
    return e;
  }

  bool flag_bits(std::size_t at, const std::uint8_t* p, std::size_t n, std::vector<std::size_t>& region_ends) {
    if (n < 40) return failed(at, "flag bits message of " + std::to_string(n) + " bytes (40 expected)");
    const std::uint8_t* incompat = p + 8;
    if ((incompat[0] & ~0x01u) != 0) return failed(at, "unknown incompatible flag bits set: the log cannot be read");
    for (int i = 1; i < 8; ++i)
      if (incompat[i] != 0) return failed(at, "unknown incompatible flag bits set: the log cannot be read");
    if (incompat[0] & 0x01u) {
      std::size_t last = at + kMessageHeaderSize + n;
      for (int i = 0; i < 3; ++i) {
        const std::uint64_t off = load<std::uint64_t>(p + 16 + 8 * i);
        if (off == 0) continue;
        if (off <= last || off > size_)
          return failed(at, "appended data offset " + std::to_string(off) + " is outside the data section");
        region_ends.push_back(std::size_t(off));
        last = std::size_t(off);
      }
    }
    return true;
  }

  bool message(std::size_t at, char type, const std::uint8_t* p, std::size_t n) {
    switch (type) {
      case 'F': return format(at, p, n);
      case 'I': return info(at, p, n, 0);
      case 'M': return info(at, p, n, 1);
      case 'P': return info(at, p, n, 0);
      case 'Q': return info(at, p, n, 1);
      case 'A': return subscribe(at, p, n);
      case 'R': {
        if (!end_definitions()) return false;
        if (n < 2) return failed(at, "unsubscription message too short");
        auto it = out_.log.subscriptions.find(load<std::uint16_t>(p));
        if (it == out_.log.subscriptions.end())
          return failed(at, "unsubscription of unknown msg_id " + std::to_string(load<std::uint16_t>(p)));
        it->second.removed = true;
        return true;
      }
      case 'D': return data(at, p, n);
      case 'L':
      case 'C': {
        if (!end_definitions()) return false;
        const std::size_t head = type == 'L' ? 9 : 11;
        if (n < head) return failed(at, std::string("logged string message '") + type + "' too short");
        UlogString s;
        s.level = p[0];
        s.timestamp_us = load<std::uint64_t>(p + head - 8);
        s.text.assign(reinterpret_cast<const char*>(p + head), n - head);
        out_.log.strings.push_back(std::move(s));
        return true;
      }
      case 'S': {
        constexpr std::uint8_t kSync[8] = {0x2F, 0x73, 0x13, 0x20, 0x25, 0x0C, 0xBB, 0x12};
        if (n < 8 || std::memcmp(p, kSync, 8) != 0) return failed(at, "sync message without the sync magic");
        ++out_.log.syncs;
        return true;
      }
      case 'O':
        if (n < 2) return failed(at, "dropout message too short");
        ++out_.log.dropouts;
        out_.log.dropout_ms += load<std::uint16_t>(p);
        return true;
      default:
        ++out_.log.unknown_messages;
        return true;
    }
  }

  bool format(std::size_t at, const std::uint8_t* p, std::size_t n) {
    const std::string_view text(reinterpret_cast<const char*>(p), n);
    const std::size_t colon = text.find(':');
    if (colon == std::string_view::npos) return failed(at, "format without ':'");
    UlogFormat f;
    f.name = std::string(text.substr(0, colon));
    f.file_offset = at;
    if (!name_chars(f.name, true) || basic(f.name)) return failed(at, "bad format name '" + f.name + "'");
    if (out_.log.format_index.count(f.name)) return failed(at, "format '" + f.name + "' defined twice");
    std::string_view rest = text.substr(colon + 1);
    while (!rest.empty()) {
      const std::size_t semi = rest.find(';');
      const std::string_view item = rest.substr(0, semi);
      rest = semi == std::string_view::npos ? std::string_view() : rest.substr(semi + 1);
      if (item.empty()) continue;
      UlogField field;
      if (std::string why = parse_field(item, field); !why.empty()) return failed(at, "format '" + f.name + "': " + why);
      for (const auto& g : f.fields)
        if (g.name == field.name) return failed(at, "format '" + f.name + "': field '" + field.name + "' twice");
      f.fields.push_back(std::move(field));
    }
    if (f.fields.empty()) return failed(at, "format '" + f.name + "' has no fields");
    out_.log.format_index[f.name] = int(out_.log.formats.size());
    out_.log.formats.push_back(std::move(f));
    if (definitions_done_) return resolve(int(out_.log.formats.size()) - 1, 0);
    return true;
  }

  /// The layout of format i and every format it nests; cycles and undefined types are errors at the 'F' message.
  bool resolve(int i, int depth) {
    UlogFormat& f = out_.log.formats[std::size_t(i)];
    if (f.resolved) return true;
    if (depth > kMaxNesting || visiting_.count(i))
      return failed(f.file_offset, "format '" + f.name + "': circular or more than " + std::to_string(kMaxNesting) +
                                       " levels of nesting");
    visiting_.insert({i, true});
    std::size_t offset = 0;
    for (std::size_t k = 0; k < out_.log.formats[std::size_t(i)].fields.size(); ++k) {
      UlogField& fd = out_.log.formats[std::size_t(i)].fields[k];
      std::size_t element = 0;
      if (const Basic* b = basic(fd.type_name)) {
        fd.type = b->type;
        element = b->size;
      } else {
        const auto it = out_.log.format_index.find(fd.type_name);
        const UlogFormat& owner = out_.log.formats[std::size_t(i)];
        if (it == out_.log.format_index.end())
          return failed(owner.file_offset, "format '" + owner.name + "': field '" + fd.name + "': type '" +
                                               fd.type_name + "' is not defined");
        const int nested = it->second;
        if (!resolve(nested, depth + 1)) return false;
        UlogField& again = out_.log.formats[std::size_t(i)].fields[k];
        again.type = UlogType::kNested;
        again.nested = nested;
        element = out_.log.formats[std::size_t(nested)].size;
      }
      UlogField& fd2 = out_.log.formats[std::size_t(i)].fields[k];
      fd2.offset = offset;
      fd2.size = element * (fd2.array_length ? fd2.array_length : 1);
      offset += fd2.size;
      if (offset > kMaxFormatSize)
        return failed(out_.log.formats[std::size_t(i)].file_offset,
                      "format '" + out_.log.formats[std::size_t(i)].name + "' is larger than any message (" +
                          std::to_string(offset) + " bytes)");
    }
    UlogFormat& g = out_.log.formats[std::size_t(i)];
    g.size = offset;
    const UlogField& last = g.fields.back();
    g.trailing_padding = last.name.rfind("_padding", 0) == 0 ? last.size : 0;
    g.resolved = true;
    visiting_.erase(i);
    return true;
  }

  bool resolve_all() {
    definitions_done_ = true;
    for (int i = 0; i < int(out_.log.formats.size()); ++i)
      if (!resolve(i, 0)) return false;
    return true;
  }

  bool end_definitions() { return definitions_done_ || resolve_all(); }

  /// 'I' and 'P' (skip = 0), 'M' and 'Q' (skip = 1: is_continued or default_types before key_len).
  bool info(std::size_t at, const std::uint8_t* p, std::size_t n, std::size_t skip) {
    const char type = char(bytes_[at + 2]);
    if (n < skip + 1 || n < skip + 1 + p[skip])
      return failed(at, std::string("message '") + type + "': key longer than the message");
    const std::size_t key_len = p[skip];
    const std::string key(reinterpret_cast<const char*>(p + skip + 1), key_len);
    const std::uint8_t* value = p + skip + 1 + key_len;
    const std::size_t value_len = n - skip - 1 - key_len;
    const std::size_t space = key.find(' ');
    if (space == std::string::npos || space == 0 || space + 1 == key.size())
      return failed(at, std::string("message '") + type + "': key '" + key + "' is not 'type name'");
    const std::string vtype = key.substr(0, space), name = key.substr(space + 1);
    if (type == 'I') {
      out_.log.info[key] = std::string(reinterpret_cast<const char*>(value), value_len);
    } else if (type == 'M') {
      auto& list = out_.log.info_multiple[key];
      if (p[0] && !list.empty()) list.back().append(reinterpret_cast<const char*>(value), value_len);
      else list.emplace_back(reinterpret_cast<const char*>(value), value_len);
    } else {
      double v = 0;
      if (vtype == "float" && value_len == 4) v = load<float>(value);
      else if (vtype == "int32_t" && value_len == 4) v = load<std::int32_t>(value);
      else return failed(at, std::string("parameter '") + name + "': type '" + vtype + "' with " +
                                 std::to_string(value_len) + " bytes (float or int32_t, 4 bytes)");
      if (type == 'P') out_.log.parameters[name] = v;
    }
    return true;
  }

  bool subscribe(std::size_t at, const std::uint8_t* p, std::size_t n) {
    if (!end_definitions()) return false;
    if (n < 4) return failed(at, "subscription message too short");
    UlogSubscription s;
    s.multi_id = p[0];
    const std::uint16_t id = load<std::uint16_t>(p + 1);
    s.name.assign(reinterpret_cast<const char*>(p + 3), n - 3);
    s.file_offset = at;
    if (out_.log.subscriptions.count(id)) return failed(at, "msg_id " + std::to_string(id) + " subscribed twice");
    const auto it = out_.log.format_index.find(s.name);
    if (it == out_.log.format_index.end()) return failed(at, "subscription of '" + s.name + "', which has no format");
    s.format = it->second;
    const UlogFormat& f = out_.log.formats[std::size_t(s.format)];
    bool stamped = false;
    for (const auto& fd : f.fields)
      if (fd.name == "timestamp" && fd.type == UlogType::kUint64 && fd.array_length == 0) {
        stamped = true;
        s.timestamp_offset = fd.offset;
      }
    if (!stamped) return failed(at, "subscription of '" + s.name + "': its format has no uint64_t timestamp");
    out_.log.subscriptions.emplace(id, std::move(s));
    return true;
  }

  bool data(std::size_t at, const std::uint8_t* p, std::size_t n) {
    if (!end_definitions()) return false;
    if (n < 2) return failed(at, "data message too short");
    const std::uint16_t id = load<std::uint16_t>(p);
    const auto it = out_.log.subscriptions.find(id);
    if (it == out_.log.subscriptions.end() || it->second.removed)
      return failed(at, "data message for unknown msg_id " + std::to_string(id));
    UlogSubscription& s = it->second;
    const UlogFormat& f = out_.log.formats[std::size_t(s.format)];
    const std::size_t len = n - 2;
    if (len != f.size && len != f.size - f.trailing_padding)
      return failed(at, "data message of " + std::to_string(len) + " bytes for '" + s.name + "' (its format has " +
                            std::to_string(f.size) + ")");
    const std::uint64_t t = load<std::uint64_t>(p + 2 + s.timestamp_offset);
    if (!s.timestamp_us.empty() && t < s.timestamp_us.back())
      return failed(at, "timestamp of '" + s.name + "' goes back (" + std::to_string(t) + " us after " +
                            std::to_string(s.timestamp_us.back()) + " us)");
    s.data.insert(s.data.end(), p + 2, p + 2 + (f.size - f.trailing_padding));
    s.timestamp_us.push_back(t);
    s.message_offset.push_back(at);
    return true;
  }

  const std::uint8_t* bytes_;
  std::size_t size_;
  UlogParse out_;
  bool failed_ = false;
  bool definitions_done_ = false;
  std::map<int, bool> visiting_;
};

double scalar(UlogType t, const std::uint8_t* p) {
  switch (t) {
    case UlogType::kInt8: return load<std::int8_t>(p);
    case UlogType::kUint8: return load<std::uint8_t>(p);
    case UlogType::kInt16: return load<std::int16_t>(p);
    case UlogType::kUint16: return load<std::uint16_t>(p);
    case UlogType::kInt32: return load<std::int32_t>(p);
    case UlogType::kUint32: return load<std::uint32_t>(p);
    case UlogType::kInt64: return double(load<std::int64_t>(p));
    case UlogType::kUint64: return double(load<std::uint64_t>(p));
    case UlogType::kFloat: return load<float>(p);
    case UlogType::kDouble: return load<double>(p);
    case UlogType::kBool: return p[0] != 0;
    default: return 0;
  }
}

}  // namespace

UlogParse parse_ulog(const std::uint8_t* bytes, std::size_t size) { return Parser(bytes, size).run(); }

UlogSeriesLookup field_series(const UlogLog& log, const std::string& topic, int multi_id, const std::string& path) {
  UlogSeriesLookup out;
  const UlogSubscription* sub = nullptr;
  for (const auto& [id, s] : log.subscriptions)
    if (s.name == topic && s.multi_id == multi_id) sub = &s;
  if (!sub) {
    out.error = UlogError{log.file_size, "topic '" + topic + "' (multi_id " + std::to_string(multi_id) +
                                             ") is not in the log"};
    return out;
  }
  const UlogFormat* f = &log.formats[std::size_t(sub->format)];
  const std::size_t f_offset = f->file_offset;
  std::size_t offset = 0;
  UlogType type = UlogType::kNested;
  std::string_view rest(path);
  auto bad = [&](const std::string& why) {
    out.error = UlogError{f_offset, "topic '" + topic + "': field '" + path + "': " + why};
    return out;
  };
  while (true) {
    const std::size_t stop = rest.find_first_of(".[");
    const std::string name(rest.substr(0, stop));
    rest = stop == std::string_view::npos ? std::string_view() : rest.substr(stop);
    const UlogField* fd = nullptr;
    for (const auto& g : f->fields)
      if (g.name == name) fd = &g;
    if (!fd) {
      std::string names;
      for (const auto& g : f->fields)
        if (g.name.rfind("_padding", 0) != 0) names += (names.empty() ? "" : ", ") + g.name;
      return bad("no field '" + name + "' in '" + f->name + "' (" + names + ")");
    }
    if (name.rfind("_padding", 0) == 0) return bad("'" + name + "' is padding, not data");
    offset += fd->offset;
    if (fd->array_length) {
      if (rest.empty() || rest[0] != '[') return bad("'" + name + "' is an array: give an index");
      const std::size_t close = rest.find(']');
      std::size_t index = 0;
      if (close == std::string_view::npos || close < 2 || close > 6) return bad("bad index");
      for (char c : rest.substr(1, close - 1)) {
        if (c < '0' || c > '9') return bad("bad index");
        index = index * 10 + std::size_t(c - '0');
      }
      if (index >= fd->array_length)
        return bad("index " + std::to_string(index) + " out of range (" + std::to_string(fd->array_length) + ")");
      offset += index * (fd->size / fd->array_length);
      rest = rest.substr(close + 1);
    }
    if (fd->type == UlogType::kNested) {
      if (rest.empty() || rest[0] != '.') return bad("'" + name + "' is a '" + fd->type_name + "': name a member");
      rest = rest.substr(1);
      f = &log.formats[std::size_t(fd->nested)];
      continue;
    }
    if (!rest.empty()) return bad("'" + name + "' has no members or indices");
    if (fd->type == UlogType::kChar) return bad("'" + name + "' is text, not a number");
    type = fd->type;
    break;
  }
  const UlogFormat& top = log.formats[std::size_t(sub->format)];
  const std::size_t size = top.size - top.trailing_padding;
  const std::size_t n = sub->timestamp_us.size();
  out.series.time_s.reserve(n);
  out.series.value.reserve(n);
  for (std::size_t k = 0; k < n; ++k) {
    out.series.time_s.push_back((double(sub->timestamp_us[k]) - double(log.start_us)) * 1e-6);
    out.series.value.push_back(scalar(type, sub->data.data() + k * size + offset));
  }
  out.series.message_offset = sub->message_offset;
  return out;
}

}  // namespace helisim::flight_log
