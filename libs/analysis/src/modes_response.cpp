#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <sstream>
#include <string_view>

#include "helisim/analysis/analysis.hpp"
#include "helisim/flight_model/constants.hpp"

namespace helisim {

namespace {


/// Names a mode from its participation factors |v_k w_k| (right times left eigenvector entries): a scale-free
/// measure of how much each state takes part in the mode, so velocities, rates and angles compare directly.
std::string classify(const std::complex<double>& eigenvalue, const Eigen::VectorXd& participation,
                     const StateSelection& s) {
  double pitch = 0, roll = 0, yaw = 0, heave = 0, surge = 0, sway = 0, cr_lon = 0, cr_lat = 0, flap = 0, actuator = 0;
  for (int i = 0; i < s.count; ++i) {
    const std::string_view name = s.name[i];
    const double a = participation[i];
    if (s.index[i] < 0) actuator += a;  // a plant's servo, delay or damper state
    else if (name == "u") surge += a;
    else if (name == "v") sway += a;
    else if (name == "w" || name == "down") heave += a;
    else if (name == "q" || name == "theta") pitch += a;
    else if (name == "p" || name == "phi") roll += a;
    else if (name == "r") yaw += a;
    else if (name == "beta_c_cr") cr_lon += a;
    else if (name == "beta_s_cr") cr_lat += a;
    else flap += a;
  }
  const bool oscillatory = std::abs(eigenvalue.imag()) > 1e-9;
  if (oscillatory && std::abs(eigenvalue) < 2.0)
    return surge + pitch >= sway + roll ? "longitudinal_oscillation" : "lateral_oscillation";
  const double best = std::max({pitch, roll, yaw, heave, surge, sway, cr_lon, cr_lat, flap, actuator});
  const double cr = std::max(cr_lon, cr_lat);
  const double body = std::max(pitch, roll);
  if (best == actuator) return "actuator";
  if (best == flap) return "flapping";
  // A control-rotor mode that shares itself with the body's pitch or roll is the coupled "body + control rotor" mode.
  if (cr > 0.1 && body > 0.1)
    return cr_lon >= cr_lat ? "pitch_plus_longitudinal_control_rotor" : "roll_plus_lateral_control_rotor";
  if (best == cr_lon) return "longitudinal_control_rotor";
  if (best == cr_lat) return "lateral_control_rotor";
  if (best == heave) return "heave";
  if (best == yaw) return "yaw";
  if (best == pitch) return oscillatory ? "pitch_oscillation" : "pitch";
  if (best == roll) return oscillatory ? "roll_oscillation" : "roll";
  if (best == surge) return "longitudinal_subsidence";
  return "lateral_subsidence";
}

}  // namespace

std::vector<Mode> modes(const LinearModel& linear) {
  Eigen::EigenSolver<Eigen::MatrixXd> solver(linear.F, true);
  std::vector<Mode> result;
  const Eigen::VectorXcd values = solver.eigenvalues();
  const Eigen::MatrixXcd vectors = solver.eigenvectors();
  const Eigen::MatrixXcd left = vectors.inverse();  // rows: left eigenvectors
  for (int i = 0; i < values.size(); ++i) {
    Eigen::VectorXd participation(values.size());
    for (int k = 0; k < values.size(); ++k) participation[k] = std::abs(vectors(k, i) * left(i, k));
    participation /= std::max(participation.sum(), 1e-300);
    Mode m;
    m.eigenvalue = values[i];
    m.frequency_rad_s = std::abs(values[i]);
    m.damping = m.frequency_rad_s > 0 ? -values[i].real() / m.frequency_rad_s : 1.0;
    m.name = classify(values[i], participation, linear.states);
    result.push_back(m);
  }
  std::sort(result.begin(), result.end(), [](const Mode& a, const Mode& b) {
    if (std::abs(a.frequency_rad_s - b.frequency_rad_s) > 1e-9) return a.frequency_rad_s < b.frequency_rad_s;
    return a.eigenvalue.imag() > b.eigenvalue.imag();
  });
  return result;
}

std::vector<double> log_frequencies(double lo, double hi, int count) {
  std::vector<double> f(count);
  for (int i = 0; i < count; ++i) f[i] = lo * std::pow(hi / lo, count > 1 ? double(i) / (count - 1) : 0.0);
  return f;
}

FrequencyResponse to_bode(const std::vector<double>& freq, const std::vector<std::complex<double>>& h) {
  FrequencyResponse out;
  double previous_phase = 0.0;
  for (std::size_t k = 0; k < freq.size(); ++k) {
    double phase = std::arg(h[k]) * 180.0 / kPi;
    if (k > 0) {  // unwrap
      while (phase - previous_phase > 180.0) phase -= 360.0;
      while (phase - previous_phase < -180.0) phase += 360.0;
    }
    previous_phase = phase;
    out.freq_rad_s.push_back(freq[k]);
    out.gain_db.push_back(20.0 * std::log10(std::max(std::abs(h[k]), 1e-300)));
    out.phase_deg.push_back(phase);
  }
  return out;
}

FrequencyResponse frequency_response(const LinearModel& linear, int control, int state_position,
                                     const std::vector<double>& freq, double delay_s) {
  const int n = linear.states.count;
  const Eigen::MatrixXcd f = linear.F.cast<std::complex<double>>();
  const Eigen::VectorXcd b = linear.G.col(control).cast<std::complex<double>>();
  std::vector<std::complex<double>> h(freq.size());
  for (std::size_t k = 0; k < freq.size(); ++k) {
    const std::complex<double> jw(0.0, freq[k]);
    const Eigen::MatrixXcd a = jw * Eigen::MatrixXcd::Identity(n, n) - f;
    const Eigen::VectorXcd x = a.partialPivLu().solve(b);
    h[k] = x[state_position] * std::exp(-jw * delay_s);
  }
  return to_bode(freq, h);
}

double InputSignal::value(double t) const {
  const double tau = t - start_s;
  switch (kind) {
    case Kind::kStep:
      return tau >= 0.0 ? amplitude_rad : 0.0;
    case Kind::kDoublet:
      if (tau < 0.0 || tau >= 2.0 * width_s) return 0.0;
      return tau < width_s ? amplitude_rad : -amplitude_rad;
    case Kind::kSine:
      if (tau < 0.0 || tau >= width_s) return 0.0;
      return amplitude_rad * std::sin(2.0 * kPi * freq0_hz * tau);
    case Kind::kChirp: {
      if (tau < 0.0 || tau >= width_s) return 0.0;
      // Linear frequency sweep: phase = 2 pi (f0 tau + (f1 - f0) tau^2 / (2 T)).
      const double phase = 2.0 * kPi * (freq0_hz * tau + (freq1_hz - freq0_hz) * tau * tau / (2.0 * width_s));
      return amplitude_rad * std::sin(phase);
    }
  }
  return 0.0;
}

std::string parse_input_signal(const std::string& text, InputSignal& out) {
  std::vector<std::string> parts;
  std::stringstream ss(text);
  for (std::string item; std::getline(ss, item, ':');) parts.push_back(item);
  if (parts.empty()) return "empty input specification";
  const std::string& kind = parts[0];
  std::size_t expected = 0;
  if (kind == "step" || kind == "doublet") {
    out.kind = kind == "step" ? InputSignal::Kind::kStep : InputSignal::Kind::kDoublet;
    expected = kind == "step" ? 4 : 5;
    if (kind == "step" && parts.size() == 5) expected = 5;  // a width on a step is accepted and ignored
  } else if (kind == "sine") {
    out.kind = InputSignal::Kind::kSine;
    expected = 6;
  } else if (kind == "chirp") {
    out.kind = InputSignal::Kind::kChirp;
    expected = 7;
  } else {
    return "unknown input kind '" + kind + "' (step, doublet, sine, chirp)";
  }
  if (parts.size() != expected)
    return "input '" + text + "' has " + std::to_string(parts.size()) + " fields, " + kind + " takes " +
           std::to_string(expected);
  int channel = -1;
  for (int i = 0; i < kControlCount; ++i)
    if (parts[1] == control_names()[i]) channel = i;
  if (channel < 0) return "unknown input channel '" + parts[1] + "' (coll_mr, b1, a1, coll_tr)";
  out.channel = channel;
  std::vector<double> numbers;
  for (std::size_t i = 2; i < parts.size(); ++i) {
    try {
      std::size_t used = 0;
      const double v = std::stod(parts[i], &used);
      if (used != parts[i].size() || !std::isfinite(v)) throw std::invalid_argument(parts[i]);
      numbers.push_back(v);
    } catch (const std::exception&) {
      return "input '" + text + "': field " + std::to_string(i + 1) + " ('" + parts[i] + "') is not a finite number";
    }
  }
  out.amplitude_rad = numbers[0];
  out.start_s = numbers[1];
  if (std::abs(out.amplitude_rad) > 0.5) return "input '" + text + "': amplitude beyond 0.5 rad";
  if (out.start_s < 0.0) return "input '" + text + "': start time is negative";
  if (numbers.size() > 2) {
    out.width_s = numbers[2];
    if (out.width_s <= 0.0) return "input '" + text + "': width/duration must be positive";
  }
  if (numbers.size() > 3) {
    out.freq0_hz = numbers[3];
    if (out.freq0_hz < 0.0) return "input '" + text + "': frequency is negative";
  }
  if (numbers.size() > 4) {
    out.freq1_hz = numbers[4];
    if (out.freq1_hz < 0.0) return "input '" + text + "': frequency is negative";
  }
  return {};
}

ControlVector InputTable::value(double t) const {
  if (time_s.empty()) return ControlVector::Zero();
  if (t <= time_s.front()) return deviation.front();
  if (t >= time_s.back()) return deviation.back();
  const auto it = std::upper_bound(time_s.begin(), time_s.end(), t);
  const std::size_t i = static_cast<std::size_t>(it - time_s.begin());
  const double a = (t - time_s[i - 1]) / (time_s[i] - time_s[i - 1]);
  return (1.0 - a) * deviation[i - 1] + a * deviation[i];
}

}  // namespace helisim
