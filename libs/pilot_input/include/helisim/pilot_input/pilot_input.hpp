#pragma once
/// @file pilot_input.hpp
/// A pilot in the loop (thesis Sections 6.1, 6.3: the simulator flown with the transmitter of real flight): Linux
/// evdev events decoded from their kernel layout, a stick mapping (channel, range, sign, expo, deadband, trim), the
/// hand-over switch between pilot and controller, the fault detection (a lost device, a frozen axis) and the blend
/// that hands the command over without a step. No DDS, no file I/O: services/pilot and services/controller call it.
///
/// Mapping of one axis (raw value r in counts, [r_min, r_max] from the mapping file):
///   x = clamp(2 (r - r_min) / (r_max - r_min) - 1, -1, 1)              normalized stick
///   x_d = 0 if |x| <= d, else sign(x) (|x| - d) / (1 - d)              deadband d (fraction of half travel)
///   y = (1 - e) x_d + e x_d^3                                          RC expo e in [0, 1]
///   u = trim + s * range * y                                           [rad], offset from the hover trim
/// The controller flies hover_trim + u on each mapped channel (an unmapped channel: hover_trim + trim).
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>

namespace helisim::pilot {

/// The command channels, in idl/actuators.idl's order.
enum Channel : int { kCollMr = 0, kB1 = 1, kA1 = 2, kCollTr = 3, kChannels = 4 };
inline constexpr const char* kChannelNames[kChannels] = {"coll_mr", "b1", "a1", "coll_tr"};

/// One evdev event: struct input_event's time (struct timeval, as seconds), type, code and value.
struct RawEvent {
  double time_s = 0.0;
  std::uint16_t type = 0, code = 0;
  std::int32_t value = 0;
};

/// Bytes of one struct input_event on this ABI (24 on x86-64: timeval 16, u16 type, u16 code, s32 value).
std::size_t input_event_size();

/// Decodes whole struct input_event records from `data` (n bytes) into `out` (at most `max`); returns how many.
/// Bytes past the last whole record are left (the caller keeps them for the next read).
std::size_t decode_events(const unsigned char* data, std::size_t n, RawEvent* out, std::size_t max);

/// One stick axis on one channel.
struct AxisMap {
  bool mapped = false;
  int code = -1;               ///< EV_ABS code (ABS_X ...)
  double raw_min = -32768.0;   ///< raw value at full deflection one way [counts]
  double raw_max = 32767.0;    ///< ... the other way [counts]
  double sign = 1.0;           ///< +1 or -1
  double expo = 0.0;           ///< [0, 1]
  double deadband = 0.0;       ///< fraction of half travel [0, 0.5]
  double range_rad = 0.0;      ///< command at full deflection, from the centre [rad]
  double trim_rad = 0.0;       ///< offset from the hover trim at the centre [rad]
  double freeze_timeout_s = 0.0;  ///< pilot in command and the value unchanged this long: frozen; 0 off [s]
};

/// The hand-over switch: an EV_KEY (pilot while pressed, or released with `pilot_when_high` false) or an EV_ABS
/// (pilot while value >= threshold, or < with `pilot_when_high` false).
struct SwitchMap {
  int type = -1;   ///< EV_KEY or EV_ABS
  int code = -1;
  double threshold = 0.5;  ///< EV_ABS: [counts]; EV_KEY: 0.5
  bool pilot_when_high = true;
};

/// The whole mapping file (docs/pilot.md): [channel.NAME] tables, [switch], [handover], [sas].
struct PilotMap {
  std::array<AxisMap, kChannels> axes{};
  SwitchMap sw;
  double blend_s = 0.5;  ///< hand-over blend time [s]
  bool sas = false;      ///< rate damping beneath the pilot
  /// Rate-damping gains [rad per rad/s]: a1 -= k_p p, b1 += k_q q, coll_tr -= k_r r (the signs of the hover G
  /// matrix, Table 5.6: dp/dA1 > 0, dq/dB1 < 0, dr/dcoll_TR > 0).
  double sas_k_p = 0.0, sas_k_q = 0.0, sas_k_r = 0.0;
  /// Rate-command augmentation ([rate], rate_command()): the sticks command the NN controller's body rates and
  /// climb rate instead of the actuators (thesis Ch. 8). Full-deflection commands [rad/s, rad/s, rad/s, m/s].
  bool rate = false;
  double rate_p_rad_s = 0.0, rate_q_rad_s = 0.0, rate_r_rad_s = 0.0, rate_climb_m_s = 0.0;
};

/// A mapping error: file, line, key, reason.
struct MapError {
  std::string file;
  int line = 0;
  std::string key, reason;
  std::string message() const;
};

/// Parses a mapping file's text (`file` names it in errors). Every key is used or refused. Returns false and fills
/// `error` on bad input. Event code names (ABS_X, BTN_TRIGGER) are resolved with libevdev.
bool parse_pilot_map(const std::string& text, const std::string& file, PilotMap& map, MapError& error);

/// The normalized, shaped and scaled value of one axis (the equations above).
double normalize(const AxisMap& a, double raw);
double shape(const AxisMap& a, double x);
double axis_command_rad(const AxisMap& a, double raw);

/// The sticks as the NN controller's command in rate mode ([rate]): with y = sign * shape(normalize(raw)) of each
/// mapped channel (the mapping above without range and trim),
///   p = p_rad_s y_a1,  q = -q_rad_s y_b1,  r = r_rad_s y_coll_tr,  climb = climb_m_s y_coll_mr,
/// so that a stick flies the rate its channel would start in actuator mode: a1 right rolls right (dp/dA1 > 0), b1
/// forward pitches nose down (dq/dB1 < 0), coll_tr right yaws right (dr/dcoll_TR > 0), collective up climbs (Table 5.6).
/// An unmapped channel commands 0. Zero unless map.rate.
struct RateCommand {
  double p_rad_s = 0.0, q_rad_s = 0.0, r_rad_s = 0.0;  ///< body rates [rad/s]
  double climb_m_s = 0.0;                              ///< climb rate, up positive [m/s]
};
RateCommand rate_command(const PilotMap& m, const std::array<double, kChannels>& raw);

/// Whether the switch value selects the pilot.
bool switch_selects_pilot(const SwitchMap& s, double value);

enum class Fault : int { none = 0, device_lost = 1, axis_frozen = 2 };

/// What the pilot service publishes each frame.
struct PilotFrame {
  std::array<double, kChannels> command_rad{};  ///< axis_command_rad per channel (trim only when unmapped)
  std::array<double, kChannels> raw{};          ///< the axes' raw values [counts]
  RateCommand rate;                             ///< rate mode ([rate]): the sticks as rate commands, else 0
  bool pilot_selected = false;                  ///< the switch's position
  bool valid = false;                           ///< pilot selected, device present, no axis frozen
  Fault fault = Fault::none;                    ///< latched until the switch goes to the controller
  int frozen_channel = -1;
};

/// The stick state: events applied as they come, evaluated once a frame on the simulation clock.
class PilotState {
 public:
  explicit PilotState(const PilotMap& map);
  /// Applies one event seen at `now_s` (simulated time): an axis value, the switch, SYN_DROPPED (counted).
  void apply(const RawEvent& e, double now_s);
  /// The device is gone (read error, ENODEV, a FIFO's writer closed): the fault stands until device_back().
  void device_lost(double now_s);
  /// The device is back (reopened, or a FIFO's new writer sent bytes): the fault clears, and the switch and the
  /// axes are unknown again (controller, centred) until the device reports them; the sample is valid again only
  /// once the switch says pilot and every mapped axis has reported (a centred stick for a frame would be a step in
  /// the hand-back's blend). The freeze clock restarts. Counted in reconnects(). No effect unless it was lost.
  void device_back(double now_s);
  bool lost() const { return lost_; }
  /// The frame at `now_s`: freeze detection, fault latching, the mapped command.
  PilotFrame evaluate(double now_s);

