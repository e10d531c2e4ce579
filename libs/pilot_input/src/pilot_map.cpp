// The mapping file (TOML): every key is used or refused; errors name file, line, key and reason.
#include <libevdev/libevdev.h>

#include <cmath>
#include <optional>
#include <set>
#include <toml++/toml.h>

#include "helisim/pilot_input/pilot_input.hpp"

namespace helisim::pilot {

std::string MapError::message() const {
  return file + ":" + std::to_string(line) + ": " + (key.empty() ? "" : key + ": ") + reason;
}

namespace {

struct Fail {
  MapError e;
};

int line_of(const toml::node& n) { return static_cast<int>(n.source().begin.line); }

[[noreturn]] void fail(const std::string& file, const toml::node& n, const std::string& key, const std::string& why) {
  throw Fail{{file, line_of(n), key, why}};
}

double number(const std::string& file, const toml::node& n, const std::string& key, double lo, double hi) {
  std::optional<double> v;
  if (n.is_floating_point()) v = n.as_floating_point()->get();
  if (n.is_integer()) v = static_cast<double>(n.as_integer()->get());
  if (!v) fail(file, n, key, "expected a number");
  if (!std::isfinite(*v)) fail(file, n, key, "not finite");
  if (*v < lo || *v > hi)
    fail(file, n, key, "out of range [" + std::to_string(lo) + ", " + std::to_string(hi) + "]: " + std::to_string(*v));
  return *v;
}

bool boolean(const std::string& file, const toml::node& n, const std::string& key) {
  if (!n.is_boolean()) fail(file, n, key, "expected true or false");
  return n.as_boolean()->get();
}

std::string text(const std::string& file, const toml::node& n, const std::string& key) {
  if (!n.is_string()) fail(file, n, key, "expected a string");
  return n.as_string()->get();
}

const toml::table& table(const std::string& file, const toml::node& n, const std::string& key) {
  if (!n.is_table()) fail(file, n, key, "expected a table");
  return *n.as_table();
}

void parse_axis(const std::string& file, const toml::table& t, const std::string& name, AxisMap& a, bool rate) {
  a.mapped = true;
  bool has_axis = false, has_range = false, has_min = false, has_max = false;
  for (const auto& [k, v] : t) {
    const std::string key = "channel." + name + "." + std::string(k.str());
    const std::string kk(k.str());
    if (kk == "axis") {
      const std::string axis = text(file, v, key);
      a.code = libevdev_event_code_from_name(EV_ABS, axis.c_str());
      if (a.code < 0) fail(file, v, key, "'" + axis + "' is not an evdev absolute axis (ABS_X, ABS_RY, ...)");
      has_axis = true;
    } else if (kk == "raw_min") {
      a.raw_min = number(file, v, key, -2147483648.0, 2147483647.0), has_min = true;
    } else if (kk == "raw_max") {
      a.raw_max = number(file, v, key, -2147483648.0, 2147483647.0), has_max = true;
    } else if (kk == "sign") {
      a.sign = number(file, v, key, -1.0, 1.0);
      if (a.sign != 1.0 && a.sign != -1.0) fail(file, v, key, "expected 1 or -1");
    } else if (kk == "expo") {
      a.expo = number(file, v, key, 0.0, 1.0);
    } else if (kk == "deadband") {
      a.deadband = number(file, v, key, 0.0, 0.5);
    } else if (rate && (kk == "range_rad" || kk == "trim_rad")) {
      fail(file, v, key, "with [rate] enabled the stick commands a rate: its full deflection is [rate]'s, and a "
                         "centred stick commands 0");
    } else if (kk == "range_rad") {
      a.range_rad = number(file, v, key, 1e-6, 1.0), has_range = true;
    } else if (kk == "trim_rad") {
      a.trim_rad = number(file, v, key, -0.5, 0.5);
    } else if (kk == "freeze_timeout_s") {
      a.freeze_timeout_s = number(file, v, key, 0.0, 600.0);
    } else {
      fail(file, v, key, "unknown key (axis, raw_min, raw_max, sign, expo, deadband, range_rad, trim_rad, freeze_timeout_s)");
    }
  }
  if (!has_axis) fail(file, t, "channel." + name + ".axis", "missing: the evdev axis of this channel");
  if (!has_range && !rate) fail(file, t, "channel." + name + ".range_rad", "missing: the command at full deflection [rad]");
  if (!has_min || !has_max) fail(file, t, "channel." + name + ".raw_min", "raw_min and raw_max are both required");
  if (!(a.raw_max > a.raw_min)) fail(file, t, "channel." + name + ".raw_max", "must be greater than raw_min");
}

void parse_switch(const std::string& file, const toml::table& t, SwitchMap& s) {
  const toml::node* threshold = nullptr;
  for (const auto& [k, v] : t) {
    const std::string kk(k.str()), key = "switch." + kk;
    if (kk == "event") {
      const std::string name = text(file, v, key);
      if ((s.code = libevdev_event_code_from_name(EV_KEY, name.c_str())) >= 0)
        s.type = EV_KEY;
      else if ((s.code = libevdev_event_code_from_name(EV_ABS, name.c_str())) >= 0)
        s.type = EV_ABS;
      else
        fail(file, v, key, "'" + name + "' is not an evdev key or absolute axis (BTN_TRIGGER, ABS_RUDDER, ...)");
    } else if (kk == "pilot_when") {
      const std::string w = text(file, v, key);
      if (w != "high" && w != "low") fail(file, v, key, "expected \"high\" or \"low\"");
      s.pilot_when_high = w == "high";
    } else if (kk == "threshold") {
      s.threshold = number(file, v, key, -2147483648.0, 2147483647.0);
      threshold = &v;
    } else {
      fail(file, v, key, "unknown key (event, pilot_when, threshold)");
    }
  }
  if (s.type < 0) fail(file, t, "switch.event", "missing: the key or axis that hands over between pilot and controller");
  if (s.type == EV_KEY && threshold) fail(file, *threshold, "switch.threshold", "a key switch has no threshold (0 or 1)");
  if (s.type == EV_ABS && !threshold) fail(file, t, "switch.threshold", "missing: an axis switch needs its threshold");
  if (s.type == EV_KEY) s.threshold = 0.5;
}

}  // namespace

bool parse_pilot_map(const std::string& source, const std::string& file, PilotMap& map, MapError& error) {
  map = PilotMap{};
  try {
    toml::table root;
    try {
      root = toml::parse(source, file);
    } catch (const toml::parse_error& e) {
      throw Fail{{file, static_cast<int>(e.source().begin.line), "", std::string(e.description())}};
    }
    bool any_channel = false, has_switch = false;
    // [rate] enabled changes what a channel's keys mean: known before the channels are read.
    const toml::node* rate_enabled = root["rate"]["enabled"].node();
    const bool rate_mode = rate_enabled && rate_enabled->is_boolean() && rate_enabled->as_boolean()->get();
    const toml::node* sas_gain = nullptr;
    bool sas_enabled_given = false;
    for (const auto& [k, v] : root) {
      const std::string kk(k.str());
      if (kk == "channel") {
        for (const auto& [ck, cv] : table(file, v, "channel")) {
          const std::string name(ck.str());
          int ch = -1;
          for (int i = 0; i < kChannels; ++i)
            if (name == kChannelNames[i]) ch = i;
          if (ch < 0) fail(file, cv, "channel." + name, "unknown channel (coll_mr, b1, a1, coll_tr)");
          parse_axis(file, table(file, cv, "channel." + name), name, map.axes[ch], rate_mode);
          any_channel = true;
        }
      } else if (kk == "switch") {
        parse_switch(file, table(file, v, "switch"), map.sw);
        has_switch = true;
      } else if (kk == "handover") {
        for (const auto& [hk, hv] : table(file, v, "handover")) {
          const std::string key = "handover." + std::string(hk.str());
          if (hk.str() != "blend_s") fail(file, hv, key, "unknown key (blend_s)");
          map.blend_s = number(file, hv, key, 0.05, 10.0);
        }
      } else if (kk == "sas") {
        for (const auto& [sk, sv] : table(file, v, "sas")) {
          const std::string skk(sk.str()), key = "sas." + skk;
          if (skk == "enabled") {
            map.sas = boolean(file, sv, key), sas_enabled_given = true;
          } else if (skk == "k_p" || skk == "k_q" || skk == "k_r") {
            const double g = number(file, sv, key, 0.0, 0.2);
            (skk == "k_p" ? map.sas_k_p : skk == "k_q" ? map.sas_k_q : map.sas_k_r) = g;
            sas_gain = &sv;
          } else {
            fail(file, sv, key, "unknown key (enabled, k_p, k_q, k_r)");
          }
        }
        if (!sas_enabled_given) fail(file, v, "sas.enabled", "missing: true or false");
        if (!map.sas && sas_gain) fail(file, *sas_gain, "sas", "gains given with enabled = false have no effect");
        if (map.sas && map.sas_k_p == 0.0 && map.sas_k_q == 0.0 && map.sas_k_r == 0.0)
          fail(file, v, "sas", "enabled with every gain 0 has no effect");
      } else if (kk == "rate") {
        bool enabled_given = false;
        const toml::node* gain = nullptr;
        for (const auto& [rk, rv] : table(file, v, "rate")) {
          const std::string rkk(rk.str()), key = "rate." + rkk;
          if (rkk == "enabled") {
            map.rate = boolean(file, rv, key), enabled_given = true;
          } else if (rkk == "p_rad_s" || rkk == "q_rad_s" || rkk == "r_rad_s") {
            // At most the NN controller's rate-command clamp (NnControllerConfig::max_rate_cmd_rad_s, 1 rad/s).
            const double g = number(file, rv, key, 0.01, 1.0);
            (rkk == "p_rad_s" ? map.rate_p_rad_s : rkk == "q_rad_s" ? map.rate_q_rad_s : map.rate_r_rad_s) = g;
            gain = &rv;
          } else if (rkk == "climb_m_s") {
            map.rate_climb_m_s = number(file, rv, key, 0.01, 5.0), gain = &rv;
          } else {
            fail(file, rv, key, "unknown key (enabled, p_rad_s, q_rad_s, r_rad_s, climb_m_s)");
          }
        }
        if (!enabled_given) fail(file, v, "rate.enabled", "missing: true or false");
        if (!map.rate && gain) fail(file, *gain, "rate", "rates given with enabled = false have no effect");
      } else {
        fail(file, v, kk, "unknown table or key (channel, switch, handover, sas, rate)");
      }
    }
    if (!any_channel) throw Fail{{file, 1, "channel", "no [channel.NAME] table: nothing for the pilot to fly"}};
    if (!has_switch) throw Fail{{file, 1, "switch", "missing: the hand-over switch"}};
    if (map.rate) {
      const toml::node& rt = *root["rate"].node();
      if (map.sas)
        throw Fail{{file, line_of(*root["sas"].node()), "sas",
                    "rate damping added to the actuators cannot go with [rate]: the NN controller flies the rates"}};
      // Each mapped channel needs its full-deflection rate, and a rate needs its channel.
      const char* keys[kChannels] = {"climb_m_s", "q_rad_s", "p_rad_s", "r_rad_s"};
      const double values[kChannels] = {map.rate_climb_m_s, map.rate_q_rad_s, map.rate_p_rad_s, map.rate_r_rad_s};
      for (int i = 0; i < kChannels; ++i) {
        if (map.axes[i].mapped && values[i] == 0.0)
          throw Fail{{file, line_of(rt), std::string("rate.") + keys[i],
                      std::string("missing: the command at full deflection of channel ") + kChannelNames[i]}};
        if (!map.axes[i].mapped && values[i] != 0.0)
          throw Fail{{file, line_of(*root["rate"][keys[i]].node()), std::string("rate.") + keys[i],
                      std::string("channel ") + kChannelNames[i] + " is not mapped: nothing commands it"}};
      }
    }
    std::set<int> codes;
    for (int i = 0; i < kChannels; ++i) {
      if (!map.axes[i].mapped) continue;
      if (!codes.insert(map.axes[i].code).second)
        throw Fail{{file, line_of(*root["channel"][kChannelNames[i]]["axis"].node()),
                    std::string("channel.") + kChannelNames[i] + ".axis",
                    std::string("this axis (") + libevdev_event_code_get_name(EV_ABS, map.axes[i].code) +
                        ") is another channel's too"}};
      if (map.sw.type == EV_ABS && map.sw.code == map.axes[i].code)
        throw Fail{{file, line_of(*root["switch"].node()), "switch.event", "the switch axis is a channel's axis"}};
    }
  } catch (const Fail& f) {
    error = f.e;
    return false;
  }
  return true;
}

}  // namespace helisim::pilot
