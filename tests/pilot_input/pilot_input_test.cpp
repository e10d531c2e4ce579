// libs/pilot_input against values worked by hand: the kernel's struct input_event layout, the stick mapping
// (normalization, deadband, expo, sign, trim), the hand-over blend, freeze and lost-device detection, and the
// mapping file's refusals (file, line, key, reason).
#include <gtest/gtest.h>
#include <linux/input-event-codes.h>

#include <cstdint>
#include <cstring>
#include <vector>

#include "helisim/pilot_input/pilot_input.hpp"

namespace hp = helisim::pilot;

namespace {

// x86-64's struct input_event written field by field at its documented offsets: tv_sec (int64) at 0, tv_usec
// (int64) at 8, type (u16) at 16, code (u16) at 18, value (s32) at 20; 24 bytes.
void put(std::vector<unsigned char>& b, std::int64_t sec, std::int64_t usec, std::uint16_t type, std::uint16_t code,
         std::int32_t value) {
  unsigned char r[24];
  std::memcpy(r + 0, &sec, 8);
  std::memcpy(r + 8, &usec, 8);
  std::memcpy(r + 16, &type, 2);
  std::memcpy(r + 18, &code, 2);
  std::memcpy(r + 20, &value, 4);
  b.insert(b.end(), r, r + 24);
}

hp::AxisMap axis(double expo, double deadband, double sign = 1.0, double trim = 0.0) {
  hp::AxisMap a;
  a.mapped = true, a.code = ABS_X, a.raw_min = 0.0, a.raw_max = 2000.0;
  a.sign = sign, a.expo = expo, a.deadband = deadband, a.range_rad = 0.08, a.trim_rad = trim;
  return a;
}

}  // namespace

TEST(PilotInput, DecodesTheKernelLayoutAndKeepsAPartialRecord) {
  ASSERT_EQ(hp::input_event_size(), 24u) << "this test writes x86-64's layout";
  std::vector<unsigned char> b;
  put(b, 12, 345678, EV_ABS, ABS_Y, -1234);
  put(b, 13, 5, EV_KEY, BTN_TRIGGER, 1);
  b.resize(b.size() + 10);  // a record read in part
  hp::RawEvent e[4];
  ASSERT_EQ(hp::decode_events(b.data(), b.size(), e, 4), 2u);
  EXPECT_DOUBLE_EQ(e[0].time_s, 12.345678);
  EXPECT_EQ(e[0].type, EV_ABS);
  EXPECT_EQ(e[0].code, ABS_Y);
  EXPECT_EQ(e[0].value, -1234);
  EXPECT_DOUBLE_EQ(e[1].time_s, 13.000005);
  EXPECT_EQ(e[1].code, BTN_TRIGGER);
  EXPECT_EQ(hp::decode_events(b.data(), b.size(), e, 1), 1u);  // never more than asked
}

TEST(PilotInput, MappingMatchesTheEquationsWorkedByHand) {
  // raw 1500 of [0, 2000]: x = 2 * 1500 / 2000 - 1 = 0.5.
  EXPECT_DOUBLE_EQ(hp::normalize(axis(0, 0), 1500.0), 0.5);
  EXPECT_DOUBLE_EQ(hp::normalize(axis(0, 0), 1000.0), 0.0);
  EXPECT_DOUBLE_EQ(hp::normalize(axis(0, 0), -50.0), -1.0);  // clamped
  EXPECT_DOUBLE_EQ(hp::normalize(axis(0, 0), 2600.0), 1.0);
  // expo 0.3: y = 0.7 * 0.5 + 0.3 * 0.125 = 0.3875.
  EXPECT_NEAR(hp::shape(axis(0.3, 0), 0.5), 0.3875, 1e-15);
  EXPECT_NEAR(hp::shape(axis(0.3, 0), -0.5), -0.3875, 1e-15);
  EXPECT_NEAR(hp::shape(axis(0.3, 0), 1.0), 1.0, 1e-15);  // full deflection is full range whatever the expo
  // deadband 0.1: x_d = (0.5 - 0.1) / 0.9 = 0.444444...; y = 0.7 x_d + 0.3 x_d^3 = 0.311111 + 0.026337 = 0.337449.
  EXPECT_NEAR(hp::shape(axis(0.3, 0.1), 0.5), 0.7 * (4.0 / 9.0) + 0.3 * (64.0 / 729.0), 1e-15);
  EXPECT_NEAR(hp::shape(axis(0.3, 0.1), 0.5), 0.337449, 1e-6);
  EXPECT_EQ(hp::shape(axis(0.3, 0.1), 0.09), 0.0);  // inside the deadband
  // sign -1, trim 0.01: u = 0.01 - 0.08 * 0.3875 = -0.021 rad.
  EXPECT_NEAR(hp::axis_command_rad(axis(0.3, 0.0, -1.0, 0.01), 1500.0), -0.021, 1e-15);
  EXPECT_NEAR(hp::axis_command_rad(axis(0.3, 0.0, -1.0, 0.01), 1000.0), 0.01, 1e-15);
}

