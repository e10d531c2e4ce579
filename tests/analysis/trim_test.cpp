// Trim: convergence over the Figure 7.1 envelope, its trends, that a trim really is an equilibrium, and clear
// failures for targets with no trim.
#include <gtest/gtest.h>

#include <cmath>

#include "helisim/analysis/analysis.hpp"
#include "helisim/flight_model/units.hpp"
#include "helisim/flight_model/constants.hpp"

namespace helisim {
namespace {

TrimResult trim_at(const Model& m, double forward_ft_s, double sideward_ft_s = 0.0, double climb_ft_s = 0.0) {
  return trim(m, default_environment(m),
              TrimTarget{forward_ft_s * units::kFoot, sideward_ft_s * units::kFoot, climb_ft_s * units::kFoot, 0, 10});
}

TEST(Trim, IsAnEquilibriumOfTheNonlinearModel) {
  for (auto options : {ModelOptions{}, ModelOptions{false, FlappingModel::kQuasiSteady},
                       ModelOptions{true, FlappingModel::kFirstOrder}}) {
    const Model m = build_model(*preset("r50"), options);
    const TrimResult t = trim_at(m, 10.0, 3.0, 2.0);
    ASSERT_TRUE(t.converged) << t.message;
    StateVector xdot;
    derivatives(m, t.state, t.controls, default_environment(m), xdot);
    for (int i = sx::u; i <= sx::r; ++i) EXPECT_NEAR(xdot[i], 0.0, 1e-8) << i;
    for (int i = sx::beta_c_cr; i < kStateCount; ++i) EXPECT_NEAR(xdot[i], 0.0, 1e-8) << i;
    // the earth-frame velocity is the target's
    EXPECT_NEAR(xdot[sx::north], 10.0 * units::kFoot, 1e-9);
    EXPECT_NEAR(xdot[sx::east], 3.0 * units::kFoot, 1e-9);
    EXPECT_NEAR(xdot[sx::down], -2.0 * units::kFoot, 1e-9);
  }
}

TEST(Trim, ConvergesOverTheFigure7_1EnvelopeWithItsTrends) {
  const Model m = build_model(*preset("r50-avionics"));
  double previous_b1 = -1.0;
  double hover_collective = 0.0;
  for (double speed = -20.0; speed <= 20.0; speed += 5.0) {
    const TrimResult t = trim_at(m, speed);
    ASSERT_TRUE(t.converged) << speed << ": " << t.message;
    // Figure 7.1: forward cyclic grows with forward speed throughout -20..20 ft/s.
    EXPECT_GT(t.controls[cx::b1], previous_b1) << speed;
    previous_b1 = t.controls[cx::b1];
    if (speed == 0.0) hover_collective = t.controls[cx::coll_mr];
  }
  // Less collective in translational flight (translational lift), both directions.
  EXPECT_LT(trim_at(m, 20.0).controls[cx::coll_mr], hover_collective);
  EXPECT_LT(trim_at(m, -20.0).controls[cx::coll_mr], hover_collective);
  for (double side = -10.0; side <= 10.0; side += 5.0) {
    const TrimResult t = trim_at(m, 0.0, side);
    ASSERT_TRUE(t.converged) << "sideward " << side << ": " << t.message;
  }
  // Sideward flight to the right needs right lateral cyclic.
  EXPECT_GT(trim_at(m, 0.0, 10.0).controls[cx::a1], trim_at(m, 0.0, -10.0).controls[cx::a1]);
}

TEST(Trim, ClimbCostsTheMomentumTheoryPower) {
  // Climb at V_c: ideal induced-plus-climb power T (V_c/2 + sqrt(V_c^2/4 + v_h^2)), v_h^2 = T/(2 rho A) (momentum
  // theory); the model's power change follows it within the fuselage download's extra parasite power (10 %).
  const Model m = build_model(*preset("r50"));
  const TrimResult hover = trim_at(m, 0.0), climb = trim_at(m, 0.0, 0.0, 10.0);
  ASSERT_TRUE(hover.converged && climb.converged);
  const double vc = 10.0 * units::kFoot, area = kPi * std::pow(m.main_rotor.radius_m, 2);
  const double rho = m.default_air_density_kg_m3;
  const double th = hover.outputs.thrust_mr_n, tc = climb.outputs.thrust_mr_n;
  const double ideal = tc * (vc / 2.0 + std::sqrt(vc * vc / 4.0 + tc / (2.0 * rho * area))) -
                       th * std::sqrt(th / (2.0 * rho * area));
  EXPECT_NEAR(climb.outputs.power_mr_w - hover.outputs.power_mr_w, ideal, 0.10 * ideal);
}

TEST(Trim, ReportsWhenNoTrimExists) {
  ParameterSet heavy = *preset("r50");
  heavy[Param::WT] = 1500.0;  // 15 times the weight: beyond any collective
  const Model m = build_model(heavy);
  const TrimResult t = trim_at(m, 0.0);
  EXPECT_FALSE(t.converged);
  EXPECT_FALSE(t.message.empty());
  EXPECT_TRUE(t.state.allFinite());
  const Model r50 = build_model(*preset("r50"));
  const TrimResult fast = trim_at(r50, 0.0, 0.0, 150.0);  // 46 m/s vertical climb: beyond the available pitch
  EXPECT_FALSE(fast.converged);
  EXPECT_FALSE(fast.message.empty());
}

}  // namespace
}  // namespace helisim
