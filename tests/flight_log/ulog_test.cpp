// The ULog parser and the mapping onto a flight record, on logs built byte by byte here from the format spec.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "helisim/flight_log/ulog.hpp"
#include "helisim/flight_log/ulog_record.hpp"

namespace fl = helisim::flight_log;
namespace hv = helisim::validation;

namespace {

struct Log {
  std::vector<std::uint8_t> b;
  explicit Log(std::uint64_t start_us = 1'000'000, std::uint8_t version = 1) {
    const std::uint8_t magic[7] = {'U', 'L', 'o', 'g', 0x01, 0x12, 0x35};
    b.assign(magic, magic + 7);
    b.push_back(version);
    put(start_us);
  }
  template <typename T>
  void put(T v) {
    std::uint8_t raw[sizeof v];
    std::memcpy(raw, &v, sizeof v);
    b.insert(b.end(), raw, raw + sizeof v);
  }
  void put(const std::string& s) { b.insert(b.end(), s.begin(), s.end()); }
  /// Starts a message; returns its offset. end() writes msg_size.
  std::size_t begin(char type) {
    open_ = b.size();
    put(std::uint16_t(0));
    b.push_back(std::uint8_t(type));
    return open_;
  }
  void end() {
    const std::uint16_t n = std::uint16_t(b.size() - open_ - 3);
    std::memcpy(&b[open_], &n, 2);
  }
  /// Starts a data message of subscription `msg_id` stamped `timestamp_us`; the caller puts the rest, then end().
  std::size_t data(std::uint16_t msg_id, std::uint64_t timestamp_us) {
    const std::size_t at = begin('D');
    put(msg_id);
    put(timestamp_us);
    return at;
  }
  std::size_t format(const std::string& text) {
    const std::size_t at = begin('F');
    put(text);
    end();
    return at;
  }
  std::size_t subscribe(std::uint16_t id, const std::string& name, std::uint8_t multi = 0) {
    const std::size_t at = begin('A');
    b.push_back(multi);
    put(id);
    put(name);
    end();
    return at;
  }
  std::size_t param(const std::string& key, float v) {
    const std::size_t at = begin('P');
    b.push_back(std::uint8_t(key.size()));
    put(key);
    put(v);
    end();
    return at;
  }
  fl::UlogParse parse() const { return fl::parse_ulog(b.data(), b.size()); }

 private:
  std::size_t open_ = 0;
};

}  // namespace