TEST(PilotInput, BlendHasNoStepAndEndsAfterBlendTime) {
  hp::Handover h(0.5);
  const std::array<double, 2> controller{0.0, 0.02}, pilot{0.05, -0.03};
  std::array<double, 2> previous = controller;
  double max_jump = 0.0;
  int frames = 0;
  for (; frames < 200 && h.step(true, 0.01) < 1.0; ++frames) {
    const auto u = hp::Handover::blend(controller, pilot, h.weight());
    for (int i = 0; i < 2; ++i) max_jump = std::max(max_jump, std::abs(u[i] - previous[i]));
    previous = u;
  }
  EXPECT_EQ(frames + 1, 50);  // 0.5 s / 0.01 s
  // |pilot - controller| * dt / blend_s: 0.05 * 0.02 = 0.001 rad per frame at most.
  EXPECT_NEAR(max_jump, 0.05 * 0.01 / 0.5, 1e-12);
  for (int k = 0; k < 49; ++k) h.step(false, 0.01);
  EXPECT_GT(h.weight(), 0.0);
  EXPECT_EQ(h.step(false, 0.01), 0.0);
}

TEST(PilotInput, FrozenAxisIsDetectedAfterItsTimeoutAndClearedBySwitchingToController) {
  hp::PilotMap m;
  m.axes[hp::kA1] = axis(0, 0);
  m.axes[hp::kA1].freeze_timeout_s = 0.5;
  m.sw.type = EV_KEY, m.sw.code = BTN_TRIGGER;
  hp::PilotState s(m);
  EXPECT_FALSE(s.evaluate(0.0).pilot_selected);  // the controller until the switch says otherwise
  s.apply({0, EV_KEY, BTN_TRIGGER, 1}, 1.0);
  for (int k = 0; k <= 100; ++k) s.apply({0, EV_ABS, ABS_X, 1000 + (k % 2)}, 1.0 + 0.01 * k);  // moving until 2.0 s
  EXPECT_TRUE(s.evaluate(2.0).valid);
  EXPECT_TRUE(s.evaluate(2.5).valid);  // 0.5 s unchanged: not yet more than the timeout
  const hp::PilotFrame f = s.evaluate(2.51);
  EXPECT_FALSE(f.valid);
  EXPECT_EQ(f.fault, hp::Fault::axis_frozen);
  EXPECT_EQ(f.frozen_channel, hp::kA1);
  s.apply({0, EV_ABS, ABS_X, 1500}, 2.6);
  EXPECT_FALSE(s.evaluate(2.6).valid);  // latched while the pilot is selected
  s.apply({0, EV_KEY, BTN_TRIGGER, 0}, 2.7);
  EXPECT_EQ(s.evaluate(2.7).fault, hp::Fault::none);
  s.apply({0, EV_KEY, BTN_TRIGGER, 1}, 2.8);  // the freeze clock starts again at the hand-over
  EXPECT_TRUE(s.evaluate(3.29).valid);
  EXPECT_EQ(s.freeze_faults(), 1u);
  s.device_lost(3.3);
  s.device_lost(3.4);
  EXPECT_EQ(s.evaluate(3.4).fault, hp::Fault::device_lost);
  EXPECT_EQ(s.device_faults(), 1u);
  s.apply({0, EV_KEY, BTN_TRIGGER, 0}, 3.5);
  EXPECT_EQ(s.evaluate(3.5).fault, hp::Fault::device_lost);  // a lost device stays lost
}

