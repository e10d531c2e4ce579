// The 100 Hz hot path allocates nothing (as Drake's LimitMalloc): every operator new in this binary is counted.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "helisim/flight_model/model.hpp"

#include "allocation_counter.hpp"

using helisim::test::g_allocations;

namespace helisim {
namespace {

TEST(NoAllocation, CountingWorks) {
  const long before = g_allocations;
  int* volatile p = new int(3);  // stored through a volatile pointer: the allocation cannot be elided
  delete p;
  EXPECT_EQ(g_allocations - before, 1);  // the counter sees allocations, so zero below means zero
}

TEST(NoAllocation, DerivativesAndStepAllocateNothing) {
  for (auto flapping : {FlappingModel::kQuasiSteady, FlappingModel::kFirstOrder}) {
    for (bool cr : {true, false}) {
      const Model model = build_model(*preset("r50"), {cr, flapping});
      const Environment env = default_environment(model);
      StateVector x = StateVector::Zero(), xdot;
      x[sx::u] = 2.0;
      ControlVector u;
      u << 0.1, 0.01, -0.01, 0.07;
      ModelOutputs out;
      const long before = g_allocations;
      for (int i = 0; i < 100; ++i) {
        derivatives(model, x, u, env, xdot, &out);
        step_rk4(model, u, env, 0.01, 2, x);
      }
      EXPECT_EQ(g_allocations - before, 0) << "control rotor " << cr;
      EXPECT_TRUE(x.allFinite());
    }
  }
}

}  // namespace
}  // namespace helisim