TEST(Ulog, MessagesNestedFormatsPaddingAndExtras) {
  Log g;
  g.begin('B');
  for (int i = 0; i < 16; ++i) g.b.push_back(0);
  for (int i = 0; i < 3; ++i) g.put(std::uint64_t(0));
  g.end();
  // A type used before it is defined; a trailing padding field the data leaves out.
  g.format("esc_status:uint64_t timestamp;uint8_t count;esc_report[2] esc;uint8_t[3] _padding0;");
  g.format("esc_report:uint32_t errors;int32_t rpm;");
  g.format("rates:uint64_t timestamp;float[3] xyz;double d;");
  g.begin('I');
  g.b.push_back(16);
  g.put(std::string("char[3] sys_name"));
  g.put(std::string("PX4"));
  g.end();
  for (std::uint8_t cont : {0, 1}) {
    g.begin('M');
    g.b.push_back(cont);
    g.b.push_back(14);
    g.put(std::string("char[2] perf_x"));
    g.put(std::string(cont ? "cd" : "ab"));
    g.end();
  }
  g.param("float MC_ROLL_P", 6.5f);
  g.subscribe(0, "esc_status");
  g.subscribe(3, "rates", 1);
  g.begin('L');
  g.b.push_back('6');
  g.put(std::uint64_t(1'500'000));
  g.put(std::string("hello"));
  g.end();
  for (int k = 0; k < 3; ++k) {
    g.data(0, std::uint64_t(2'000'000 + 10'000 * k));
    g.b.push_back(2);
    for (int e = 0; e < 2; ++e) {
      g.put(std::uint32_t(0));
      g.put(std::int32_t(1000 * (e + 1) + k));
    }
    g.end();
    g.data(3, std::uint64_t(2'000'000 + 10'000 * k));
    for (float v : {0.5f * k, -1.0f, 2.0f}) g.put(v);
    g.put(double(k) / 3.0);
    g.end();
  }
  g.param("float MC_ROLL_P", 7.0f);  // a change in flight
  g.begin('S');
  for (std::uint8_t v : {0x2F, 0x73, 0x13, 0x20, 0x25, 0x0C, 0xBB, 0x12}) g.b.push_back(v);
  g.end();
  g.begin('O');
  g.put(std::uint16_t(25));
  g.end();
  g.begin('Z');  // unknown: skipped
  g.put(std::string("future"));
  g.end();

  const auto p = g.parse();
  ASSERT_FALSE(p.error) << p.error->offset << ": " << p.error->reason;
  const auto& log = p.log;
  EXPECT_FALSE(log.truncated);
  EXPECT_EQ(log.start_us, 1'000'000u);
  EXPECT_EQ(log.info.at("char[3] sys_name"), "PX4");
  ASSERT_EQ(log.info_multiple.at("char[2] perf_x").size(), 1u);
  EXPECT_EQ(log.info_multiple.at("char[2] perf_x")[0], "abcd");
  EXPECT_EQ(log.parameters.at("MC_ROLL_P"), 7.0);
  ASSERT_EQ(log.strings.size(), 1u);
  EXPECT_EQ(log.strings[0].text, "hello");
  EXPECT_EQ(log.syncs, 1u);
  EXPECT_EQ(log.dropouts, 1u);
  EXPECT_EQ(log.dropout_ms, 25u);
  EXPECT_EQ(log.unknown_messages, 1u);
  // 8 + 1 + 2 * 8 + 3 bytes; the padding is the last field.
  const auto& esc = log.formats[std::size_t(log.format_index.at("esc_status"))];
  EXPECT_EQ(esc.size, 28u);
  EXPECT_EQ(esc.trailing_padding, 3u);
  // Stored without the trailing padding: a log cannot make the reader hold more than it logged.
  EXPECT_EQ(log.subscriptions.at(0).data.size(), 3u * 25u);

  const auto rpm = fl::field_series(log, "esc_status", 0, "esc[1].rpm");
  ASSERT_FALSE(rpm.error) << rpm.error->reason;
  ASSERT_EQ(rpm.series.value.size(), 3u);
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(rpm.series.value[std::size_t(k)], 2000 + k);
    EXPECT_DOUBLE_EQ(rpm.series.time_s[std::size_t(k)], 1.0 + 0.01 * k);
  }
  const auto x = fl::field_series(log, "rates", 1, "xyz[0]");
  ASSERT_FALSE(x.error);
  EXPECT_EQ(x.series.value[2], 1.0);
  EXPECT_EQ(fl::field_series(log, "rates", 1, "d").series.value[1], 1.0 / 3.0);
  // Not subscribed under multi_id 0; no such field; index out of range; an array without index; text.
  EXPECT_TRUE(fl::field_series(log, "rates", 0, "d").error);
  for (const char* bad : {"y", "xyz[3]", "xyz", "esc.rpm", "esc[0]", "d[0]", "esc[0].rpm.x"}) {
    const auto e = fl::field_series(log, bad[0] == 'e' ? "esc_status" : "rates", bad[0] == 'e' ? 0 : 1, bad);
    ASSERT_TRUE(e.error) << bad;
    const auto& f = log.formats[std::size_t(log.format_index.at(bad[0] == 'e' ? "esc_status" : "rates"))];
    EXPECT_EQ(e.error->offset, f.file_offset) << bad;
  }
  const auto pad = fl::field_series(log, "esc_status", 0, "_padding0");
  ASSERT_TRUE(pad.error);
  EXPECT_NE(pad.error->reason.find("padding, not data"), std::string::npos);
}

TEST(Ulog, TruncatedLogKeepsWhatCameBefore) {
  Log g;
  g.format("t:uint64_t timestamp;float v;");
  g.subscribe(0, "t");
  std::size_t last = 0;
  for (int k = 0; k < 4; ++k) {
    last = g.data(0, std::uint64_t(1'000'000 + 1000 * k));
    g.put(float(k));
    g.end();
  }
  g.b.resize(g.b.size() - 3);
  const auto p = g.parse();
  ASSERT_FALSE(p.error);
  ASSERT_TRUE(p.log.truncated);
  EXPECT_EQ(p.log.truncated->offset, last);
  EXPECT_EQ(fl::field_series(p.log, "t", 0, "v").series.value.size(), 3u);
}

TEST(Ulog, AppendedDataAfterAMessageCutOff) {
  Log g(0, 2);
  const std::size_t flags = g.begin('B');
  for (int i = 0; i < 8; ++i) g.b.push_back(0);
  g.b.push_back(1);  // DATA_APPENDED
  for (int i = 0; i < 7; ++i) g.b.push_back(0);
  for (int i = 0; i < 3; ++i) g.put(std::uint64_t(0));
  g.end();
  g.format("t:uint64_t timestamp;float v;");
  g.subscribe(0, "t");
  auto data = [&](std::uint64_t t, float v) {
    g.data(0, t);
    g.put(v);
    g.end();
  };
  data(10, 1.0f);
  data(20, 2.0f);
  g.b.resize(g.b.size() - 5);  // the log stopped inside this message; the crash dump follows
  const std::uint64_t appended = g.b.size();
  std::memcpy(&g.b[flags + 3 + 16], &appended, 8);
  data(30, 3.0f);
  const auto p = g.parse();
  ASSERT_FALSE(p.error) << p.error->reason;
  EXPECT_FALSE(p.log.truncated);
  const auto v = fl::field_series(p.log, "t", 0, "v").series.value;
  EXPECT_EQ(v, (std::vector<double>{1.0, 3.0}));
}

TEST(Ulog, ErrorsNameTheOffsetOfTheMessageAtFault) {
  struct Case {
    const char* name;
    Log log;
    std::size_t offset;
    const char* reason;
  };
  std::vector<Case> cases;
  auto add = [&](const char* name, auto build, const char* reason) {
    Case c{name, Log(), 0, reason};
    c.offset = build(c.log);
    cases.push_back(std::move(c));
  };
  add("circular", [](Log& g) {
    const std::size_t a = g.format("a:uint64_t timestamp;b x;");
    g.format("b:a y;");
    (void)a;
    g.subscribe(0, "a");
    return std::size_t(16);
  }, "circular");
  add("undefined", [](Log& g) {
    const std::size_t a = g.format("a:uint64_t timestamp;nothing x;");
    g.subscribe(0, "a");
    return a;
  }, "type 'nothing' is not defined");
  add("too_large", [](Log& g) {
    g.format("big:uint64_t[5000] x;");
    const std::size_t a = g.format("a:uint64_t timestamp;big[2] x;");
    g.subscribe(0, "a");
    return a;
  }, "larger than any message");
  add("no_timestamp", [](Log& g) {
    g.format("a:float x;");
    return g.subscribe(0, "a");
  }, "no uint64_t timestamp");
  add("no_format", [](Log& g) { return g.subscribe(0, "a"); }, "has no format");
  add("wrong_size", [](Log& g) {
    g.format("a:uint64_t timestamp;float x;");
    g.subscribe(0, "a");
    const std::size_t at = g.data(0, std::uint64_t(1));
    g.end();
    return at;
  }, "data message of 8 bytes");
  add("time_back", [](Log& g) {
    g.format("a:uint64_t timestamp;");
    g.subscribe(0, "a");
    std::size_t at = 0;
    for (std::uint64_t t : {5, 4}) {
      at = g.data(0, t);
      g.end();
    }
    return at;
  }, "goes back");
  add("unknown_id", [](Log& g) {
    g.format("a:uint64_t timestamp;");
    g.subscribe(0, "a");
    const std::size_t at = g.data(7, std::uint64_t(1));
    g.end();
    return at;
  }, "unknown msg_id 7");
  add("removed", [](Log& g) {
    g.format("a:uint64_t timestamp;");
    g.subscribe(0, "a");
    g.begin('R');
    g.put(std::uint16_t(0));
    g.end();
    const std::size_t at = g.data(0, std::uint64_t(1));
    g.end();
    return at;
  }, "unknown msg_id 0");
  add("incompat", [](Log& g) {
    const std::size_t at = g.begin('B');
    for (int i = 0; i < 16; ++i) g.b.push_back(i == 9 ? 1 : 0);
    for (int i = 0; i < 3; ++i) g.put(std::uint64_t(0));
    g.end();
    return at;
  }, "unknown incompatible flag bits");
  add("flags_late", [](Log& g) {
    g.format("a:uint64_t timestamp;");
    const std::size_t at = g.begin('B');
    for (int i = 0; i < 40; ++i) g.b.push_back(0);
    g.end();
    return at;
  }, "not the first message");
  add("bad_field", [](Log& g) { return g.format("a:uint64_t timestamp;float[x] y;"); }, "bad array length");
  add("twice", [](Log& g) {
    g.format("a:uint64_t timestamp;");
    return g.format("a:uint64_t timestamp;");
  }, "defined twice");
  add("bad_param", [](Log& g) {
    const std::size_t at = g.begin('P');
    g.b.push_back(9);
    g.put(std::string("double XY"));
    g.put(1.0);
    g.end();
    return at;
  }, "float or int32_t");
  add("sync", [](Log& g) {
    const std::size_t at = g.begin('S');
    for (int i = 0; i < 8; ++i) g.b.push_back(0);
    g.end();
    return at;
  }, "sync magic");
  for (const auto& c : cases) {
    const auto p = c.log.parse();
    ASSERT_TRUE(p.error) << c.name;
    EXPECT_EQ(p.error->offset, c.offset) << c.name << ": " << p.error->reason;
    EXPECT_NE(p.error->reason.find(c.reason), std::string::npos) << c.name << ": " << p.error->reason;
  }
  const std::uint8_t not_ulog[16] = {'U', 'L', 'o', 'g', 0x01, 0x12, 0x34};
  EXPECT_NE(fl::parse_ulog(not_ulog, 16).error->reason.find("wrong magic"), std::string::npos);
  EXPECT_TRUE(fl::parse_ulog(not_ulog, 15).error);
}

namespace {

constexpr const char* kInputs = R"(
[channels.coll_mr]
topic = "c"
field = "u[0]"
[channels.b1]
topic = "c"
field = "u[1]"
[channels.a1]
topic = "c"
field = "u[2]"
[channels.coll_tr]
topic = "c"
field = "u[3]"
)";

/// Controls at 50 Hz, u[i] = (i + 1) t; attitude at 50 Hz; rates as doubles at irregular times; velocity NED at 25 Hz.
Log mapping_log(double psi_rate) {
  Log g(2'000'000);
  g.format("c:uint64_t timestamp;float[4] u;");
  g.format("att:uint64_t timestamp;float[4] q;");
  g.format("rate:uint64_t timestamp;double p;");
  g.format("pos:uint64_t timestamp;float vx;float vy;float vz;");
  g.subscribe(0, "c");
  g.subscribe(1, "att");
  g.subscribe(2, "rate");
  g.subscribe(3, "pos");
  for (int k = 0; k <= 100; ++k) {
    const double t = 0.02 * k;
    const std::uint64_t us = 2'000'000 + std::uint64_t(std::llround(t * 1e6));
    g.data(0, us);
    for (int i = 0; i < 4; ++i) g.put(float((i + 1) * t));
    g.end();
    // Yaw psi_rate t about z, then roll 0.3 about x: q = q_z(psi) q_x(0.3).
    const double psi = psi_rate * t, c = std::cos(psi / 2), s = std::sin(psi / 2), cr = std::cos(0.15),
                 sr = std::sin(0.15);
    g.data(1, us);
    for (double v : {c * cr, c * sr, s * sr, s * cr}) g.put(float(v));
    g.end();
    g.data(2, us + std::uint64_t(3000 * (k % 3)));
    g.put(10.0 - 4.0 * (t + 0.003 * (k % 3)));
    g.end();
    if (k % 2 == 0) {
      g.data(3, us);
      for (float v : {1.0f, 0.0f, 0.0f}) g.put(v);
      g.end();
    }
  }
  return g;
}

fl::UlogMap map_of(const std::string& text) {
  const auto m = fl::parse_ulog_map(text, "map.toml");
  EXPECT_FALSE(m.error) << m.error->line << ": " << m.error->key << ": " << m.error->reason;
  return m.map;
}

}  // namespace

TEST(UlogRecord, ResamplesUnitsSignsAndEuler) {
  const Log g = mapping_log(4.0);  // yaw through +-pi at t = 0.785 s
  const auto p = g.parse();
  ASSERT_FALSE(p.error);
  const std::string text = std::string("[grid]\nrate_hz = 100\n[attitude]\ntopic = \"att\"\nfield = \"q\"\n") + kInputs +
                           "interpolation = \"previous\"\n"
                           "[channels.p]\ntopic = \"rate\"\nfield = \"p\"\nunit = \"deg/s\"\nsign = -1\nscale = 2\n"
                           "offset = 0.5\n"
                           "[channels.phi]\neuler = \"roll\"\n[channels.psi]\neuler = \"yaw\"\n"
                           "[channels.u]\ntopic = \"pos\"\nned = [\"vx\", \"vy\", \"vz\"]\nbody_axis = \"x\"\n"
                           "[channels.v]\ntopic = \"pos\"\nned = [\"vx\", \"vy\", \"vz\"]\nbody_axis = \"y\"\n";
  const auto r = fl::ulog_to_record(p.log, map_of(text));
  ASSERT_FALSE(r.error) << r.error->offset << ": " << r.error->reason;
  const auto& rec = r.record;
  // The common span: 0 ... 2 s of log time (the rates' last sample is at 2.0 s, k = 100 has k % 3 = 1: 2.003 s).
  ASSERT_EQ(rec.size(), 201u);
  EXPECT_DOUBLE_EQ(rec.time_s.front(), 0.0);
  EXPECT_DOUBLE_EQ(rec.time_s.back(), 2.0);
  for (std::size_t k = 0; k < rec.size(); ++k) {
    const double t = rec.time_s[k];
    // Linear interpolation of a linear function is exact; float32 storage of u (2e-7 of 8) sets the tolerance.
    EXPECT_NEAR(rec.input_rad[0][k], 1.0 * t, 1e-6) << t;
    // coll_tr holds the previous 50 Hz sample.
    EXPECT_NEAR(rec.input_rad[3][k], 4.0 * 0.02 * std::floor(t / 0.02 + 1e-9), 1e-6) << t;
    // -2 deg/s * (10 - 4 t) + 0.5, from doubles at irregular times: exact to rounding.
    EXPECT_NEAR(rec.output[hv::ch::p][k], -2.0 * (10.0 - 4.0 * t) * M_PI / 180.0 + 0.5, 1e-12) << t;
    // Roll 0.3 (float32 quaternion: 1e-7); yaw 4 t unwrapped past pi, from a quaternion interpolated between samples
    // 0.08 rad apart (chord vs arc: 0.04^2 / 8 rad = 2e-4 rad at most).
    EXPECT_NEAR(rec.output[hv::ch::phi][k], 0.3, 1e-6) << t;
    EXPECT_NEAR(rec.output[hv::ch::psi][k], 4.0 * t, 2.5e-4) << t;
    // North 1 m/s in body axes of a vehicle yawed psi, rolled 0.3: u = cos psi, v = -sin psi cos 0.3.
    EXPECT_NEAR(rec.output[hv::ch::u][k], std::cos(4.0 * t), 3e-4) << t;
    EXPECT_NEAR(rec.output[hv::ch::v][k], -std::sin(4.0 * t) * std::cos(0.3), 3e-4) << t;
  }
  EXPECT_TRUE(rec.present[hv::ch::p] && rec.present[hv::ch::psi] && !rec.present[hv::ch::q]);
}

TEST(UlogRecord, GridLimitsGapsAndTruncation) {
  Log g = mapping_log(0.0);
  const std::string base = std::string("[attitude]\ntopic = \"att\"\nfield = \"q\"\n") + kInputs;
  auto p = g.parse();
  auto r = fl::ulog_to_record(p.log, map_of("[grid]\nrate_hz = 10\nstart_s = 0.55\nend_s = 1.5\n" + base));
  ASSERT_FALSE(r.error);
  EXPECT_EQ(r.record.size(), 10u);  // 0.55, 0.65, ... 1.45
  EXPECT_DOUBLE_EQ(r.record.time_s.front(), 0.55);
  // A gap in the controls longer than max_gap_s: at the offset of the message after it.
  r = fl::ulog_to_record(p.log, map_of("[grid]\nrate_hz = 10\nmax_gap_s = 0.015\n" + base));
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->offset, p.log.subscriptions.at(0).message_offset[1]);
  EXPECT_NE(r.error->reason.find("no message from 0.000000 s to 0.020000 s"), std::string::npos) << r.error->reason;
  // A field the topic lacks, at its format's offset.
  r = fl::ulog_to_record(p.log, map_of("[grid]\nrate_hz = 10\n" + base + "[channels.q]\ntopic = \"rate\"\nfield = \"q\"\n"));
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->offset, p.log.formats[std::size_t(p.log.format_index.at("rate"))].file_offset);
  // Truncated: refused unless accepted.
  g.b.resize(g.b.size() - 2);
  p = g.parse();
  ASSERT_TRUE(p.log.truncated);
  r = fl::ulog_to_record(p.log, map_of("[grid]\nrate_hz = 10\n" + base));
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->offset, p.log.truncated->offset);
  r = fl::ulog_to_record(p.log, map_of("[grid]\nrate_hz = 10\n[log]\naccept_truncated = true\n" + base));
  EXPECT_FALSE(r.error);
}

