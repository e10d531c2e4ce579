#include "helisim/pilot_input/pilot_input.hpp"

#include <linux/input.h>

#include <algorithm>
#include <cmath>
#include <cstring>

namespace helisim::pilot {

std::size_t input_event_size() { return sizeof(struct input_event); }

std::size_t decode_events(const unsigned char* data, std::size_t n, RawEvent* out, std::size_t max) {
  const std::size_t size = sizeof(struct input_event);
  std::size_t count = 0;
  for (std::size_t off = 0; off + size <= n && count < max; off += size) {
    struct input_event ev;
    std::memcpy(&ev, data + off, size);
    RawEvent& e = out[count++];
    e.time_s = static_cast<double>(ev.input_event_sec) + 1e-6 * static_cast<double>(ev.input_event_usec);
    e.type = ev.type;
    e.code = ev.code;
    e.value = ev.value;
  }
  return count;
}

double normalize(const AxisMap& a, double raw) {
  const double x = 2.0 * (raw - a.raw_min) / (a.raw_max - a.raw_min) - 1.0;
  return std::clamp(x, -1.0, 1.0);
}

double shape(const AxisMap& a, double x) {
  const double m = std::abs(x);
  const double d = m <= a.deadband ? 0.0 : std::copysign((m - a.deadband) / (1.0 - a.deadband), x);
  return (1.0 - a.expo) * d + a.expo * d * d * d;
}

double axis_command_rad(const AxisMap& a, double raw) {
  return a.trim_rad + a.sign * a.range_rad * shape(a, normalize(a, raw));
}

RateCommand rate_command(const PilotMap& m, const std::array<double, kChannels>& raw) {
  RateCommand c;
  if (!m.rate) return c;
  const auto y = [&](int ch) {
    const AxisMap& a = m.axes[ch];
    return a.mapped ? a.sign * shape(a, normalize(a, raw[ch])) : 0.0;
  };
  c.p_rad_s = m.rate_p_rad_s * y(kA1);
  c.q_rad_s = -m.rate_q_rad_s * y(kB1);
  c.r_rad_s = m.rate_r_rad_s * y(kCollTr);
  c.climb_m_s = m.rate_climb_m_s * y(kCollMr);
  return c;
}

bool switch_selects_pilot(const SwitchMap& s, double value) {
  const bool high = value >= s.threshold;
  return s.pilot_when_high ? high : !high;
}

PilotState::PilotState(const PilotMap& map) : map_(map) {
  // Until an axis reports, it stands at its centre (the device's absinfo is not read: a file has none).
  for (int i = 0; i < kChannels; ++i) raw_[i] = 0.5 * (map_.axes[i].raw_min + map_.axes[i].raw_max);
  pilot_selected_ = false;  // the controller flies until the switch reports the pilot's position
}

void PilotState::apply(const RawEvent& e, double now_s) {
  ++events_;
  if (e.type == EV_SYN && e.code == SYN_DROPPED) ++dropped_;
  if (e.type == map_.sw.type && e.code == map_.sw.code) {
    const bool pilot = switch_selects_pilot(map_.sw, e.value);
    if (pilot != pilot_selected_) {
      ++switch_changes_;
      pilot_selected_ = pilot;
      if (pilot) engaged_at_s_ = now_s;  // the freeze clock starts at the hand-over
    }
  }
  if (e.type != EV_ABS) return;
  for (int i = 0; i < kChannels; ++i) {
    if (!map_.axes[i].mapped || map_.axes[i].code != e.code) continue;
    if (!seen_[i] || raw_[i] != e.value) last_change_s_[i] = now_s;
    seen_[i] = true;
    raw_[i] = e.value;
  }
}

void PilotState::device_lost(double) {
  if (!lost_) ++device_faults_;
  lost_ = true;
}

void PilotState::device_back(double now_s) {
  if (!lost_) return;
  lost_ = false;
  ++reconnects_;
  if (fault_ == Fault::device_lost) fault_ = Fault::none;
  // What the device reported before it went may no longer hold: the controller flies until it reports the switch.
  for (int i = 0; i < kChannels; ++i) raw_[i] = 0.5 * (map_.axes[i].raw_min + map_.axes[i].raw_max);
  seen_ = {};
  await_axes_ = true;
  pilot_selected_ = false;
  engaged_at_s_ = now_s;
}

PilotFrame PilotState::evaluate(double now_s) {
  // A fault is latched while the pilot is selected; the switch to the controller clears it (the pilot acknowledges).
  // A lost device stays lost until it is back (device_back).
  if (!pilot_selected_ && fault_ == Fault::axis_frozen) fault_ = Fault::none, frozen_channel_ = -1;
  if (lost_) fault_ = Fault::device_lost;
  if (await_axes_) {
    bool all = true;
    for (int i = 0; i < kChannels; ++i) all = all && (!map_.axes[i].mapped || seen_[i]);
    await_axes_ = !all;
  }
  if (pilot_selected_ && fault_ == Fault::none && !await_axes_) {
    for (int i = 0; i < kChannels; ++i) {
      const AxisMap& a = map_.axes[i];
      if (!a.mapped || a.freeze_timeout_s <= 0.0) continue;
      const double since = now_s - std::max(last_change_s_[i], engaged_at_s_);
      if (since > a.freeze_timeout_s) {
        fault_ = Fault::axis_frozen;
        frozen_channel_ = i;
        ++freeze_faults_;
        break;
      }
    }
  }
  PilotFrame f;
  for (int i = 0; i < kChannels; ++i) {
    f.raw[i] = raw_[i];
    f.command_rad[i] = map_.axes[i].mapped ? axis_command_rad(map_.axes[i], raw_[i]) : 0.0;
  }
  f.rate = rate_command(map_, raw_);
  f.pilot_selected = pilot_selected_;
  f.fault = fault_;
  f.frozen_channel = frozen_channel_;
  f.valid = pilot_selected_ && fault_ == Fault::none && !await_axes_;
  return f;
}

void ReconnectBackoff::failed(double now_s) {
  ++attempts_;
  delay_s_ = std::min(max_s_, 2.0 * delay_s_);
  next_s_ = now_s + delay_s_;
}

double Handover::step(bool pilot, double dt_s) {
  const double rate = dt_s / blend_s_;
  w_ = pilot ? std::min(1.0, w_ + rate) : std::max(0.0, w_ - rate);
  return w_;
}

std::array<double, kChannels> sas_offsets(const PilotMap& m, double p, double q, double r) {
  std::array<double, kChannels> d{};
  if (!m.sas) return d;
  d[kA1] = -m.sas_k_p * p;
  d[kB1] = m.sas_k_q * q;
  d[kCollTr] = -m.sas_k_r * r;
  return d;
}

}  // namespace helisim::pilot
