// The extended plant's step (delay line, actuator lag, yaw damper, RK4, gyro filter) allocates nothing: it runs
// 100 Hz in the synthetic records and twice per grid step in every replay. Every operator new here is counted.
#include <gtest/gtest.h>

#include "helisim/analysis/analysis.hpp"
#include "helisim/validation/extensions.hpp"

#include "allocation_counter.hpp"

namespace hv = helisim::validation;

TEST(PlantNoAllocation, CountingWorks) {
  const long before = helisim::test::allocations();
  int* volatile p = new int(3);
  delete p;
  EXPECT_EQ(helisim::test::allocations() - before, 1);  // the counter sees allocations, so zero below means zero
}

TEST(PlantNoAllocation, StepWithEveryWrapperAllocatesNothing) {
  const auto base = *helisim::preset("r50");
  auto ext = hv::nominal_extension(base);
  ext[hv::ep::delay_a1_s] = 0.1;
  ext[hv::ep::actuator_time_constant_s] = 0.05;
  ext[hv::ep::yaw_damper_gain_rad_per_rad_s] = 0.1;
  ext[hv::ep::sensor_cutoff_hz] = 5.0;
  ext[hv::ep::bias_p_rad_s] = 0.01;
  const hv::PlantConfig cfg = hv::build_plant(base, {}, ext, 0.01);
  const auto tr = helisim::trim(cfg.model, cfg.env, {});
  ASSERT_TRUE(tr.converged);
  hv::PlantState s;
  hv::reset_plant(cfg, s, tr.state, tr.controls);
  helisim::ControlVector cmd = tr.controls;
  const long before = helisim::test::allocations();
  for (int k = 0; k < 500; ++k) {
    cmd[helisim::cx::a1] = tr.controls[helisim::cx::a1] + (k > 100 && k < 150 ? 0.01 : 0.0);
    hv::plant_step(cfg, s, cmd);
  }
  EXPECT_EQ(helisim::test::allocations() - before, 0);
  // The delayed doublet reached the vehicle: the roll rate moved (and stayed finite).
  EXPECT_TRUE(s.x.allFinite());
  EXPECT_GT(std::abs(s.x[helisim::sx::p]), 1e-4);
}

// Analytic check of the wrappers: a step command through a pure delay and a first-order lag reaches
// 1 - exp(-(t - T_d)/tau) at t (discretised exactly, so to rounding).
TEST(PlantNoAllocation, DelayAndLagFollowTheirEquations) {
  const auto base = *helisim::preset("r50");
  auto ext = hv::nominal_extension(base);
  ext[hv::ep::delay_b1_s] = 0.05;
  ext[hv::ep::actuator_time_constant_s] = 0.1;
  const hv::PlantConfig cfg = hv::build_plant(base, {}, ext, 0.01);
  hv::PlantState s;
  hv::reset_plant(cfg, s, helisim::StateVector::Zero(), helisim::ControlVector::Zero());
  helisim::ControlVector cmd = helisim::ControlVector::Zero();
  cmd[helisim::cx::b1] = 0.01;
  for (int k = 1; k <= 30; ++k) {
    hv::plant_step(cfg, s, cmd);
    // After k steps the delayed command has been 1 for k - 5 + 1 steps of the exact lag update.
    const int held = std::max(0, k - 5);
    const double expected = 0.01 * (1.0 - std::exp(-held * 0.01 / 0.1));
    EXPECT_NEAR(s.actuator[helisim::cx::b1], expected, 1e-12) << k;
  }
}
