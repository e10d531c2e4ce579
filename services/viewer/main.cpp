// helisim-viewer: a live 3-D view in FlightGear. Subscribes to helisim/truth (an observer: no frame waits for it)
// and sends every Nth truth sample as a FlightGear native-FDM packet (libs/flightgear, FGNetFDM version 24) over UDP
// to --flightgear HOST:PORT, at --rate-hz of simulated time (30-60 Hz). docs/flightgear.md has FlightGear's command
// line. Ends after the stopping frame of the clock, or when no truth came for the idle timeout.
#include <arpa/inet.h>
#include <netdb.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cmath>

#include "helisim/config_io/config_io.hpp"
#include "helisim/flight_model/model.hpp"
#include "helisim/flightgear/net_fdm.hpp"
#include "service.hpp"

namespace {

/// HOST:PORT as a UDP destination; InputError naming the option when it does not resolve.
sockaddr_storage resolve(const std::string& spec, socklen_t& length) {
  const auto colon = spec.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == spec.size())
    throw helisim::runtime::InputError("--flightgear '" + spec + "': expected HOST:PORT");
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_DGRAM;
  addrinfo* found = nullptr;
  const int rc = getaddrinfo(spec.substr(0, colon).c_str(), spec.substr(colon + 1).c_str(), &hints, &found);
  if (rc != 0 || !found)
    throw helisim::runtime::InputError("--flightgear '" + spec + "': " + gai_strerror(rc));
  sockaddr_storage a{};
  std::memcpy(&a, found->ai_addr, found->ai_addrlen);
  length = found->ai_addrlen;
  freeaddrinfo(found);
  return a;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace helisim::runtime;
  CLI::App app{"helisim-viewer: the truth as FlightGear native-FDM packets over UDP"};
  ServiceOptions o;
  o.realtime_priority = 30;  // below every service that a frame waits for
  std::string destination, params = "r50";
  std::vector<std::string> overrides;
  double rate_hz = 50.0, dt_s = 0.01, latitude_deg = 35.0, longitude_deg = 139.0, altitude_m = 0.0;
  add_service_options(app, o);
  app.add_option("--flightgear", destination, "FlightGear's native-FDM input, HOST:PORT")->required();
  app.add_option("--rate-hz", rate_hz, "packets per second of simulated time")->check(CLI::Range(30.0, 60.0));
  app.add_option("--dt", dt_s, "frame period [s]")->check(CLI::Range(1e-4, 0.1));
  app.add_option("--origin-lat", latitude_deg, "latitude of the NED origin [deg]")->check(CLI::Range(-89.0, 89.0));
  app.add_option("--origin-lon", longitude_deg, "longitude of the NED origin [deg]")->check(CLI::Range(-180.0, 180.0));
  app.add_option("--origin-alt", altitude_m, "altitude of the ground at the origin above sea level [m]")
      ->check(CLI::Range(-500.0, 9000.0));
  app.add_option("--params", params, "parameter file or preset (the rotor speed)");
  app.add_option("--set", overrides, "NAME=VALUE overrides");
  return service_main("helisim-viewer", app, argc, argv, [&]() -> int {
    socklen_t length = 0;
    const sockaddr_storage to = resolve(destination, length);
    const int sock = socket(to.ss_family, SOCK_DGRAM, 0);
    if (sock < 0) throw std::runtime_error("socket: " + std::string(std::strerror(errno)));
    const helisim::Model model = helisim::build_model(helisim::config_io::load_vehicle({params, "", overrides, dt_s}).airframe);
    const double rotor_rpm = model.main_rotor.omega_rad_s * 60.0 / (2.0 * M_PI);
    const long long every = std::max(1LL, std::llround(1.0 / (rate_hz * dt_s)));
    helisim::flightgear::Origin origin{latitude_deg * M_PI / 180.0, longitude_deg * M_PI / 180.0, altitude_m};

    const helisim::dds::Participant p(o.domain);
    const Topics t(p);
    const helisim::dds::Reader<helisim_msg_VehicleTruth> truth_in(p, t.truth, t.qos.stream);
    const helisim::dds::Reader<helisim_msg_FrameClock> clock_in(p, t.frame_clock, t.qos.latest);
    helisim::dds::WaitSet waitset(p);
    waitset.attach(truth_in);
    unsigned long long sent = 0, send_errors = 0;
    long long last_frame = -1, stop_frame = -1;
    double last_activity = monotonic_s();
    const double first_wait_s = o.join_timeout_s + o.idle_timeout_s;
    while (!stop_requested().load()) {
      waitset.wait(std::chrono::milliseconds(20));
      helisim_msg_VehicleTruth s;
      dds_sample_info_t info;
      while (truth_in.take(s, info)) {
        if (s.run_id != o.run_id || static_cast<long long>(s.stamp.frame) <= last_frame) continue;
        last_frame = static_cast<long long>(s.stamp.frame);
        last_activity = monotonic_s();
        if (last_frame % every != 0) continue;
        helisim::flightgear::State v;
        for (int i = 0; i < 3; ++i) {
          v.position_ned_m[i] = s.position_ned_m[i];
          v.velocity_ned_m_s[i] = s.velocity_ned_m_s[i];
          v.velocity_body_m_s[i] = s.velocity_body_m_s[i];
          v.euler_rad[i] = s.euler_rad[i];
          v.rates_body_rad_s[i] = s.rates_body_rad_s[i];
          v.accel_body_m_s2[i] = s.accel_body_m_s2[i];
        }
        v.rotor_rpm = rotor_rpm;
        v.unix_time_s = wall_time_s();
        const helisim::flightgear::Packet packet = helisim::flightgear::encode(v, origin);
        if (sendto(sock, packet.data(), packet.size(), 0, reinterpret_cast<const sockaddr*>(&to), length) ==
            static_cast<ssize_t>(packet.size()))
          ++sent;
        else
          ++send_errors;  // nobody listening yet (ICMP refused) or a full buffer: the next packet replaces it
      }
      helisim_msg_FrameClock c;
      while (clock_in.take(c, info))
        if (c.run_id == o.run_id && c.stopping) stop_frame = static_cast<long long>(c.stamp.frame);
      const double idle = monotonic_s() - last_activity;
      if ((stop_frame >= 0 && last_frame >= stop_frame) || (stop_frame >= 0 && idle > 1.0) ||
          idle > (last_frame >= 0 ? o.idle_timeout_s : first_wait_s))
        break;
    }
    close(sock);
    const bool completed = stop_frame >= 0 && last_frame >= stop_frame;
    write_summary(o.summary_path, {{"service", "viewer"},
                                   {"destination", destination},
                                   {"packets_sent", sent},
                                   {"send_errors", send_errors},
                                   {"every_frames", every},
                                   {"last_frame", last_frame},
                                   {"completed", completed}});
    return completed ? 0 : 4;
  });
}
