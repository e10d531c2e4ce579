#pragma once
/// @file analysis.hpp
/// What a flight-dynamics engineer runs on the model: trim, linearization by central differences (Eq. 2.2),
/// modes, frequency response, and the scripted inputs of time histories (flown by libs/plant). Every function works on copies of the state and calls
/// the one pure derivatives() function; nothing pauses or mutates a running simulation.

#include <complex>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "helisim/flight_model/model.hpp"

namespace helisim {

/// Steady flight condition to trim for. Velocities are relative to the earth, resolved in the heading frame.
struct TrimTarget {
  double forward_m_s = 0.0;   ///< along the heading
  double sideward_m_s = 0.0;  ///< to the right of the heading
  double climb_m_s = 0.0;     ///< up
  double heading_rad = 0.0;
  double altitude_m = 0.0;    ///< height of the CG, sets the position state only
};

struct TrimResult {
  bool converged = false;
  double residual = 0.0;  ///< max |xdot| over the trimmed derivatives, accelerations in m/s^2 and rad/s^2
  int iterations = 0;
  StateVector state = StateVector::Zero();
  ControlVector controls = ControlVector::Zero();
  ModelOutputs outputs;
  std::string message;    ///< why it failed, empty on success
};

/// Controls and attitudes that zero all forces and moments (and the rotor-state derivatives) at the target.
/// Newton's method with a finite-difference Jacobian and a backtracking line search; bounded iterations.
TrimResult trim(const Model& model, const Environment& env, const TrimTarget& target);

/// Linear model xdot = F x + G u about an operating point, in the analysis states of the model's options.
struct LinearModel {
  StateSelection states;
  Eigen::MatrixXd F;  ///< SI: rows/columns in m/s, rad/s, rad
  Eigen::MatrixXd G;  ///< SI: per rad of control
};

/// F and G by central differences about (x0, u0), Eq. 2.2: F_ij = (f_i(x0 + h e_j) - f_i(x0 - h e_j)) / 2h.
LinearModel linearize(const Model& model, const Environment& env, const StateVector& x0, const ControlVector& u0);

/// xdot = f(x, u) of a system whose states are the airframe's: derivatives() in a fixed environment, or a plant's
/// airframe in air and ground effect that follow the state (libs/plant).
using DerivativeFunction = std::function<void(const StateVector& x, const ControlVector& u, StateVector& xdot)>;

/// The same central differences of any such f, over `states` (every entry an airframe state).
LinearModel linearize(const StateSelection& states, const DerivativeFunction& f, const StateVector& x0,
                      const ControlVector& u0);

struct Mode {
  std::complex<double> eigenvalue;
  double damping = 0.0;         ///< -Re/|lambda|
  double frequency_rad_s = 0.0; ///< |lambda|
  std::string name;             ///< heave, yaw, pitch, roll, longitudinal_oscillation, ..., see classify in .cpp
};

/// Eigenvalues of F (Eigen), sorted by frequency, each named from its eigenvector.
std::vector<Mode> modes(const LinearModel& linear);

struct FrequencyResponse {
  std::vector<double> freq_rad_s, gain_db, phase_deg;
};

/// H(jw) = e_out^T (jw I - F)^-1 G e_in * exp(-jw delay), phase unwrapped from the lowest frequency.
FrequencyResponse frequency_response(const LinearModel& linear, int control, int state_position,
                                     const std::vector<double>& freq_rad_s, double delay_s = 0.0);

/// Gain [dB] and phase [deg] of complex responses H(j w_k), the phase unwrapped from the lowest frequency.
FrequencyResponse to_bode(const std::vector<double>& freq_rad_s, const std::vector<std::complex<double>>& h);

/// Logarithmically spaced frequencies.
std::vector<double> log_frequencies(double lo_rad_s, double hi_rad_s, int count);

/// A control deviation as a function of time (rad).
struct InputSignal {
  enum class Kind { kStep, kDoublet, kSine, kChirp } kind = Kind::kStep;
  int channel = cx::b1;
  double amplitude_rad = 0.0;
  double start_s = 0.0;
  double width_s = 1.0;      ///< doublet half-width, or duration of sine/chirp (step: unused)
  double freq0_hz = 0.0;     ///< sine frequency, chirp start frequency
  double freq1_hz = 0.0;     ///< chirp end frequency
  double value(double t_s) const;
};

/// Parses "step|doublet:CHANNEL:AMPLITUDE_RAD:START_S:WIDTH_S", "sine:CHANNEL:AMP:START_S:DURATION_S:FREQ_HZ",
/// "chirp:CHANNEL:AMP:START_S:DURATION_S:F0_HZ:F1_HZ". Empty error string on success.
std::string parse_input_signal(const std::string& text, InputSignal& out);

/// A tabulated deviation history (time, four controls), linearly interpolated, held after its end.
struct InputTable {
  std::vector<double> time_s;
  std::vector<ControlVector, Eigen::aligned_allocator<ControlVector>> deviation;
  ControlVector value(double t_s) const;
};

}  // namespace helisim
