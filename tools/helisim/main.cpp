// helisim: the command line of the flight model — trim, trim tables, linearization and modes, frequency response,
// nonlinear and linear time histories. Thin: parses options, reads files, calls libs/, formats output.

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "helisim/analysis/analysis.hpp"
#include "helisim/flight_model/units.hpp"
#include "helisim/parameter_file/parameter_file.hpp"
#include "run.hpp"
#include "scenario.hpp"
#include "terrain_cmd.hpp"
#include "validate.hpp"

#ifndef HELISIM_PLOT_SCRIPT
#define HELISIM_PLOT_SCRIPT "tools/helisim/plot.py"
#endif

namespace {

using helisim::ControlVector;
using helisim::StateVector;
using json = nlohmann::json;

/// Bad input: reported with its reason, exit status 2, nothing written.
struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct CommonOptions {
  std::string params = "r50";
  std::vector<std::string> overrides;
  bool json = false;
  std::string units = "si";
  bool no_control_rotor = false;
  std::string flapping = "quasi-steady";
  std::string plot;
};

struct TrimOptions {
  double speed = 0.0, sideslip = 0.0, climb = 0.0, altitude = 10.0, heading = 0.0;
};

void add_common(CLI::App* app, CommonOptions& o) {
  app->add_option("--params", o.params, "parameter file or preset (r50, r50-avionics, r50-appendix-a)");
  app->add_option("--set", o.overrides, "override NAME=VALUE in Appendix A units (repeatable)");
  app->add_flag("--json", o.json, "machine-readable output");
  app->add_option("--units", o.units, "si (default) or english (ft, ft/s: the thesis's units)")
      ->check(CLI::IsMember({"si", "english"}));
  app->add_flag("--no-control-rotor", o.no_control_rotor, "k_MR = 1, k_beta = 0, control-rotor states dropped");
  app->add_option("--flapping", o.flapping, "quasi-steady (8-DOF, default) or first-order (10-DOF)")
      ->check(CLI::IsMember({"quasi-steady", "first-order"}));
  app->add_option("--plot", o.plot, "write a plot (PNG or SVG) with matplotlib");
}

void add_trim(CLI::App* app, TrimOptions& t) {
  app->add_option("--speed", t.speed, "forward speed over ground (m/s, ft/s with --units english)");
  app->add_option("--sideslip", t.sideslip, "sideward speed, positive right (m/s or ft/s)");
  app->add_option("--climb", t.climb, "climb rate, positive up (m/s or ft/s)");
  app->add_option("--altitude", t.altitude, "height of the CG (m or ft)");
  app->add_option("--heading", t.heading, "heading (rad)");
}

bool english(const CommonOptions& o) { return o.units == "english"; }
double length_scale(const CommonOptions& o) { return english(o) ? 1.0 / helisim::units::kFoot : 1.0; }

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot be read");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

helisim::ParameterSet load_parameters(const CommonOptions& o) {
  helisim::ParameterSet params;
  if (auto p = helisim::preset(o.params)) {
    params = *p;
  } else {
    const auto load = helisim::parse_parameter_text(read_file(o.params), o.params);
    if (load.error) throw InputError(load.error->message());
    params = load.params;
  }
  for (const auto& assignment : o.overrides) {
    if (auto e = helisim::apply_override(params, assignment)) throw InputError(e->message());
  }
  if (auto e = helisim::validate_parameters(params, o.params)) throw InputError(e->message());
  return params;
}

helisim::ModelOptions model_options(const CommonOptions& o) {
  helisim::ModelOptions m;
  m.control_rotor = !o.no_control_rotor;
  m.flapping = o.flapping == "first-order" ? helisim::FlappingModel::kFirstOrder : helisim::FlappingModel::kQuasiSteady;
  return m;
}

helisim::TrimTarget trim_target(const CommonOptions& o, const TrimOptions& t) {
  for (double v : {t.speed, t.sideslip, t.climb, t.altitude, t.heading})
    if (!std::isfinite(v)) throw InputError("trim target: values must be finite");
  const double k = 1.0 / length_scale(o);
  helisim::TrimTarget target;
  target.forward_m_s = t.speed * k;
  target.sideward_m_s = t.sideslip * k;
  target.climb_m_s = t.climb * k;
  target.altitude_m = t.altitude * k;
  target.heading_rad = t.heading;
  if (std::hypot(target.forward_m_s, target.sideward_m_s) > 100.0 || std::abs(target.climb_m_s) > 30.0)
    throw InputError("trim target beyond the model's envelope (speed <= 100 m/s, |climb| <= 30 m/s)");
  return target;
}

/// Unit of each state for display: velocities scale with length.
double state_scale(const CommonOptions& o, const std::string& name) {
  return (name == "u" || name == "v" || name == "w") ? length_scale(o) : 1.0;
}

json state_json(const CommonOptions& o, const StateVector& x) {
  static const char* names[] = {"u", "v", "w", "p", "q", "r", "phi", "theta", "psi", "north", "east", "down",
                                "beta_c_cr", "beta_s_cr", "a1s", "b1s"};
  json j;
  for (int i = 0; i < helisim::kStateCount; ++i) {
    const std::string n = names[i];
    const double s = (i <= 2 || (i >= 9 && i <= 11)) ? length_scale(o) : 1.0;
    j[n] = x[i] * s;
  }
  return j;
}

json controls_json(const ControlVector& u) {
  json j;
  for (int i = 0; i < helisim::kControlCount; ++i) j[helisim::control_names()[i]] = u[i];
  return j;
}

json trim_json(const CommonOptions& o, const helisim::TrimResult& t) {
  json j;
  j["converged"] = t.converged;
  j["residual"] = t.residual;
  j["iterations"] = t.iterations;
  if (!t.message.empty()) j["message"] = t.message;
  j["units"] = o.units;
  j["state"] = state_json(o, t.state);
  j["state"]["a1s"] = t.outputs.a1s_rad;
  j["state"]["b1s"] = t.outputs.b1s_rad;
  j["controls"] = controls_json(t.controls);
  const double f = english(o) ? 1.0 / helisim::units::kPound : 1.0;
  const double pw = english(o) ? 1.0 / (helisim::units::kPound * helisim::units::kFoot) : 1.0;
  j["rotor"] = {{"thrust_mr", t.outputs.thrust_mr_n * f},
                {"inflow_mr", t.outputs.inflow_mr_m_s * length_scale(o)},
                {"thrust_tr", t.outputs.thrust_tr_n * f},
                {"inflow_tr", t.outputs.inflow_tr_m_s * length_scale(o)},
                {"power_mr", t.outputs.power_mr_w * pw},
                {"torque_mr", t.outputs.torque_mr_n_m * pw},
                {"force_unit", english(o) ? "lb" : "N"},
                {"power_unit", english(o) ? "ft*lb/s" : "W"}};
  return j;
}

void print_trim_text(const CommonOptions& o, const helisim::TrimResult& t) {
  const char* vu = english(o) ? "ft/s" : "m/s";
  std::cout << (t.converged ? "trim converged" : "TRIM FAILED") << " in " << t.iterations
            << " iterations, residual " << std::scientific << std::setprecision(2) << t.residual << std::fixed << "\n";
  if (!t.message.empty()) std::cout << "  " << t.message << "\n";
  std::cout << std::setprecision(4);
  std::cout << "  theta " << t.state[helisim::sx::theta] << " rad   phi " << t.state[helisim::sx::phi] << " rad\n";
  std::cout << "  u " << t.state[helisim::sx::u] * length_scale(o) << "  v " << t.state[helisim::sx::v] * length_scale(o)
            << "  w " << t.state[helisim::sx::w] * length_scale(o) << " " << vu << "\n";
  std::cout << "  coll_mr " << t.controls[0] << "  b1 " << t.controls[1] << "  a1 " << t.controls[2] << "  coll_tr "
            << t.controls[3] << " rad\n";
  std::cout << "  a1s " << t.outputs.a1s_rad << "  b1s " << t.outputs.b1s_rad << " rad   beta_c_cr "
            << t.state[helisim::sx::beta_c_cr] << "  beta_s_cr " << t.state[helisim::sx::beta_s_cr] << " rad\n";
  std::cout << "  main-rotor thrust " << t.outputs.thrust_mr_n << " N, power " << t.outputs.power_mr_w
            << " W; tail-rotor thrust " << t.outputs.thrust_tr_n << " N\n";
}

/// F and G in the requested units: velocity rows scale by L, velocity columns by 1/L.
void scale_linear(const CommonOptions& o, helisim::LinearModel& lin) {
  for (int i = 0; i < lin.states.count; ++i) {
    const double si = state_scale(o, lin.states.name[i]);
    for (int j = 0; j < lin.states.count; ++j) lin.F(i, j) *= si / state_scale(o, lin.states.name[j]);
    for (int j = 0; j < helisim::kControlCount; ++j) lin.G(i, j) *= si;
  }
}

json matrix_json(const Eigen::MatrixXd& m) {
  json rows = json::array();
  for (int i = 0; i < m.rows(); ++i) {
    json row = json::array();
    for (int j = 0; j < m.cols(); ++j) row.push_back(m(i, j));
    rows.push_back(row);
  }
  return rows;
}

json modes_json(const std::vector<helisim::Mode>& modes) {
  json j = json::array();
  for (const auto& m : modes)
    j.push_back({{"re", m.eigenvalue.real()},
                 {"im", m.eigenvalue.imag()},
                 {"damping", m.damping},
                 {"freq", m.frequency_rad_s},
                 {"name", m.name}});
  return j;
}

void run_plot(const std::string& kind, const json& data, const std::string& out) {
  if (out.empty()) return;
  const std::string data_path = out + ".json";
  std::ofstream(data_path) << data.dump();
  const std::string cmd = "/usr/bin/python3 '" HELISIM_PLOT_SCRIPT "' " + kind + " '" + data_path + "' '" + out + "'";
  const int rc = std::system(cmd.c_str());
  std::remove(data_path.c_str());
  if (rc != 0) std::cerr << "helisim: plotting failed (needs /usr/bin/python3 with matplotlib): " << out << "\n";
}

helisim::TrimResult require_trim(const helisim::Model& model, const helisim::Environment& env,
                                 const helisim::TrimTarget& target) {
  auto t = helisim::trim(model, env, target);
  if (!t.converged) throw InputError("trim: " + t.message);
  return t;
}

int control_index(const std::string& name) {
  for (int i = 0; i < helisim::kControlCount; ++i)
    if (name == helisim::control_names()[i]) return i;
  throw InputError("unknown input '" + name + "' (coll_mr, b1, a1, coll_tr)");
}

helisim::InputTable read_input_table(const std::string& path) {
  std::istringstream in(read_file(path));
  helisim::InputTable table;
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (line.empty() || line[0] == '#' || line.rfind("t,", 0) == 0 || line.rfind("t ", 0) == 0) continue;
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream fields(line);
    double t = 0;
    ControlVector d;
    if (!(fields >> t >> d[0] >> d[1] >> d[2] >> d[3]))
      throw InputError(path + ":" + std::to_string(number) + ": expected t, coll_mr, b1, a1, coll_tr");
    if (!std::isfinite(t) || !d.allFinite())
      throw InputError(path + ":" + std::to_string(number) + ": values must be finite");
    if (!table.time_s.empty() && t <= table.time_s.back())
      throw InputError(path + ":" + std::to_string(number) + ": time must increase");
    if (d.cwiseAbs().maxCoeff() > 0.5)
      throw InputError(path + ":" + std::to_string(number) + ": deviation beyond 0.5 rad");
    table.time_s.push_back(t);
    table.deviation.push_back(d);
  }
  if (table.time_s.empty()) throw InputError(path + ": no input rows");
  return table;
}

