// Parameter files (TOML, Appendix A names) and --set overrides: values, and errors that name file, line, key, reason.
#include <gtest/gtest.h>

#include "helisim/parameter_file/parameter_file.hpp"

namespace helisim {
namespace {

TEST(ParameterFile, ReadsAppendixANamesOnTopOfTheBasePreset) {
  const auto load = parse_parameter_text("base = \"r50-appendix-a\"\nWT = 122.85\nE_MR = 0.1875 # ft\nB_MR = 2\n", "a.toml");
  ASSERT_FALSE(load.error) << load.error->message();
  EXPECT_DOUBLE_EQ(load.params[Param::WT], 122.85);
  EXPECT_DOUBLE_EQ(load.params[Param::E_MR], 0.1875);
  EXPECT_DOUBLE_EQ(load.params[Param::B_MR], 2.0);  // an integer is a number too
  EXPECT_DOUBLE_EQ(load.params[Param::TR_INDUCED_SIGN], 1.0);  // from the base, not from r50
}

TEST(ParameterFile, RoundTripsThroughItsOwnText) {
  ParameterSet p = *preset("r50-avionics");
  p[Param::IX] = 1.234567890123;
  const auto load = parse_parameter_text(to_parameter_text(p, "test"), "round.toml");
  ASSERT_FALSE(load.error) << load.error->message();
  for (int i = 0; i < kParamCount; ++i) EXPECT_DOUBLE_EQ(load.params.values[i], p.values[i]) << i;
}

struct BadCase {
  const char* text;
  int line;
  const char* key;
  const char* reason_part;
};

class BadParameterFile : public ::testing::TestWithParam<BadCase> {};

TEST_P(BadParameterFile, IsRejectedNamingFileLineKeyAndReason) {
  const BadCase c = GetParam();
  const auto load = parse_parameter_text(c.text, "bad.toml");
  ASSERT_TRUE(load.error);
  EXPECT_EQ(load.error->source, "bad.toml");
  EXPECT_EQ(load.error->line, c.line) << load.error->message();
  EXPECT_EQ(load.error->key, c.key) << load.error->message();
  EXPECT_NE(load.error->reason.find(c.reason_part), std::string::npos) << load.error->message();
  EXPECT_EQ(load.error->message().rfind("bad.toml:", 0), 0u);
}

INSTANTIATE_TEST_SUITE_P(
    Cases, BadParameterFile,
    ::testing::Values(BadCase{"WT = 97.85\nWTT = 1.0\n", 2, "WTT", "unknown parameter"},
                      BadCase{"\n\nWT = \"heavy\"\n", 3, "WT", "must be a number"},
                      BadCase{"WT = true\n", 1, "WT", "must be a number"},
                      BadCase{"R_MR = -5.05\n", 1, "R_MR", "outside"},
                      BadCase{"# c\nIX = nan\n", 2, "IX", "not finite"},
                      BadCase{"IY = inf\n", 1, "IY", "not finite"},
                      BadCase{"DIR = 0.0\n", 1, "DIR", "DIR must be"},
                      BadCase{"WT = 97.85\nE_MR = = 1\n", 2, "", "not valid TOML"},
                      BadCase{"base = \"r99\"\n", 1, "base", "unknown preset"},
                      BadCase{"[main_rotor]\nR = 5\n", 1, "main_rotor", "unknown parameter"},
                      BadCase{"R_MR = 3.0\nE_MR = 1.9\n", 0, "E_MR", "half the rotor radius"}));

TEST(ParameterFile, OverridesAreCheckedLikeTheFile) {
  ParameterSet p = *preset("r50");
  EXPECT_FALSE(apply_override(p, "E_MR=0.1"));
  EXPECT_DOUBLE_EQ(p[Param::E_MR], 0.1);
  EXPECT_FALSE(apply_override(p, "WT = 100"));
  EXPECT_DOUBLE_EQ(p[Param::WT], 100.0);
  const ParameterSet before = p;
  for (const char* bad : {"E_MR=abc", "E_MR=", "E_MR", "FOO=1", "WT=nan", "WT=1e9", "WT=1.0x"}) {
    const auto e = apply_override(p, bad);
    ASSERT_TRUE(e) << bad;
    EXPECT_EQ(e->source, "--set");
    EXPECT_FALSE(e->reason.empty());
  }
  for (int i = 0; i < kParamCount; ++i) EXPECT_EQ(p.values[i], before.values[i]);  // a rejected override loses nothing
}

}  // namespace
}  // namespace helisim
