#include "helisim/flight_log/ulog_record.hpp"

#include <algorithm>
#include <cmath>
#include <toml++/toml.h>

#include "helisim/flight_model/constants.hpp"
#include "helisim/flight_model/units.hpp"

namespace helisim::flight_log {

namespace hv = helisim::validation;

namespace {

enum class Dim { kAngle, kRate, kVelocity, kAccel, kLength };

struct Unit {
  const char* name;
  Dim dim;
  double factor;
};
constexpr double kStandardGravity = 9.80665;  // m/s^2 per g (CGPM 1901)
const Unit kUnits[] = {{"rad", Dim::kAngle, 1.0},          {"deg", Dim::kAngle, kDegree},
                       {"rad/s", Dim::kRate, 1.0},         {"deg/s", Dim::kRate, kDegree},
                       {"m/s", Dim::kVelocity, 1.0},       {"ft/s", Dim::kVelocity, units::kFoot},
                       {"m/s^2", Dim::kAccel, 1.0},        {"ft/s^2", Dim::kAccel, units::kFoot},
                       {"g", Dim::kAccel, kStandardGravity}, {"m", Dim::kLength, 1.0},
                       {"ft", Dim::kLength, units::kFoot}, {"cm", Dim::kLength, 0.01},
                       {"mm", Dim::kLength, 0.001}};

/// -1: not a channel; kControlCount + c for output channel c.
int channel_index(std::string_view name) {
  for (int i = 0; i < kControlCount; ++i)
    if (name == control_names()[i]) return i;
  for (int c = 0; c < hv::kChannelCount; ++c)
    if (name == hv::channel_names()[c]) return kControlCount + c;
  return -1;
}

Dim channel_dim(int index) {
  if (index < kControlCount) return Dim::kAngle;
  switch (index - kControlCount) {
    case hv::ch::p: case hv::ch::q: case hv::ch::r: return Dim::kRate;
    case hv::ch::u: case hv::ch::v: case hv::ch::w: return Dim::kVelocity;
    case hv::ch::ax: case hv::ch::ay: case hv::ch::az: return Dim::kAccel;
    case hv::ch::phi: case hv::ch::theta: case hv::ch::psi: return Dim::kAngle;
    default: return Dim::kLength;
  }
}

struct MapReader {
  UlogMapParse out;
  bool ok = true;

  void fail(const toml::node& n, const std::string& key, const std::string& why) {
    if (!ok) return;
    out.error = UlogMapError{int(n.source().begin.line), key, why};
    ok = false;
  }

  std::optional<double> number(const toml::node& n, const std::string& key) {
    if (auto v = n.as_floating_point(); v && std::isfinite(v->get())) return v->get();
    if (auto v = n.as_integer()) return double(v->get());
    fail(n, key, "must be a finite number");
    return std::nullopt;
  }
  std::optional<std::string> text(const toml::node& n, const std::string& key) {
    if (auto v = n.as_string(); v && !v->get().empty()) return v->get();
    fail(n, key, "must be a non-empty string");
    return std::nullopt;
  }
  std::optional<int> multi_id(const toml::node& n, const std::string& key) {
    if (auto v = n.as_integer(); v && v->get() >= 0 && v->get() <= 255) return int(v->get());
    fail(n, key, "must be an integer 0 ... 255");
    return std::nullopt;
  }

  void grid(const toml::table& t) {
    for (const auto& [k, n] : t) {
      const std::string key = "grid." + std::string(k.str());
      if (k == "rate_hz") {
        if (auto v = number(n, key); v && (*v <= 0 || *v > 10000)) fail(n, key, "must be in (0, 10000] Hz");
        else if (v) out.map.rate_hz = *v;
      } else if (k == "start_s") {
        if (auto v = number(n, key)) out.map.start_s = *v;
      } else if (k == "end_s") {
        if (auto v = number(n, key)) out.map.end_s = *v;
      } else if (k == "max_gap_s") {
        if (auto v = number(n, key); v && *v <= 0) fail(n, key, "must be > 0");
        else if (v) out.map.max_gap_s = *v;
      } else {
        fail(n, key, "unknown key (rate_hz, start_s, end_s, max_gap_s)");
      }
    }
  }

