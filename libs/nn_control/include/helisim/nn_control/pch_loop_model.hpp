#pragma once
/// @file pch_loop_model.hpp
/// The pseudo-control hedge's model of the loop around the NN controller (Johnson & Calise 2000), from the same
/// actuator and sensor tables the simulated aircraft flies.
///
/// PCH subtracts nu_h = B (delta_cmd - delta_hat) from the reference model, delta_hat being the controller's estimate
/// of what the loop has delivered **as seen by its rate feedback**. With a servo of pure delay T_s and first-order
/// lag tau_s, and a gyro with latency T_l behind a 2nd-order Bessel anti-aliasing filter of -3 dB frequency f_c
/// (group delay at DC tau_g = 1.36165 / (2 pi f_c), sensors/bessel.hpp), the measured rate responds to a command after
///
///     T = T_s + T_l + tau_g,   then with the lag tau_s,
///
/// so delta_hat is the command delayed by T and lagged by tau_s. A hedge that leaves the sensor part out lets the
/// reference model run ahead of every measured response by T_l + tau_g (about 32 ms for the R-50 defaults), and that
/// unmodelled delay is what the NN then tries, and fails, to learn.
#include "helisim/actuators/actuators.hpp"
#include "helisim/sensors/sensor.hpp"

namespace helisim {

struct PchLoopModel {
  double delay_s = 0.0;           ///< T above [s]
  double time_constant_s = 0.0;   ///< tau_s [s]; 0: none
  /// Roll-off the controller adds to its moment commands: 0.05 s when the actuators are ideal (no lag anywhere,
  /// NnControllerConfig::output_filter_s), none behind real servos, whose lag already rolls the loop off.
  double output_filter_s = 0.0;
};

/// From the longitudinal-cyclic servo (the pitch channel of Figure 8.3; the R-50 servos are alike) and the gyro.
/// Ideal actuators (enabled = false) contribute no delay and no lag.
PchLoopModel pch_loop_model(const actuators::ActuatorSuiteConfig& actuators, const sensors::SensorSuiteConfig& sensors);

}  // namespace helisim