TEST(UlogRecord, MappingErrorsNameLineAndKey) {
  struct Case {
    std::string text;
    int line;
    const char* key;
  };
  const std::string grid = "[grid]\nrate_hz = 100\n";
  const std::vector<Case> cases = {
      {grid + kInputs + "[channels.p]\ntopic = \"r\"\nfield = \"p\"\nunit = \"deg\"\n", 19, "channels.p.unit"},
      {grid + kInputs + "[channels.p]\ntopic = \"r\"\n", 16, "channels.p"},
      {grid + kInputs + "[channels.phi]\neuler = \"roll\"\n", 1, "channels.phi"},  // no [attitude]
      {grid + kInputs + "[channels.zz]\nfield = \"x\"\n", 16, "channels.zz"},
      {grid + "rate = 3\n" + kInputs, 3, "grid.rate"},
      {"[grid]\nrate_hz = -1\n" + std::string(kInputs), 2, "grid.rate_hz"},
      {std::string(kInputs), 1, "grid.rate_hz"},
      {grid + "[channels.b1]\ntopic = \"c\"\nfield = \"u[1]\"\n", 1, "channels.coll_mr"},
      {grid + kInputs + "[channels.u]\ntopic = \"c\"\nfield = \"x\"\nbody_axis = \"x\"\n", 16, "channels.u"},
      {grid + kInputs + "[channels.p]\ntopic = \"r\"\nfield = \"p\"\ninterpolation = \"cubic\"\n", 19,
       "channels.p.interpolation"},
      {grid + "[bogus]\n" + kInputs, 3, "bogus"},
  };
  for (const auto& c : cases) {
    const auto m = fl::parse_ulog_map(c.text, "map.toml");
    ASSERT_TRUE(m.error) << c.text;
    EXPECT_EQ(m.error->line, c.line) << c.text << m.error->reason;
    EXPECT_EQ(m.error->key, c.key) << c.text << m.error->reason;
  }
}