  void channel(const std::string& name, const toml::table& t) {
    const std::string prefix = "channels." + name;
    const int index = channel_index(name);
    if (index < 0) return fail(t, prefix, "unknown channel (coll_mr, b1, a1, coll_tr, u ... h_agl)");
    UlogChannelMap c;
    c.channel = name;
    c.line = int(t.source().begin.line);
    int sources = 0;
    double scale = 1.0, sign = 1.0, unit = 1.0;
    for (const auto& [k, n] : t) {
      const std::string key = prefix + "." + std::string(k.str());
      if (k == "topic") {
        if (auto v = text(n, key)) c.topic = *v;
      } else if (k == "multi_id") {
        if (auto v = multi_id(n, key)) c.multi_id = *v;
      } else if (k == "field") {
        ++sources;
        if (auto v = text(n, key)) c.field = *v;
      } else if (k == "euler") {
        ++sources;
        c.kind = UlogChannelMap::Kind::kEuler;
        const auto v = text(n, key);
        if (v && *v == "roll") c.axis = 0;
        else if (v && *v == "pitch") c.axis = 1;
        else if (v && *v == "yaw") c.axis = 2;
        else fail(n, key, "must be \"roll\", \"pitch\" or \"yaw\"");
      } else if (k == "ned") {
        ++sources;
        c.kind = UlogChannelMap::Kind::kBody;
        const auto* a = n.as_array();
        if (!a || a->size() != 3) {
          fail(n, key, "must be three field names [north, east, down]");
          continue;
        }
        for (int i = 0; i < 3; ++i)
          if (auto v = text((*a)[std::size_t(i)], key)) c.ned[std::size_t(i)] = *v;
      } else if (k == "body_axis") {
        const auto v = text(n, key);
        if (v && (*v == "x" || *v == "y" || *v == "z")) c.axis = (*v)[0] - 'x';
        else fail(n, key, "must be \"x\", \"y\" or \"z\"");
      } else if (k == "unit") {
        const auto v = text(n, key);
        if (!v) continue;
        const Unit* u = nullptr;
        for (const auto& w : kUnits)
          if (*v == w.name) u = &w;
        if (!u || u->dim != channel_dim(index)) fail(n, key, "'" + *v + "' is not a unit of " + name);
        else unit = u->factor;
      } else if (k == "scale") {
        if (auto v = number(n, key); v && *v == 0) fail(n, key, "must not be 0");
        else if (v) scale = *v;
      } else if (k == "sign") {
        if (auto v = number(n, key); v && *v != 1 && *v != -1) fail(n, key, "must be 1 or -1");
        else if (v) sign = *v;
      } else if (k == "offset") {
        if (auto v = number(n, key)) c.offset = *v;
      } else if (k == "interpolation") {
        const auto v = text(n, key);
        if (v && (*v == "linear" || *v == "previous")) c.hold = *v == "previous";
        else fail(n, key, "must be \"linear\" or \"previous\"");
      } else {
        fail(n, key, "unknown key (topic, multi_id, field | euler | ned + body_axis, unit, scale, sign, offset, "
                     "interpolation)");
      }
    }
    if (!ok) return;
    if (sources != 1) return fail(t, prefix, "needs exactly one of field, euler, ned");
    if (c.kind == UlogChannelMap::Kind::kEuler) {
      if (!c.topic.empty() || t.contains("multi_id")) return fail(t, prefix, "euler comes from [attitude]: no topic");
      if (t.contains("unit")) return fail(t, prefix, "euler is in rad: no unit");
      if (channel_dim(index) != Dim::kAngle || index < kControlCount)
        return fail(t, prefix, "euler maps only onto phi, theta, psi");
    } else if (c.topic.empty()) {
      return fail(t, prefix, "needs a topic");
    }
    if (c.kind == UlogChannelMap::Kind::kBody && channel_dim(index) != Dim::kVelocity &&
        channel_dim(index) != Dim::kAccel)
      return fail(t, prefix, "ned maps only onto u, v, w, ax, ay, az");
    if (t.contains("body_axis") != (c.kind == UlogChannelMap::Kind::kBody))
      return fail(t, prefix, "body_axis goes with ned, and only with it");
    c.factor = sign * scale * unit;
    out.map.channels.push_back(std::move(c));
  }

