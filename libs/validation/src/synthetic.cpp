#include "helisim/validation/synthetic.hpp"

#include <algorithm>
#include <cmath>

#include "helisim/flight_model/constants.hpp"
#include "helisim/hover_control/hover_controller.hpp"
#include "helisim/plant/plant.hpp"

namespace helisim::validation {

FlightRecord generate_record(const VehicleConfig& truth_base, const ExtensionValues& truth, const SyntheticSettings& s,
                             std::string* error) {
  constexpr double kDt = 0.01;
  FlightRecord rec;
  plant::PlantModel plant;
  try {
    plant = plant::build_plant(apply_extension(truth_base, truth), kDt);
  } catch (const InputError& e) {
    if (error) *error = std::string("truth configuration: ") + e.what();
    return rec;
  }
  TrimTarget target;
  target.altitude_m = s.height_agl_m;  // over the flat ground at NED down = 0
  const plant::PlantTrim tr = plant::trim(plant, target);
  if (!tr.trim.converged) {
    if (error) *error = "truth model does not trim: " + tr.trim.message;
    return rec;
  }
  // The pilot: an LQR on the truth's airframe in the trim's air, softer than the default autopilot.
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
  const auto design = design_hover_controller(plant.airframe, tr.env, tr.trim, pc, error);
  if (!design) return rec;
  HoverControllerState pilot = initial_hover_controller_state(*design);

  random::NormalRng rng(random::stream_seed(s.seed, 0));

  // Excitation: per axis a doublet and a sine dwell, the axes one after another.
  std::vector<InputSignal> signals;
  const double amp[] = {0.015, 0.012, 0.012, 0.02};  // rad: coll_mr, b1, a1, coll_tr
  double t = s.steady_s;
  const int order[] = {cx::a1, cx::b1, cx::coll_tr, cx::coll_mr};
  int moved = 0;
  for (int c = 0; c < kControlCount; ++c) moved += s.excited[c] && !s.held[c];
  const double slot = (s.duration_s - s.steady_s - 1.0) / std::max(1, moved * ((s.doublets ? 1 : 0) + (s.sine_dwells ? 1 : 0)));
  for (int c : order) {
    if (!s.excited[c] || s.held[c]) continue;
    const double a = amp[c] * s.excitation_scale * (c == cx::coll_mr ? s.collective_excitation_scale : 1.0) *
                     (0.7 + 0.6 * rng.uniform());
    if (s.doublets) {
      InputSignal d;
      d.kind = InputSignal::Kind::kDoublet;
      d.channel = c;
      d.amplitude_rad = a;
      d.start_s = t;
      d.width_s = std::min(0.3 + 0.5 * rng.uniform(), slot / 3.0);
      signals.push_back(d);
      t += slot;
    }
    if (s.sine_dwells) {
      InputSignal w;
      w.kind = InputSignal::Kind::kSine;
      w.channel = c;
      w.amplitude_rad = 0.7 * a;
      w.start_s = t;
      w.freq0_hz = 0.5 + 1.5 * rng.uniform();
      w.width_s = std::max(1.0, std::floor(0.7 * slot * w.freq0_hz) / w.freq0_hz);
      signals.push_back(w);
      t += slot;
    }
  }

  const double sig_rate = 0.005 * s.noise_scale, sig_att = 0.002 * s.noise_scale, sig_vel = 0.03 * s.noise_scale;
  plant::PlantState st;
  plant::reset(plant, st, tr.trim.state, tr.trim.controls, random::stream_seed(s.seed, 1));
  const int steps = static_cast<int>(std::round(s.duration_s / kDt));
  const int every = std::max(1, static_cast<int>(std::round(1.0 / (s.sample_hz * kDt))));
  for (int c = 0; c < kChannelCount; ++c) rec.present[c] = c <= ch::psi || c == ch::h_agl;
  ControlVector cmd = tr.trim.controls, pilot_cmd = tr.trim.controls;
  // The pilot's hands: a first-order lag of 0.05 s on the loop's command (a human does not move at 100 Hz).
  const double hands = std::exp(-kDt / 0.05);
  const int preroll = static_cast<int>(std::round(s.preroll_s / kDt));
  for (int k = -preroll; k <= steps; ++k) {
    const double tk = k * kDt;
    const Eigen::Vector3d& rates = st.gyro_rad_s;
    std::array<double, kChannelCount> y{};
    y[ch::u] = st.x[sx::u] + sig_vel * rng.normal();
    y[ch::v] = st.x[sx::v] + sig_vel * rng.normal();
    y[ch::w] = st.x[sx::w] + sig_vel * rng.normal();
    y[ch::p] = rates[0] + sig_rate * rng.normal();
    y[ch::q] = rates[1] + sig_rate * rng.normal();
    y[ch::r] = rates[2] + sig_rate * rng.normal();
    y[ch::phi] = st.x[sx::phi] + sig_att * rng.normal();
    y[ch::theta] = st.x[sx::theta] + sig_att * rng.normal();
    y[ch::psi] = st.x[sx::psi] + sig_att * rng.normal();
    y[ch::h_agl] = -st.x[sx::down];
    HoverMeasurement m;
    m.u = y[ch::u], m.v = y[ch::v], m.w = y[ch::w];
    m.p = y[ch::p], m.q = y[ch::q], m.r = y[ch::r];
    m.phi = y[ch::phi], m.theta = y[ch::theta], m.psi = y[ch::psi];
    m.north = st.x[sx::north], m.east = st.x[sx::east], m.down = st.x[sx::down];
    HoverSetpoint sp;
    sp.down_m = tr.trim.state[sx::down];
    pilot_cmd = hands * pilot_cmd + (1.0 - hands) * hover_control_update(*design, pilot, m, sp);
    cmd = pilot_cmd;
    for (const auto& sig : signals) cmd[sig.channel] += sig.value(tk);
    for (int i = 0; i < kControlCount; ++i)
      if (s.held[i]) cmd[i] = tr.trim.controls[i];
    if (k >= 0 && k % every == 0) {
      rec.time_s.push_back(tk);
      for (int i = 0; i < kControlCount; ++i) rec.input_rad[i].push_back(cmd[i]);
      for (int c = 0; c < kChannelCount; ++c)
        if (rec.present[c]) rec.output[c].push_back(y[c]);
    }
    plant::step(plant, st, cmd);
    if (st.diverged || st.x.segment<3>(sx::p).cwiseAbs().maxCoeff() > 3.0 ||
        std::abs(st.x[sx::phi]) > 0.8 || std::abs(st.x[sx::theta]) > 0.8 || -st.x[sx::down] < 0.2) {
      if (error) *error = "the synthetic flight left the hover envelope (|rate| > 3 rad/s, |attitude| > 0.8 rad or CG below 0.2 m) at " + std::to_string(tk) + " s";
      return FlightRecord{};
    }
  }
  if (error) error->clear();
  return rec;
}

ExtensionValues draw_effect(Effect effect, const VehicleConfig& base, random::NormalRng& rng) {
  auto range = [&](double lo, double hi) { return lo + (hi - lo) * rng.uniform(); };
  auto either = [&](double lo1, double hi1, double lo2, double hi2) {
    return rng.uniform() < 0.5 ? range(lo1, hi1) : range(lo2, hi2);
  };
  auto sign = [&]() { return rng.uniform() < 0.5 ? -1.0 : 1.0; };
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
      v[ep::k_mr] *= either(0.6, 0.8, 1.2, 1.4);
      v[ep::k_beta] *= either(0.6, 0.8, 1.2, 1.4);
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
    // Away from the base's k = 1 on both sides: weaker and stronger than the image source.
    case Effect::kGroundEffect: v[ep::ground_effect_gain] = either(0.1, 0.4, 1.6, 2.5); break;
    case Effect::kWind: {
      const double speed = range(2.0, 5.0), toward = range(0.0, kTwoPi);
      v[ep::wind_north_m_s] = speed * std::cos(toward);
      v[ep::wind_east_m_s] = speed * std::sin(toward);
      break;
    }
    case Effect::kControlPhase: v[ep::control_phase_deg] = sign() * range(10.0, 30.0); break;
    case Effect::kInputScale:
      for (int i = 0; i < kControlCount; ++i) v[ep::input_scale_coll_mr + i] = either(0.7, 0.85, 1.15, 1.3);
      break;
    case Effect::kSensorScale:
      for (int i = 0; i < 3; ++i) v[ep::gyro_scale_p + i] = sign() * range(0.08, 0.2);
      break;
    // A governor set off nominal, or a droop it does not correct: 4-10 % either way.
    case Effect::kRotorSpeed: v[ep::rotor_speed_rad_s] *= either(0.90, 0.96, 1.04, 1.10); break;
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
