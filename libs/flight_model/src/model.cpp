#include "helisim/flight_model/model.hpp"

#include <cmath>
#include <sstream>

#include "helisim/flight_model/units.hpp"
#include "helisim/flight_model/constants.hpp"
#include "helisim/flight_model/kinematics.hpp"
#include "helisim/flight_model/check.hpp"

namespace helisim {

namespace {


double sign_abs_square(double x) { return std::abs(x) * x; }

/// Uniform-inflow momentum theory (Eq. 5.1-5.6): solves T = k (w_blade - s v_i) together with
/// v_i^2 = sqrt((vhat^2/2)^2 + (T/(2 rho A))^2) - vhat^2/2,  vhat^2 = v_edge^2 + w_r (w_r - 2 s v_i)
/// by Newton's method on v_i. k = rho * thrust_slope_per_density; s = +1 is momentum theory, s = -1 the thesis's tail
/// rotor, whose induced velocity adds to the blade's inflow angle. No allocation; bounded iterations.
struct ThrustInflow {
  double thrust_n;
  double inflow_m_s;
};

/// g(v_i) = v_i^2 - (sqrt((vhat^2/2)^2 + (T/(2 rho A))^2) - vhat^2/2), whose root is the inflow; and dg/dv_i.
struct InflowEquation {
  double k, w_blade, w_r, v_edge2, two_rho_a, sign;
  void operator()(double vi, double& g, double& dg) const {
    const double thrust = k * (w_blade - sign * vi);
    const double half_vhat2 = 0.5 * (v_edge2 + w_r * (w_r - 2.0 * sign * vi));
    const double y = thrust / two_rho_a;
    const double s = std::sqrt(half_vhat2 * half_vhat2 + y * y);
    g = vi * vi - (s - half_vhat2);
    const double dx = -sign * w_r, dy = -sign * k / two_rho_a;
    dg = 2.0 * vi - ((s > 0.0 ? (half_vhat2 * dx + y * dy) / s : 0.0) - dx);
  }
};

ThrustInflow solve_thrust_inflow(double k, double w_blade, double w_r, double v_edge2, double rho, double area,
                                 double guess, double sign = 1.0) {
  const InflowEquation f{k, w_blade, w_r, v_edge2, 2.0 * rho * area, sign};
  double vi = guess;
  if (!(vi > 0.0)) {
    // Exact in hover (vhat = 0): v_i^2 = k |w_blade - s v_i| / (2 rho A), the positive root; a close start elsewhere.
    const double b = sign * k / f.two_rho_a, c = std::abs(k * w_blade) / f.two_rho_a;
    vi = 0.5 * (-b + std::sqrt(b * b + 4.0 * c));
  }
  const double start = vi;
  // Newton's method on the equation squared, P(v_i) = v_i^4 + 2 a v_i^2 - y^2 = 0 with a = vhat^2/2 and
  // y = T/(2 rho A) (both affine in v_i): its roots with v_i^2 + a >= 0 are the roots of g, and a step needs no square
  // root and one division. Two or three steps from the start above in the normal envelope.
  {
    const double y0 = k * w_blade / f.two_rho_a, y1 = sign * k / f.two_rho_a;  // y = y0 - y1 v_i
    const double c2 = v_edge2 + w_r * w_r, c3 = -2.0 * sign * w_r;           // 2a = c2 + c3 v_i
    for (int iteration = 0; iteration < 30; ++iteration) {
      const double y = y0 - y1 * vi, vi2 = vi * vi;
      const double p = vi2 * (vi2 + c2 + c3 * vi) - y * y;
      const double dp = vi * (4.0 * vi2 + 2.0 * c2 + 3.0 * c3 * vi) + 2.0 * y1 * y;
      if (!(std::abs(dp) > 1e-12)) break;
      const double next = vi - p / dp;
      if (!(next >= 0.0)) break;  // the inflow is non-negative: leave it to the safeguarded iteration on g
      const double change = std::abs(next - vi);
      vi = next;
      // Quadratic convergence: once a step is below 1e-7 m/s, the error left after it is ~1e-14 m/s.
      if (change <= 1e-7 * (1.0 + vi)) {
        // A root of g only on the branch sqrt(a^2 + y^2) = v_i^2 + a >= 0.
        if (vi * vi + 0.5 * (c2 + c3 * vi) >= 0.0) return {k * (w_blade - sign * vi), vi};
        break;
      }
    }
  }
  vi = start;
  double g = 0.0, dg = 0.0;
  // Newton's method on g itself where the squared equation did not settle on g's branch.
  for (int iteration = 0; iteration < 30; ++iteration) {
    f(vi, g, dg);
    if (!(std::abs(dg) > 1e-12)) break;
    double next = vi - g / dg;
    if (!(next >= 0.0)) next = 0.5 * vi;  // the inflow is non-negative (Heffley & Mnich use T^2)
    const double change = std::abs(next - vi);
    vi = next;
    // Quadratic convergence: once a step is below 1e-7 m/s, the error left after it is ~1e-14 m/s.
    if (change <= 1e-7 * (1.0 + vi)) return {k * (w_blade - sign * vi), vi};
  }
  // Safeguarded fallback where Newton cycles (several roots near vortex-ring states): g(0) <= 0 and g grows as
  // v_i^2, so a root is bracketed in [0, hi]; bisection steps wherever a Newton step would leave the bracket.
  double lo = 0.0, hi = std::max(1.0, 2.0 * vi), g_hi = 0.0;
  for (int doubling = 0; doubling < 60; ++doubling, hi *= 2.0) {
    f(hi, g_hi, dg);
    if (g_hi > 0.0) break;
  }
  vi = 0.5 * (lo + hi);
  for (int iteration = 0; iteration < 200 && hi - lo > 1e-12 * (1.0 + hi); ++iteration) {
    f(vi, g, dg);
    if (g > 0.0) hi = vi; else lo = vi;
    const double newton = dg != 0.0 ? vi - g / dg : -1.0;
    vi = (newton > lo && newton < hi) ? newton : 0.5 * (lo + hi);
    if (std::abs(g) < 1e-13 * (1.0 + vi * vi)) break;
  }
  return {k * (w_blade - sign * vi), vi};
}

/// Lift of a surface in the quadratic form of Heffley & Mnich, with stall when the local incidence is large.
double surface_force(double half_rho, const Model::Surface& s, double u, double wa, double speed2) {
  if (std::abs(wa) > 0.3 * std::abs(u)) return half_rho * s.max_m2 * std::sqrt(speed2) * wa;
  return half_rho * (s.uu_m2 * std::abs(u) * u + s.uw_m2 * std::abs(u) * wa);
}

}  // namespace

Model build_model(const ParameterSet& p, const ModelOptions& options) {
  using namespace units;
  // The caller checks the values (parameter_file validate_parameters); a set that slipped past is a programming error.
  HELISIM_CHECK(p[Param::WT] > 0.0 && p[Param::G] > 0.0 && p[Param::R_MR] > 0.0 && p[Param::R_TR] > 0.0 &&
                    p[Param::E_MR] < 0.5 * p[Param::R_MR],
                "build_model: a parameter set that validate_parameters() accepts");
  Model m;
  m.options = options;
  m.direction = p[Param::DIR];
  m.gravity_m_s2 = p[Param::G] * kFoot;
  m.mass_kg = p[Param::WT] / p[Param::G] * kSlug;
  m.default_air_density_kg_m3 = p[Param::RHO] * kSlugPerCubicFoot;
  m.ix = p[Param::IX] * kSlugFoot2;
  m.iy = p[Param::IY] * kSlugFoot2;
  m.iz = p[Param::IZ] * kSlugFoot2;
  m.ixz = p[Param::IXZ] * kSlugFoot2;

  auto position = [&](Param fs, Param wl) {
    return Model::Position{(p[fs] - p[Param::FS_CG]) * kInch, (p[wl] - p[Param::WL_CG]) * kInch};
  };
  m.hub = position(Param::FS_HUB, Param::WL_HUB);
  m.fuselage = position(Param::FS_FUS, Param::WL_FUS);
  m.wing = position(Param::FS_WN, Param::WL_WN);
  m.horizontal_tail = position(Param::FS_HT, Param::WL_HT);
  m.vertical_tail = position(Param::FS_VT, Param::WL_VT);
  m.tail_rotor_hub = position(Param::FS_TR, Param::WL_TR);

  auto rotor = [&](Param radius, Param rpm, Param slope, Param blades, Param chord, Param twist, Param cd0) {
    Model::Rotor r;
    r.radius_m = p[radius] * kFoot;
    r.omega_rad_s = p[rpm] * 2.0 * kPi / 60.0;
    r.tip_speed_m_s = r.omega_rad_s * r.radius_m;
    r.disk_area_m2 = kPi * r.radius_m * r.radius_m;
    r.lift_slope = p[slope];
    r.blades = p[blades];
    r.chord_m = p[chord] * kFoot;
    r.twist_rad = p[twist];
    r.cd0 = p[cd0];
    r.solidity = r.blades * r.chord_m / (kPi * r.radius_m);
    r.thrust_slope_per_density = r.tip_speed_m_s * r.radius_m * r.lift_slope * r.blades * r.chord_m / 4.0;
    return r;
  };
  m.main_rotor = rotor(Param::R_MR, Param::RPM_MR, Param::A_MR, Param::B_MR, Param::C_MR, Param::TWST_MR, Param::CDO);
  m.tail_rotor = rotor(Param::R_TR, Param::RPM_TR, Param::A_TR, Param::B_TR, Param::C_TR, Param::TWST_TR,
                       Param::CDO_TR);
  m.tail_rotor_induced_sign = p[Param::TR_INDUCED_SIGN];

  const Model::Rotor& mr = m.main_rotor;
  const double blade_inertia = p[Param::I_B] * kSlugFoot2;
  m.shaft_tilt_rad = p[Param::IS];
  m.hinge_offset_ratio = p[Param::E_MR] / p[Param::R_MR];
  m.lock_number_per_density = mr.lift_slope * mr.chord_m * std::pow(mr.radius_m, 4) / blade_inertia;
  m.hub_stiffness_n_m_rad = 0.75 * mr.blades * blade_inertia * mr.omega_rad_s * mr.omega_rad_s * m.hinge_offset_ratio;
  m.hub_cyclic_moment_per_density = mr.blades / 12.0 * mr.lift_slope * mr.chord_m * mr.radius_m * mr.radius_m *
                                    mr.tip_speed_m_s * mr.tip_speed_m_s * m.hinge_offset_ratio;
  m.pitch_flap_k1 = p[Param::K1];
  m.vtrans_m_s = p[Param::VTRANS] * kFoot;

  m.fus = {p[Param::XUU_FUS] * kFoot2, p[Param::YVV_FUS] * kFoot2, p[Param::ZWW_FUS] * kFoot2};
  m.wing_aero = {p[Param::ZUU_WN] * kFoot2, p[Param::ZUW_WN] * kFoot2, p[Param::ZMAX_WN] * kFoot2};
  m.horizontal_tail_aero = {p[Param::ZUU_HT] * kFoot2, p[Param::ZUW_HT] * kFoot2, p[Param::ZMAX_HT] * kFoot2};
  m.vertical_tail_aero = {p[Param::YUU_VT] * kFoot2, p[Param::YUV_VT] * kFoot2, p[Param::YMAX_VT] * kFoot2};
  m.wing_span_m = p[Param::B_WN] * kFoot;

  m.cr.radius_m = p[Param::R_CR] * kFoot;
  m.cr.lock_number_per_density =
      p[Param::A_CR] * p[Param::C_CR] * kFoot * std::pow(m.cr.radius_m, 4) / (p[Param::I_B_CR] * kSlugFoot2);
  m.cr.limited_extension = 1.0 - std::pow(1.0 - p[Param::LB_CR] / p[Param::R_CR], 4);
  m.cr.k_cr = p[Param::K_CR];
  m.cr.theta0_rad = p[Param::THETA0_CR];
  if (options.control_rotor) {
    m.cr.k_mr = p[Param::K_MR];
    m.cr.k_beta = p[Param::K_BETA];
  } else {  // Section 5.7: swashplate tilt goes one-to-one to the main-rotor blades
    m.cr.k_mr = 1.0;
    m.cr.k_beta = 0.0;
  }
  return m;
}

Environment default_environment(const Model& model) {
  Environment env;
  env.air_density_kg_m3 = model.default_air_density_kg_m3;
  return env;
}

namespace {

struct Flapping {
  double a1s, b1s;        // TPP tilt relative to the hub plane [rad]
  double a1s_dot, b1s_dot; // first-order dynamics (zero in the quasi-steady solution)
};

/// Main-rotor flapping. Eq. 5.14-5.15 give the TPP tilt relative to the swashplate,
///   E_a = a1s - lambda Kc b1s + B1,MR - (da1/du) u (1 + 2 f_wake)
///   E_b = b1s + lambda Kc a1s - A1,MR - (db1/dv) v (1 + f_wake)
/// Eq. 5.18-5.19 their dynamics,
///   a1s' = -q - w_in E_a - lambda w_off E_b,   b1s' = -p - w_in E_b + lambda w_off E_a,
/// and Eq. 5.24-5.27 the quasi-steady solution a1s' = b1s' = 0, solved here as two 2x2 systems.
struct FlapCoefficients {
  double w_in, w_off, kc, db1dv;
};

/// The flap-rate and cross-coupling coefficients, which depend on the air density and the rotor speed.
FlapCoefficients flap_coefficients(const Model& m, double rho, double omega) {
  const double gamma = rho * m.lock_number_per_density;                                  // Eq. 5.12
  const double omega_f = gamma * omega / 16.0 * (1.0 + 8.0 / 3.0 * m.hinge_offset_ratio);  // Eq. 5.11
  const double k2 = 0.75 * m.hinge_offset_ratio * omega / omega_f;                       // Eq. 5.10
  const double ratio = omega / omega_f;
  const double w_off = omega / (1.0 + ratio * ratio);                                     // Eq. 5.21
  const double w_in = w_off * ratio;
  return {w_in, w_off, m.pitch_flap_k1 + k2, 0.0};                                        // Eq. 5.13
}

/// The dihedral derivative db1/dv of Eq. 5.7 at the given thrust and tip speed.
double dihedral(const Model& m, double rho, double thrust, double tip_speed) {
  const Model::Rotor& mr = m.main_rotor;
  const double ct = std::max(0.0, thrust / (rho * mr.disk_area_m2 * tip_speed * tip_speed));
  return -2.0 / tip_speed * (8.0 * ct / (mr.lift_slope * mr.solidity) + std::sqrt(ct / 2.0));
}

/// Wake function of the dihedral effect: 1 at low speed (the thesis: "for the R-50 flying at low speed, this variable
/// will always be equal to 1"), fading to 0 above VTRANS as in Heffley & Mnich.
double wake_function(const Model& m, double u, double v) {
  const double x = 10.0 * (std::sqrt(u * u + v * v) / m.vtrans_m_s - 1.0);
  if (x < -18.5) return 1.0;  // 1 / (1 + e^-37) rounds to 1: the same value, without the exp
  return 1.0 / (1.0 + std::exp(2.0 * x));  // = (1 - tanh x) / 2
}

Flapping flapping(const Model& m, const FlapCoefficients& c, double f_wake, double u, double v, double p, double q,
                  double a1_mr, double b1_mr, const StateVector& x) {
  const double lambda = m.direction;
  const double da1du = -c.db1dv;  // Eq. 5.8
  const double ca = b1_mr - da1du * u * (1.0 + 2.0 * f_wake);
  const double cb = -a1_mr - c.db1dv * v * (1.0 + f_wake);
  const double kc = lambda * c.kc;
  Flapping f{};
  if (m.options.flapping == FlappingModel::kFirstOrder) {
    f.a1s = x[sx::a1s];
    f.b1s = x[sx::b1s];
    const double ea = f.a1s - kc * f.b1s + ca, eb = f.b1s + kc * f.a1s + cb;
    f.a1s_dot = -q - c.w_in * ea - lambda * c.w_off * eb;
    f.b1s_dot = -p - c.w_in * eb + lambda * c.w_off * ea;
    return f;
  }
  const double det = c.w_in * c.w_in + c.w_off * c.w_off;
  const double ea = (-c.w_in * q + lambda * c.w_off * p) / det;
  const double eb = (-lambda * c.w_off * q - c.w_in * p) / det;
  const double ra = ea - ca, rb = eb - cb;
  const double d = 1.0 + kc * kc;
  f.a1s = (ra + kc * rb) / d;
  f.b1s = (-kc * ra + rb) / d;
  return f;
}

}  // namespace

void derivatives(const Model& m, const StateVector& x, const ControlVector& ctl, const Environment& env,
                 StateVector& xdot, ModelOutputs* out) {
  const double lambda = m.direction;
  const double rho = env.air_density_kg_m3;
  const double half_rho = 0.5 * rho;
  const double phi = x[sx::phi], theta = x[sx::theta], psi = x[sx::psi];
  const double p = x[sx::p], q = x[sx::q], r = x[sx::r];
  // Rates relative to the air, for the aerodynamic terms; the rotors' gyroscopic flap terms take the body's rates.
  const double p_air = p - env.gust_rates_body_rad_s.x(), q_air = q - env.gust_rates_body_rad_s.y(),
               r_air = r - env.gust_rates_body_rad_s.z();
  const double cf = std::cos(phi), sf = std::sin(phi), ct = std::cos(theta), st = std::sin(theta);
  const Eigen::Matrix3d c_bn = body_from_ned(cf, sf, ct, st, std::cos(psi), std::sin(psi));
  const Eigen::Vector3d v_body(x[sx::u], x[sx::v], x[sx::w]);
  const Eigen::Vector3d v_air = v_body - c_bn * env.wind_ned_m_s - env.gust_body_m_s;
  const double ua = v_air.x(), va = v_air.y(), wa = v_air.z();

  // Control rotor (Eq. 5.57-5.59) and swashplate mixing (Eq. 5.16-5.17).
  const double beta_c = m.options.control_rotor ? x[sx::beta_c_cr] : 0.0;
  const double beta_s = m.options.control_rotor ? x[sx::beta_s_cr] : 0.0;
  const double a1_mr = m.cr.k_mr * ctl[cx::a1] + m.cr.k_beta * beta_s;
  const double b1_mr = m.cr.k_mr * ctl[cx::b1] - m.cr.k_beta * beta_c;

  // Main rotor: thrust and inflow (Eq. 5.1-5.6) coupled with the TPP tilt through w_r and the dihedral effect.
  // The rotor speed flown: n = 1 multiplies exactly, so the constant-speed model is unchanged bit for bit.
  const double n = env.rotor_speed_ratio;
  const Model::Rotor& mr = m.main_rotor;
  const double omega = mr.omega_rad_s * n, tip = mr.tip_speed_m_s * n;
  const double k_mr = rho * mr.thrust_slope_per_density * n;
  const double w_collective = 2.0 / 3.0 * tip * (ctl[cx::coll_mr] + 0.75 * mr.twist_rad);  // Eq. 5.3
  const double v_edge2 = ua * ua + va * va;
  Flapping flap{};
  if (m.options.flapping == FlappingModel::kFirstOrder) {
    flap.a1s = x[sx::a1s];
    flap.b1s = x[sx::b1s];
  }
  ThrustInflow mrt{};
  FlapCoefficients fc = flap_coefficients(m, rho, omega);
  const double f_wake = wake_function(m, ua, va);
  double w_r = 0.0;
  if (m.options.flapping == FlappingModel::kFirstOrder) {
    w_r = wa + (flap.a1s + m.shaft_tilt_rad) * ua - flap.b1s * va;  // Eq. 5.4
    mrt = solve_thrust_inflow(k_mr, w_r + w_collective, w_r, v_edge2, rho, mr.disk_area_m2, 0.0);
    fc.db1dv = dihedral(m, rho, mrt.thrust_n, tip);
    flap = flapping(m, fc, f_wake, ua, va, p, q, a1_mr, b1_mr, x);
  } else {
    // The quasi-steady TPP is affine in the dihedral derivative D = db1/dv (Eq. 5.14-5.15 are linear in it), and D is
    // the only way the thrust enters it: TPP(D) = base + D unit, and the coupled solution is the scalar fixed point
    // D = dihedral(T(w_r(TPP(D)))), Eq. 5.4-5.7.
    fc.db1dv = 0.0;
    const Flapping base = flapping(m, fc, f_wake, ua, va, p, q, a1_mr, b1_mr, x);
    fc.db1dv = 1.0;
    const Flapping one = flapping(m, fc, f_wake, ua, va, p, q, a1_mr, b1_mr, x);
    const double unit_a = one.a1s - base.a1s, unit_b = one.b1s - base.b1s;
    const double tpp_per_d = std::abs(unit_a) + std::abs(unit_b);
    // First estimate of D from the thrust of the hover-exact inflow, so that the passes start close.
    const double w_r0 = wa + m.shaft_tilt_rad * ua;
    const double b = k_mr / (2.0 * rho * mr.disk_area_m2);
    const double c = std::abs(k_mr * (w_r0 + w_collective)) / (2.0 * rho * mr.disk_area_m2);
    double d = dihedral(m, rho, k_mr * (w_r0 + w_collective - 0.5 * (-b + std::sqrt(b * b + 4.0 * c))), tip);
    double d_before = d, previous_change = 0.0;
    for (int pass = 0; pass < 8; ++pass) {
      w_r = wa + (base.a1s + d * unit_a + m.shaft_tilt_rad) * ua - (base.b1s + d * unit_b) * va;  // Eq. 5.4
      mrt = solve_thrust_inflow(k_mr, w_r + w_collective, w_r, v_edge2, rho, mr.disk_area_m2, mrt.inflow_m_s);
      double next = dihedral(m, rho, mrt.thrust_n, tip);
      if (pass == 1) {  // Aitken's extrapolation replaces the linear convergence (factor ~1e-4 in hover)
        const double d1 = d - d_before, d2 = next - d;
        if (std::abs(d1 - d2) > 1e-300 && std::abs(d2) < std::abs(d1)) next -= d2 * d2 / (d2 - d1);
      }
      const double change = std::abs(next - d) * tpp_per_d;  // change of the TPP tilt [rad]
      d_before = d;
      d = next;
      // Stop when the TPP's next change, predicted from the last two, is below 1e-11 rad (moments below 1e-8 N m).
      if (change < 1e-12 || (previous_change > 0.0 && change * change / previous_change < 1e-11)) break;
      previous_change = change;
    }
    flap.a1s = base.a1s + d * unit_a;
    flap.b1s = base.b1s + d * unit_b;
  }
  // Ground effect (Cheeseman-Bennett, ground_effect.hpp): at the same power the rotor gives ratio times the thrust,
  // i.e. its induced velocity at that thrust falls by the ratio. A non-finite or non-positive ratio counts as 1.
  const bool ge_valid = std::isfinite(env.ground_effect_thrust_ratio) && env.ground_effect_thrust_ratio > 0.0;
  const double ge_ratio = ge_valid ? env.ground_effect_thrust_ratio : 1.0;
  const double thrust = mrt.thrust_n * ge_ratio;
  const double vi = mrt.inflow_m_s;
  const double a1s = flap.a1s, b1s = flap.b1s;

  // Rotor forces with the thrust normal to the TPP (Eq. 5.28-5.30).
  Eigen::Vector3d force(-thrust * std::sin(a1s + m.shaft_tilt_rad), thrust * std::sin(b1s),
                        -thrust * std::cos(b1s) * std::cos(a1s + m.shaft_tilt_rad));
  // Hub moments (Eq. 5.37-5.38): thrust arm, hinge-offset stiffness (5.23) and cyclic-pitch moment (5.22).
  const double hub_cyclic = rho * m.hub_cyclic_moment_per_density * n * n;
  const double hub_stiffness = m.hub_stiffness_n_m_rad * n * n;
  Eigen::Vector3d moment(force.y() * m.hub.above_m + hub_stiffness * b1s + hub_cyclic * (a1_mr - lambda * a1s),
                         force.z() * m.hub.aft_m - force.x() * m.hub.above_m + hub_stiffness * a1s +
                             hub_cyclic * (b1_mr + lambda * b1s),
                         0.0);

  // Fuselage: flat-plate drag in the rotor downwash (Heffley & Mnich).
  const double w_fus = wa - vi;
  const Eigen::Vector3d f_fus(half_rho * m.fus.xuu_m2 * sign_abs_square(ua), half_rho * m.fus.yvv_m2 * sign_abs_square(va),
                              half_rho * m.fus.zww_m2 * sign_abs_square(w_fus));
  force += f_fus;
  moment.x() += f_fus.y() * m.fuselage.above_m;
  moment.y() += f_fus.z() * m.fuselage.aft_m - f_fus.x() * m.fuselage.above_m;

  // Wing in the downwash, with induced drag.
  if (m.wing_aero.uu_m2 != 0.0 || m.wing_aero.uw_m2 != 0.0 || m.wing_aero.max_m2 != 0.0) {
    const double w_wn = wa - vi;
    const double speed2 = ua * ua + w_wn * w_wn;
    const double z_wn = surface_force(half_rho, m.wing_aero, ua, w_wn, speed2);
    const double x_wn = speed2 > 1e-6 ? -z_wn * z_wn / (half_rho * speed2 * kPi * m.wing_span_m * m.wing_span_m) : 0.0;
    force.x() += x_wn;
    force.z() += z_wn;
    moment.y() += z_wn * m.wing.aft_m - x_wn * m.wing.above_m;
  }

  // Horizontal tail in the triangular rotor wake (Heffley & Mnich): the wake factor falls from 2 to 0 across it.
  {
    const double v_down = std::max(vi - wa, 1e-3);
    const double d_wake = ua / v_down * (m.hub.above_m - m.horizontal_tail.above_m) -
                          (m.horizontal_tail.aft_m - m.hub.aft_m - mr.radius_m);
    const double wake = (d_wake > 0.0 && d_wake < mr.radius_m) ? 2.0 * (1.0 - d_wake / mr.radius_m) : 0.0;
    const double w_ht = wa - wake * vi + m.horizontal_tail.aft_m * q_air;
    const double z_ht = surface_force(half_rho, m.horizontal_tail_aero, ua, w_ht, ua * ua + va * va + w_ht * w_ht);
    force.z() += z_ht;
    moment.y() += z_ht * m.horizontal_tail.aft_m;
  }

  // Tail rotor: thrust along lambda * y (pull configuration), momentum inflow as the main rotor.
  const Model::Rotor& tr = m.tail_rotor;
  const double tip_tr = tr.tip_speed_m_s * n;
  const double v_tr = va - m.tail_rotor_hub.aft_m * r_air + m.tail_rotor_hub.above_m * p_air;
  const double w_tr_edge = wa + m.tail_rotor_hub.aft_m * q_air;
  const double vr_tr = -lambda * v_tr;
  const double w_blade_tr = vr_tr + 2.0 / 3.0 * tip_tr * (ctl[cx::coll_tr] + 0.75 * tr.twist_rad);
  const ThrustInflow trt = solve_thrust_inflow(rho * tr.thrust_slope_per_density * n, w_blade_tr, vr_tr,
                                               ua * ua + w_tr_edge * w_tr_edge, rho, tr.disk_area_m2, 0.0,
                                               m.tail_rotor_induced_sign);
  const double y_tr = lambda * trt.thrust_n;
  force.y() += y_tr;
  moment.x() += y_tr * m.tail_rotor_hub.above_m;
  moment.z() += -y_tr * m.tail_rotor_hub.aft_m;

  // Vertical fin in the tail-rotor wash.
  {
    // The wash blows away from the rotor's thrust; with the thesis's reversed induced velocity it reverses too.
    const double v_vt = va + m.tail_rotor_induced_sign * lambda * trt.inflow_m_s - m.vertical_tail.aft_m * r_air +
                        m.vertical_tail.above_m * p_air;
    const double y_vt = surface_force(half_rho, m.vertical_tail_aero, ua, v_vt, ua * ua + v_vt * v_vt);
    force.y() += y_vt;
    moment.x() += y_vt * m.vertical_tail.above_m;
    moment.z() += -y_vt * m.vertical_tail.aft_m;
  }

  // Main-rotor power and torque (Eq. 5.31-5.36); induced plus climb power as T (v_i - w_r).
  const double power_profile = rho / 8.0 * mr.cd0 * mr.blades * mr.chord_m * mr.radius_m * tip *
                               (tip * tip + 4.6 * v_edge2);
  const double power_parasite = -(f_fus.x() * ua + f_fus.y() * va + f_fus.z() * w_fus);
  const Eigen::Vector3d v_ned = c_bn.transpose() * v_body;
  const double power_climb_thesis = m.options.thesis_climb_power ? m.mass_kg * m.gravity_m_s2 * v_ned.z() : 0.0;
  // Induced power T v_i at the ground-effect thrust uses the reduced induced velocity v_i / ratio (Cheeseman-Bennett's
  // constant-power premise); out of ground effect the ratio is 1 and this is T (v_i - w_r).
  const double power_mr = thrust * (vi / ge_ratio - w_r) + power_profile + power_parasite + power_climb_thesis;
  const double torque_mr = power_mr / omega;
  const double power_tr = trt.thrust_n * (m.tail_rotor_induced_sign * trt.inflow_m_s - vr_tr) +
                          rho / 8.0 * tr.cd0 * tr.blades * tr.chord_m * tr.radius_m * tip_tr * tip_tr * tip_tr;
  // Eq. 5.39 with a rigid drive; with the rotor speed a state the fuselage reacts what the drivetrain delivers.
  const bool drive_flown = !std::isnan(env.engine_torque_n_m);
  moment.z() += lambda * (drive_flown ? env.engine_torque_n_m - power_tr / omega : torque_mr);

  // Rigid body (Appendix B), body axes, flat earth.
  const double g = m.gravity_m_s2;
  const double u = x[sx::u], v = x[sx::v], w = x[sx::w];
  xdot.setZero();
  xdot[sx::u] = force.x() / m.mass_kg - g * st - q * w + r * v;
  xdot[sx::v] = force.y() / m.mass_kg + g * sf * ct - r * u + p * w;
  xdot[sx::w] = force.z() / m.mass_kg + g * cf * ct - p * v + q * u;
  const double l_rhs = moment.x() - q * r * (m.iz - m.iy) + m.ixz * p * q;
  const double m_rhs = moment.y() - r * p * (m.ix - m.iz) - m.ixz * (p * p - r * r);
  const double n_rhs = moment.z() - p * q * (m.iy - m.ix) - m.ixz * q * r;
  const double det = m.ix * m.iz - m.ixz * m.ixz;
  xdot[sx::p] = (m.iz * l_rhs + m.ixz * n_rhs) / det;
  xdot[sx::q] = m_rhs / m.iy;
  xdot[sx::r] = (m.ixz * l_rhs + m.ix * n_rhs) / det;
  xdot[sx::phi] = p + (q * sf + r * cf) * st / ct;
  xdot[sx::theta] = q * cf - r * sf;
  xdot[sx::psi] = (q * sf + r * cf) / ct;
  xdot[sx::north] = v_ned.x();
  xdot[sx::east] = v_ned.y();
  xdot[sx::down] = v_ned.z();

  if (m.options.control_rotor) {
    // Eq. 5.57-5.58 with the gust terms 5.55-5.56 and the inputs 5.59; c = gamma_CR xi Omega / 16.
    const double gamma_xi = rho * m.cr.lock_number_per_density * m.cr.limited_extension;
    const double c = gamma_xi * omega / 16.0;
    const double gust_scale = m.cr.theta0_rad / (gamma_xi * omega * m.cr.radius_m);
    const double d_beta_c = gust_scale * ua, d_beta_s = -gust_scale * va;
    xdot[sx::beta_c_cr] = -c * (beta_c + m.cr.k_cr * ctl[cx::b1] - d_beta_c) - q + lambda * c / omega * p_air;
    xdot[sx::beta_s_cr] = -c * (beta_s - m.cr.k_cr * ctl[cx::a1] - d_beta_s) - p - lambda * c / omega * q_air;
  }
  if (m.options.flapping == FlappingModel::kFirstOrder) {
    xdot[sx::a1s] = flap.a1s_dot;
    xdot[sx::b1s] = flap.b1s_dot;
  }

  if (out) {
    out->thrust_mr_n = thrust;
    out->inflow_mr_m_s = vi;
    out->a1s_rad = a1s;
    out->b1s_rad = b1s;
    out->thrust_tr_n = trt.thrust_n;
    out->inflow_tr_m_s = trt.inflow_m_s;
    out->power_mr_w = power_mr;
    out->power_tr_w = power_tr;
    out->torque_mr_n_m = torque_mr;
    out->rotor_speed_rad_s = omega;
    out->shaft_load_torque_n_m = (power_mr + power_tr) / omega;
    out->ground_effect_ratio_replaced = !ge_valid;
    out->a1_mr_rad = a1_mr;
    out->b1_mr_rad = b1_mr;
    out->force_body_n = force;
    out->moment_body_n_m = moment;
  }
}

void step_rk4(const Model& model, const ControlVector& u, const Environment& env, double dt_s, int substeps,
              StateVector& x, ModelOutputs* first_stage) {
  HELISIM_CHECK(substeps >= 1 && dt_s > 0.0 && std::isfinite(dt_s), "step_rk4: a positive step and substeps >= 1");
  const double h = dt_s / substeps;
  StateVector k1, k2, k3, k4, tmp;
  for (int i = 0; i < substeps; ++i) {
    derivatives(model, x, u, env, k1, i == 0 ? first_stage : nullptr);
    tmp = x + 0.5 * h * k1;
    derivatives(model, tmp, u, env, k2);
    tmp = x + 0.5 * h * k2;
    derivatives(model, tmp, u, env, k3);
    tmp = x + h * k3;
    derivatives(model, tmp, u, env, k4);
    x += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  }
}

StateSelection analysis_states(const ModelOptions& options) {
  StateSelection s;
  auto add = [&s](int index, const char* name) {
    s.index[s.count] = index;
    s.name[s.count] = name;
    ++s.count;
  };
  add(sx::u, "u");
  add(sx::w, "w");
  add(sx::q, "q");
  add(sx::theta, "theta");
  if (options.control_rotor) add(sx::beta_c_cr, "beta_c_cr");
  add(sx::v, "v");
  add(sx::p, "p");
  add(sx::phi, "phi");
  add(sx::r, "r");
  if (options.control_rotor) add(sx::beta_s_cr, "beta_s_cr");
  if (options.flapping == FlappingModel::kFirstOrder) {
    add(sx::a1s, "a1s");
    add(sx::b1s, "b1s");
  }
  return s;
}

const std::array<const char*, kControlCount>& control_names() {
  static const std::array<const char*, kControlCount> names = {"coll_mr", "b1", "a1", "coll_tr"};
  return names;
}

std::string check_controls(const ControlVector& u) {
  for (int i = 0; i < kControlCount; ++i) {
    if (!std::isfinite(u[i])) return std::string("control ") + control_names()[i] + " is not finite";
    if (std::abs(u[i]) > 1.0)
      return std::string("control ") + control_names()[i] + " = " + std::to_string(u[i]) + " rad is beyond +-1 rad";
  }
  return {};
}

}  // namespace helisim