  unsigned long long events() const { return events_; }
  unsigned long long dropped_syncs() const { return dropped_; }
  unsigned long long device_faults() const { return device_faults_; }
  unsigned long long freeze_faults() const { return freeze_faults_; }
  unsigned long long switch_changes() const { return switch_changes_; }
  unsigned long long reconnects() const { return reconnects_; }

 private:
  PilotMap map_;
  std::array<double, kChannels> raw_{}, last_change_s_{};
  std::array<bool, kChannels> seen_{};
  bool pilot_selected_ = false, lost_ = false, lost_latched_ = false, await_axes_ = false;
  Fault fault_ = Fault::none;
  int frozen_channel_ = -1;
  double engaged_at_s_ = 0.0;
  unsigned long long events_ = 0, dropped_ = 0, device_faults_ = 0, freeze_faults_ = 0, switch_changes_ = 0,
                     reconnects_ = 0;
};

/// When to try to reopen a lost device: the first attempt first_s after the loss, then after each failed attempt the
/// delay doubles, up to max_s (bounded exponential backoff: no busy loop, and a device that comes back is found
/// within max_s plus one attempt). Times on any monotonic clock [s].
class ReconnectBackoff {
 public:
  explicit ReconnectBackoff(double first_s = 0.05, double max_s = 1.0) : first_s_(first_s), max_s_(max_s) {}
  /// The device was lost at now_s: the first attempt is due at now_s + first_s.
  void lost(double now_s) { delay_s_ = first_s_, next_s_ = now_s + delay_s_, waiting_ = true; }
  /// Whether an attempt is due.
  bool due(double now_s) const { return waiting_ && now_s >= next_s_; }
  /// The attempt at now_s failed: the next one after twice the delay (at most max_s).
  void failed(double now_s);
  /// The attempt succeeded: nothing is scheduled until the next loss.
  void succeeded() { waiting_ = false; }
  bool waiting() const { return waiting_; }
  double delay_s() const { return delay_s_; }
  double next_s() const { return next_s_; }
  unsigned long long attempts() const { return attempts_; }

 private:
  double first_s_, max_s_, delay_s_ = 0.0, next_s_ = 0.0;
  bool waiting_ = false;
  unsigned long long attempts_ = 0;
};

/// The hand-over: the pilot's weight w moves linearly to 1 (pilot valid) or 0 (controller) at dt / blend_s per frame;
/// the command flown is (1 - w) controller + w pilot. With both sources continuous, the per-frame jump at a hand-over
/// is at most |pilot - controller| dt / blend_s plus the sources' own per-frame changes.
class Handover {
 public:
  explicit Handover(double blend_s) : blend_s_(blend_s) {}
  /// Advances w by one frame of dt_s toward the target; returns w.
  double step(bool pilot, double dt_s);
  double weight() const { return w_; }
  template <class V>
  static V blend(const V& controller, const V& pilot, double w) {
    V out = controller;
    for (std::size_t i = 0; i < out.size(); ++i) out[i] = (1.0 - w) * controller[i] + w * pilot[i];
    return out;
  }

 private:
  double blend_s_, w_ = 0.0;
};

/// The rate damping beneath the pilot (PilotMap's sas gains): the offsets [rad] added to coll_mr, b1, a1, coll_tr
/// from the body rates p, q, r [rad/s].
std::array<double, kChannels> sas_offsets(const PilotMap& m, double p, double q, double r);

}  // namespace helisim::pilot