TEST(PilotInput, ALostDeviceThatComesBackClearsTheFaultAndWaitsForTheSwitch) {
  hp::PilotMap m;
  m.axes[hp::kA1] = axis(0, 0);
  m.axes[hp::kA1].freeze_timeout_s = 0.5;
  m.sw.type = EV_KEY, m.sw.code = BTN_TRIGGER;
  hp::PilotState s(m);
  s.apply({0, EV_KEY, BTN_TRIGGER, 1}, 0.0);
  s.apply({0, EV_ABS, ABS_X, 1500}, 0.0);
  EXPECT_TRUE(s.evaluate(0.1).valid);
  s.device_back(0.2);  // not lost: nothing to do
  EXPECT_EQ(s.reconnects(), 0u);
  s.device_lost(0.3);
  EXPECT_EQ(s.evaluate(0.4).fault, hp::Fault::device_lost);
  s.device_back(1.0);
  EXPECT_EQ(s.reconnects(), 1u);
  EXPECT_EQ(s.device_faults(), 1u);
  hp::PilotFrame f = s.evaluate(1.0);
  EXPECT_EQ(f.fault, hp::Fault::none);
  EXPECT_FALSE(f.pilot_selected);  // the switch is unknown again: the controller flies until it reports
  EXPECT_FALSE(f.valid);
  EXPECT_EQ(f.raw[hp::kA1], 1000.0);  // the axis is centred until it reports: (0 + 2000) / 2
  s.apply({0, EV_KEY, BTN_TRIGGER, 1}, 1.1);
  EXPECT_FALSE(s.evaluate(1.1).valid);  // the switch says pilot, but the stick has not reported since it came back
  s.apply({0, EV_ABS, ABS_X, 1200}, 1.1);
  f = s.evaluate(1.1);
  EXPECT_TRUE(f.valid);
  EXPECT_EQ(f.raw[hp::kA1], 1200.0);
  EXPECT_TRUE(s.evaluate(1.6).valid);   // the freeze clock restarted at the hand-back (1.1 s): 0.5 s, not more
  EXPECT_FALSE(s.evaluate(1.61).valid);
  s.device_lost(2.0);  // lost again: counted again
  EXPECT_EQ(s.device_faults(), 2u);
}

TEST(PilotInput, ReconnectBackoffDoublesUpToItsBound) {
  hp::ReconnectBackoff b(0.05, 1.0);
  EXPECT_FALSE(b.due(0.0));
  b.lost(10.0);
  EXPECT_FALSE(b.due(10.049));
  EXPECT_TRUE(b.due(10.05));
  // Attempts that fail at the moment they are due: delays 0.1, 0.2, 0.4, 0.8, then 1.0 (the bound) for ever.
  const double want[] = {0.1, 0.2, 0.4, 0.8, 1.0, 1.0, 1.0};
  double t = 10.05;
  for (double d : want) {
    b.failed(t);
    EXPECT_DOUBLE_EQ(b.delay_s(), d);
    EXPECT_FALSE(b.due(t + d - 1e-6));
    t += d;
    EXPECT_TRUE(b.due(t));
  }
  EXPECT_EQ(b.attempts(), 7u);
  b.succeeded();
  EXPECT_FALSE(b.due(1e9));
  b.lost(20.0);  // a new loss starts again at the first delay
  EXPECT_TRUE(b.due(20.05));
}

TEST(PilotInput, SasDampsWithTheSignsOfTheHoverControlMatrix) {
  hp::PilotMap m;
  m.sas = true, m.sas_k_p = 0.01, m.sas_k_q = 0.03, m.sas_k_r = 0.02;
  const auto d = hp::sas_offsets(m, 1.0, 1.0, 1.0);
  EXPECT_EQ(d[hp::kA1], -0.01);     // dp/dA1 > 0 (Table 5.6: 171.9)
  EXPECT_EQ(d[hp::kB1], 0.03);      // dq/dB1 < 0 (-29.7)
  EXPECT_EQ(d[hp::kCollTr], -0.02); // dr/dcoll_TR > 0 (180.7)
  EXPECT_EQ(d[hp::kCollMr], 0.0);
  m.sas = false;
  EXPECT_EQ(hp::sas_offsets(m, 1.0, 1.0, 1.0)[hp::kA1], 0.0);
}

