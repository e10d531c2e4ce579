// Time histories: the nonlinear response to a small doublet against the linear model's (same trim), input signals,
// and bad inputs never integrated.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "helisim/analysis/analysis.hpp"

namespace helisim {
namespace {

std::vector<SimulationSample> run(const Model& m, const TrimResult& t, const std::vector<InputSignal>& in, bool linear,
                                  double duration) {
  std::vector<SimulationSample> out;
  SimulationSettings s;
  s.duration_s = duration;
  s.linear = linear;
  simulate(m, default_environment(m), t, in, nullptr, s, [&](const SimulationSample& x) { out.push_back(x); });
  return out;
}

class DoubletMatchesLinearModel : public ::testing::TestWithParam<std::pair<int, int>> {};

TEST_P(DoubletMatchesLinearModel, WithinFivePercentOverTheFirstSecond) {
  // The criterion: a small doublet (0.25 s each way), the nonlinear and the linear model about the same trim
  // agree within 5 % of the response's peak over the first second, in the axis the input drives. "Small": a thrust
  // change of a few percent; the tail rotor gives 25 % of its hover thrust per 0.01 rad, so it gets 0.002 rad.
  const auto [channel, state] = GetParam();
  const double amplitude = channel == cx::coll_tr ? 0.002 : channel == cx::coll_mr ? 0.005 : 0.01;
  const Model m = build_model(*preset("r50"));
  const TrimResult t = trim(m, default_environment(m), TrimTarget{});
  ASSERT_TRUE(t.converged);
  InputSignal doublet;
  doublet.kind = InputSignal::Kind::kDoublet;
  doublet.channel = channel;
  doublet.amplitude_rad = amplitude;
  doublet.start_s = 0.1;
  doublet.width_s = 0.25;
  const auto nl = run(m, t, {doublet}, false, 1.0), li = run(m, t, {doublet}, true, 1.0);
  ASSERT_EQ(nl.size(), 101u);
  ASSERT_EQ(li.size(), nl.size());
  double peak = 0.0, worst = 0.0;
  for (std::size_t k = 0; k < nl.size(); ++k) {
    const double a = nl[k].state[state] - t.state[state], b = li[k].state[state] - t.state[state];
    peak = std::max(peak, std::abs(b));
    worst = std::max(worst, std::abs(a - b));
  }
  EXPECT_GT(peak, 1e-3);  // the doublet excites the axis
  EXPECT_LT(worst, 0.05 * peak) << "peak " << peak << " worst difference " << worst;
}

INSTANTIATE_TEST_SUITE_P(Axes, DoubletMatchesLinearModel,
                         ::testing::Values(std::make_pair(int(cx::b1), int(sx::q)), std::make_pair(int(cx::a1), int(sx::p)),
                                           std::make_pair(int(cx::coll_tr), int(sx::r)),
                                           std::make_pair(int(cx::coll_mr), int(sx::w))));

TEST(Simulate, ControlSignsAreThePilotsConventions) {
  const Model m = build_model(*preset("r50"));
  const TrimResult t = trim(m, default_environment(m), TrimTarget{});
  auto response = [&](int channel, int state) {
    InputSignal step;
    step.channel = channel;
    step.amplitude_rad = 0.01;
    return run(m, t, {step}, false, 0.3).back().state[state] - t.state[state];
  };
  EXPECT_LT(response(cx::b1, sx::q), 0.0);       // forward cyclic pitches the nose down
  EXPECT_GT(response(cx::a1, sx::p), 0.0);       // right cyclic rolls right
  EXPECT_LT(response(cx::coll_mr, sx::w), 0.0);  // up collective climbs (w up is negative)
  EXPECT_GT(response(cx::coll_tr, sx::r), 0.0);  // more tail-rotor pitch (pushes the tail left) yaws right
}

TEST(Simulate, InputSignalsParseAndEvaluate) {
  InputSignal s;
  ASSERT_EQ(parse_input_signal("doublet:a1:0.02:2.0:1.0", s), "");
  EXPECT_EQ(s.channel, cx::a1);
  EXPECT_DOUBLE_EQ(s.value(1.9), 0.0);
  EXPECT_DOUBLE_EQ(s.value(2.5), 0.02);
  EXPECT_DOUBLE_EQ(s.value(3.5), -0.02);
  EXPECT_DOUBLE_EQ(s.value(4.1), 0.0);
  ASSERT_EQ(parse_input_signal("sine:b1:0.01:1:4:0.5", s), "");
  EXPECT_NEAR(s.value(1.5), 0.01, 1e-12);  // quarter period of 0.5 Hz
  ASSERT_EQ(parse_input_signal("chirp:coll_tr:0.01:0:10:0.1:2", s), "");
  EXPECT_DOUBLE_EQ(s.value(10.5), 0.0);
  for (const char* bad : {"doublet:a1:0.02:2.0", "pulse:a1:1:1:1", "doublet:x1:0.02:2:1", "doublet:a1:nan:2:1",
                          "doublet:a1:0.02:-1:1", "doublet:a1:0.02:2:0", "step:b1:2.0:0", "doublet:a1:0.02:2:1x"})
    EXPECT_NE(parse_input_signal(bad, s), "") << bad;
}

TEST(Simulate, BadInputsAreRejectedAndCountedNeverIntegrated) {
  const Model m = build_model(*preset("r50"));
  const TrimResult t = trim(m, default_environment(m), TrimTarget{});
  InputTable table;
  table.time_s = {0.0, 0.5, 1.0};
  ControlVector ok = ControlVector::Zero(), bad = ControlVector::Zero();
  bad[cx::b1] = std::nan("");
  table.deviation = {ok, bad, ok};
  SimulationSettings s;
  s.duration_s = 2.0;
  const auto summary = simulate(m, default_environment(m), t, {}, &table, s, nullptr);
  EXPECT_GT(summary.rejected_inputs, 0);
  EXPECT_TRUE(summary.final_state.allFinite());
  EXPECT_FALSE(summary.diverged);
}

}  // namespace
}  // namespace helisim
