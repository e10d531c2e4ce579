#include "helisim/validation/record.hpp"

#include <cmath>
#include <cstdlib>
#include <sstream>

#include "helisim/flight_model/units.hpp"

namespace helisim::validation {

const std::array<const char*, kChannelCount>& channel_names() {
  static const std::array<const char*, kChannelCount> n = {"u", "v", "w", "p", "q", "r", "phi", "theta",
                                                            "psi", "ax", "ay", "az", "x", "y", "z", "h_agl"};
  return n;
}

namespace {

std::string trim(std::string_view s) {
  std::size_t a = 0, b = s.size();
  while (a < b && (s[a] == ' ' || s[a] == '\t' || s[a] == '\r')) ++a;
  while (b > a && (s[b - 1] == ' ' || s[b - 1] == '\t' || s[b - 1] == '\r')) --b;
  return std::string(s.substr(a, b - a));
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  for (std::string f; std::getline(ss, f, ',');) out.push_back(trim(f));
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

bool is_length_channel(int c) {
  return c == ch::u || c == ch::v || c == ch::w || c == ch::ax || c == ch::ay || c == ch::az || c == ch::x ||
         c == ch::y || c == ch::z || c == ch::h_agl;
}

}  // namespace

RecordParse parse_record_csv(std::string_view text) {
  RecordParse out;
  auto fail = [&](int line, int column, std::string why) {
    out.error = RecordError{line, column, std::move(why)};
    return out;
  };
  bool english = false;
  std::vector<int> column_role;  // -1 time, 100+i input i, channel index otherwise
  int line_no = 0;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    const std::size_t end = std::min(text.find('\n', pos), text.size());
    const std::string line = trim(text.substr(pos, end - pos));
    pos = end + 1;
    ++line_no;
    if (line.empty()) {
      if (end >= text.size()) break;
      continue;
    }
    if (line[0] == '#') {
      std::string c = trim(std::string_view(line).substr(1));
      if (c.rfind("units:", 0) == 0) {
        const std::string u = trim(std::string_view(c).substr(6));
        if (u == "english") english = true;
        else if (u == "si") english = false;
        else return fail(line_no, 0, "units must be 'si' or 'english', not '" + u + "'");
      }
      continue;
    }
    const auto fields = split(line);
    if (column_role.empty()) {
      // The header row.
      std::array<bool, kControlCount> have_input{};
      bool have_t = false;
      for (std::size_t i = 0; i < fields.size(); ++i) {
        const std::string& name = fields[i];
        int role = -2;
        if (name == "t") role = -1, have_t = true;
        for (int k = 0; k < kControlCount; ++k)
          if (name == control_names()[k]) role = 100 + k, have_input[k] = true;
        for (int k = 0; k < kChannelCount; ++k)
          if (name == channel_names()[k]) {
            if (out.record.present[k]) return fail(line_no, int(i) + 1, "column '" + name + "' appears twice");
            role = k;
            out.record.present[k] = true;
          }
        if (role == -2) return fail(line_no, int(i) + 1, "unknown column '" + name + "'");
        column_role.push_back(role);
      }
      if (!have_t) return fail(line_no, 0, "missing column 't'");
      for (int k = 0; k < kControlCount; ++k)
        if (!have_input[k]) return fail(line_no, 0, std::string("missing input column '") + control_names()[k] + "'");
      continue;
    }
    if (fields.size() != column_role.size())
      return fail(line_no, int(std::min(fields.size(), column_role.size())) + 1,
                  "expected " + std::to_string(column_role.size()) + " fields, found " + std::to_string(fields.size()));
    for (std::size_t i = 0; i < fields.size(); ++i) {
      const char* begin = fields[i].c_str();
      char* stop = nullptr;
      const double value = std::strtod(begin, &stop);
      if (fields[i].empty() || stop != begin + fields[i].size())
        return fail(line_no, int(i) + 1, "'" + fields[i] + "' is not a number");
      if (!std::isfinite(value)) return fail(line_no, int(i) + 1, "value is not finite");
      const int role = column_role[i];
      if (role == -1) {
        if (!out.record.time_s.empty() && value <= out.record.time_s.back())
          return fail(line_no, int(i) + 1, "time does not increase");
        out.record.time_s.push_back(value);
      } else if (role >= 100) {
        out.record.input_rad[role - 100].push_back(value);
      } else {
        out.record.output[role].push_back(english && is_length_channel(role) ? value * units::kFoot : value);
      }
    }
  }
  if (column_role.empty()) return fail(0, 0, "no header row");
  if (out.record.time_s.empty()) return fail(0, 0, "no data rows");
  return out;
}

std::string check_record(const FlightRecord& r) {
  const std::size_t n = r.size();
  if (n < 10) return "too few samples (" + std::to_string(n) + ", at least 10)";
  for (std::size_t k = 0; k < n; ++k) {
    if (!std::isfinite(r.time_s[k])) return "time at sample " + std::to_string(k) + " is not finite";
    if (k > 0 && r.time_s[k] <= r.time_s[k - 1]) return "time does not increase at sample " + std::to_string(k);
  }
  const double duration = r.time_s.back() - r.time_s.front();
  if (duration < 3.0) return "record too short (" + std::to_string(duration) + " s, at least 3 s: 2 s steady flight and a response)";
  for (int i = 0; i < kControlCount; ++i) {
    if (r.input_rad[i].size() != n) return std::string("input ") + control_names()[i] + " has a different length";
    for (double v : r.input_rad[i])
      if (!std::isfinite(v)) return std::string("input ") + control_names()[i] + " has a non-finite value";
  }
  for (int c = 0; c < kChannelCount; ++c) {
    if (!r.present[c]) continue;
    if (r.output[c].size() != n) return std::string("channel ") + channel_names()[c] + " has a different length";
    for (double v : r.output[c])
      if (!std::isfinite(v)) return std::string("channel ") + channel_names()[c] + " has a non-finite value";
  }
  for (int c : {ch::p, ch::q, ch::r, ch::phi, ch::theta})
    if (!r.present[c]) return std::string("channel ") + channel_names()[c] + " is required (body rates and attitudes)";
  return {};
}

}  // namespace helisim::validation
