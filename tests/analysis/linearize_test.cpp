// Linearization, modes and frequency response at analytic points.
#include <gtest/gtest.h>

#include <cmath>

#include "helisim/analysis/analysis.hpp"
#include "helisim/flight_model/constants.hpp"

namespace helisim {
namespace {


struct Fixture {
  Model model = build_model(*preset("r50"));
  Environment env = default_environment(model);
  TrimResult t = trim(model, env, TrimTarget{3.0, 0.0, 0.0, 0.0, 10.0});
  LinearModel lin = linearize(model, env, t.state, t.controls);
  int s(const std::string& n) const {
    for (int i = 0; i < lin.states.count; ++i)
      if (n == lin.states.name[i]) return i;
    return -1;
  }
};

TEST(Linearize, GravityAndKinematicEntriesAreExact) {
  const Fixture f;
  ASSERT_TRUE(f.t.converged);
  const double g = f.model.gravity_m_s2, th = f.t.state[sx::theta], ph = f.t.state[sx::phi];
  // Appendix B: u' = ... - g sin(theta), v' = ... + g sin(phi) cos(theta), w' = ... + g cos(phi) cos(theta),
  // phi' = p + (q sin(phi) + r cos(phi)) tan(theta), theta' = q cos(phi) - r sin(phi).
  const double tol = 1e-6;  // central differences of smooth functions, h = 1e-5
  EXPECT_NEAR(f.lin.F(f.s("u"), f.s("theta")), -g * std::cos(th), tol);
  EXPECT_NEAR(f.lin.F(f.s("v"), f.s("phi")), g * std::cos(ph) * std::cos(th), tol);
  EXPECT_NEAR(f.lin.F(f.s("w"), f.s("phi")), -g * std::sin(ph) * std::cos(th), tol);
  EXPECT_NEAR(f.lin.F(f.s("theta"), f.s("q")), std::cos(ph), tol);
  EXPECT_NEAR(f.lin.F(f.s("theta"), f.s("r")), -std::sin(ph), tol);
  EXPECT_NEAR(f.lin.F(f.s("phi"), f.s("p")), 1.0, tol);
  EXPECT_NEAR(f.lin.F(f.s("phi"), f.s("r")), std::cos(ph) * std::tan(th), tol);
  // Control rotor (Eq. 5.58-5.59): d(beta_c')/dB1 = -k_CR gamma_CR xi Omega / 16.
  const double c = f.env.air_density_kg_m3 * f.model.cr.lock_number_per_density * f.model.cr.limited_extension *
                   f.model.main_rotor.omega_rad_s / 16.0;
  EXPECT_NEAR(f.lin.G(f.s("beta_c_cr"), cx::b1), -f.model.cr.k_cr * c, 1e-6);
  EXPECT_NEAR(f.lin.F(f.s("beta_c_cr"), f.s("beta_c_cr")), -c, 1e-6);
}

TEST(Linearize, TenStateVariantKeepsTheBodyModesAndAddsFastFlapping) {
  const Fixture eight;
  const Model fo = build_model(*preset("r50"), {true, FlappingModel::kFirstOrder});
  const Environment env = default_environment(fo);
  const TrimResult t = trim(fo, env, TrimTarget{3.0, 0.0, 0.0, 0.0, 10.0});
  ASSERT_TRUE(t.converged) << t.message;
  const LinearModel lin = linearize(fo, env, t.state, t.controls);
  ASSERT_EQ(lin.states.count, 12);
  const auto slow = modes(eight.lin), all = modes(lin);
  // Eq. 5.18-5.19 alone have the poles -(w_in + w_off Kc) +- j (w_off - Kc w_in) (with lambda^2 = 1); coupled to the
  // body the pair stays within 15 % of that damping. The slow modes (below 2 rad/s) move by less than 5 %; the fast
  // body modes keep their frequency within 15 % but lose damping to the TPP lag (docs/model.md).
  const double rho = env.air_density_kg_m3, omega = fo.main_rotor.omega_rad_s;
  const double omega_f = rho * fo.lock_number_per_density * omega / 16.0 * (1.0 + 8.0 / 3.0 * fo.hinge_offset_ratio);
  const double w_off = omega / (1.0 + std::pow(omega / omega_f, 2)), w_in = w_off * omega / omega_f;
  const double kc = 0.75 * fo.hinge_offset_ratio * omega / omega_f;
  int flapping = 0;
  for (const Mode& m : all) {
    if (m.name != "flapping") continue;
    ++flapping;
    EXPECT_NEAR(-m.eigenvalue.real(), w_in + w_off * kc, 0.15 * (w_in + w_off * kc));
  }
  EXPECT_EQ(flapping, 2);
  for (const Mode& m : slow) {
    double nearest = 1e9, nearest_freq = 0.0;
    for (const Mode& n : all) {
      if (std::abs(n.eigenvalue - m.eigenvalue) < nearest) nearest = std::abs(n.eigenvalue - m.eigenvalue), nearest_freq = n.frequency_rad_s;
    }
    if (m.frequency_rad_s < 2.0) {
      EXPECT_LT(nearest, 0.05 * m.frequency_rad_s) << m.name << " " << m.eigenvalue;
    } else {
      EXPECT_NEAR(nearest_freq, m.frequency_rad_s, 0.15 * m.frequency_rad_s) << m.name;
    }
  }
}

TEST(FrequencyResponse, FirstOrderLagWithDelayIsAnalytic) {
  // x' = -a x + b u: |H| = b / sqrt(w^2 + a^2), arg H = -atan(w / a) - w tau.
  LinearModel lin;
  lin.states.count = 1;
  lin.states.index[0] = sx::p;
  lin.states.name[0] = "p";
  lin.F = Eigen::MatrixXd::Constant(1, 1, -5.6);
  lin.G = Eigen::MatrixXd::Zero(1, kControlCount);
  lin.G(0, cx::a1) = 25.6;  // Table 7.2, roll axis
  const auto freq = log_frequencies(0.5, 50.0, 40);
  const auto r = frequency_response(lin, cx::a1, 0, freq, 0.112);
  for (std::size_t k = 0; k < freq.size(); ++k) {
    const double w = freq[k];
    EXPECT_NEAR(r.gain_db[k], 20.0 * std::log10(25.6 / std::hypot(w, 5.6)), 1e-9);
    EXPECT_NEAR(r.phase_deg[k], (-std::atan(w / 5.6) - w * 0.112) * 180.0 / kPi, 1e-7);  // unwrapped below -180
  }
}

TEST(Modes, NamesAndDampingOfAKnownSystem) {
  LinearModel lin;
  lin.states = analysis_states({true, FlappingModel::kQuasiSteady});
  const int n = lin.states.count;  // u w q theta bc v p phi r bs
  lin.F = Eigen::MatrixXd::Zero(n, n);
  lin.G = Eigen::MatrixXd::Zero(n, kControlCount);
  lin.F(1, 1) = -0.7;  // heave
  lin.F(8, 8) = -1.9;  // yaw
  lin.F(6, 6) = -18.0, lin.F(7, 6) = 1.0, lin.F(7, 7) = -1e-3;  // roll subsidence, phi
  lin.F(2, 2) = -1.0, lin.F(2, 4) = 50.0, lin.F(4, 2) = -1.0, lin.F(4, 4) = -2.2;  // pitch + control rotor
  lin.F(3, 2) = 1.0, lin.F(3, 3) = -1e-3, lin.F(0, 0) = -0.05, lin.F(5, 5) = -0.06, lin.F(9, 9) = -2.16;
  const auto m = modes(lin);
  auto name_of = [&](double re) {
    for (const auto& x : m)
      if (std::abs(x.eigenvalue.real() - re) < 1e-6 && x.eigenvalue.imag() == 0.0) return x.name;
    return std::string("missing");
  };
  EXPECT_EQ(name_of(-0.7), "heave");
  EXPECT_EQ(name_of(-1.9), "yaw");
  EXPECT_EQ(name_of(-18.0), "roll");
  EXPECT_EQ(name_of(-2.16), "lateral_control_rotor");
  int coupled = 0;
  for (const auto& x : m) coupled += x.name == "pitch_plus_longitudinal_control_rotor";
  EXPECT_EQ(coupled, 2);
  for (const auto& x : m) {
    if (x.name == "pitch_plus_longitudinal_control_rotor") {
      // s^2 + 3.2 s + (2.2 + 50) : wn = sqrt(52.2), zeta = 3.2 / (2 wn)
      EXPECT_NEAR(x.frequency_rad_s, std::sqrt(52.2), 1e-9);
      EXPECT_NEAR(x.damping, 3.2 / (2.0 * std::sqrt(52.2)), 1e-9);
    }
  }
}

}  // namespace
}  // namespace helisim