std::vector<double> parse_range(const std::string& spec) {
  std::vector<double> parts;
  std::stringstream ss(spec);
  for (std::string item; std::getline(ss, item, ':');) {
    try {
      std::size_t used = 0;
      parts.push_back(std::stod(item, &used));
      if (used != item.size()) throw std::invalid_argument(item);
    } catch (const std::exception&) {
      throw InputError("--speeds '" + spec + "': expected START:STOP:STEP numbers");
    }
  }
  if (parts.size() != 3 || parts[2] <= 0 || parts[1] < parts[0] || (parts[1] - parts[0]) / parts[2] > 1000)
    throw InputError("--speeds '" + spec + "': expected START:STOP:STEP with STEP > 0 and STOP >= START");
  std::vector<double> values;
  for (double v = parts[0]; v <= parts[1] + 1e-9 * parts[2]; v += parts[2]) values.push_back(v);
  return values;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"helisim: R-50 flight model, trim, linearization, modes, frequency response and simulation"};
  app.require_subcommand(1);
  CommonOptions common;
  TrimOptions trim_opts;

  auto* trim_cmd = app.add_subcommand("trim", "controls and attitudes that zero all forces and moments");
  add_common(trim_cmd, common);
  add_trim(trim_cmd, trim_opts);
  helisim::cli::TrimTerrainOptions trim_terrain;
  helisim::cli::add_trim_terrain_options(trim_cmd, trim_terrain);
  helisim::cli::RangeOptions range_opts;
  auto* range_cmd = helisim::cli::add_range_command(app, range_opts);

  std::string speeds = "-20:20:5";
  std::string axis = "forward";
  auto* table_cmd = app.add_subcommand("trim-table", "trim over a range of speeds (Figure 7.1)");
  add_common(table_cmd, common);
  add_trim(table_cmd, trim_opts);
  table_cmd->add_option("--speeds", speeds, "START:STOP:STEP (m/s, ft/s with --units english)");
  table_cmd->add_option("--axis", axis, "forward (default) or sideward")->check(CLI::IsMember({"forward", "sideward"}));

  auto* lin_cmd = app.add_subcommand("linearize", "F and G by central differences about a trim, with modes");
  add_common(lin_cmd, common);
  add_trim(lin_cmd, trim_opts);

  std::string bode_input = "a1", bode_output = "p";
  double delay = 0.0, w_min = 0.1, w_max = 100.0;
  int points = 200;
  auto* bode_cmd = app.add_subcommand("bode", "frequency response of the linear model");
  add_common(bode_cmd, common);
  add_trim(bode_cmd, trim_opts);
  bode_cmd->add_option("--input", bode_input, "coll_mr, b1, a1 or coll_tr");
  bode_cmd->add_option("--output", bode_output, "a state of the linear model (u, w, q, theta, ..., p, r)");
  bode_cmd->add_option("--delay", delay, "pure delay added to the input (s)")->check(CLI::Range(0.0, 10.0));
  bode_cmd->add_option("--wmin", w_min, "lowest frequency (rad/s)")->check(CLI::PositiveNumber);
  bode_cmd->add_option("--wmax", w_max, "highest frequency (rad/s)")->check(CLI::PositiveNumber);
  bode_cmd->add_option("--points", points, "number of frequencies")->check(CLI::Range(2, 100000));

  double duration = 20.0, dt = 0.01;
  int substeps = 1;
  std::vector<std::string> inputs;
  std::string input_file, csv;
  bool linear = false;
  auto* sim_cmd = app.add_subcommand("simulate", "time history from trim");
  add_common(sim_cmd, common);
  add_trim(sim_cmd, trim_opts);
  sim_cmd->add_option("--duration", duration, "simulated time (s)")->check(CLI::Range(0.0, 1e7));
  sim_cmd->add_option("--dt", dt, "step (s), 0.01 for 100 Hz")->check(CLI::Range(1e-5, 0.1));
  sim_cmd->add_option("--substeps", substeps, "RK4 sub-steps per step")->check(CLI::Range(1, 100));
  sim_cmd->add_option("--input", inputs,
                      "step|doublet:CH:AMP_RAD:START_S:WIDTH_S, sine:CH:AMP:START:DURATION:FREQ_HZ, "
                      "chirp:CH:AMP:START:DURATION:F0_HZ:F1_HZ (repeatable)");
  sim_cmd->add_option("--input-file", input_file, "CSV of input deviations: t, coll_mr, b1, a1, coll_tr");
  sim_cmd->add_option("--csv", csv, "write t, coll_mr, b1, a1, coll_tr, u, v, w, p, q, r, phi, theta, psi (SI)");
  sim_cmd->add_flag("--linear", linear, "integrate the linear perturbation model about the trim instead");

  auto* params_cmd = app.add_subcommand("params", "print the resolved parameter set as a parameter file");
  add_common(params_cmd, common);

  helisim::cli::RunOptions run_opts;
  bool lockstep_flag = false;
  auto* run_cmd = app.add_subcommand("run", "the distributed simulation: five services as processes over DDS");
  run_cmd->add_option("--scenario", run_opts.scenario, "builtin:default (hover at 10 m, a doublet per axis), builtin:hover, builtin:nn-doublets (Fig. 8.3)");
  run_cmd->add_option("--duration", run_opts.duration_s, "simulated time [s]")->check(CLI::Range(0.0, 1e6));
  auto* rt = run_cmd->add_flag("--realtime", run_opts.realtime, "100 Hz on absolute deadlines");
  run_cmd->add_flag("--lockstep", lockstep_flag, "as fast as every service allows, deterministic (default)")->excludes(rt);
  run_cmd->add_option("--seed", run_opts.seed, "seed of the run");
  run_cmd->add_option("--controller", run_opts.controller, "controller law: hover, nn, inversion (NN off)")
      ->check(CLI::IsMember({"hover", "nn", "inversion"}));
  run_cmd->add_option("--out", run_opts.out, "HDF5 dataset (never overwritten)");
  run_cmd->add_option("--compression", run_opts.compression,
                      "gzip level of the dataset's tables, 0-9 (0: none, a file about 2x larger, lockstep ~15 % faster)")
      ->check(CLI::Range(0, 9));
  run_cmd->add_flag("--json", run_opts.json, "machine-readable summary");
  run_cmd->add_option("--without", run_opts.without, "leave a service to an outside DDS participant (repeatable)");
  run_cmd->add_option("--params", run_opts.params, "parameter file or preset");
  run_cmd->add_option("--set", run_opts.overrides, "NAME=VALUE overrides");
  run_cmd->add_option("--domain", run_opts.domain, "DDS domain id")->check(CLI::Range(0, 230));
  run_cmd->add_flag("--stall-probe,!--no-stall-probe", run_opts.stall_probe,
                    "real time: measure the platform's stalls beside the run and split deadline misses by cause (perturbs jitter)");
  run_cmd->add_flag("--shm", run_opts.shared_memory, "iceoryx shared memory between the services (starts iox-roudi)");
  run_cmd->add_option("--config", run_opts.config, "Cyclone DDS XML for every service (a lab: deploy/lab/)");
  run_cmd->add_option("--restart", run_opts.restarts,
                      "restarts per service that dies mid-run (default 3 in real time, 0 in lockstep)")
      ->check(CLI::Range(0, 100));
  run_cmd->add_option("--restart-delay", run_opts.restart_delay_s, "seconds between a service's death and its restart")
      ->check(CLI::Range(0.0, 60.0));
  run_cmd->add_option("--terrain", run_opts.terrain, "terrain for helisim-terrain (default builtin:flat)");
  run_cmd->add_option("--terrain-backend", run_opts.terrain_backend, "embree or octomap")
      ->check(CLI::IsMember({"embree", "octomap"}));

  helisim::cli::ValidateOptions validate_opts;
  auto* validate_cmd = app.add_subcommand("validate", "model validation against a flight record: name what the model misses");
  add_common(validate_cmd, common);
  validate_cmd->add_option("--data", validate_opts.data, "flight record (CSV: t, coll_mr, b1, a1, coll_tr, u, ..., psi)")
      ->required();
  validate_cmd->add_option("--report", validate_opts.report_dir, "directory for plots and the extended parameter file");

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return 2;
  }

  if (*run_cmd) {
    try {
      if (run_opts.scenario.rfind("builtin:", 0) != 0) {
        // A scenario file, then whatever the command line gave explicitly on top.
        helisim::cli::RunOptions from_file;
        from_file.scenario = run_opts.scenario;
        std::ifstream in(run_opts.scenario);
        if (!in) throw helisim::cli::RunInputError(run_opts.scenario + ": cannot be read");
        std::stringstream text;
        text << in.rdbuf();
        helisim::cli::apply_scenario_text(text.str(), run_opts.scenario, from_file);
        if (run_cmd->count("--duration")) from_file.duration_s = run_opts.duration_s;
        if (run_cmd->count("--realtime")) from_file.realtime = true;
        if (lockstep_flag) from_file.realtime = false;
        if (run_cmd->count("--seed")) from_file.seed = run_opts.seed;
        if (run_cmd->count("--controller")) from_file.controller = run_opts.controller;
        if (run_cmd->count("--out")) from_file.out = run_opts.out;
        if (run_cmd->count("--without")) from_file.without = run_opts.without;
        if (run_cmd->count("--params")) from_file.params = run_opts.params;
        if (run_cmd->count("--set")) from_file.overrides = run_opts.overrides;
        if (run_cmd->count("--domain")) from_file.domain = run_opts.domain;
        if (run_cmd->count("--config")) from_file.config = run_opts.config;
        if (run_cmd->count("--restart")) from_file.restarts = run_opts.restarts;
        from_file.restart_delay_s = run_opts.restart_delay_s;
        if (run_cmd->count("--terrain")) from_file.terrain = run_opts.terrain;
        if (run_cmd->count("--terrain-backend")) from_file.terrain_backend = run_opts.terrain_backend;
        from_file.json = run_opts.json;
        from_file.shared_memory = run_opts.shared_memory;
        from_file.stall_probe = run_opts.stall_probe;
        run_opts = from_file;
      }
      if (!run_opts.config.empty() && !std::filesystem::is_regular_file(run_opts.config))
        throw helisim::cli::RunInputError("--config '" + run_opts.config + "': no such file");
      return helisim::cli::run_command(run_opts, std::cout, std::cerr);
    } catch (const helisim::cli::RunInputError& e) {
      std::cerr << "helisim run: " << e.what() << "\n";
      return 2;
    } catch (const std::exception& e) {
      std::cerr << "helisim run: " << e.what() << "\n";
      return 1;
    }
  }
  if (*range_cmd) return helisim::cli::run_range_command(range_opts, std::cout, std::cerr);
  try {
    const helisim::ParameterSet params = load_parameters(common);
    const helisim::Model model = helisim::build_model(params, model_options(common));
    const helisim::Environment env = helisim::default_environment(model);

    if (*validate_cmd) {
      validate_opts.json = common.json;
      validate_opts.params_name = common.params;
      validate_opts.plot_script = HELISIM_VALIDATE_PLOT_SCRIPT;
      // A record states its own units ("# units: english"), and the report draws the plots.
      if (validate_cmd->count("--units") || validate_cmd->count("--plot"))
        throw InputError("validate: --units and --plot do not apply (the record's '# units:' line; --report DIR)");
      validate_opts.overrides = common.overrides;
      validate_opts.no_control_rotor = common.no_control_rotor;
      if (validate_cmd->count("--flapping")) validate_opts.flapping = common.flapping;
      try {
        return helisim::cli::validate_command(validate_opts, std::cout, std::cerr);
      } catch (const helisim::cli::ValidateInputError& e) {
        throw InputError(e.what());
      }
    }
    if (*params_cmd) {
      if (common.json) {
        json out = json::object();
        for (int i = 0; i < helisim::kParamCount; ++i) {
          const auto& info = helisim::parameter_table()[i];
          out[std::string(info.name)] = {{"value", params.values[i]}, {"unit", std::string(info.unit)}};
        }
        std::cout << out.dump(2) << "\n";
      } else {
        std::cout << helisim::to_parameter_text(params, "helisim parameter set (" + common.params + ")");
      }
      return 0;
    }
    if (*trim_cmd && trim_cmd->count("--altitude-agl")) {  // in ground effect over terrain
      json ground_effect;
      helisim::TrimResult t;
      try {
        t = helisim::cli::trim_over_terrain(model, env, trim_target(common, trim_opts), trim_terrain, ground_effect);
      } catch (const std::runtime_error& e) {
        throw InputError(e.what());
      }
      json j = trim_json(common, t);
      j["ground_effect"] = ground_effect;
      if (common.json) std::cout << j.dump(2) << "\n";
      else print_trim_text(common, t), std::cout << "  ground effect: " << ground_effect.dump() << "\n";
      return t.converged ? 0 : 2;
    }
    if (*trim_cmd) {
      const auto t = helisim::trim(model, env, trim_target(common, trim_opts));
      if (common.json) std::cout << trim_json(common, t).dump(2) << "\n";
      else print_trim_text(common, t);
      return t.converged ? 0 : 2;
    }
    if (*table_cmd) {
      json rows = json::array();
      bool all = true;
      for (double s : parse_range(speeds)) {
        TrimOptions o = trim_opts;
        (axis == "forward" ? o.speed : o.sideslip) = s;
        const auto t = helisim::trim(model, env, trim_target(common, o));
        all = all && t.converged;
        json row = trim_json(common, t);
        row["speed"] = s;
        rows.push_back(row);
      }
      json out = {{"axis", axis}, {"units", common.units}, {"rows", rows}};
      if (common.json) {
        std::cout << out.dump(2) << "\n";
      } else {
        std::cout << "speed     theta      phi      coll_mr    b1         a1         coll_tr   converged\n";
        for (const auto& r : rows)
          std::cout << std::fixed << std::setprecision(4) << std::setw(8) << r["speed"].get<double>() << " "
                    << std::setw(9) << r["state"]["theta"].get<double>() << " " << std::setw(9)
                    << r["state"]["phi"].get<double>() << " " << std::setw(9) << r["controls"]["coll_mr"].get<double>()
                    << " " << std::setw(9) << r["controls"]["b1"].get<double>() << " " << std::setw(9)
                    << r["controls"]["a1"].get<double>() << " " << std::setw(9)
                    << r["controls"]["coll_tr"].get<double>() << "  " << (r["converged"].get<bool>() ? "yes" : "NO")
                    << "\n";
      }
      run_plot("trim-table", out, common.plot);
      return all ? 0 : 2;
    }
    const helisim::TrimResult t = require_trim(model, env, trim_target(common, trim_opts));
    if (*lin_cmd) {
      helisim::LinearModel lin = helisim::linearize(model, env, t.state, t.controls);
      const auto modes = helisim::modes(lin);
      scale_linear(common, lin);
      json states = json::array();
      for (int i = 0; i < lin.states.count; ++i) states.push_back(lin.states.name[i]);
      json out = {{"units", common.units},
                  {"states", states},
                  {"inputs", {"coll_mr", "b1", "a1", "coll_tr"}},
                  {"F", matrix_json(lin.F)},
                  {"G", matrix_json(lin.G)},
                  {"modes", modes_json(modes)},
                  {"trim", trim_json(common, t)}};
      if (common.json) {
        std::cout << out.dump(2) << "\n";
      } else {
        std::cout << "F (" << common.units << ")\n       ";
        for (int j = 0; j < lin.states.count; ++j) std::cout << std::setw(11) << lin.states.name[j];
        std::cout << "\n";
        for (int i = 0; i < lin.states.count; ++i) {
          std::cout << std::setw(10) << lin.states.name[i];
          for (int j = 0; j < lin.states.count; ++j) std::cout << std::setw(11) << std::setprecision(4) << lin.F(i, j);
          std::cout << "\n";
        }
        std::cout << "G\n          " << std::setw(11) << "coll_mr" << std::setw(11) << "b1" << std::setw(11) << "a1"
                  << std::setw(11) << "coll_tr\n";
        for (int i = 0; i < lin.states.count; ++i) {
          std::cout << std::setw(10) << lin.states.name[i];
          for (int j = 0; j < helisim::kControlCount; ++j) std::cout << std::setw(11) << lin.G(i, j);
          std::cout << "\n";
        }
        std::cout << "modes\n";
        for (const auto& m : modes)
          std::cout << std::setw(10) << m.eigenvalue.real() << std::setw(10) << m.eigenvalue.imag() << "  damping "
                    << std::setw(8) << m.damping << "  freq " << std::setw(8) << m.frequency_rad_s << " rad/s  "
                    << m.name << "\n";
      }
      run_plot("poles", out, common.plot);
      return 0;
    }
    if (*bode_cmd) {
      helisim::LinearModel lin = helisim::linearize(model, env, t.state, t.controls);
      scale_linear(common, lin);
      const int input = control_index(bode_input);
      int output = -1;
      for (int i = 0; i < lin.states.count; ++i)
        if (bode_output == lin.states.name[i]) output = i;
      if (output < 0) throw InputError("unknown output '" + bode_output + "' for this model's states");
      if (w_max <= w_min) throw InputError("--wmax must exceed --wmin");
      const auto r = helisim::frequency_response(lin, input, output, helisim::log_frequencies(w_min, w_max, points), delay);
      json out = {{"input", bode_input}, {"output", bode_output}, {"delay_s", delay}, {"units", common.units},
                  {"freq_rad_s", r.freq_rad_s}, {"gain_db", r.gain_db}, {"phase_deg", r.phase_deg}};
      if (common.json) {
        std::cout << out.dump(2) << "\n";
      } else {
        std::cout << "freq_rad_s  gain_db  phase_deg   (" << bode_output << " / " << bode_input << ")\n";
        for (std::size_t k = 0; k < r.freq_rad_s.size(); k += std::max<std::size_t>(1, r.freq_rad_s.size() / 20))
          std::cout << std::setw(10) << r.freq_rad_s[k] << std::setw(10) << r.gain_db[k] << std::setw(10)
                    << r.phase_deg[k] << "\n";
      }
      run_plot("bode", out, common.plot);
      return 0;
    }
    if (*sim_cmd) {
      std::vector<helisim::InputSignal> signals;
      for (const auto& spec : inputs) {
        helisim::InputSignal s;
        const std::string why = helisim::parse_input_signal(spec, s);
        if (!why.empty()) throw InputError("--input: " + why);
        signals.push_back(s);
      }
      helisim::InputTable table;
      if (!input_file.empty()) table = read_input_table(input_file);
      helisim::SimulationSettings settings;
      settings.duration_s = duration;
      settings.dt_s = dt;
      settings.substeps = substeps;
      settings.linear = linear;
      std::ofstream csv_out;
      if (!csv.empty()) {
        csv_out.open(csv);
        if (!csv_out) throw InputError(csv + ": cannot be written");
        csv_out << "t,coll_mr,b1,a1,coll_tr,u,v,w,p,q,r,phi,theta,psi\n" << std::setprecision(9);
      }
      std::function<void(const helisim::SimulationSample&)> sink;
      if (csv_out.is_open()) {
        sink = [&csv_out](const helisim::SimulationSample& s) {
          csv_out << s.t_s;
          for (int i = 0; i < helisim::kControlCount; ++i) csv_out << ',' << s.controls[i];
          for (int i = 0; i <= helisim::sx::psi; ++i) csv_out << ',' << s.state[i];
          csv_out << '\n';
        };
      }
      const auto summary = helisim::simulate(model, env, t, signals, input_file.empty() ? nullptr : &table, settings, sink);
      json out = {{"steps", summary.steps},
                  {"duration_s", duration},
                  {"linear", linear},
                  {"diverged", summary.diverged},
                  {"final_state", state_json(common, summary.final_state)},
                  {"peak_excursion", state_json(common, summary.peak_deviation)},
                  {"units", common.units}};
      if (summary.diverged) out["diverged_at_s"] = summary.diverged_at_s;
      if (!csv.empty()) out["csv"] = csv;
      if (common.json) {
        std::cout << out.dump(2) << "\n";
      } else {
        std::cout << "simulated " << summary.steps << " steps (" << duration << " s, " << (linear ? "linear" : "nonlinear")
                  << ")" << (summary.diverged ? ", DIVERGED" : "") << "\n";
        const auto& pk = out["peak_excursion"];
        std::cout << std::setprecision(4) << "  peak excursion: u " << pk["u"].get<double>() << " v "
                  << pk["v"].get<double>() << " w " << pk["w"].get<double>() << " ("
                  << (english(common) ? "ft/s" : "m/s") << "), p " << pk["p"].get<double>() << " q "
                  << pk["q"].get<double>() << " r " << pk["r"].get<double>() << " rad/s, phi " << pk["phi"].get<double>()
                  << " theta " << pk["theta"].get<double>() << " psi " << pk["psi"].get<double>() << " rad\n";
        if (!csv.empty()) std::cout << "  wrote " << csv << "\n";
      }
      return summary.diverged ? 1 : 0;
    }
  } catch (const InputError& e) {
    std::cerr << "helisim: " << e.what() << "\n";
    return 2;
  }
  return 0;
}
