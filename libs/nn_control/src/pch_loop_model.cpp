#include "helisim/nn_control/pch_loop_model.hpp"

#include <cmath>
#include "helisim/flight_model/constants.hpp"

namespace helisim {

PchLoopModel pch_loop_model(const actuators::ActuatorSuiteConfig& a, const sensors::SensorSuiteConfig& z) {
  PchLoopModel m;
  const sensors::TriadConfig& gyro = z.gyro;
  m.delay_s = gyro.latency_s;
  if (gyro.filter_enabled && gyro.filter_cutoff_hz > 0.0) m.delay_s += 1.36165 / (kTwoPi * gyro.filter_cutoff_hz);
  if (a.enabled) {
    const actuators::ServoConfig& servo = a.servo[1];  // b1, in cx order
    m.delay_s += servo.delay_s;
    // A second-order servo as its equivalent first-order lag: the time constant of its DC group delay 2 zeta / wn.
    if (servo.order == actuators::LagOrder::kFirst) m.time_constant_s = servo.time_constant_s;
    if (servo.order == actuators::LagOrder::kSecond)
      m.time_constant_s = 2.0 * servo.damping_ratio / servo.natural_frequency_rad_s;
  } else {
    m.output_filter_s = 0.05;
  }
  return m;
}

}  // namespace helisim