namespace {
std::string parse_error(const std::string& text) {
  hp::PilotMap m;
  hp::MapError e;
  if (hp::parse_pilot_map(text, "map.toml", m, e)) return "";
  return e.message();
}
const char* kGood = R"([channel.a1]
axis = "ABS_X"
raw_min = 0
raw_max = 2047
range_rad = 0.08
[switch]
event = "BTN_TRIGGER"
)";
}  // namespace

TEST(PilotInput, MappingFileParsesAndRefusesWithFileLineKeyReason) {
  hp::PilotMap m;
  hp::MapError e;
  ASSERT_TRUE(hp::parse_pilot_map(std::string(kGood) + "[handover]\nblend_s = 0.25\n", "map.toml", m, e)) << e.message();
  EXPECT_TRUE(m.axes[hp::kA1].mapped);
  EXPECT_EQ(m.axes[hp::kA1].code, ABS_X);
  EXPECT_EQ(m.sw.type, EV_KEY);
  EXPECT_EQ(m.sw.code, BTN_TRIGGER);
  EXPECT_EQ(m.blend_s, 0.25);
  EXPECT_FALSE(m.axes[hp::kB1].mapped);
  EXPECT_EQ(parse_error(std::string(kGood) + "colour = 1\n"), "map.toml:8: switch.colour: unknown key (event, pilot_when, threshold)");
  EXPECT_EQ(parse_error("[channel.a1]\naxis = \"ABS_X\"\nraw_min = 0\nraw_max = 9\nrange_rad = 0.1\nexpo = 2\n[switch]\nevent = \"BTN_0\"\n"),
            "map.toml:6: channel.a1.expo: out of range [0.000000, 1.000000]: 2.000000");
  EXPECT_EQ(parse_error("[channel.a1]\naxis = \"ABS_NOPE\"\n"),
            "map.toml:2: channel.a1.axis: 'ABS_NOPE' is not an evdev absolute axis (ABS_X, ABS_RY, ...)");
  EXPECT_NE(parse_error("[channel.yaw]\naxis = \"ABS_X\"\n").find("map.toml:1: channel.yaw: unknown channel"), std::string::npos);
  EXPECT_NE(parse_error(std::string(kGood) + "[sas]\nenabled = false\nk_p = 0.01\n").find("map.toml:10: sas: gains given with enabled = false"),
            std::string::npos);
  EXPECT_NE(parse_error(std::string(kGood) + "threshold = 3\n").find("switch.threshold: a key switch has no threshold"),
            std::string::npos);
  EXPECT_NE(parse_error(std::string(kGood) + "[channel.b1]\naxis = \"ABS_X\"\nraw_min = 0\nraw_max = 1\nrange_rad = 0.1\n")
                .find("map.toml:2: channel.a1.axis: this axis (ABS_X) is another channel's too"),
            std::string::npos);
  EXPECT_NE(parse_error("[channel.a1]\naxis = \"ABS_X\"\nraw_min = 5\nraw_max = 5\nrange_rad = 0.1\n[switch]\nevent=\"BTN_0\"\n")
                .find("raw_max: must be greater than raw_min"),
            std::string::npos);
  EXPECT_NE(parse_error("[channel.a1]\naxis = \"ABS_X\"\nraw_min = 0\nraw_max = 5\nrange_rad = \"big\"\n").find("map.toml:5: channel.a1.range_rad: expected a number"),
            std::string::npos);
  EXPECT_NE(parse_error("[channel.a1\n").find("map.toml:1:"), std::string::npos);
  EXPECT_NE(parse_error(kGood + std::string("[switch2]\n")).find("switch2: unknown table"), std::string::npos);
}

