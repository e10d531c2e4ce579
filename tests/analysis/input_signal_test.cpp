// The scripted inputs of simulate and the controllers (libs/analysis): signals parse, evaluate, and refuse bad specs;
// tables interpolate. (The flights they drive are the plant's: tests/plant.)
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "helisim/analysis/analysis.hpp"

namespace helisim {
namespace {

TEST(InputSignal, ParseAndEvaluate) {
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

TEST(InputTable, InterpolatesAndHolds) {
  InputTable table;
  table.time_s = {0.0, 1.0};
  ControlVector a = ControlVector::Zero(), b = ControlVector::Zero();
  b[cx::a1] = 0.02;
  table.deviation = {a, b};
  EXPECT_DOUBLE_EQ(table.value(0.25)[cx::a1], 0.005);  // linear between the rows
  EXPECT_DOUBLE_EQ(table.value(5.0)[cx::a1], 0.02);    // held after the end
  EXPECT_DOUBLE_EQ(table.value(-1.0)[cx::a1], 0.0);    // and before the start
}

}  // namespace
}  // namespace helisim
