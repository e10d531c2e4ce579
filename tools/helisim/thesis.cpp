#include "thesis.hpp"

#include "json_matrix.hpp"

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "helisim/analysis/analysis.hpp"
#include "helisim/flight_model/constants.hpp"
#include "helisim/flight_model/units.hpp"
#include "helisim/flight_test/flight_test.hpp"
#include "helisim/nn_control/nn_experiment.hpp"
#include "helisim/parameter_file/vehicle.hpp"
#include "helisim/plant/plant.hpp"

namespace helisim::cli {
namespace {

using json = nlohmann::json;

double english_scale(const char* name) {
  const std::string s = name;
  return (s == "u" || s == "v" || s == "w") ? 1.0 / units::kFoot : 1.0;
}

json complex_list(const std::vector<std::complex<double>>& v) {
  json out = json::array();
  for (const auto& c : v) out.push_back({c.real(), c.imag()});
  return out;
}

VehicleConfig vehicle(const std::string& preset, bool control_rotor = true) {
  VehicleConfig c = *preset_vehicle(preset);
  c.sections.model.control_rotor = control_rotor;
  return c;
}

plant::PlantTrim trimmed(const plant::PlantModel& m, double forward_ft_s = 0.0) {
  TrimTarget t;
  t.altitude_m = 10.0;
  t.forward_m_s = forward_ft_s * units::kFoot;
  plant::PlantTrim p = plant::trim(m, t);
  if (!p.trim.converged) throw InputError("thesis: no trim at " + std::to_string(forward_ft_s) + " ft/s");
  return p;
}

json trim_json(const plant::PlantTrim& p) {
  const auto& x = p.trim.state;
  const auto& u = p.trim.controls;
  return {{"theta0", x[sx::theta]}, {"phi0", x[sx::phi]}, {"b1", u[cx::b1]},
          {"a1", u[cx::a1]},       {"coll_mr", u[cx::coll_mr]}, {"coll_tr", u[cx::coll_tr]}};
}

/// The bare airframe's linear model in hover in the tables' English units, with modes.
json linear_json(const VehicleConfig& c, LinearModel* keep = nullptr) {
  const plant::PlantModel m = plant::build_plant(c, 0.01, nullptr, true);
  LinearModel lin = plant::linearize(m, trimmed(m));
  for (int i = 0; i < lin.states.count; ++i) {
    for (int j = 0; j < lin.states.count; ++j)
      lin.F(i, j) *= english_scale(lin.states.name[i]) / english_scale(lin.states.name[j]);
    for (int j = 0; j < kControlCount; ++j) lin.G(i, j) *= english_scale(lin.states.name[i]);
  }
  json states = json::array(), modes_out = json::array();
  for (int i = 0; i < lin.states.count; ++i) states.push_back(lin.states.name[i]);
  for (const Mode& mode : modes(lin))
    modes_out.push_back({{"re", mode.eigenvalue.real()}, {"im", mode.eigenvalue.imag()}, {"name", mode.name},
                         {"freq", mode.frequency_rad_s}, {"damping", mode.damping}});
  if (keep) *keep = lin;
  return {{"states", states}, {"inputs", {"coll_mr", "b1", "a1", "coll_tr"}}, {"F", matrix_json(lin.F)},
          {"G", matrix_json(lin.G)}, {"modes", modes_out}};
}

json dwells(const plant::PlantModel& m, bool measured) {
  const plant::PlantTrim t = flight_test::hover_trim(m);
  flight_test::DwellOptions o;
  o.measured = measured;
  json axes = json::array();
  for (const auto& axis : flight_test::section_7_2_axes()) {
    const flight_test::AxisIdentification id = flight_test::identify_axis(m, t, axis, o);
    axes.push_back({{"axis", axis.rate},
                    {"a", std::isfinite(id.fit.a) ? json(id.fit.a) : json(nullptr)},
                    {"b", std::isfinite(id.fit.b) ? json(id.fit.b) : json(nullptr)},
                    {"td_s", id.fit.td_s},
                    {"tau_s", id.fit.tau_s},
                    {"gain", id.fit.gain},
                    {"rms_phase_deg", id.fit.rms_phase_deg},
                    {"rms_gain_db", id.fit.rms_gain_db},
                    {"freq_rad_s", id.freq_rad_s},
                    {"flown", complex_list(id.flown)},
                    {"linear", complex_list(id.linear)}});
  }
  return axes;
}

json step_json(const flight_test::StepRecord& s, const OutputErrorFit& fit, const ParametrizedLinearModel& model) {
  const Eigen::MatrixXd sim = simulate_linear(model, fit.theta, s.t_s, s.u);
  return {{"t", s.t_s},
          {"u", std::vector<double>(s.u.data(), s.u.data() + s.u.rows())},
          {"x", matrix_json(s.x)},
          {"fit", matrix_json(sim)},
          {"theta", std::vector<double>(fit.theta.data(), fit.theta.data() + fit.theta.size())},
          {"cost", fit.cost},
          {"initial_cost", fit.initial_cost},
          {"iterations", fit.iterations},
          {"converged", fit.converged}};
}

json chapter7() {
  json out;
  const plant::PlantModel bare = plant::build_plant(vehicle("r50-avionics"), 0.01, nullptr, true);
  const plant::PlantModel flight = plant::build_plant(vehicle("r50-flight"), 0.01);
  out["table_7_2"] = {{"bare", dwells(bare, false)}, {"flight", dwells(flight, true)}};

  const plant::PlantTrim t = flight_test::hover_trim(flight);
  const flight_test::StepRecord lat = flight_test::fly_step(flight, t, cx::a1, 0.02, 2.0, 10.0, true, 1);
  const flight_test::StepRecord lon = flight_test::fly_step(flight, t, cx::b1, 0.02, 2.0, 12.0, true, 1);
  out["table_7_3"] = step_json(lat, flight_test::fit_table_7_3(lat), flight_test::eq_7_17_model());
  out["table_7_4"] = step_json(lon, flight_test::fit_table_7_4(lon), flight_test::eq_7_18_model());

  // Eq. 7.10: the decoupled longitudinal part of the bare avionics-box model (Appendix D), and Figure 7.7.
  LinearModel lin;
  out["appendix_d"] = linear_json(vehicle("r50-avionics"), &lin);
  const char* names[] = {"u", "w", "q", "theta", "beta_c_cr"};
  std::vector<int> idx;
  for (const char* n : names)
    for (int i = 0; i < lin.states.count; ++i)
      if (std::string(lin.states.name[i]) == n) idx.push_back(i);
  LinearModel lon_model;
  lon_model.states.count = 5;
  lon_model.F.resize(5, 5);
  lon_model.G = Eigen::MatrixXd::Zero(5, kControlCount);
  for (int i = 0; i < 5; ++i) {
    lon_model.states.name[i] = names[i];
    lon_model.states.index[i] = lin.states.index[idx[i]];
    for (int j = 0; j < 5; ++j) lon_model.F(i, j) = lin.F(idx[i], idx[j]);
    lon_model.G(i, cx::b1) = lin.G(idx[i], cx::b1);
  }
  const std::vector<double> w = log_frequencies(1.0, 100.0, 120);
  const FrequencyResponse fig77 = frequency_response(lon_model, cx::b1, 2, w, 0.31);
  const plant::PlantTrim ft = flight_test::hover_trim(flight);
  const StateSelection fs = plant::airframe_states(flight, ft);
  int q_pos = 0;
  for (int i = 0; i < fs.count; ++i)
    if (std::string(fs.name[i]) == "q") q_pos = i;
  const FrequencyResponse flight_fr = plant::frequency_response(flight, ft, cx::b1, q_pos, w);
  out["eq_7_10"] = {{"states", names},
                    {"F", matrix_json(lon_model.F)},
                    {"G", matrix_json(lon_model.G.col(cx::b1))}};
  out["figure_7_7"] = {{"freq_rad_s", w},
                       {"model_delay_gain_db", fig77.gain_db},
                       {"model_delay_phase_deg", fig77.phase_deg},
                       {"r50_flight_gain_db", flight_fr.gain_db},
                       {"r50_flight_phase_deg", flight_fr.phase_deg}};

  out["figure_7_1"] = json::array();
  const plant::PlantModel box = plant::build_plant(vehicle("r50-avionics"), 0.01, nullptr, true);
  for (int v = -20; v <= 20; v += 5) {
    json row = trim_json(trimmed(box, v));
    row["speed_ft_s"] = v;
    out["figure_7_1"].push_back(row);
  }
  out["table_7_1"] = {{"sim_hover_no_avionics_box", trim_json(trimmed(plant::build_plant(vehicle("r50"), 0.01, nullptr, true)))},
                      {"sim_hover_with_avionics_box", trim_json(trimmed(box))},
                      {"sim_forward_20fps_with_avionics_box", trim_json(trimmed(box, 20.0))}};
  return out;
}

json chapter5() {
  json out;
  out["table_5_2_5_4"] = linear_json(vehicle("r50", false));
  out["table_5_5_5_7"] = linear_json(vehicle("r50"));
  out["table_5_1"] = {
      {"hover_no_control_rotor", trim_json(trimmed(plant::build_plant(vehicle("r50", false), 0.01, nullptr, true)))},
      {"hover_with_control_rotor", trim_json(trimmed(plant::build_plant(vehicle("r50"), 0.01, nullptr, true)))}};
  return out;
}

/// Figure 8.3: the NN controller's pitch-rate doublets with the wrong inversion model, NN off and on
/// (libs/nn_control's experiment, seed 1, 60 s).
json chapter8() {
  const VehicleConfig r50 = *preset_vehicle("r50");
  const NnNominalHover nominal = nn_nominal_hover(r50, 10.0);
  json out;
  for (bool on : {false, true}) {
    NnExperimentOptions o;
    o.nn_enabled = on;
    std::vector<double> t, cmd, q;
    const NnExperimentResult r = run_nn_experiment(
        r50, nominal, nominal.config, o, [&](double ts, const StateVector& x, const NnControllerState&) {
          if (std::lround(ts * 100) % 5 != 0) return;
          t.push_back(ts), cmd.push_back(nn_experiment_pitch_command(o, ts)), q.push_back(x[sx::q]);
        });
    out[on ? "nn_on" : "nn_off"] = {{"t", t}, {"q_cmd", cmd}, {"q", q},
                                    {"tracking_rms_rad_s", {r.tracking_rms_rad_s[0], r.tracking_rms_rad_s[1],
                                                            r.tracking_rms_rad_s[2]}},
                                    {"finite", r.finite}};
  }
  return out;
}

}  // namespace

int run_thesis(const std::string& out_dir) {
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec || !std::filesystem::is_directory(out_dir)) throw InputError(out_dir + ": --out: cannot be created");
  json data;
  data["chapter5"] = chapter5();
  data["chapter7"] = chapter7();
  data["chapter8"] = chapter8();
  const std::string path = out_dir + "/thesis_data.json";
  std::ofstream file(path);
  if (!(file << data.dump(1))) throw InputError(path + ": --out: cannot be written");
  file.close();
  const std::string cmd = "/usr/bin/python3 '" HELISIM_THESIS_SCRIPT "' '" + path + "' '" HELISIM_REFERENCE_DIR "' '" +
                          out_dir + "'";
  const int rc = std::system(cmd.c_str());
  if (rc != 0) {
    std::cerr << "helisim thesis: the report script failed (needs /usr/bin/python3 with numpy and matplotlib)\n";
    return 1;
  }
  return 0;
}

}  // namespace helisim::cli
