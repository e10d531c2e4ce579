#include "helisim/validation/synthetic.hpp"

#include <cmath>
#include <random>

#include "helisim/analysis/analysis.hpp"
#include "helisim/hover_control/hover_controller.hpp"

namespace helisim::validation {

FlightRecord generate_record(const ParameterSet& truth_base, const ModelOptions& options, const ExtensionValues& truth,
                             const SyntheticSettings& s, std::string* error) {
  constexpr double kDt = 0.01;
  FlightRecord rec;
  PlantConfig plant = build_plant(truth_base, options, truth, kDt);
  TrimTarget target;
  target.altitude_m = s.height_agl_m;
  // Trimmed in the ground effect of the start height; plant_step follows the height from there.
  plant.env.ground_effect_thrust_ratio = plant_ground_effect_ratio(plant, s.height_agl_m);
  const TrimResult tr = trim(plant.model, plant.env, target);
  if (!tr.converged) {
    if (error) *error = "truth model does not trim: " + tr.message;
    return rec;
  }
  // The pilot: an LQR on the aircraft as it is without the hidden wrappers, softer than the default autopilot.
  const Model pilot_model = build_model(apply_to_parameters(truth_base, truth), options);
  HoverControllerConfig pc;
  pc.dt_s = kDt;
  // A low-bandwidth pilot (cheap states, dear controls), so that the loop tolerates the delays of Table 7.2.
  pc.max_attitude_rad = 0.3;
  pc.max_roll_pitch_rate_rad_s = 3.0;
  pc.max_yaw_rate_rad_s = 2.0;
  pc.max_horizontal_position_m = 5.0;
  pc.max_vertical_position_m = 2.0;
  pc.max_horizontal_speed_m_s = 3.0;
  pc.max_vertical_speed_m_s = 1.0;
  pc.max_heading_rad = 0.3;
  pc.max_cyclic_rad = 0.01;
  pc.max_collective_rad = 0.02;
  pc.max_tail_rotor_rad = 0.03;
  const auto design = design_hover_controller(pilot_model, plant.env, trim(pilot_model, plant.env, target), pc, error);
  if (!design) return rec;
  HoverControllerState pilot = initial_hover_controller_state(*design);

  std::mt19937 rng(s.seed);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::normal_distribution<double> gauss(0.0, 1.0);

  // Excitation: per axis a doublet and a sine dwell, the axes one after another.
  std::vector<InputSignal> signals;
  const double amp[] = {0.015, 0.012, 0.012, 0.02};  // rad: coll_mr, b1, a1, coll_tr
  double t = s.steady_s;
  const int order[] = {cx::a1, cx::b1, cx::coll_tr, cx::coll_mr};
  const double slot = (s.duration_s - s.steady_s - 1.0) / ((s.doublets ? 4 : 0) + (s.sine_dwells ? 4 : 0));
  for (int c : order) {
    const double a = amp[c] * s.excitation_scale * (c == cx::coll_mr ? s.collective_excitation_scale : 1.0) *
                     (0.7 + 0.6 * uni(rng));
    if (s.doublets) {
      InputSignal d;
      d.kind = InputSignal::Kind::kDoublet;
      d.channel = c;
      d.amplitude_rad = a;
      d.start_s = t;
      d.width_s = std::min(0.3 + 0.5 * uni(rng), slot / 3.0);
      signals.push_back(d);
      t += slot;
    }
    if (s.sine_dwells) {
      InputSignal w;
      w.kind = InputSignal::Kind::kSine;
      w.channel = c;
      w.amplitude_rad = 0.7 * a;
      w.start_s = t;
      w.freq0_hz = 0.5 + 1.5 * uni(rng);
      w.width_s = std::max(1.0, std::floor(0.7 * slot * w.freq0_hz) / w.freq0_hz);
      signals.push_back(w);
      t += slot;
    }
  }

  const double sig_rate = 0.005 * s.noise_scale, sig_att = 0.002 * s.noise_scale, sig_vel = 0.03 * s.noise_scale;
  PlantState st;
  reset_plant(plant, st, tr.state, tr.controls);
  const int steps = static_cast<int>(std::round(s.duration_s / kDt));
  const int every = std::max(1, static_cast<int>(std::round(1.0 / (s.sample_hz * kDt))));
  for (int c = 0; c < kChannelCount; ++c) rec.present[c] = c <= ch::psi || c == ch::h_agl;
  ControlVector cmd = tr.controls, pilot_cmd = tr.controls;
  // The pilot's hands: a first-order lag of 0.05 s on the loop's command (a human does not move at 100 Hz).
  const double hands = std::exp(-kDt / 0.05);
  const int preroll = static_cast<int>(std::round(s.preroll_s / kDt));
  for (int k = -preroll; k <= steps; ++k) {
    const double tk = k * kDt;
    const Eigen::Vector3d rates = measured_rates(plant, st);
    std::array<double, kChannelCount> y{};
    y[ch::u] = st.x[sx::u] + sig_vel * gauss(rng);
    y[ch::v] = st.x[sx::v] + sig_vel * gauss(rng);
    y[ch::w] = st.x[sx::w] + sig_vel * gauss(rng);
    y[ch::p] = rates[0] + sig_rate * gauss(rng);
    y[ch::q] = rates[1] + sig_rate * gauss(rng);
    y[ch::r] = rates[2] + sig_rate * gauss(rng);
    y[ch::phi] = st.x[sx::phi] + sig_att * gauss(rng);
    y[ch::theta] = st.x[sx::theta] + sig_att * gauss(rng);
    y[ch::psi] = st.x[sx::psi] + sig_att * gauss(rng);
    y[ch::h_agl] = -st.x[sx::down];
    HoverMeasurement m;
    m.u = y[ch::u], m.v = y[ch::v], m.w = y[ch::w];
    m.p = y[ch::p], m.q = y[ch::q], m.r = y[ch::r];
    m.phi = y[ch::phi], m.theta = y[ch::theta], m.psi = y[ch::psi];
    m.north = st.x[sx::north], m.east = st.x[sx::east], m.down = st.x[sx::down];
    HoverSetpoint sp;
    sp.down_m = tr.state[sx::down];
    pilot_cmd = hands * pilot_cmd + (1.0 - hands) * hover_control_update(*design, pilot, m, sp);
    cmd = pilot_cmd;
    for (const auto& sig : signals) cmd[sig.channel] += sig.value(tk);
    if (k >= 0 && k % every == 0) {
      rec.time_s.push_back(tk);
      for (int i = 0; i < kControlCount; ++i) rec.input_rad[i].push_back(cmd[i]);
      for (int c = 0; c < kChannelCount; ++c)
        if (rec.present[c]) rec.output[c].push_back(y[c]);
    }
    st.height_agl_m = -st.x[sx::down];
    plant_step(plant, st, cmd);
    if (!st.x.allFinite() || st.x.segment<3>(sx::p).cwiseAbs().maxCoeff() > 3.0 ||
        std::abs(st.x[sx::phi]) > 0.8 || std::abs(st.x[sx::theta]) > 0.8 || -st.x[sx::down] < 0.2) {
      if (error) *error = "the synthetic flight left the hover envelope (|rate| > 3 rad/s, |attitude| > 0.8 rad or CG below 0.2 m) at " + std::to_string(tk) + " s";
      return FlightRecord{};
    }
  }
  if (error) error->clear();
  return rec;
}

ExtensionValues draw_effect(Effect effect, const ParameterSet& base, std::mt19937& rng) {
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  auto range = [&](double lo, double hi) { return lo + (hi - lo) * uni(rng); };
  auto sign = [&]() { return uni(rng) < 0.5 ? -1.0 : 1.0; };
  ExtensionValues v = nominal_extension(base);
  switch (effect) {
    case Effect::kTimeDelay:
      for (int i = 0; i < kControlCount; ++i) v[ep::delay_coll_mr_s + i] = range(0.03, 0.15);
      break;
    case Effect::kActuatorLag: v[ep::actuator_time_constant_s] = range(0.04, 0.15); break;
    case Effect::kYawDamper: v[ep::yaw_damper_gain_rad_per_rad_s] = range(0.05, 0.2); break;
    case Effect::kPayload:
      v[ep::payload_mass_kg] = range(5.0, 15.0);
      v[ep::payload_cg_shift_aft_m] = range(0.0, 0.08);
      v[ep::payload_cg_shift_down_m] = range(0.0, 0.2);
      break;
    case Effect::kHingeOffset: v[ep::hinge_offset_m] *= range(1.5, 2.5); break;
    case Effect::kFlybarMixing:
      v[ep::k_mr] *= uni(rng) < 0.5 ? range(0.6, 0.8) : range(1.2, 1.4);
      v[ep::k_beta] *= uni(rng) < 0.5 ? range(0.6, 0.8) : range(1.2, 1.4);
      break;
    case Effect::kInertia:
      v[ep::ix_kg_m2] *= range(1.3, 1.8);
      v[ep::iy_kg_m2] *= range(1.3, 1.8);
      v[ep::iz_kg_m2] *= range(1.3, 1.8);
      break;
    case Effect::kSensorFilter: v[ep::sensor_cutoff_hz] = range(2.0, 8.0); break;
    case Effect::kSensorBias:
      for (int i = 0; i < 3; ++i) v[ep::bias_p_rad_s + i] = sign() * range(0.01, 0.03);
      break;
    case Effect::kGroundEffect: v[ep::ground_effect_gain] = range(0.6, 1.5); break;
    case Effect::kWind: {
      const double speed = range(2.0, 5.0), dir = range(0.0, 6.283185307179586);
      v[ep::wind_north_m_s] = speed * std::cos(dir);
      v[ep::wind_east_m_s] = speed * std::sin(dir);
      break;
    }
    default: break;
  }
  return v;
}

void adapt_flight(Effect effect, SyntheticSettings& s) {
  if (effect != Effect::kGroundEffect) return;
  s.height_agl_m = 0.6;
  s.collective_excitation_scale = 2.5;
}

}  // namespace helisim::validation
