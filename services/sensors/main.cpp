// helisim-sensors: answers every truth sample with a sensor sample. Here the sensors pass the truth through; the
// sensors issue brings noise, bias, filters, latency and rates (libs/, with this service staying a thin wrapper).
#include "service.hpp"

int main(int argc, char** argv) {
  using namespace helisim::runtime;
  CLI::App app{"helisim-sensors: sensor samples from the vehicle truth"};
  ServiceOptions o;
  add_service_options(app, o);
  return service_main("helisim-sensors", app, argc, argv, [&] {
    const helisim::dds::Participant p(o.domain);
    const Topics t(p);
    const helisim::dds::Reader<helisim_msg_VehicleTruth> truth(p, t.truth, t.qos.stream);
    const helisim::dds::Writer<helisim_msg_SensorSample> out(p, t.sensors, t.qos.stream);
    auto stats = react(o, helisim_msg_SERVICE_SENSORS, p, t, truth, out,
                       [](const helisim_msg_VehicleTruth& s, helisim_msg_SensorSample& r) {
                         r.stamp = s.stamp;
                         r.stamp.frame_id = helisim_msg_FRAME_BODY;
                         for (int i = 0; i < 3; ++i) {
                           r.gyro_rad_s[i] = s.rates_body_rad_s[i];
                           r.accel_m_s2[i] = s.accel_body_m_s2[i];
                           r.euler_rad[i] = s.euler_rad[i];
                           r.gps_position_ned_m[i] = s.position_ned_m[i];
                           r.gps_velocity_ned_m_s[i] = s.velocity_ned_m_s[i];
                         }
                         // Magnetic north, horizontal, seen in body axes (heading only).
                         r.mag_body[0] = std::cos(s.euler_rad[2]);
                         r.mag_body[1] = -std::sin(s.euler_rad[2]);
                         r.mag_body[2] = 0.0;
                         r.gps_valid = true;
                         return true;
                       });
    stats["service"] = "sensors";
    write_summary(o.summary_path, stats);
    return stats["completed"].get<bool>() ? 0 : 4;
  });
}
