// The thesis's tables reproduced: Tables 5.1-5.7, Appendix D and the simulated rows of Table 7.1 (tests/reference).
// Tolerances are the acceptance criteria: diagonal stability derivatives and control derivatives within 10 %,
// eigenvalue frequencies within 15 % with the same mode structure, trims within 0.01 rad. Entries that the documented
// model cannot reach are listed below by name, each with the reason (docs/model.md) and a wider bound that still
// catches a regression. The "Finding" tests show the evidence for each parameter the tables imply.

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <string>
#include <vector>

#include "helisim/analysis/analysis.hpp"
#include "helisim/flight_model/units.hpp"
#include "reference_csv.hpp"

namespace helisim {
namespace {

using test::CsvTable;
using test::read_reference;

struct Case {
  std::string preset;
  ModelOptions options;
};

struct Linear {
  LinearModel lin;  // English units, as the tables
  TrimResult trim;
  std::vector<Mode> modes;
  int state(const std::string& name) const {
    for (int i = 0; i < lin.states.count; ++i)
      if (name == lin.states.name[i]) return i;
    return -1;
  }
};

Linear linear_model(const Case& c) {
  const Model model = build_model(*preset(c.preset), c.options);
  const Environment env = default_environment(model);
  Linear out;
  out.trim = trim(model, env, TrimTarget{});
  EXPECT_TRUE(out.trim.converged) << out.trim.message;
  out.lin = linearize(model, env, out.trim.state, out.trim.controls);
  out.modes = modes(out.lin);
  // SI -> the tables' English units: velocity rows times 1/ft, velocity columns times ft.
  auto scale = [](const char* n) {
    const std::string s = n;
    return (s == "u" || s == "v" || s == "w") ? 1.0 / units::kFoot : 1.0;
  };
  for (int i = 0; i < out.lin.states.count; ++i) {
    for (int j = 0; j < out.lin.states.count; ++j)
      out.lin.F(i, j) *= scale(out.lin.states.name[i]) / scale(out.lin.states.name[j]);
    for (int j = 0; j < kControlCount; ++j) out.lin.G(i, j) *= scale(out.lin.states.name[i]);
  }
  return out;
}

int control_column(const std::string& name) {
  if (name == "coll_MR") return cx::coll_mr;
  if (name == "B1") return cx::b1;
  if (name == "A1") return cx::a1;
  if (name == "coll_TR") return cx::coll_tr;
  return -1;
}

/// An entry the documented model does not reach within the tolerance: its reason and a wider bound.
struct Unreached {
  std::string row, col;
  double bound;
  std::string reason;
};

const Unreached* find(const std::vector<Unreached>& list, const std::string& row, const std::string& col) {
  for (const auto& u : list)
    if (u.row == row && u.col == col) return &u;
  return nullptr;
}

double relative_error(double ours, double thesis) { return std::abs(ours - thesis) / std::abs(thesis); }

// Entries proportional to the trim pitch attitude: helisim trims theta = 0.0096 rad vs 0.0073 (inside 0.01 rad).
const std::string kBoxTheta = "proportional to the trim pitch angle, 0.0096 vs the thesis's 0.0073 rad";

/// One table entry: zero where the thesis prints zero (within `zero_tolerance`), else within 10 % (the bound
/// for diagonal stability and control derivatives) or within the wider bound of a named unreached entry.
void check_entry(const std::string& label, double ours, double thesis, double zero_tolerance, const Unreached* u) {
  if (thesis == 0.0) {
    EXPECT_NEAR(ours, 0.0, zero_tolerance) << label;
    return;
  }
  EXPECT_LE(relative_error(ours, thesis), u ? u->bound : 0.10)
      << label << ": thesis " << thesis << ", helisim " << ours << (u ? " [unreached: " + u->reason + "]" : "");
}

void check_f_diagonal(const Linear& m, const std::string& table, const std::vector<Unreached>& unreached) {
  const CsvTable t = read_reference(table);
  for (const auto& row : t.row_names) {
    const int i = m.state(row);
    ASSERT_GE(i, 0) << row;
    check_entry(table + " F(" + row + "," + row + ")", m.lin.F(i, i), t.number(row, row), 1e-3,
                find(unreached, row, row));
  }
}

void check_g(const Linear& m, const std::string& table, const std::vector<Unreached>& unreached) {
  const CsvTable t = read_reference(table);
  for (const auto& row : t.row_names) {
    const int i = m.state(row);
    // Table 5.3 prints the control-rotor rows of the 10-state layout; the 8-state model has no such states.
    if (i < 0) continue;
    for (const auto& col : t.header) {
      const int j = control_column(col);
      ASSERT_GE(j, 0) << col;
      check_entry(table + " G(" + row + "," + col + ")", m.lin.G(i, j), t.number(row, col), 1e-6,
                  find(unreached, row, col));
    }
  }
}

/// Each thesis eigenvalue is paired with the nearest unused helisim eigenvalue; frequency within 15 %, the same
/// kind (real or complex), and the control-rotor coupling the thesis names.
void check_modes(const Linear& m, const std::string& table, double bound, bool names_trusted) {
  const CsvTable t = read_reference(table);
  std::vector<bool> used(m.modes.size(), false);
  const bool has_cr = m.state("beta_c_cr") >= 0;
  for (std::size_t r = 0; r < t.row_names.size(); ++r) {
    const std::complex<double> thesis(std::stod(t.row_names[r]), std::stod(t.cells[r][0]));
    const std::string name = t.cells[r][3];
    if (!has_cr && name.find("control_rotor") != std::string::npos) continue;  // decoupled CR poles, 10-state table
    std::size_t best = 0;
    double best_distance = 1e300;
    for (std::size_t k = 0; k < m.modes.size(); ++k) {
      const double d = std::abs(m.modes[k].eigenvalue - thesis);
      if (!used[k] && d < best_distance) best = k, best_distance = d;
    }
    used[best] = true;
    const Mode& mode = m.modes[best];
    EXPECT_LE(relative_error(mode.frequency_rad_s, std::abs(thesis)), bound)  // issue: every frequency within 15 %
        << table << " " << name << ": thesis " << thesis << ", helisim " << mode.eigenvalue;
    EXPECT_EQ(std::abs(thesis.imag()) > 0, std::abs(mode.eigenvalue.imag()) > 0) << table << " " << name;
    const bool cr_coupled = name.find("plus") != std::string::npos;
    EXPECT_EQ(cr_coupled, mode.name.find("plus") != std::string::npos) << table << " " << name << " vs " << mode.name;
    if (names_trusted) {
      EXPECT_EQ(name, mode.name) << table << " " << thesis;
    }
  }
}

TEST(ReferenceTables, Table5_2_5_3_5_4_HoverWithoutControlRotor) {
  const Linear m = linear_model({"r50", {false, FlappingModel::kQuasiSteady}});
  check_f_diagonal(m, "table_5_2_F_hover_no_cr.csv", {});
  check_g(m, "table_5_3_G_hover_no_cr.csv", {});
  // Names: the two slow oscillations are half longitudinal, half lateral here (participation 0.45/0.55), so the
  // thesis's labels and helisim's may differ; the frequencies and kinds are checked.
  check_modes(m, "table_5_4_modes_hover_no_cr.csv", 0.15, false);
}

TEST(ReferenceTables, Table5_5_5_6_5_7_HoverWithControlRotor) {
  const Linear m = linear_model({"r50", {}});
  check_f_diagonal(m, "table_5_5_F_hover_cr.csv", {});
  check_g(m, "table_5_6_G_hover_cr.csv", {});
  check_modes(m, "table_5_7_modes_hover_cr.csv", 0.15, true);
}

TEST(ReferenceTables, AppendixD_HoverWithControlRotorAndAvionicsBox) {
  const Linear m = linear_model({"r50-avionics", {}});
  check_f_diagonal(m, "appendix_d_F_hover_cr_avionics.csv", {});
  check_g(m, "appendix_d_G_hover_cr_avionics.csv",
          {{"u", "coll_MR", 0.40, kBoxTheta}, {"w", "B1", 0.45, kBoxTheta}, {"q", "coll_MR", 0.20, kBoxTheta}});
  // Appendix D labels its two slow oscillations the other way round from their eigenvectors (the 0.56 rad/s mode is
  // 86 % lateral by participation, in the thesis's own F as in helisim's): names not compared.
  check_modes(m, "appendix_d_modes_hover_cr_avionics.csv", 0.15, false);
}

/// Trims in the thesis's control convention: with the control rotor, the thesis's B1 and A1 columns are swapped
/// (Finding below).
struct TrimRow {
  std::string table, row, preset;
  ModelOptions options;
  double forward_ft_s;
  bool swapped_cyclic;
};

void check_trim(const TrimRow& r) {
  const CsvTable t = read_reference(r.table);
  const Model model = build_model(*preset(r.preset), r.options);
  const TrimResult trimmed =
      trim(model, default_environment(model), TrimTarget{r.forward_ft_s * units::kFoot, 0.0, 0.0, 0.0, 0.0});
  ASSERT_TRUE(trimmed.converged) << trimmed.message;
  const double tol = 0.01;  // issue: trims within 0.01 rad
  EXPECT_NEAR(trimmed.state[sx::theta], t.number(r.row, "theta0"), tol) << r.row;
  EXPECT_NEAR(trimmed.state[sx::phi], t.number(r.row, "phi0"), tol) << r.row;
  EXPECT_NEAR(trimmed.controls[cx::coll_mr], t.number(r.row, "coll_MR"), tol) << r.row;
  const std::string b1 = r.swapped_cyclic ? "A1_SP_lat_cyclic" : "B1_SP_long_cyclic";
  const std::string a1 = r.swapped_cyclic ? "B1_SP_long_cyclic" : "A1_SP_lat_cyclic";
  EXPECT_NEAR(trimmed.controls[cx::b1], t.number(r.row, b1), tol) << r.row;
  EXPECT_NEAR(trimmed.controls[cx::a1], t.number(r.row, a1), tol) << r.row;
  EXPECT_NEAR(trimmed.controls[cx::coll_tr], t.number(r.row, "coll_TR"), tol) << r.row;
}

TEST(ReferenceTables, Table5_1_HoverTrim) {
  check_trim({"table_5_1_trim_hover.csv", "hover_no_control_rotor", "r50", {false, FlappingModel::kQuasiSteady}, 0,
              false});
  check_trim({"table_5_1_trim_hover.csv", "hover_with_control_rotor", "r50", {}, 0, true});
}

TEST(ReferenceTables, Table7_1_SimulatedTrims) {
  check_trim({"table_7_1_trim.csv", "sim_hover_no_avionics_box", "r50", {}, 0, true});
  check_trim({"table_7_1_trim.csv", "sim_hover_with_avionics_box", "r50-avionics", {}, 0, true});
  check_trim({"table_7_1_trim.csv", "sim_forward_20fps_with_avionics_box", "r50-avionics", {}, 20, true});
}

// ---- Findings: each parameter or convention the tables imply, with the evidence.

TEST(Finding, HingeOffsetOfTheTablesIs2_25Inches) {
  // Appendix A prints E_MR = 0*2.25/12: with e = 0 the roll damping is a third of Table 5.2's -17.881 1/s;
  // with e = 2.25 in it is within 1 %.
  const Linear zero = linear_model({"r50-appendix-a", {false, FlappingModel::kQuasiSteady}});
  const Linear offset = linear_model({"r50", {false, FlappingModel::kQuasiSteady}});
  const double thesis = -17.881;
  const double lp_zero = zero.lin.F(zero.state("p"), zero.state("p"));
  const double lp_offset = offset.lin.F(offset.state("p"), offset.state("p"));
  EXPECT_GT(relative_error(lp_zero, thesis), 0.5) << lp_zero;
  EXPECT_LT(relative_error(lp_offset, thesis), 0.01) << lp_offset;
}

TEST(Finding, ControlRotorTrimColumnsAreSwappedInTable5_1) {
  // Without the control rotor the steady main-rotor cyclic is the swashplate tilt; with it, the steady gain is
  // k_MR + k_beta k_CR = 1.537. Table 5.1's with-control-rotor B1 (-0.007) is the no-rotor A1 (-0.0108) / 1.537 and its
  // A1 (-0.0291) is the no-rotor B1 (-0.0447) / 1.537: the columns are swapped.
  const CsvTable t = read_reference("table_5_1_trim_hover.csv");
  const ParameterSet p = *preset("r50");
  const double gain = p[Param::K_MR] + p[Param::K_BETA] * p[Param::K_CR];
  EXPECT_NEAR(t.number("hover_no_control_rotor", "B1_SP_long_cyclic") / gain,
              t.number("hover_with_control_rotor", "A1_SP_lat_cyclic"), 0.0005);  // table rounding: 4 decimals
  EXPECT_NEAR(t.number("hover_no_control_rotor", "A1_SP_lat_cyclic") / gain,
              t.number("hover_with_control_rotor", "B1_SP_long_cyclic"), 0.0005);
  // and helisim's own trims obey the same steady gain.
  const Model with = build_model(p, {});
  const Model without = build_model(p, {false, FlappingModel::kQuasiSteady});
  const TrimResult tw = trim(with, default_environment(with), {});
  const TrimResult to = trim(without, default_environment(without), {});
  EXPECT_NEAR(tw.controls[cx::b1] * gain, to.controls[cx::b1], 1e-4);
  EXPECT_NEAR(tw.controls[cx::a1] * gain, to.controls[cx::a1], 1e-4);
}

TEST(Finding, AvionicsBoxShiftsTheCombinedCgAftAndDown) {
  // "dxCG = -3 in, dzCG = 7 in" read as body axes (x forward, z down) shifts of the combined CG reproduces Table 7.1's
  // theta0 = 0.0073 rad; the opposite x sign, or a shift of the box alone, does not.
  const CsvTable t = read_reference("table_7_1_trim.csv");
  const double thesis = t.number("sim_hover_with_avionics_box", "theta0");
  auto theta_for = [](double fs_cg, double wl_cg) {
    ParameterSet p = *preset("r50");
    p[Param::WT] += 25.0;
    p[Param::FS_CG] = fs_cg;
    p[Param::WL_CG] = wl_cg;
    const Model m = build_model(p, {});
    return trim(m, default_environment(m), {}).state[sx::theta];
  };
  EXPECT_NEAR(theta_for(24.99 + 3.0, 20.154 - 7.0), thesis, 0.01);
  EXPECT_GT(std::abs(theta_for(24.99 - 3.0, 20.154 - 7.0) - thesis), 0.03);
  const double box_alone = 25.0 / 122.85;  // the box 3 in aft and 7 in below the CG moves the CG by 20 % of that
  EXPECT_GT(std::abs(theta_for(24.99 + 3.0 * box_alone, 20.154 - 7.0 * box_alone) - thesis), 0.03);
}

TEST(Finding, TablesTailRotorAddsItsInducedVelocity) {
  // With momentum theory (TR_INDUCED_SIGN = +1) Appendix A's tail rotor gives N_thetaTR = 63 rad/s^2/rad, a tail-rotor
  // pitch of 0.14 rad in hover, and tail-rotor derivatives that grow with the avionics box's weight. The tables are a
  // tail rotor whose induced velocity adds to the blade's inflow angle (T = k (w_b + v_i)): that gives Table 5.2's
  // N_thetaTR = 180.7 and N_r = -1.75, Table 5.1's 0.0046 rad, Table 7.1's 0.0166 and 0.0198 rad, and Appendix D's
  // 14 % smaller N_thetaTR with the box, all at once.
  struct Result {
    double n_theta_tr, n_r, coll_tr_hover, coll_tr_box_hover, coll_tr_box_forward, n_theta_tr_box;
  };
  auto run = [](double sign) {
    Result out{};
    for (const char* name : {"r50", "r50-avionics"}) {
      ParameterSet p = *preset(name);
      p[Param::TR_INDUCED_SIGN] = sign;
      const Model m = build_model(p, {false, FlappingModel::kQuasiSteady});
      const Environment env = default_environment(m);
      const TrimResult t = trim(m, env, {});
      const LinearModel lin = linearize(m, env, t.state, t.controls);
      const int r = 7;  // u w q theta v p phi r
      if (std::string(name) == "r50") {
        out.n_theta_tr = lin.G(r, cx::coll_tr);
        out.n_r = lin.F(r, r);
        out.coll_tr_hover = t.controls[cx::coll_tr];
      } else {
        out.n_theta_tr_box = lin.G(r, cx::coll_tr);
        out.coll_tr_box_hover = t.controls[cx::coll_tr];
        out.coll_tr_box_forward = trim(m, env, TrimTarget{20.0 * units::kFoot}).controls[cx::coll_tr];
      }
    }
    return out;
  };
  const Result momentum = run(1.0), thesis = run(-1.0);
  EXPECT_GT(relative_error(momentum.n_theta_tr, 180.7083), 0.5);
  EXPECT_GT(relative_error(momentum.n_r, -1.7523), 0.5);
  EXPECT_GT(std::abs(momentum.coll_tr_hover - 0.0046), 0.1);
  // Appendix D over Table 5.6: N_thetaTR falls to 156.16 / 180.71 = 0.864 with the box; momentum theory keeps it.
  const double box_ratio = 156.1621 / 180.708;
  EXPECT_GT(std::abs(momentum.n_theta_tr_box / momentum.n_theta_tr - box_ratio), 0.10);
  EXPECT_LT(relative_error(thesis.n_theta_tr, 180.7083), 0.10);
  EXPECT_LT(relative_error(thesis.n_r, -1.7523), 0.10);
  EXPECT_NEAR(thesis.coll_tr_hover, 0.0046, 0.002);        // Table 5.1, 0.002: a fifth of the trim tolerance
  EXPECT_NEAR(thesis.coll_tr_box_hover, 0.0166, 0.002);    // Table 7.1
  EXPECT_NEAR(thesis.coll_tr_box_forward, 0.0198, 0.002);  // Table 7.1, 20 ft/s
  EXPECT_NEAR(thesis.n_theta_tr_box / thesis.n_theta_tr, box_ratio, 0.05);
}

TEST(Finding, TablesCountClimbPowerWithTheNedSign) {
  // Table 5.2's N_w = -0.2397 and N_u = -0.0116 1/(ft s) follow from Eq. 5.33 evaluated with z down (m g zdot_NED),
  // which cancels the climb power already in T (v_i - w_r). helisim's default keeps the physical power (N_w ~ 0).
  const Linear physical = linear_model({"r50", {false, FlappingModel::kQuasiSteady}});
  ModelOptions thesis_options{false, FlappingModel::kQuasiSteady};
  thesis_options.thesis_climb_power = true;
  const Linear thesis = linear_model({"r50", thesis_options});
  const int r = physical.state("r"), w = physical.state("w"), u = physical.state("u");
  EXPECT_LT(relative_error(thesis.lin.F(r, w), -0.2397), 0.10);
  EXPECT_LT(relative_error(thesis.lin.F(r, u), -0.0116), 0.10);
  EXPECT_GT(relative_error(physical.lin.F(r, w), -0.2397), 0.5);
}

}  // namespace
}  // namespace helisim
