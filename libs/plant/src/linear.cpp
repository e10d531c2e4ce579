// The plant about a trim: its airframe linearized in air and ground effect that follow the state, and its actuators'
// linear chain (plant.hpp, linearize() and frequency_response()).
#include <Eigen/Dense>
#include <complex>

#include "helisim/plant/plant.hpp"
#include "helisim/flight_model/constants.hpp"

namespace helisim::plant {

namespace {

constexpr double kHeightStateRadii = 4.0;

/// The actuators as a linear system from the command (after the damper) to the rotor: block diagonal over the
/// channels, with the damper's washout handled by the caller.
struct LinearChain {
  Eigen::MatrixXd a, b, c, d;          // z' = a z + b in, u = c z + d in
  std::vector<const char*> names;
};

enum class ChainState { kDelay, kServo, kServoRate };

const char* chain_name(ChainState kind, int channel) {
  static const char* names[3][kControlCount] = {
      {"delay_coll_mr", "delay_b1", "delay_a1", "delay_coll_tr"},
      {"servo_coll_mr", "servo_b1", "servo_a1", "servo_coll_tr"},
      {"servo_rate_coll_mr", "servo_rate_b1", "servo_rate_a1", "servo_rate_coll_tr"}};
  return names[static_cast<int>(kind)][channel];
}

LinearChain actuator_chain(const actuators::ActuatorSuiteConfig& act) {
  // One channel at a time: the Pade delay in series with the servo, then placed on the diagonal.
  std::vector<Eigen::MatrixXd> as, bs, cs;
  std::vector<double> ds;
  LinearChain out;
  for (int i = 0; i < kControlCount; ++i) {
    Eigen::MatrixXd a1(0, 0), b1(0, 1), c1(1, 0);
    double d1 = 1.0;
    const auto& s = act.servo[i];
    if (act.enabled && s.delay_s > 0.0) {
      a1 = Eigen::MatrixXd::Constant(1, 1, -2.0 / s.delay_s);
      b1 = Eigen::MatrixXd::Constant(1, 1, 2.0 / s.delay_s);
      c1 = Eigen::MatrixXd::Constant(1, 1, 2.0);
      d1 = -1.0;
      out.names.push_back(chain_name(ChainState::kDelay, i));
    }
    Eigen::MatrixXd a2(0, 0), b2(0, 1), c2(1, 0);
    double d2 = 1.0;
    if (act.enabled && s.order == actuators::LagOrder::kFirst) {
      a2 = Eigen::MatrixXd::Constant(1, 1, -1.0 / s.time_constant_s);
      b2 = Eigen::MatrixXd::Constant(1, 1, 1.0 / s.time_constant_s);
      c2 = Eigen::MatrixXd::Constant(1, 1, 1.0);
      d2 = 0.0;
      out.names.push_back(chain_name(ChainState::kServo, i));
    } else if (act.enabled && s.order == actuators::LagOrder::kSecond) {
      const double wn = s.natural_frequency_rad_s, z = s.damping_ratio;
      a2.resize(2, 2);
      a2 << 0.0, 1.0, -wn * wn, -2.0 * z * wn;
      b2.resize(2, 1);
      b2 << 0.0, wn * wn;
      c2.resize(1, 2);
      c2 << 1.0, 0.0;
      d2 = 0.0;
      out.names.push_back(chain_name(ChainState::kServo, i));
      out.names.push_back(chain_name(ChainState::kServoRate, i));
    }
    // Series: delay (1) then servo (2).
    const int n1 = static_cast<int>(a1.rows()), n2 = static_cast<int>(a2.rows());
    Eigen::MatrixXd a = Eigen::MatrixXd::Zero(n1 + n2, n1 + n2), b(n1 + n2, 1), c(1, n1 + n2);
    a.topLeftCorner(n1, n1) = a1;
    a.bottomRightCorner(n2, n2) = a2;
    a.bottomLeftCorner(n2, n1) = b2 * c1;
    b.topRows(n1) = b1;
    b.bottomRows(n2) = b2 * d1;
    c.leftCols(n1) = d2 * c1;
    c.rightCols(n2) = c2;
    as.push_back(a), bs.push_back(b), cs.push_back(c), ds.push_back(d2 * d1);
  }
  int m = 0;
  for (const auto& a : as) m += static_cast<int>(a.rows());
  out.a = Eigen::MatrixXd::Zero(m, m);
  out.b = Eigen::MatrixXd::Zero(m, kControlCount);
  out.c = Eigen::MatrixXd::Zero(kControlCount, m);
  out.d = Eigen::MatrixXd::Zero(kControlCount, kControlCount);
  for (int i = 0, at = 0; i < kControlCount; ++i) {
    const int k = static_cast<int>(as[i].rows());
    out.a.block(at, at, k, k) = as[i];
    out.b.block(at, i, k, 1) = bs[i];
    out.c.block(i, at, 1, k) = cs[i];
    out.d(i, i) = ds[i];
    at += k;
  }
  return out;
}

/// Exact transfer function of channel i's actuator at s = jw: e^{-sT} times the servo's lag.
std::complex<double> channel_response(const actuators::ActuatorSuiteConfig& act, int i, std::complex<double> s) {
  if (!act.enabled) return 1.0;
  const auto& servo = act.servo[i];
  std::complex<double> h = std::exp(-s * servo.delay_s);
  if (servo.order == actuators::LagOrder::kFirst) h /= 1.0 + servo.time_constant_s * s;
  if (servo.order == actuators::LagOrder::kSecond) {
    const double wn = servo.natural_frequency_rad_s, z = servo.damping_ratio;
    h *= wn * wn / (s * s + 2.0 * z * wn * s + wn * wn);
  }
  return h;
}

LinearModel airframe_linear(const PlantModel& m, const PlantTrim& t) {
  const double vi = t.trim.outputs.inflow_mr_m_s;
  return linearize(
      airframe_states(m, t),
      [&](const StateVector& x, const ControlVector& u, StateVector& xdot) { steady_derivatives(m, x, u, vi, xdot); },
      t.trim.state, t.rotor_controls);
}

Eigen::MatrixXd linkage_of(const actuators::ActuatorSuiteConfig& act) {
  const actuators::LinkageMatrix l = actuators::linkage_matrix(act);
  Eigen::MatrixXd out(kControlCount, kControlCount);
  for (int i = 0; i < kControlCount; ++i)
    for (int j = 0; j < kControlCount; ++j) out(i, j) = l[i][j];
  return out;
}

int position_of_r(const StateSelection& s) {
  for (int i = 0; i < s.count; ++i)
    if (s.index[i] == sx::r) return i;
  return -1;
}

}  // namespace

StateSelection airframe_states(const PlantModel& m, const PlantTrim& t) {
  // In ground effect the thrust depends on the height: the vertical position joins the states (the heave's spring),
  // with the hub within 4 R of the ground (T_IGE/T_OGE - 1 > 0.4 %; above, the spring is slower than any mode).
  StateSelection states = analysis_states(m.airframe.options);
  const double z = t.ground.hub_height_agl_m, radius = m.airframe.main_rotor.radius_m;
  if (m.config.sections.ground_effect.enabled && std::isfinite(z) && z < kHeightStateRadii * radius) {
    states.index[states.count] = sx::down;
    states.name[states.count] = "down";
    ++states.count;
  }
  return states;
}

void steady_derivatives(const PlantModel& m, const StateVector& x, const ControlVector& u, double vi, StateVector& xdot) {
  Environment env = m.still_air;
  const GroundReading g = ground_effect(m, x, env, vi);
  const double altitude = std::isfinite(g.hub_height_agl_m) ? g.hub_height_agl_m : -x[sx::down];
  const auto& w = m.config.sections.wind.steady;
  const double toward = w.direction_from_rad + kPi, speed = disturbances::shear_speed_m_s(w, altitude);
  env.wind_ned_m_s = Eigen::Vector3d(speed * std::cos(toward), speed * std::sin(toward), w.vertical_m_s);
  // The ground effect in the air of this state (the washout sees the air speed relative to this wind).
  env.ground_effect_thrust_ratio = ground_effect(m, x, env, vi).ratio;
  derivatives(m.airframe, x, u, env, xdot);
}

LinearModel linearize(const PlantModel& m, const PlantTrim& t) {
  const LinearModel air = airframe_linear(m, t);
  const auto& act = m.config.sections.actuators;
  const LinearChain chain = actuator_chain(act);
  const int n = air.states.count, mc = static_cast<int>(chain.a.rows());
  const bool damper = act.yaw_damper.enabled;
  const bool washout = damper && act.yaw_damper.washout_time_constant_s > 0.0;
  const int total = n + mc + (washout ? 1 : 0);
  if (total > StateSelection::kCapacity) throw InputError("linearize: more states than a linear model holds");
  // The damper: in = c + e_TR kd (sign r - lp), kd = -K (its authority is a large-signal limit).
  const double kd = damper ? -act.yaw_damper.gain_rad_per_rad_s : 0.0, sign = m.yaw_rate_feedback_sign;
  Eigen::MatrixXd mx = Eigen::MatrixXd::Zero(kControlCount, n), mlp = Eigen::MatrixXd::Zero(kControlCount, 1);
  const int r = position_of_r(air.states);
  if (damper && r >= 0) mx(cx::coll_tr, r) = kd * sign;
  if (washout) mlp(cx::coll_tr, 0) = -kd;
  LinearModel out;
  out.states = air.states;
  out.F = Eigen::MatrixXd::Zero(total, total);
  out.G = Eigen::MatrixXd::Zero(total, kControlCount);
  const Eigen::MatrixXd gd = air.G * chain.d;
  out.F.topLeftCorner(n, n) = air.F + gd * mx;
  out.F.block(0, n, n, mc) = air.G * chain.c;
  out.F.block(n, 0, mc, n) = chain.b * mx;
  out.F.block(n, n, mc, mc) = chain.a;
  // The commands reach the servos through the linkage.
  const Eigen::MatrixXd link = linkage_of(act);
  out.G.topRows(n) = gd * link;
  out.G.block(n, 0, mc, kControlCount) = chain.b * link;
  for (int i = 0; i < mc; ++i) {
    out.states.index[n + i] = -1;
    out.states.name[n + i] = chain.names[i];
  }
  if (washout) {
    const double tau = act.yaw_damper.washout_time_constant_s;
    const int w = n + mc;
    out.F.block(0, w, n, 1) = gd * mlp;
    out.F.block(n, w, mc, 1) = chain.b * mlp;
    if (r >= 0) out.F(w, r) = sign / tau;
    out.F(w, w) = -1.0 / tau;
    out.states.index[w] = -1;
    out.states.name[w] = "damper_washout";
  }
  out.states.count = total;
  return out;
}

FrequencyResponse frequency_response(const PlantModel& m, const PlantTrim& t, int control, int state_position,
                                     const std::vector<double>& freq, double extra_delay_s) {
  const LinearModel air = airframe_linear(m, t);
  const auto& act = m.config.sections.actuators;
  const int n = air.states.count, r = position_of_r(air.states);
  const Eigen::MatrixXcd f = air.F.cast<std::complex<double>>(), g = air.G.cast<std::complex<double>>();
  const Eigen::VectorXcd link = linkage_of(act).col(control).cast<std::complex<double>>();
  std::vector<std::complex<double>> h(freq.size());
  for (std::size_t k = 0; k < freq.size(); ++k) {
    const std::complex<double> s(0.0, freq[k]);
    Eigen::VectorXcd d(kControlCount);
    for (int i = 0; i < kControlCount; ++i) d[i] = channel_response(act, i, s);
    // (sI - F - G D e_TR W kd sign e_r^T) x = G D e_control, W the washout s tau / (1 + s tau) (1 without one).
    Eigen::MatrixXcd a = s * Eigen::MatrixXcd::Identity(n, n) - f;
    if (act.yaw_damper.enabled && r >= 0) {
      const double tau = act.yaw_damper.washout_time_constant_s;
      const std::complex<double> washout = tau > 0.0 ? s * tau / (1.0 + s * tau) : std::complex<double>(1.0);
      const std::complex<double> loop = -act.yaw_damper.gain_rad_per_rad_s * m.yaw_rate_feedback_sign * washout;
      a.col(r) -= g.col(cx::coll_tr) * d[cx::coll_tr] * loop;
    }
    const Eigen::VectorXcd x = a.partialPivLu().solve(g * d.asDiagonal() * link);
    h[k] = x[state_position] * std::exp(-s * extra_delay_s);
  }
  return to_bode(freq, h);
}

}  // namespace helisim::plant
