// helisim-pilot: a pilot in the loop (thesis Sections 6.1, 6.3). Reads a transmitter or joystick through Linux evdev
// and publishes its sticks, mapped (libs/pilot_input), once a frame of the frame clock on helisim/pilot.
//
// DEVICE is read with read(2) as struct input_event records, whatever it is: /dev/input/eventN (a character device,
// checked with libevdev against the mapping), a FIFO (live, like a device), or a regular file of recorded events,
// which is replayed on the simulation clock: an event whose time is tau after the file's first event is applied at
// the first frame with sim_time_s >= tau. A read error or ENODEV (device unplugged), or a FIFO whose writer closed,
// is a lost device; the end of a recording is not (the sticks stay where they were). A lost device is reopened with
// a bounded backoff (libs/pilot_input ReconnectBackoff) and is back once it opens and fits the mapping (a FIFO: once
// a new writer's bytes arrive); its switch and axes are then unknown until it reports them, as at the start.
#include <fcntl.h>
#include <libevdev/libevdev.h>
#include <poll.h>
#include <sys/stat.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>
#include <vector>

#include "helisim/pilot_input/pilot_input.hpp"
#include "service.hpp"

namespace hp = helisim::pilot;

int main(int argc, char** argv) {
  using namespace helisim::runtime;
  CLI::App app{"helisim-pilot: a transmitter or joystick (Linux evdev) on helisim/pilot"};
  ServiceOptions o;
  o.realtime_priority = 45;
  add_service_options(app, o);
  std::string device, map_path;
  app.add_option("--device", device, "/dev/input/eventN, a FIFO, or a file of recorded struct input_event")
      ->required();
  app.add_option("--map", map_path, "the mapping file (TOML; deploy/pilot/)")->required()->check(CLI::ExistingFile);
  return service_main("helisim-pilot", app, argc, argv, [&]() -> int {
    std::ifstream in(map_path);
    std::stringstream text;
    text << in.rdbuf();
    hp::PilotMap map;
    hp::MapError error;
    if (!hp::parse_pilot_map(text.str(), map_path, map, error)) throw InputError(error.message());

    // The mapping against an evdev device: every mapped axis and the switch must exist on it. Empty when it fits,
    // else why not; `info` gets its name and each axis's absinfo; `dev_out` (if given) keeps the libevdev handle.
    const auto check_evdev = [&](int dev_fd, nlohmann::json& info, libevdev** dev_out) -> std::string {
      libevdev* dev = nullptr;
      if (libevdev_new_from_fd(dev_fd, &dev) < 0)
        return "--device " + device + ": not an evdev device (libevdev: " + std::strerror(errno) + ")";
      info["name"] = libevdev_get_name(dev);
      nlohmann::json axes = nlohmann::json::object();
      for (int i = 0; i < hp::kChannels; ++i) {
        const hp::AxisMap& a = map.axes[i];
        if (!a.mapped) continue;
        if (!libevdev_has_event_code(dev, EV_ABS, a.code)) {
          libevdev_free(dev);
          return map_path + ": channel." + hp::kChannelNames[i] + ".axis: the device " + device + " has no " +
                 libevdev_event_code_get_name(EV_ABS, a.code);
        }
        const input_absinfo* abs = libevdev_get_abs_info(dev, a.code);
        axes[hp::kChannelNames[i]] = {{"min", abs->minimum}, {"max", abs->maximum}, {"flat", abs->flat},
                                      {"fuzz", abs->fuzz}};
      }
      if (!libevdev_has_event_code(dev, map.sw.type, map.sw.code)) {
        libevdev_free(dev);
        return map_path + ": switch.event: the device " + device + " has no " +
               libevdev_event_code_get_name(map.sw.type, map.sw.code);
      }
      info["absinfo"] = axes;
      if (dev_out) *dev_out = dev;
      else libevdev_free(dev);  // the fd stays open: it is read below like any other source
      return "";
    };

    int fd = open(device.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) throw InputError("--device " + device + ": " + std::strerror(errno));
    struct stat st {};
    fstat(fd, &st);
    const bool replay = S_ISREG(st.st_mode), fifo = S_ISFIFO(st.st_mode), evdev = S_ISCHR(st.st_mode);
    if (!replay && !fifo && !evdev)
      throw InputError("--device " + device + ": not an evdev device, a FIFO or a file of input events");
    nlohmann::json device_info = {{"path", device}, {"kind", replay ? "recording" : fifo ? "fifo" : "evdev"}};
    if (evdev) {
      const std::string why = check_evdev(fd, device_info, nullptr);
      if (!why.empty()) throw InputError(why);
    }

    const helisim::dds::Participant p(o.domain);
    const Topics t(p);
    const helisim::dds::Reader<helisim_msg_FrameClock> clock(p, t.frame_clock, t.qos.latest);
    const helisim::dds::Writer<helisim_msg_PilotCommand> out(p, t.pilot, t.qos.stream);

    hp::PilotState state(map);
    constexpr std::size_t kBatch = 64;
    const std::size_t event_size = hp::input_event_size();
    unsigned char buf[kBatch * 32];
    std::size_t have = 0;  // bytes of a partly read record
    hp::RawEvent events[kBatch];
    std::size_t pending = 0, next = 0;  // replay: decoded events not yet due
    bool eof = false, any_bytes = false;  // any_bytes: on this open of a FIFO
    double first_event_s = -1.0, now_s = 0.0, replay_ended_s = -1.0;
    unsigned long long frames = 0, valid_frames = 0, selected_frames = 0, read_errors = 0;
    std::string lost_reason, reopen_error;
    long long last_frame = -1, stop_frame = -1;
    double last_activity = monotonic_s();
    // A lost device (or FIFO) is reopened with a bounded backoff (50 ms doubling to 1 s): found within about 1 s of
    // its return, and no busy loop while it is away. Each outage: when it went and came back (simulated time).
    hp::ReconnectBackoff backoff(0.05, 1.0);
    unsigned long long reopen_failures = 0;
    struct Outage {
      double lost_at_s, back_at_s;
      std::string reason;
    };
    constexpr std::size_t kMaxOutages = 64;  // the summary lists the first ones; the counters count all
    std::vector<Outage> outages;
    outages.reserve(kMaxOutages);
    ino_t fifo_inode = st.st_ino;

    const auto lose = [&](const std::string& reason) {
      if (fd >= 0) close(fd);
      fd = -1;
      have = 0, any_bytes = false;
      if (!state.lost()) {
        lost_reason = reason;
        state.device_lost(now_s);
        if (outages.size() < kMaxOutages) outages.push_back({now_s, -1.0, reason});
      }
      backoff.lost(monotonic_s());
    };
    const auto back = [&]() {
      if (!state.lost()) return;
      state.device_back(now_s);
      backoff.succeeded();
      if (!outages.empty() && outages.back().back_at_s < 0.0) outages.back().back_at_s = now_s;
    };
    // One attempt to reopen DEVICE. An evdev device is back once it opens and fits the mapping (its switch and
    // axes as they stand now are applied); a FIFO once a writer's bytes arrive (read_some).
    const auto reopen = [&]() {
      const int nfd = open(device.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
      struct stat nst {};
      std::string why;
      if (nfd < 0) why = std::strerror(errno);
      else if (fstat(nfd, &nst) != 0 || (fifo && !S_ISFIFO(nst.st_mode)) || (evdev && !S_ISCHR(nst.st_mode)))
        why = "no longer a " + std::string(fifo ? "FIFO" : "character device");
      libevdev* dev = nullptr;
      nlohmann::json info = device_info;
      if (why.empty() && evdev) why = check_evdev(nfd, info, &dev);
      if (!why.empty()) {
        if (nfd >= 0) close(nfd);
        ++reopen_failures, reopen_error = why;
        backoff.failed(monotonic_s());
        return;
      }
      fd = nfd, have = 0, any_bytes = false;
      if (fifo) {
        fifo_inode = nst.st_ino;
        backoff.failed(monotonic_s());  // keeps checking that the path is still this FIFO until a writer comes
        return;
      }
      device_info = info;
      back();
      // The kernel sends changes only: a switch held through the replug would never be reported again.
      for (int i = 0; i < hp::kChannels; ++i)
        if (map.axes[i].mapped)
          state.apply({0.0, EV_ABS, static_cast<std::uint16_t>(map.axes[i].code),
                       libevdev_get_event_value(dev, EV_ABS, map.axes[i].code)}, now_s);
      state.apply({0.0, static_cast<std::uint16_t>(map.sw.type), static_cast<std::uint16_t>(map.sw.code),
                   libevdev_get_event_value(dev, map.sw.type, map.sw.code)}, now_s);
      libevdev_free(dev);
    };

    // One read(2) of whole records; returns the records decoded into `events` (a partial record is kept).
    auto read_some = [&]() -> std::size_t {
      if (fd < 0 || eof) return 0;
      const ssize_t n = read(fd, buf + have, kBatch * event_size - have);
      if (n > 0) {
        any_bytes = true;
        back();  // a FIFO's new writer
        have += static_cast<std::size_t>(n);
        const std::size_t count = hp::decode_events(buf, have, events, kBatch);
        const std::size_t used = count * event_size;
        std::memmove(buf, buf + used, have - used);
        have -= used;
        return count;
      }
      if (n == 0) {
        if (replay) {
          eof = true, replay_ended_s = now_s;
        } else if (fifo && any_bytes) {  // the writer closed: the device is gone
          lose("the FIFO's writer closed");
        }
        return 0;
      }
      if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) return 0;
      ++read_errors;
      lose(std::strerror(errno));
      return 0;
    };

    // Frame k's sample, published as soon as clock(k) arrives (on the listener's thread, like the services' answers),
    // so that it reaches the controller with sensors(k) or one frame later.
    std::mutex busy;
    auto frame = [&] {
      const std::lock_guard<std::mutex> lock(busy);
      helisim_msg_FrameClock tick{};
      if (!clock.take_latest(tick) || tick.run_id != o.run_id) return;
      if (tick.stopping) stop_frame = static_cast<long long>(tick.stamp.frame);
      if (static_cast<long long>(tick.stamp.frame) <= last_frame) return;
      now_s = tick.stamp.sim_time_s;
      // Replay: every recorded event due by this frame's time.
      while (replay) {
        if (next == pending) {
          pending = read_some(), next = 0;
          if (pending == 0) break;
        }
        if (first_event_s < 0.0) first_event_s = events[next].time_s;
        if (events[next].time_s - first_event_s > now_s + 1e-9) break;
        state.apply(events[next++], now_s);
      }
      const hp::PilotFrame f = state.evaluate(now_s);
      helisim_msg_PilotCommand c{};
      c.stamp = tick.stamp;
      c.stamp.frame_id = helisim_msg_FRAME_NONE;
      c.coll_mr_rad = f.command_rad[hp::kCollMr];
      c.b1_rad = f.command_rad[hp::kB1];
      c.a1_rad = f.command_rad[hp::kA1];
      c.coll_tr_rad = f.command_rad[hp::kCollTr];
      for (int i = 0; i < hp::kChannels; ++i) c.raw[i] = f.raw[i];
      c.rate_cmd_rad_s[0] = f.rate.p_rad_s;
      c.rate_cmd_rad_s[1] = f.rate.q_rad_s;
      c.rate_cmd_rad_s[2] = f.rate.r_rad_s;
      c.climb_cmd_m_s = f.rate.climb_m_s;
      c.pilot_selected = f.pilot_selected;
      c.valid = f.valid;
      c.fault = static_cast<helisim_msg_PilotFault>(f.fault);
      c.frozen_channel = f.frozen_channel;
      c.events = state.events();
      c.device_faults = state.device_faults();
      c.freeze_faults = state.freeze_faults();
      c.reconnects = state.reconnects();
      c.run_id = o.run_id;
      out.write(c);
      ++frames, valid_frames += f.valid, selected_frames += f.pilot_selected;
      last_frame = static_cast<long long>(tick.stamp.frame);
      last_activity = monotonic_s();
    };
    const helisim::dds::DataAvailableListener listener(clock, frame);

    for (;;) {
      if (!replay && fd >= 0) {
        pollfd pfd{fd, POLLIN, 0};
        poll(&pfd, 1, 1);
        const std::lock_guard<std::mutex> lock(busy);
        const bool hangup = pfd.revents & (POLLERR | POLLHUP | POLLNVAL) && !(pfd.revents & POLLIN);
        if (hangup && !fifo) lose("poll: device error or hang-up");
        for (std::size_t n; (n = read_some()) > 0;)
          for (std::size_t i = 0; i < n; ++i) state.apply(events[i], now_s);
        // A FIFO's writer that came and went without a byte: reopened (poll would report the hang-up for ever).
        if (fifo && fd >= 0 && hangup && !any_bytes) lose("the FIFO's writer closed");
        // A reopened FIFO waiting for its writer: the path removed or made again is another FIFO; reopen that.
        if (fifo && fd >= 0 && state.lost() && backoff.due(monotonic_s())) {
          struct stat now_st {};
          if (stat(device.c_str(), &now_st) != 0 || now_st.st_ino != fifo_inode) {
            close(fd), fd = -1;
            ++reopen_failures, reopen_error = "the FIFO was removed or made again";
          }
          backoff.failed(monotonic_s());
        }
      } else {
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
        const std::lock_guard<std::mutex> lock(busy);
        if (!replay && fd < 0 && backoff.due(monotonic_s())) reopen();
      }
      frame();  // a clock sample that came before the listener was attached
      const std::lock_guard<std::mutex> lock(busy);
      const bool completed = stop_frame >= 0 && last_frame >= stop_frame;
      const double idle_bound_s = last_frame < 0 ? o.join_timeout_s + o.idle_timeout_s : o.idle_timeout_s;
      if (completed || monotonic_s() - last_activity > idle_bound_s || stop_requested().load()) {
        if (fd >= 0) close(fd);
        nlohmann::json outage_list = nlohmann::json::array();
        for (const Outage& x : outages)
          outage_list.push_back({{"lost_at_s", x.lost_at_s}, {"back_at_s", x.back_at_s},
                                 {"outage_s", x.back_at_s < 0.0 ? -1.0 : x.back_at_s - x.lost_at_s},
                                 {"reason", x.reason}});
        nlohmann::json stats = {{"service", "pilot"},
                                {"device", device_info},
                                {"frames_done", frames},
                                {"last_frame", last_frame},
                                {"completed", completed},
                                {"pilot_valid_frames", valid_frames},
                                {"pilot_selected_frames", selected_frames},
                                {"events", state.events()},
                                {"switch_changes", state.switch_changes()},
                                {"syn_dropped", state.dropped_syncs()},
                                {"faults", {{"device_lost", state.device_faults()},
                                            {"axis_frozen", state.freeze_faults()},
                                            {"reconnects", state.reconnects()},
                                            {"lost_at_end", state.lost()},
                                            {"reopen_failures", reopen_failures},
                                            {"reopen_error", reopen_error},
                                            {"outages", outage_list},
                                            {"read_errors", read_errors},
                                            {"lost_reason", lost_reason}}},
                                {"replay_ended_at_s", replay_ended_s},
                                {"realtime_warning", o.realtime_warning}};
        write_summary(o.summary_path, stats);
        return completed ? 0 : 4;
      }
    }
  });
}
