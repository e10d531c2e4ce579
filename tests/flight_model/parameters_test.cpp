// Parameter names, presets and bounds.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <set>

#include "helisim/flight_model/parameters.hpp"

namespace helisim {
namespace {

TEST(Parameters, NamesAreUniqueAndFindable) {
  std::set<std::string_view> names;
  for (const auto& info : parameter_table()) {
    EXPECT_TRUE(names.insert(info.name).second) << info.name;
    ASSERT_TRUE(find_parameter(info.name));
    EXPECT_EQ(parameter_table()[static_cast<int>(*find_parameter(info.name))].name, info.name);
  }
  EXPECT_FALSE(find_parameter("NOT_A_PARAMETER"));
  EXPECT_FALSE(find_parameter("wt"));  // Appendix A names are case-sensitive
}

TEST(Parameters, EveryPresetIsWithinBounds) {
  for (auto name : preset_names()) {
    const auto p = preset(name);
    ASSERT_TRUE(p) << name;
    for (int i = 0; i < kParamCount; ++i)
      EXPECT_EQ(check_parameter_value(static_cast<Param>(i), p->values[i]), "") << name << " " << parameter_table()[i].name;
  }
  EXPECT_FALSE(preset("r60"));
}

TEST(Parameters, PresetsDifferWhereDocumented) {
  const ParameterSet a = *preset("r50-appendix-a"), r = *preset("r50"), box = *preset("r50-avionics");
  EXPECT_EQ(a[Param::E_MR], 0.0);                 // Appendix A prints 0*2.25/12
  EXPECT_DOUBLE_EQ(r[Param::E_MR], 2.25 / 12.0);  // what the Chapter 5 tables were computed with
  EXPECT_DOUBLE_EQ(box[Param::WT], 97.85 + 25.0);
  EXPECT_DOUBLE_EQ(box[Param::FS_CG], 24.99 + 3.0);
  EXPECT_DOUBLE_EQ(box[Param::WL_CG], 20.154 - 7.0);
  int differing = 0;
  for (int i = 0; i < kParamCount; ++i) differing += a.values[i] != r.values[i];
  EXPECT_EQ(differing, 2);  // E_MR and TR_INDUCED_SIGN, nothing else silently
}

TEST(Parameters, BadValuesAreRejectedWithAReason) {
  EXPECT_NE(check_parameter_value(Param::WT, std::numeric_limits<double>::quiet_NaN()), "");
  EXPECT_NE(check_parameter_value(Param::WT, std::numeric_limits<double>::infinity()), "");
  EXPECT_NE(check_parameter_value(Param::WT, -5.0), "");
  EXPECT_NE(check_parameter_value(Param::DIR, 0.5), "");
  EXPECT_EQ(check_parameter_value(Param::DIR, 1.0), "");
  EXPECT_NE(check_parameter_value(Param::R_MR, 0.0).find("outside"), std::string::npos);
}

}  // namespace
}  // namespace helisim