TEST(PilotInput, RateModeMapsTheSticksToTheNnRatesWithTheHoverControlSigns) {
  const std::string text = R"([channel.a1]
axis = "ABS_X"
raw_min = 0
raw_max = 2000
expo = 0.5
[channel.b1]
axis = "ABS_Y"
raw_min = 0
raw_max = 2000
[channel.coll_tr]
axis = "ABS_RX"
raw_min = 0
raw_max = 2000
sign = -1
[channel.coll_mr]
axis = "ABS_Z"
raw_min = 0
raw_max = 2000
[switch]
event = "BTN_TRIGGER"
[rate]
enabled = true
p_rad_s = 0.4
q_rad_s = 0.3
r_rad_s = 0.5
climb_m_s = 1.0
)";
  hp::PilotMap m;
  hp::MapError e;
  ASSERT_TRUE(hp::parse_pilot_map(text, "map.toml", m, e)) << e.message();
  EXPECT_TRUE(m.rate);
  // Three quarters of full deflection on every stick: x = 0.5; a1 with expo 0.5: y = 0.5 (0.5) + 0.5 (0.125) = 0.3125.
  const std::array<double, hp::kChannels> raw = {1500.0, 1500.0, 1500.0, 1500.0};
  const hp::RateCommand c = hp::rate_command(m, raw);
  EXPECT_DOUBLE_EQ(c.p_rad_s, 0.4 * 0.3125);   // a1 right rolls right (dp/dA1 = +171.9, Table 5.6)
  EXPECT_DOUBLE_EQ(c.q_rad_s, -0.3 * 0.5);     // b1 forward pitches nose down (dq/dB1 = -29.7)
  EXPECT_DOUBLE_EQ(c.r_rad_s, -0.5 * 0.5);     // coll_tr with sign -1: the stick right yaws left
  EXPECT_DOUBLE_EQ(c.climb_m_s, 1.0 * 0.5);    // collective up climbs
  const std::array<double, hp::kChannels> centre = {1000.0, 1000.0, 1000.0, 1000.0};
  const hp::RateCommand z = hp::rate_command(m, centre);
  EXPECT_EQ(z.p_rad_s, 0.0);
  EXPECT_EQ(z.climb_m_s, 0.0);
  // The state publishes it once a frame.
  hp::PilotState s(m);
  s.apply({0, EV_ABS, ABS_X, 2000}, 0.0);
  EXPECT_DOUBLE_EQ(s.evaluate(0.0).rate.p_rad_s, 0.4);
  // Refusals: range or trim on a rate channel, a mapped channel without its rate, a rate without its channel,
  // [sas] beside [rate], rates with enabled = false, an out-of-range rate.
  const auto err = [](const std::string& t) {
    hp::PilotMap mm;
    hp::MapError ee;
    return hp::parse_pilot_map(t, "map.toml", mm, ee) ? std::string() : ee.message();
  };
  const std::string one = "[channel.a1]\naxis = \"ABS_X\"\nraw_min = 0\nraw_max = 9\n[switch]\nevent = \"BTN_0\"\n";
  EXPECT_EQ(err(one + "[rate]\nenabled = true\np_rad_s = 0.5\n"), "");
  EXPECT_NE(err("[channel.a1]\naxis = \"ABS_X\"\nraw_min = 0\nraw_max = 9\nrange_rad = 0.1\n[switch]\nevent = \"BTN_0\"\n"
                "[rate]\nenabled = true\np_rad_s = 0.5\n")
                .find("map.toml:5: channel.a1.range_rad: with [rate] enabled the stick commands a rate"),
            std::string::npos);
  EXPECT_EQ(err(one + "[rate]\nenabled = true\n"),
            "map.toml:7: rate.p_rad_s: missing: the command at full deflection of channel a1");
  EXPECT_EQ(err(one + "[rate]\nenabled = true\np_rad_s = 0.5\nr_rad_s = 0.5\n"),
            "map.toml:10: rate.r_rad_s: channel coll_tr is not mapped: nothing commands it");
  EXPECT_NE(err(one + "[rate]\nenabled = true\np_rad_s = 0.5\n[sas]\nenabled = true\nk_p = 0.01\n").find("sas: rate damping"),
            std::string::npos);
  const std::string raw_one = "[channel.a1]\naxis = \"ABS_X\"\nraw_min = 0\nraw_max = 9\nrange_rad = 0.1\n[switch]\nevent = \"BTN_0\"\n";
  EXPECT_NE(err(raw_one + "[rate]\nenabled = false\np_rad_s = 0.5\n").find("rates given with enabled = false"),
            std::string::npos);
  EXPECT_NE(err(one + "[rate]\nenabled = true\np_rad_s = 3\n").find("rate.p_rad_s: out of range"), std::string::npos);
  EXPECT_NE(err(raw_one + "[rate]\np_rad_s = 0.5\n").find("rate.enabled: missing"), std::string::npos);
  // Without [rate] the range is still required.
  EXPECT_NE(err(one).find("channel.a1.range_rad: missing"), std::string::npos);
}