  void read(const toml::table& root) {
    for (const auto& [k, n] : root) {
      const std::string key(k.str());
      const auto* t = n.as_table();
      if (!t) {
        fail(n, key, "unknown key (tables [grid], [log], [attitude], [channels.NAME])");
      } else if (k == "grid") {
        grid(*t);
      } else if (k == "log") {
        for (const auto& [lk, ln] : *t) {
          if (lk != "accept_truncated") fail(ln, "log." + std::string(lk.str()), "unknown key (accept_truncated)");
          else if (auto b = ln.as_boolean()) out.map.accept_truncated = b->get();
          else fail(ln, "log.accept_truncated", "must be true or false");
        }
      } else if (k == "attitude") {
        for (const auto& [ak, an] : *t) {
          const std::string akey = "attitude." + std::string(ak.str());
          if (ak == "topic") {
            if (auto v = text(an, akey)) out.map.attitude_topic = *v;
          } else if (ak == "field") {
            if (auto v = text(an, akey)) out.map.attitude_field = *v;
          } else if (ak == "multi_id") {
            if (auto v = multi_id(an, akey)) out.map.attitude_multi_id = *v;
          } else {
            fail(an, akey, "unknown key (topic, field, multi_id)");
          }
        }
        if (ok && (out.map.attitude_topic.empty() || out.map.attitude_field.empty()))
          fail(*t, "attitude", "needs topic and field (the quaternion w, x, y, z)");
      } else if (k == "channels") {
        for (const auto& [ck, cn] : *t) {
          if (const auto* ct = cn.as_table()) channel(std::string(ck.str()), *ct);
          else fail(cn, "channels." + std::string(ck.str()), "must be a table");
        }
      } else {
        fail(n, key, "unknown table ([grid], [log], [attitude], [channels.NAME])");
      }
      if (!ok) return;
    }
    if (out.map.rate_hz <= 0) return fail(root, "grid.rate_hz", "is required");
    if (out.map.start_s && out.map.end_s && *out.map.end_s <= *out.map.start_s)
      return fail(root, "grid.end_s", "must be after start_s");
    for (int i = 0; i < kControlCount; ++i) {
      bool have = false;
      for (const auto& c : out.map.channels) have = have || c.channel == control_names()[i];
      if (!have) return fail(root, std::string("channels.") + control_names()[i], "the input is required");
    }
    for (const auto& c : out.map.channels)
      if (c.kind != UlogChannelMap::Kind::kField && out.map.attitude_topic.empty())
        return fail(root, "channels." + c.channel, "needs the [attitude] table");
  }
};

/// Value at t: linear between the samples around it, or the last sample at or before it. A sample within half a
/// microsecond (the timestamps' resolution) of t is the value at t, whatever the rounding of the grid's time.
double sample(const UlogSeries& s, double t, bool hold) {
  const auto it = std::upper_bound(s.time_s.begin(), s.time_s.end(), t + 0.5e-6);
  const std::size_t j = std::size_t(it - s.time_s.begin());
  if (j == 0) return s.value.front();
  if (j == s.time_s.size() || hold || t - s.time_s[j - 1] <= 0.5e-6) return s.value[j - 1];
  const double a = std::max(0.0, (t - s.time_s[j - 1]) / (s.time_s[j] - s.time_s[j - 1]));
  return s.value[j - 1] + a * (s.value[j] - s.value[j - 1]);
}

void unwrap(std::vector<double>& a) {
  double shift = 0;
  for (std::size_t k = 1; k < a.size(); ++k) {
    const double raw = a[k] + shift;
    if (raw - a[k - 1] > kPi) shift -= kTwoPi;
    else if (raw - a[k - 1] < -kPi) shift += kTwoPi;
    a[k] += shift;
  }
}

}  // namespace

UlogMapParse parse_ulog_map(std::string_view text, const std::string& source) {
  MapReader r;
  toml::table root;
  try {
    root = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    r.out.error = UlogMapError{int(e.source().begin.line), "", std::string(e.description())};
    return r.out;
  }
  r.read(root);
  return r.out;
}

UlogRecord ulog_to_record(const UlogLog& log, const UlogMap& map) {
  UlogRecord out;
  if (log.truncated && !map.accept_truncated) {
    out.error = UlogError{log.truncated->offset, log.truncated->reason + " (the mapping's [log] accept_truncated = "
                                                                          "true reads what came before)"};
    return out;
  }
  struct Source {
    std::string topic;
    const UlogChannelMap* channel = nullptr;  // null for the attitude quaternion
    std::vector<UlogSeries> series;
  };
  std::vector<Source> sources;
  auto lookup = [&](const std::string& topic, int multi_id, const std::vector<std::string>& fields, Source& s) {
    for (const auto& f : fields) {
      auto l = field_series(log, topic, multi_id, f);
      if (l.error) {
        out.error = l.error;
        return false;
      }
      if (l.series.time_s.size() < 2) {
        out.error = UlogError{log.file_size, "topic '" + topic + "' has " + std::to_string(l.series.time_s.size()) +
                                                 " messages (at least 2)"};
        return false;
      }
      s.series.push_back(std::move(l.series));
    }
    return true;
  };
  bool need_attitude = false;
  for (const auto& c : map.channels) {
    Source s;
    s.topic = c.topic;
    s.channel = &c;
    if (c.kind == UlogChannelMap::Kind::kEuler) {
      need_attitude = true;
      continue;
    }
    const std::vector<std::string> fields = c.kind == UlogChannelMap::Kind::kBody
                                                ? std::vector<std::string>(c.ned.begin(), c.ned.end())
                                                : std::vector<std::string>{c.field};
    need_attitude = need_attitude || c.kind == UlogChannelMap::Kind::kBody;
    if (!lookup(c.topic, c.multi_id, fields, s)) return out;
    sources.push_back(std::move(s));
  }
  if (need_attitude) {
    Source s;
    s.topic = map.attitude_topic;
    std::vector<std::string> q;
    for (int i = 0; i < 4; ++i) q.push_back(map.attitude_field + "[" + std::to_string(i) + "]");
    if (!lookup(map.attitude_topic, map.attitude_multi_id, q, s)) return out;
    // q and -q are the same attitude: keep consecutive samples in one hemisphere so that interpolation is sound.
    auto& v = s.series;
    for (std::size_t k = 1; k < v[0].value.size(); ++k) {
      double dot = 0;
      for (int i = 0; i < 4; ++i) dot += v[std::size_t(i)].value[k] * v[std::size_t(i)].value[k - 1];
      if (dot < 0)
        for (int i = 0; i < 4; ++i) v[std::size_t(i)].value[k] = -v[std::size_t(i)].value[k];
    }
    sources.push_back(std::move(s));
  }

  double t0 = map.start_s.value_or(-INFINITY), t1 = map.end_s.value_or(INFINITY);
  for (const auto& s : sources) {
    t0 = std::max(t0, s.series[0].time_s.front());
    t1 = std::min(t1, s.series[0].time_s.back());
  }
  if (!(t1 > t0)) {
    out.error = UlogError{log.file_size, "the mapped topics (and start_s, end_s) have no common time span"};
    return out;
  }
  for (const auto& s : sources) {
    const auto& t = s.series[0].time_s;
    for (std::size_t k = 1; k < t.size(); ++k)
      if (t[k] > t0 && t[k - 1] < t1 && t[k] - t[k - 1] > map.max_gap_s) {
        out.error = UlogError{s.series[0].message_offset[k],
                              "topic '" + s.topic + "' has no message from " + std::to_string(t[k - 1]) + " s to " +
                                  std::to_string(t[k]) + " s (max_gap_s = " + std::to_string(map.max_gap_s) + ")"};
        return out;
      }
  }
  const std::size_t n = std::size_t(std::floor((t1 - t0) * map.rate_hz + 1e-9)) + 1;
  if (n > 10'000'000) {  // 28 h at 100 Hz; beyond, the record's vectors would not fit in memory
    out.error = UlogError{log.file_size, "the grid would have " + std::to_string(n) + " samples"};
    return out;
  }
  auto& rec = out.record;
  rec.time_s.resize(n);
  for (std::size_t k = 0; k < n; ++k) rec.time_s[k] = t0 + double(k) / map.rate_hz;

  std::array<std::vector<double>, 3> euler;
  std::vector<std::array<double, 4>> q;
  if (need_attitude) {
    const auto& a = sources.back().series;
    q.resize(n);
    for (auto& e : euler) e.resize(n);
    for (std::size_t k = 0; k < n; ++k) {
      double norm = 0;
      for (int i = 0; i < 4; ++i) {
        q[k][std::size_t(i)] = sample(a[std::size_t(i)], rec.time_s[k], false);
        norm += q[k][std::size_t(i)] * q[k][std::size_t(i)];
      }
      norm = std::sqrt(norm);
      if (!(norm > 1e-6) || !std::isfinite(norm)) {
        out.error = UlogError{a[0].message_offset[0], "topic '" + map.attitude_topic + "': quaternion of norm " +
                                                          std::to_string(norm) + " at " + std::to_string(rec.time_s[k]) + " s"};
        return out;
      }
      for (auto& c : q[k]) c /= norm;
      const double w = q[k][0], x = q[k][1], y = q[k][2], z = q[k][3];
      euler[0][k] = std::atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y));
      euler[1][k] = std::asin(std::clamp(2 * (w * y - x * z), -1.0, 1.0));
      euler[2][k] = std::atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z));
    }
    unwrap(euler[0]);
    unwrap(euler[2]);
  }

  std::size_t next_source = 0;
  for (const auto& c : map.channels) {
    std::vector<double> v(n);
    if (c.kind == UlogChannelMap::Kind::kEuler) {
      for (std::size_t k = 0; k < n; ++k) v[k] = euler[std::size_t(c.axis)][k];
    } else {
      const auto& s = sources[next_source++].series;
      for (std::size_t k = 0; k < n; ++k) {
        if (c.kind == UlogChannelMap::Kind::kField) {
          v[k] = sample(s[0], rec.time_s[k], c.hold);
          continue;
        }
        const double ned[3] = {sample(s[0], rec.time_s[k], c.hold), sample(s[1], rec.time_s[k], c.hold),
                               sample(s[2], rec.time_s[k], c.hold)};
        const double w = q[k][0], x = q[k][1], y = q[k][2], z = q[k][3];
        // Columns of R(q), body to NED: v_body[i] = sum_j R[j][i] v_ned[j].
        const double r[3][3] = {{1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)},
                                {2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)},
                                {2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)}};
        v[k] = r[0][c.axis] * ned[0] + r[1][c.axis] * ned[1] + r[2][c.axis] * ned[2];
      }
    }
    for (double& e : v) e = c.factor * e + c.offset;
    const int index = channel_index(c.channel);
    if (index < kControlCount) {
      rec.input_rad[std::size_t(index)] = std::move(v);
    } else {
      rec.output[std::size_t(index - kControlCount)] = std::move(v);
      rec.present[std::size_t(index - kControlCount)] = true;
    }
  }
  return out;
}

}  // namespace helisim::flight_log
