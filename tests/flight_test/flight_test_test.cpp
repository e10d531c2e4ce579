// Section 7.2's procedures flown on the plant: a sine dwell of the bare airframe measures the plant's own linear
// frequency response; the r50-flight preset's sensor-to-actuator chain shows up as Eq. 7.3's delay; a step record
// carries the preset's damped yaw.

#include <gtest/gtest.h>

#include <cmath>

#include "helisim/flight_model/constants.hpp"
#include "helisim/flight_test/flight_test.hpp"
#include "helisim/parameter_file/vehicle.hpp"

namespace helisim::flight_test {
namespace {

plant::PlantModel plant_of(const char* preset, bool bare) {
  return plant::build_plant(*preset_vehicle(preset), 0.01, nullptr, bare);
}

TEST(FlightTest, DwellOfTheBareAirframeIsItsLinearResponse) {
  const plant::PlantModel m = plant_of("r50-avionics", true);
  const plant::PlantTrim t = hover_trim(m);
  DwellOptions o;
  o.measured = false;
  o.frequencies = 3;
  for (const DwellAxis& axis : section_7_2_axes()) {
    const AxisIdentification id = identify_axis(m, t, axis, o);
    for (std::size_t k = 0; k < id.flown.size(); ++k) {
      // Small amplitude (rates 0.1-0.4 rad/s) about trim: the nonlinear plant is its linearization to a few percent;
      // the slow unstable hover modes' drift is removed by the trend, what leaks of it is below 3 % / 2 deg.
      // The plant holds each command over its 10 ms step: a zero-order hold, e^{-jw dt/2} beside the linear model.
      const double w = id.freq_rad_s[k];
      const std::complex<double> ratio = id.flown[k] / (id.linear[k] * std::polar(1.0, -w * 0.005));
      EXPECT_NEAR(std::abs(ratio), 1.0, 0.03) << axis.rate << " " << id.freq_rad_s[k];
      EXPECT_NEAR(std::arg(ratio) * 180 / kPi, 0.0, 2.0) << axis.rate << " " << id.freq_rad_s[k];
    }
  }
}

TEST(FlightTest, FlightPresetAddsItsChainDelayToEq7_3) {
  // Pitch: the r50-flight chain (Bessel 10 Hz 0.0217 s, latency 0.01 s, servo lag 0.05 s, servo delay 0.0333 s:
  // 0.115 s, Table 7.2's Td by construction) moves Eq. 7.3's low-frequency phase delay tau + Td by that much, within
  // 0.01 s: the servo lag and the Bessel filter are delay-like only at low frequency, and the discrete Bessel filter
  // is 3 % short of its analog delay at f_s/f_c = 10 (docs/sensors.md).
  const plant::PlantModel bare = plant_of("r50-avionics", true), flight = plant_of("r50-flight", false);
  DwellOptions truth, gyro;
  truth.measured = false;
  gyro.measured = true;
  const DwellAxis q = section_7_2_axes()[1];
  const FirstOrderDelayFit b = identify_axis(bare, hover_trim(bare), q, truth).fit;
  const FirstOrderDelayFit f = identify_axis(flight, hover_trim(flight), q, gyro).fit;
  const double td_bare = b.td_s + b.tau_s, td_flight = f.td_s + f.tau_s;
  EXPECT_NEAR(td_flight - td_bare, 0.115, 0.01) << td_bare << " " << td_flight;
}

TEST(FlightTest, YawDamperOfTheFlightPresetGivesTable7_2YawPole) {
  // The yaw damper's gain was chosen to move Appendix D's N_r to Table 7.2's -1.838 1/s; the dwell and fit must
  // find it again, within the 15 %.
  const plant::PlantModel flight = plant_of("r50-flight", false);
  const AxisIdentification id = identify_axis(flight, hover_trim(flight), section_7_2_axes()[2], DwellOptions{});
  EXPECT_NEAR(id.fit.a, 1.838, 0.15 * 1.838);
}

}  // namespace
}  // namespace helisim::flight_test
