#include "helisim/flight_model/parameters.hpp"

#include <cmath>
#include <sstream>

namespace helisim {

const std::array<ParamInfo, kParamCount>& parameter_table() {
  static const std::array<ParamInfo, kParamCount> table = {{
#define HELISIM_PARAM_INFO(name, unit, lo, hi, text) ParamInfo{#name, unit, lo, hi, text},
      HELISIM_PARAMETER_TABLE(HELISIM_PARAM_INFO)
#undef HELISIM_PARAM_INFO
  }};
  return table;
}

std::optional<Param> find_parameter(std::string_view name) {
  const auto& table = parameter_table();
  for (int i = 0; i < kParamCount; ++i) {
    if (table[i].name == name) return static_cast<Param>(i);
  }
  return std::nullopt;
}

namespace {

// Appendix A of the thesis, verbatim (E_MR = 0*2.25/12), with the keys Appendix A lacks filled in.
ParameterSet appendix_a() {
  ParameterSet p;
  p[Param::FS_CG] = 24.99;
  p[Param::WL_CG] = 20.154;
  p[Param::WT] = 97.85;
  p[Param::IX] = 0.1997 * 7.345;
  p[Param::IY] = 0.6231 * 7.345;
  p[Param::IZ] = 0.6 * 7.345;
  p[Param::IXZ] = 0.0;
  p[Param::FS_HUB] = 27.50;
  p[Param::WL_HUB] = 42.25;
  p[Param::IS] = 0.0;
  p[Param::E_MR] = 0.0 * 2.25 / 12.0;
  p[Param::I_B] = 0.86754;
  p[Param::R_MR] = 5.05;
  p[Param::A_MR] = 6.0;
  p[Param::RPM_MR] = 870.0;
  p[Param::CDO] = 0.010;
  p[Param::B_MR] = 2.0;
  p[Param::C_MR] = 0.354;
  p[Param::TWST_MR] = 0.0;
  p[Param::K1] = 0.0;
  p[Param::DIR] = -1.0;
  p[Param::FS_FUS] = 25.25;
  p[Param::WL_FUS] = 6.904;
  p[Param::XUU_FUS] = -2.322;
  p[Param::YVV_FUS] = -7.849;
  p[Param::ZWW_FUS] = -6.960;
  p[Param::FS_WN] = 0.0;
  p[Param::WL_WN] = 0.0;
  p[Param::ZUU_WN] = 0.0;
  p[Param::ZUW_WN] = 0.0;
  p[Param::ZMAX_WN] = 0.0;
  p[Param::B_WN] = 1.0;
  p[Param::FS_HT] = 64.50;
  p[Param::WL_HT] = 27.30;
  p[Param::ZUU_HT] = 0.0;
  p[Param::ZUW_HT] = -1.9374;
  p[Param::ZMAX_HT] = -1.2536;
  p[Param::FS_VT] = 99.0;
  p[Param::WL_VT] = 29.5;
  p[Param::YUU_VT] = 0.0;
  p[Param::YUV_VT] = -0.6876;
  p[Param::YMAX_VT] = -0.2487;
  p[Param::FS_TR] = 97.5;
  p[Param::WL_TR] = 25.85;
  p[Param::R_TR] = 0.853;
  p[Param::A_TR] = 3.0;
  p[Param::SOL_TR] = 0.10807;
  p[Param::RPM_TR] = 5400.0;
  p[Param::TWST_TR] = 0.0;
  p[Param::B_TR] = 2.0;
  p[Param::C_TR] = 0.1458;
  p[Param::CDO_TR] = 0.010;
  p[Param::TR_INDUCED_SIGN] = 1.0;
  p[Param::R_CR] = 1.8537;
  p[Param::LB_CR] = 0.4921;
  p[Param::A_CR] = 2.657;
  p[Param::C_CR] = 0.328;
  p[Param::I_B_CR] = 0.04566;
  // Mixing implied by Tables 5.3/5.5/5.6 (see ../shared/reference/README.md): G_cr/G_nocr = 0.3456, F_cr(q,beta_c)/|G_nocr(q,B1)| = 0.611.
  p[Param::K_MR] = 0.3456;
  p[Param::K_BETA] = 0.611;
  p[Param::K_CR] = 1.95;  // measured, Eq. 5.59
  // Paddle pitch in the gust terms: the value that gives Table 5.5's d(beta_c_dot)/du = 0.0101 1/ft with Eq. 5.56.
  p[Param::THETA0_CR] = 0.30;
  p[Param::VTRANS] = 30.0;
  p[Param::RHO] = 0.002377;
  p[Param::G] = 32.174;
  return p;
}

// The parameter set that produced the thesis's Chapter 5 tables. Two entries differ from Appendix A, each found from
// the tables and documented in docs/model.md with the test that shows it (tests/flight_model/reference_tables_test.cpp):
//  - E_MR = 2.25/12 ft: the listing prints 0*2.25/12, but with e = 0 the roll damping is a third of Table 5.2's.
//  - TR_INDUCED_SIGN = -1: the tables' tail rotor has its induced velocity with the opposite sign (adding to the
//    blade's inflow angle), which gives their tail-rotor derivatives and trim pitch.
ParameterSet r50() {
  ParameterSet p = appendix_a();
  p[Param::E_MR] = 2.25 / 12.0;
  p[Param::TR_INDUCED_SIGN] = -1.0;
  return p;
}

// Table 7.1's avionics box: 25 lbm; the printed "dxCG = -3 in, dzCG = 7 in" is the shift of the combined CG in body
// axes (x forward, z down): 3 in aft and 7 in down. Inertias as without the box (Appendix D's control derivatives
// scale with the new hub height at unchanged IX, IY).
ParameterSet r50_avionics() {
  ParameterSet p = r50();
  p[Param::WT] = 97.85 + 25.0;
  p[Param::FS_CG] = 24.99 + 3.0;
  p[Param::WL_CG] = 20.154 - 7.0;
  return p;
}

}  // namespace

std::array<std::string_view, 3> preset_names() { return {"r50", "r50-avionics", "r50-appendix-a"}; }

std::optional<ParameterSet> preset(std::string_view name) {
  if (name == "r50") return r50();
  if (name == "r50-avionics") return r50_avionics();
  if (name == "r50-appendix-a") return appendix_a();
  return std::nullopt;
}

std::string check_parameter_value(Param p, double value) {
  const ParamInfo& info = parameter_table()[static_cast<int>(p)];
  std::ostringstream why;
  if (!std::isfinite(value)) {
    why << "value is not finite";
  } else if (value < info.min_value || value > info.max_value) {
    why << "value " << value << " " << info.unit << " is outside [" << info.min_value << ", " << info.max_value << "]";
  } else if (p == Param::DIR && value != -1.0 && value != 1.0) {
    why << "DIR must be -1 (clockwise) or +1 (counter-clockwise)";
  } else if (p == Param::TR_INDUCED_SIGN && value != -1.0 && value != 1.0) {
    why << "TR_INDUCED_SIGN must be +1 (momentum theory) or -1 (the thesis's tail rotor)";
  }
  return why.str();
}

}  // namespace helisim
