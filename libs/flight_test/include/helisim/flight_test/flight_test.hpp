#pragma once
/// @file flight_test.hpp
/// The thesis's Chapter 7 flight tests flown on the plant (libs/plant) in hover: the sine dwells of Section 7.2.2
/// with the first-order-plus-delay fit of Eq. 7.3 (Table 7.2), and the step inputs of Section 7.2.3 with the
/// Levenberg-Marquardt output-error fits of the structures of Eq. 7.17 (Table 7.3) and Eq. 7.18 (Table 7.4). Rates
/// are read as the flight test read them: from the plant's gyro (its filter and latency, noise seeded), or, for the
/// bare airframe, the true rates. English units (ft, ft/s) in the records, as the thesis's tables. Pure: no I/O.

#include <array>
#include <complex>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "helisim/analysis/identification.hpp"
#include "helisim/plant/plant.hpp"

namespace helisim::flight_test {

/// One axis of Section 7.2.2's dwells: input channel, rate output and the band the flight tests could fly.
struct DwellAxis {
  const char* rate = "q";
  int channel = cx::b1;
  int rate_index = 1;        ///< 0 p, 1 q, 2 r
  double lowest_hz = 0.5;
  double highest_hz = 2.0;
  double amplitude_rad = 0.035;
};

/// Sec. 7.2.2: "Controllable flight maneuvers down to 0.5Hz in the pitch axis, 0.3Hz in the roll axis and 0.2Hz in the
/// yaw axis ... As a maximum limit 2Hz is chosen in all three axes." Pitch amplitude 0.035 rad as Figure 7.3; roll
/// 0.02 rad and yaw 0.005 rad (not printed; chosen to give rates of the pitch dwell's order, 0.1-0.4 rad/s).
std::array<DwellAxis, 3> section_7_2_axes();

struct DwellOptions {
  int frequencies = 8;        ///< logarithmically spaced over the axis's band
  int settle_periods = 3;     ///< flown before the measurement (at least settle_min_s)
  double settle_min_s = 4.0;
  int periods = 4;            ///< measured, at least periods_min_s
  double periods_min_s = 6.0;
  bool measured = true;       ///< the gyro's output (sensor chain); false: the true rates
  std::uint64_t seed = 1;
};

struct AxisIdentification {
  DwellAxis axis;
  std::vector<double> freq_rad_s;
  std::vector<std::complex<double>> flown;   ///< rate / input from the dwells (rad/s per rad)
  std::vector<std::complex<double>> linear;  ///< plant::frequency_response at the same frequencies (no sensors)
  FirstOrderDelayFit fit;                    ///< Eq. 7.3 fitted to `flown`
};

/// The plant's hover trim at 10 m, where every procedure starts. Throws InputError without one.
plant::PlantTrim hover_trim(const plant::PlantModel& model);

/// One sine dwell: u = trim + A sin(2 pi f t) on the axis's channel, the rate's response at f (dwell_response over
/// the measured periods).
std::complex<double> fly_dwell(const plant::PlantModel& model, const plant::PlantTrim& trim, const DwellAxis& axis,
                               double freq_hz, const DwellOptions& options);

/// Every dwell of an axis, and Eq. 7.3 fitted to them.
AxisIdentification identify_axis(const plant::PlantModel& model, const plant::PlantTrim& trim, const DwellAxis& axis,
                                 const DwellOptions& options);

/// A step record, sampled at the flight test's 10 Hz (Sec. 7.1), deviations from trim: columns of `x`
/// v [ft/s], p, q, r [rad/s], phi [rad]; `u` the channel's deviation [rad].
struct StepRecord {
  std::vector<double> t_s;
  Eigen::MatrixXd u, x;
};
enum StepColumn : int { kV = 0, kP, kQ, kR, kPhi };

/// Section 7.2.3's input: a step of `amplitude_rad` on `channel` from 1 s, back to trim after `width_s` (the flight
/// tests' steps were taken back, Figures 7.8-7.9), recorded over `duration_s`. Rates from the gyro and phi from the
/// AHRS when `measured`, v from the truth (the DGPS's 2 cm/s is below the record's resolution).
StepRecord fly_step(const plant::PlantModel& model, const plant::PlantTrim& trim, int channel, double amplitude_rad,
                    double width_s, double duration_s, bool measured, std::uint64_t seed);

/// Eq. 7.17, states (v, p, phi, r), input lateral cyclic, with Table 7.2's roll and yaw results and the flight trim's
/// geometric terms fixed:
///   v' = a1 v + a2 p + 32.070 phi + a3 r + a8 d,  p' = a4 v - 5.6 p + a5 r + 25.6 d,
///   phi' = p + 0.0524 r,                          r' = a6 v + a7 p - 1.838 r.
/// (32.070 = g cos(theta0) cos(phi0), 0.0524 = tan(theta0) cos(phi0) at Table 7.1's flight trim; the garbled print
/// read so, see docs/flight_test.md.)
ParametrizedLinearModel eq_7_17_model();

/// Eq. 7.18, states (p, q, r), input longitudinal cyclic:
///   p' = a1 p + a2 q + a3 r + a8 d,  q' = a4 p + a5 q + a9 d,  r' = a6 p + a7 r.
ParametrizedLinearModel eq_7_18_model();

/// Table 7.3: Eq. 7.17 fitted to a lateral step record, the error in v, p and phi (the yaw rate's neglected, as the
/// thesis), from theta = 0 (the thesis prints no initial guess).
OutputErrorFit fit_table_7_3(const StepRecord& lateral_step);

/// Table 7.4: Eq. 7.18 fitted to a longitudinal step record, the error in p, q and r, from Table 7.2's diagonal and
/// b_q (a1 = -5.6, a5 = -2.772, a7 = -1.838, a9 = -14.716) with the off-diagonal terms zero, as the thesis.
OutputErrorFit fit_table_7_4(const StepRecord& longitudinal_step);

}  // namespace helisim::flight_test
