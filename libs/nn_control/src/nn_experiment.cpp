#include "helisim/nn_control/nn_experiment.hpp"

#include <cmath>
#include <random>
#include <vector>

namespace helisim {

double nn_experiment_pitch_command(const NnExperimentOptions& o, double t_s) {
  if (t_s < o.doublet_start_s) return 0.0;
  const double phase = std::fmod(t_s - o.doublet_start_s, o.doublet_period_s);
  if (phase < o.doublet_half_width_s) return o.doublet_amplitude_rad_s;
  if (phase < 2.0 * o.doublet_half_width_s) return -o.doublet_amplitude_rad_s;
  return 0.0;
}

NnExperimentResult run_nn_experiment(const Model& nominal, const Environment& env, const TrimResult& hover_trim,
                                     const LinearModel& hover, const NnControllerConfig& config,
                                     const NnExperimentOptions& o,
                                     const std::function<void(double, const StateVector&, const NnControllerState&)>&
                                         trace) {
  NnControllerConfig c = config;
  c.model = inversion_model_from_linear(hover, o.diagonal_only, o.model_scale, o.quasi_steady_rotor);
  c.actuator_time_constant_s = o.pch ? o.actuator_time_constant_s * o.pch_model_error : 0.0;
  c.actuator_delay_s = o.pch ? o.actuator_delay_s * o.pch_model_error : 0.0;
  NnControllerState s = initial_nn_controller_state(c);
  nn_set_enabled(s, o.nn_enabled);

  // The flown aircraft: the nominal one with a payload at the CG (mass and inertias scaled), started in its own trim.
  Model plant = nominal;
  plant.mass_kg *= o.payload_mass_ratio;
  plant.ix *= o.payload_mass_ratio, plant.iy *= o.payload_mass_ratio, plant.iz *= o.payload_mass_ratio;
  plant.ixz *= o.payload_mass_ratio;
  StateVector x = hover_trim.state;
  ControlVector actuator = hover_trim.controls;
  if (o.payload_mass_ratio != 1.0) {
    TrimTarget target;
    target.altitude_m = -hover_trim.state[sx::down];
    const TrimResult t = trim(plant, env, target);
    if (t.converged) x = t.state, actuator = t.controls;
  }

  std::mt19937 rng(o.seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const int delay_n = static_cast<int>(std::lround(o.actuator_delay_s / o.dt_s));
  std::vector<ControlVector> line(delay_n + 1, actuator);
  int head = 0;
  Eigen::Vector3d gust = Eigen::Vector3d::Zero();
  Environment e = env;
  NnSetpoint sp;
  sp.mode = NnMode::kRate;
  sp.position_ned_m = hover_trim.state.segment<3>(sx::north);

  NnExperimentResult r;
  const long steps = std::lround(o.duration_s / o.dt_s);
  const long last_minute = std::max(0L, steps - std::lround(60.0 / o.dt_s));
  long counted = 0, counted_last = 0;
  Eigen::Vector3d sum2 = Eigen::Vector3d::Zero(), sum2_rate = Eigen::Vector3d::Zero(),
                  sum2_last = Eigen::Vector3d::Zero();
  for (long k = 0; k < steps; ++k) {
    const double t = k * o.dt_s;
    NnMeasurement m = nn_measurement_from_state(x);
    for (int i = 0; i < 3; ++i) {
      m.rate_rad_s[i] += o.gyro_bias_rad_s[i] + o.gyro_noise_rad_s * gauss(rng);
      m.euler_rad[i] += o.attitude_bias_rad[i] + o.attitude_noise_rad * gauss(rng);
      m.velocity_body_m_s[i] += o.velocity_noise_m_s * gauss(rng);
      m.position_ned_m[i] += o.position_noise_m * gauss(rng);
    }
    sp.rate_rad_s = Eigen::Vector3d(0.0, nn_experiment_pitch_command(o, t), 0.0);
    const ControlVector u = nn_control_update(c, s, m, sp, o.dt_s);

    if (trace) trace(t, x, s);
    // Tracking against the truth: the controller's filtered (hedged) command of this sample vs the true rate.
    const Eigen::Vector3d omega(x[sx::p], x[sx::q], x[sx::r]);
    const Eigen::Vector3d err = s.rate_ref_rad_s - omega;
    if (t >= o.doublet_start_s) {
      sum2 += err.cwiseAbs2();
      sum2_rate += omega.cwiseAbs2();
      ++counted;
      r.peak_error_rad_s = r.peak_error_rad_s.cwiseMax(err.cwiseAbs());
      if (k >= last_minute) sum2_last += err.cwiseAbs2(), ++counted_last;
    }
    r.max_w_norm = std::max(r.max_w_norm, s.w.norm());
    r.max_v_norm = std::max(r.max_v_norm, s.v.norm());
    r.max_roll_deviation_rad = std::max(r.max_roll_deviation_rad, std::abs(x[sx::phi] - hover_trim.state[sx::phi]));
    r.max_height_deviation_m = std::max(r.max_height_deviation_m, std::abs(x[sx::down] - hover_trim.state[sx::down]));

    // Actuators: pure delay, then a first-order lag (exact discretization).
    line[head] = u;
    head = (head + 1) % static_cast<int>(line.size());
    const ControlVector& delayed = line[head];
    actuator += (1.0 - std::exp(-o.dt_s / std::max(o.actuator_time_constant_s, 1e-9))) * (delayed - actuator);

    // Gusts: first-order Gauss-Markov with the given RMS.
    const double a = std::exp(-o.dt_s / o.gust_time_constant_s);
    for (int i = 0; i < 3; ++i) gust[i] = a * gust[i] + o.gust_rms_m_s * std::sqrt(1.0 - a * a) * gauss(rng);
    e.gust_body_m_s = gust;
    step_rk4(plant, actuator, e, o.dt_s, 1, x);
    if (!x.allFinite() || std::abs(x[sx::phi]) > 1.2 || std::abs(x[sx::theta]) > 1.2 || !s.w.allFinite() ||
        !s.v.allFinite()) {
      r.finite = false;
      r.diverged_at_s = t;
      break;
    }
  }
  if (counted > 0) {
    r.tracking_rms_rad_s = (sum2 / counted).cwiseSqrt();
    r.rate_rms_rad_s = (sum2_rate / counted).cwiseSqrt();
  }
  if (counted_last > 0) r.last_minute_tracking_rms_rad_s = (sum2_last / counted_last).cwiseSqrt();
  r.final_w_norm = s.w.norm();
  r.final_v_norm = s.v.norm();
  r.saturated_steps = s.saturated_steps;
  r.weight_clamps = s.weight_clamps;
  r.rejected = s.rejected_measurements;
  return r;
}

}  // namespace helisim
