#include "helisim/flight_test/flight_test.hpp"

#include <cmath>
#include <string>

#include "helisim/flight_model/constants.hpp"
#include "helisim/flight_model/units.hpp"
#include "helisim/parameter_file/vehicle.hpp"

namespace helisim::flight_test {

std::array<DwellAxis, 3> section_7_2_axes() {
  return {DwellAxis{"p", cx::a1, 0, 0.3, 2.0, 0.02}, DwellAxis{"q", cx::b1, 1, 0.5, 2.0, 0.035},
          DwellAxis{"r", cx::coll_tr, 2, 0.2, 2.0, 0.005}};
}

plant::PlantTrim hover_trim(const plant::PlantModel& model) {
  TrimTarget target;
  target.altitude_m = 10.0;
  plant::PlantTrim t = plant::trim(model, target);
  if (!t.trim.converged) throw InputError("flight test: no hover trim at 10 m: " + t.trim.message);
  return t;
}

namespace {

/// Flies the plant from trim with a deviation on one channel; calls record(t, deviation, truth state, readings).
template <class Input, class Record>
void fly(const plant::PlantModel& model, const plant::PlantTrim& trim, int channel, double duration_s, bool measured,
         std::uint64_t seed, Input input, Record record) {
  plant::PlantState state;
  plant::reset(model, state, trim.trim.state, trim.trim.controls, seed);
  plant::PlantTruth truth;
  plant::SensorOutputState sensors;
  const long steps = std::lround(duration_s / model.dt_s);
  for (long k = 0; k <= steps; ++k) {
    const double t = static_cast<double>(k) * model.dt_s;
    const double d = input(t);
    plant::prepare(model, state);
    sensors::SensorReadings readings;
    if (measured) {
      plant::truth(model, state, truth);
      readings = plant::measure(model, sensors, plant::sensor_input(truth), t, seed);
    }
    record(k, t, d, state.x, readings);
    ControlVector u = trim.trim.controls;
    u[channel] += d;
    plant::advance(model, state, u);
  }
}

}  // namespace

std::complex<double> fly_dwell(const plant::PlantModel& model, const plant::PlantTrim& trim, const DwellAxis& axis,
                               double freq_hz, const DwellOptions& o) {
  const double period = 1.0 / freq_hz;
  const double settle = std::max(o.settle_periods * period, o.settle_min_s);
  const int periods = std::max(o.periods, static_cast<int>(std::ceil(o.periods_min_s * freq_hz)));
  const double start = std::ceil(settle / period) * period;
  const double end = start + periods * period;
  std::vector<double> t, u, y;
  fly(model, trim, axis.channel, end, o.measured, o.seed,
      [&](double ts) { return axis.amplitude_rad * std::sin(kTwoPi * freq_hz * ts); },
      [&](long, double ts, double d, const StateVector& x, const sensors::SensorReadings& r) {
        if (ts < start - 1e-9 || ts >= end - 1e-9) return;
        t.push_back(ts), u.push_back(d);
        y.push_back(o.measured ? r.gyro.value[axis.rate_index] : x[sx::p + axis.rate_index]);
      });
  return dwell_response(t, u, y, freq_hz);
}

AxisIdentification identify_axis(const plant::PlantModel& model, const plant::PlantTrim& trim, const DwellAxis& axis,
                                 const DwellOptions& o) {
  AxisIdentification out;
  out.axis = axis;
  const std::vector<double> f = log_frequencies(axis.lowest_hz, axis.highest_hz, o.frequencies);
  for (double hz : f) {
    out.freq_rad_s.push_back(kTwoPi * hz);
    out.flown.push_back(fly_dwell(model, trim, axis, hz, o));
  }
  const StateSelection states = plant::airframe_states(model, trim);
  int position = -1;
  for (int i = 0; i < states.count; ++i)
    if (std::string(states.name[i]) == axis.rate) position = i;
  const FrequencyResponse fr = plant::frequency_response(model, trim, axis.channel, position, out.freq_rad_s);
  for (std::size_t k = 0; k < fr.freq_rad_s.size(); ++k)
    out.linear.push_back(std::polar(std::pow(10.0, fr.gain_db[k] / 20.0), fr.phase_deg[k] * kPi / 180.0));
  out.fit = fit_first_order_delay(out.freq_rad_s, out.flown);
  return out;
}

StepRecord fly_step(const plant::PlantModel& model, const plant::PlantTrim& trim, int channel, double amplitude_rad,
                    double width_s, double duration_s, bool measured, std::uint64_t seed) {
  const long every = std::lround(0.1 / model.dt_s);  // 10 Hz, Sec. 7.1
  const long samples = std::lround(duration_s / 0.1) + 1;
  StepRecord rec;
  rec.u = Eigen::MatrixXd::Zero(samples, 1);
  rec.x = Eigen::MatrixXd::Zero(samples, 5);
  const StateVector& x0 = trim.trim.state;
  // Bias and trim removed as the thesis did (Sec. 7.1): the sensors' first sample, at rest in trim, is the zero.
  double phi0 = x0[sx::phi];
  Eigen::Vector3d gyro0 = Eigen::Vector3d::Zero();
  fly(model, trim, channel, duration_s, measured, seed,
      [&](double t) { return (t >= 1.0 - 1e-9 && t < 1.0 + width_s - 1e-9) ? amplitude_rad : 0.0; },
      [&](long k, double t, double d, const StateVector& x, const sensors::SensorReadings& r) {
        if (measured && k == 0) phi0 = r.ahrs.value[0], gyro0 = r.gyro.value;
        if (k % every != 0) return;
        const long i = k / every;
        if (i >= samples) return;
        rec.t_s.push_back(t);
        rec.u(i, 0) = d;
        rec.x(i, kV) = (x[sx::v] - x0[sx::v]) / units::kFoot;
        for (int a = 0; a < 3; ++a)
          rec.x(i, kP + a) = measured ? r.gyro.value[a] - gyro0[a] : x[sx::p + a] - x0[sx::p + a];
        rec.x(i, kPhi) = (measured ? r.ahrs.value[0] : x[sx::phi]) - phi0;
      });
  return rec;
}

ParametrizedLinearModel eq_7_17_model() {
  ParametrizedLinearModel m;
  m.states = 4, m.inputs = 1;
  m.build = [](const Eigen::VectorXd& a, Eigen::MatrixXd& A, Eigen::MatrixXd& B) {
    A << a(0), a(1), 32.070, a(2),  //
        a(3), -5.6, 0.0, a(4),      //
        0.0, 1.0, 0.0, 0.0524,      //
        a(5), a(6), 0.0, -1.838;
    B << a(7), 25.6, 0.0, 0.0;
  };
  return m;
}

ParametrizedLinearModel eq_7_18_model() {
  ParametrizedLinearModel m;
  m.states = 3, m.inputs = 1;
  m.build = [](const Eigen::VectorXd& a, Eigen::MatrixXd& A, Eigen::MatrixXd& B) {
    A << a(0), a(1), a(2),  //
        a(3), a(4), 0.0,    //
        a(5), 0.0, a(6);
    B << a(7), a(8), 0.0;
  };
  return m;
}

OutputErrorFit fit_table_7_3(const StepRecord& s) {
  Eigen::MatrixXd measured(s.x.rows(), 4);
  measured << s.x.col(kV), s.x.col(kP), s.x.col(kPhi), s.x.col(kR);
  return fit_output_error(eq_7_17_model(), Eigen::VectorXd::Zero(8), s.t_s, s.u, measured, {0, 1, 2}, {1.0, 1.0, 1.0});
}

OutputErrorFit fit_table_7_4(const StepRecord& s) {
  Eigen::MatrixXd measured(s.x.rows(), 3);
  measured << s.x.col(kP), s.x.col(kQ), s.x.col(kR);
  Eigen::VectorXd a0 = Eigen::VectorXd::Zero(9);
  a0(0) = -5.6, a0(4) = -2.772, a0(6) = -1.838, a0(8) = -14.716;
  return fit_output_error(eq_7_18_model(), a0, s.t_s, s.u, measured, {0, 1, 2}, {1.0, 1.0, 1.0});
}

}  // namespace helisim::flight_test
