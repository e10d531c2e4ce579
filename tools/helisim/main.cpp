// helisim: the command line of the vehicle -- trim, trim tables, linearization and modes, frequency response,
// nonlinear and linear time histories, validation, and the distributed run. Thin: parses options, reads files, calls
// libs/ (the one plant: libs/plant), formats output. Bad input exits 2 with file:line: key: reason; an internal error
// exits 1 with its message.

#include <CLI/CLI.hpp>
#include <sys/wait.h>
#include <unistd.h>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "helisim/analysis/analysis.hpp"
#include "helisim/flight_model/units.hpp"
#include "helisim/parameter_file/parameter_file.hpp"
#include "batch.hpp"
#include "contract_doc.hpp"
#include "helisim/plant/plant.hpp"
#include "lab_keys.hpp"
#include "run.hpp"
#include "scenario.hpp"
#include "simulate.hpp"
#include "terrain_cmd.hpp"
#include "thesis.hpp"
#include "validate.hpp"
#include "json_matrix.hpp"
#include "vehicle_cli.hpp"

#ifndef HELISIM_BATCH_SUMMARIZE_SCRIPT
#define HELISIM_BATCH_SUMMARIZE_SCRIPT "tools/helisim/batch_summarize.py"
#endif
#ifndef HELISIM_PLOT_SCRIPT
#define HELISIM_PLOT_SCRIPT "tools/helisim/plot.py"
#endif

namespace {

using helisim::ControlVector;
using helisim::InputError;
using helisim::StateVector;
using helisim::cli::VehicleOptions;
using helisim::cli::matrix_json;
using json = nlohmann::json;

/// The default height of a trim: 10 m whatever --units says (the ground effect depends on it).
constexpr double kDefaultAltitude_m = 10.0;

struct TrimOptions {
  double speed = 0.0, sideslip = 0.0, climb = 0.0, heading = 0.0;
  double altitude = std::numeric_limits<double>::quiet_NaN();  ///< NaN: kDefaultAltitude_m
  double altitude_agl = -1.0;  ///< >= 0: the CG this high above the terrain under the origin (replaces altitude)
};

void add_trim(CLI::App* app, TrimOptions& t) {
  app->add_option("--speed", t.speed, "forward speed over ground (m/s, ft/s with --units english)");
  app->add_option("--sideslip", t.sideslip, "sideward speed, positive right (m/s or ft/s)");
  app->add_option("--climb", t.climb, "climb rate, positive up (m/s or ft/s)");
  app->add_option("--altitude", t.altitude, "height of the CG above the NED origin (m or ft; default 10 m)")
      ->check(CLI::Validator(
          [](std::string& v) {
            char* end = nullptr;
            const double x = std::strtod(v.c_str(), &end);
            return std::isfinite(x) && std::abs(x) <= 1e5 ? std::string() : "must be a finite height within 100 km";
          },
          "HEIGHT"));
  app->add_option("--altitude-agl", t.altitude_agl,
                  "height of the CG above the terrain under the origin, in its ground effect (m; replaces --altitude)")
      ->check(CLI::Range(0.01, 1000.0));
  app->add_option("--heading", t.heading, "heading (rad)");
}

bool english(const VehicleOptions& o) { return o.units == "english"; }
double length_scale(const VehicleOptions& o) { return english(o) ? 1.0 / helisim::units::kFoot : 1.0; }

helisim::TrimTarget trim_target(const VehicleOptions& o, const TrimOptions& t) {
  for (double v : {t.speed, t.sideslip, t.climb, t.heading})
    if (!std::isfinite(v)) throw InputError("trim target: values must be finite");
  if (std::isinf(t.altitude)) throw InputError("trim target: values must be finite");
  const double k = 1.0 / length_scale(o);
  helisim::TrimTarget target;
  target.forward_m_s = t.speed * k;
  target.sideward_m_s = t.sideslip * k;
  target.climb_m_s = t.climb * k;
  target.altitude_m = std::isnan(t.altitude) ? kDefaultAltitude_m : t.altitude * k;
  target.heading_rad = t.heading;
  if (std::hypot(target.forward_m_s, target.sideward_m_s) > 100.0 || std::abs(target.climb_m_s) > 30.0)
    throw InputError("trim target beyond the model's envelope (speed <= 100 m/s, |climb| <= 30 m/s)");
  return target;
}

/// The surface's height (up) under the origin, for --altitude-agl.
double terrain_height_up_m(const helisim::terrain::Terrain& t) {
  const Eigen::Vector3d probe(0.0, 0.0, t.bounds().min_ned_m.z() - 1.0);
  const auto below = helisim::terrain::height_above_terrain(t, probe, t.bounds().max_ned_m.z() - probe.z() + 1.0);
  if (!below.valid) throw InputError("--altitude-agl: no terrain below the trim position (0, 0)");
  return -(probe.z() + below.height_m);
}

/// Unit of each state for display: velocities scale with length.
double state_scale(const VehicleOptions& o, const std::string& name) {
  return (name == "u" || name == "v" || name == "w" || name == "down") ? length_scale(o) : 1.0;
}

json state_json(const VehicleOptions& o, const StateVector& x) {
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

json number_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json trim_json(const VehicleOptions& o, const helisim::plant::PlantTrim& p, const helisim::plant::PlantModel& m) {
  const helisim::TrimResult& t = p.trim;
  json j;
  j["converged"] = t.converged;
  j["residual"] = t.residual;
  j["iterations"] = t.iterations;
  if (!t.message.empty()) j["message"] = t.message;
  j["units"] = o.units;
  j["bare"] = o.bare;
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
                {"power_tr", t.outputs.power_tr_w * pw},
                {"torque_mr", t.outputs.torque_mr_n_m * pw},
                {"force_unit", english(o) ? "lb" : "N"},
                {"power_unit", english(o) ? "ft*lb/s" : "W"}};
  // The plant's steady air and ground at the trim (libs/plant trim()).
  j["ground_effect"] = {{"thrust_ratio", p.ground.ratio},
                        {"hub_height_agl_m", number_or_null(p.ground.hub_height_agl_m)},
                        {"hub_height_over_radius", number_or_null(p.ground.hub_height_agl_m / m.airframe.main_rotor.radius_m)},
                        {"terrain", o.terrain},
                        {"passes", p.passes}};
  j["wind_ned_m_s"] = {p.env.wind_ned_m_s.x(), p.env.wind_ned_m_s.y(), p.env.wind_ned_m_s.z()};
  return j;
}

void print_trim_text(const VehicleOptions& o, const helisim::plant::PlantTrim& p) {
  const helisim::TrimResult& t = p.trim;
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
  if (!o.bare)
    std::cout << "  ground effect T_IGE/T_OGE " << std::setprecision(6) << p.ground.ratio << " (hub "
              << std::setprecision(3) << p.ground.hub_height_agl_m << " m above " << o.terrain << "), wind "
              << p.env.wind_ned_m_s.transpose() << " m/s NED\n";
}

/// F and G in the requested units: velocity rows scale by L, velocity columns by 1/L.
void scale_linear(const VehicleOptions& o, helisim::LinearModel& lin) {
  for (int i = 0; i < lin.states.count; ++i) {
    const double si = state_scale(o, lin.states.name[i]);
    for (int j = 0; j < lin.states.count; ++j) lin.F(i, j) *= si / state_scale(o, lin.states.name[j]);
    for (int j = 0; j < helisim::kControlCount; ++j) lin.G(i, j) *= si;
  }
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

int control_index(const std::string& name) {
  for (int i = 0; i < helisim::kControlCount; ++i)
    if (name == helisim::control_names()[i]) return i;
  throw InputError("unknown input '" + name + "' (coll_mr, b1, a1, coll_tr)");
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
  CLI::App app{"helisim: the R-50 -- trim, linearization, modes, frequency response, simulation, validation, runs"};
  app.require_subcommand(1);
  VehicleOptions common;
  TrimOptions trim_opts;

  auto* trim_cmd = app.add_subcommand("trim", "controls and attitudes that zero all forces and moments");
  helisim::cli::add_vehicle_options(trim_cmd, common);
  add_trim(trim_cmd, trim_opts);
  helisim::cli::RangeOptions range_opts;
  auto* range_cmd = helisim::cli::add_range_command(app, range_opts);

  std::string speeds = "-20:20:5";
  std::string axis = "forward";
  auto* table_cmd = app.add_subcommand("trim-table", "trim over a range of speeds (Figure 7.1)");
  helisim::cli::add_vehicle_options(table_cmd, common);
  add_trim(table_cmd, trim_opts);
  table_cmd->add_option("--speeds", speeds, "START:STOP:STEP (m/s, ft/s with --units english)");
  table_cmd->add_option("--axis", axis, "forward (default) or sideward")->check(CLI::IsMember({"forward", "sideward"}));

  auto* lin_cmd = app.add_subcommand(
      "linearize", "F and G by central differences about a trim, with modes (the actuators' lags and Pade delays)");
  helisim::cli::add_vehicle_options(lin_cmd, common);
  add_trim(lin_cmd, trim_opts);

  std::string bode_input = "a1", bode_output = "p";
  double delay = 0.0, w_min = 0.1, w_max = 100.0;
  int points = 200;
  auto* bode_cmd = app.add_subcommand("bode", "frequency response of the linear model (the actuators exactly)");
  helisim::cli::add_vehicle_options(bode_cmd, common);
  add_trim(bode_cmd, trim_opts);
  bode_cmd->add_option("--input", bode_input, "coll_mr, b1, a1 or coll_tr");
  bode_cmd->add_option("--output", bode_output, "a state of the linear model (u, w, q, theta, ..., p, r)");
  bode_cmd->add_option("--delay", delay, "pure delay added to the input (s)")->check(CLI::Range(0.0, 10.0));
  bode_cmd->add_option("--wmin", w_min, "lowest frequency (rad/s)")->check(CLI::PositiveNumber);
  bode_cmd->add_option("--wmax", w_max, "highest frequency (rad/s)")->check(CLI::PositiveNumber);
  bode_cmd->add_option("--points", points, "number of frequencies")->check(CLI::Range(2, 100000));

  helisim::cli::SimulateOptions sim;
  auto* sim_cmd = app.add_subcommand("simulate", "time history of the whole plant from trim, in-process");
  helisim::cli::add_vehicle_options(sim_cmd, common);
  add_trim(sim_cmd, trim_opts);
  sim_cmd->add_option("--duration", sim.duration_s, "simulated time (s)")->check(CLI::Range(0.0, 1e7));
  sim_cmd->add_option("--dt", sim.dt_s, "step (s), 0.01 for 100 Hz")->check(CLI::Range(1e-5, 0.1));
  sim_cmd->add_option("--substeps", sim.substeps, "RK4 sub-steps per step")->check(CLI::Range(1, 100));
  sim_cmd->add_option("--input", sim.inputs,
                      "step|doublet:CH:AMP_RAD:START_S:WIDTH_S, sine:CH:AMP:START:DURATION:FREQ_HZ, "
                      "chirp:CH:AMP:START:DURATION:F0_HZ:F1_HZ (repeatable)");
  sim_cmd->add_option("--input-file", sim.input_file, "CSV of input deviations: t, coll_mr, b1, a1, coll_tr");
  sim_cmd->add_option("--csv", sim.csv,
                      "write t, coll_mr, b1, a1, coll_tr (the commands), u, v, w, p, q, r, phi, theta, psi (SI)");
  sim_cmd->add_option("--out", sim.out, "HDF5 dataset with helisim run's tables (truth, actuators, environment[, sensors])");
  sim_cmd->add_flag("--sensors", sim.sensors, "also the sensors' output equation (CSV columns, the dataset's sensors)");
  sim_cmd->add_option("--seed", sim.seed, "seed of the turbulence and the sensors' noise");
  sim_cmd->add_option("--scenario", sim.scenario,
                      "a scenario file of helisim run: duration, seed, aircraft, initial height, inputs, wind, terrain")
      ->check(CLI::ExistingFile);
  sim_cmd->add_flag("--linear", sim.linear, "integrate the plant's linear model about the trim instead");

  bool list_keys = false;
  auto* params_cmd = app.add_subcommand("params", "print the resolved vehicle as a parameter file");
  helisim::cli::add_vehicle_options(params_cmd, common);
  params_cmd->add_flag("--keys", list_keys, "list every key of the parameter file's tables with its unit and default");

  helisim::cli::RunOptions run_opts;
  bool lockstep_flag = false;
  auto* run_cmd = app.add_subcommand("run", "the distributed simulation: five services as processes over DDS");
  run_cmd->add_option("--scenario", run_opts.scenario, "builtin:default (hover at 10 m, a doublet per axis), builtin:hover, builtin:nn-doublets (Fig. 8.3)");
  run_cmd->add_option("--duration", run_opts.duration_s, "simulated time [s]")->check(CLI::Range(0.0, 1e6));
  auto* rt = run_cmd->add_flag("--realtime", run_opts.realtime, "100 Hz on absolute deadlines");
  run_cmd->add_flag("--lockstep", lockstep_flag, "as fast as every service allows, deterministic (default)")->excludes(rt);
  run_cmd->add_option("--seed", run_opts.seed, "seed of the run");
  run_cmd->add_option("--controller", run_opts.controller,
                      "controller law: hover, nn, inversion (NN off), open-loop (the plant's hover trim)")
      ->check(CLI::IsMember({"hover", "nn", "inversion", "open-loop"}));
  run_cmd->add_option("--out", run_opts.out, "HDF5 dataset (never overwritten)");
  run_cmd->add_option("--compression", run_opts.compression,
                      "the dataset's tables: gzip level 0-9 (default 1; 0: none, a file about 2.6x larger), or lz4 "
                      "(2.3x the recorder's speed of gzip 1, a file ~13 % larger; Debian's hdf5-filter-plugin)")
      ->check(CLI::IsMember({"0", "1", "2", "3", "4", "5", "6", "7", "8", "9", "lz4"}));
  run_cmd->add_flag("--json", run_opts.json, "machine-readable summary");
  run_cmd->add_option("--without", run_opts.without,
                      "leave a role to an outside DDS participant, which start-up and lockstep wait for exactly as for "
                      "the service (repeatable; docs/contract.md)");
  run_cmd->add_option("--omit", run_opts.omit,
                      "leave a role unplayed: nothing starts or is waited for (the controller's: the safe command)");
  run_cmd->add_option("--join-timeout", run_opts.join_timeout_s,
                      "start-up: seconds to wait for every role to join (the error names the missing ones)")
      ->check(CLI::Range(0.1, 600.0));
  run_cmd->add_option("--frame-timeout", run_opts.frame_timeout_s,
                      "lockstep: seconds a frame waits for its answers before the run ends")
      ->check(CLI::Range(0.01, 60.0));
  run_cmd->add_option("--params", run_opts.params, "parameter file or preset");
  run_cmd->add_option("--set", run_opts.overrides, "NAME=VALUE overrides");
  run_cmd->add_option("--domain", run_opts.domain,
                      "DDS domain id; default 1, or the lowest free one above it when another helisim run on this "
                      "machine holds it (the run names it on stderr at the start and in the summary)")
      ->check(CLI::Range(0, helisim::cli::kMaxDomain));
  run_cmd->add_flag("--stall-probe,!--no-stall-probe", run_opts.stall_probe,
                    "real time: measure the platform's stalls beside the run and split deadline misses by cause (perturbs jitter)");
  run_cmd->add_flag("--shm", run_opts.shared_memory, "iceoryx shared memory between the services (starts iox-roudi)");
  run_cmd->add_option("--config", run_opts.config, "Cyclone DDS XML for every service (a lab: deploy/lab/)");
  run_cmd->add_option("--security", run_opts.security,
                      "DDS Security: a `helisim lab keys` directory; each service joins with its own identity and "
                      "least-privilege permissions (docs/security.md)");
  run_cmd->add_option("--restart", run_opts.restarts,
                      "restarts per service that dies mid-run (default 3 in real time, 0 in lockstep)")
      ->check(CLI::Range(0, 100));
  run_cmd->add_option("--restart-delay", run_opts.restart_delay_s, "seconds between a service's death and its restart")
      ->check(CLI::Range(0.0, 60.0));
  run_cmd->add_option("--terrain", run_opts.terrain, "terrain for helisim-terrain (default builtin:flat)");
  run_cmd->add_option("--terrain-backend", run_opts.terrain_backend, "embree or octomap")
      ->check(CLI::IsMember({"embree", "octomap"}));
  run_cmd->add_option("--executor", run_opts.executor,
                      "dds: one process per service over DDS (default); fused: the five roles in one process, no DDS "
                      "(lockstep only; the same dataset)")
      ->check(CLI::IsMember({"dds", "fused"}));

  helisim::cli::BatchOptions batch_opts;
  std::string merge_dir;
  auto* batch_cmd = app.add_subcommand(
      "batch", "the runs of a plan (sweeps, seeded draws) in parallel, with a manifest; resumable (docs/datasets.md)");
  batch_cmd->add_option("plan", batch_opts.plan, "the plan (TOML)");
  batch_cmd->add_option("--jobs", batch_opts.jobs, "runs at a time")->check(CLI::Range(1, 256));
  batch_cmd->add_option("--out", batch_opts.out, "the batch's directory (default out/batch-PLAN)");
  batch_cmd->add_flag("--resume", batch_opts.resume, "skip runs whose dataset is complete with the same configuration hash");
  batch_cmd->add_option("--compression", batch_opts.compression,
                        "passed to helisim run --compression: 0-9 (gzip level, default 1) or lz4")
      ->check(CLI::IsMember({"0", "1", "2", "3", "4", "5", "6", "7", "8", "9", "lz4"}));
  batch_cmd->add_option("--executor", batch_opts.executor, "passed to helisim run --executor (fused or dds)")
      ->check(CLI::IsMember({"fused", "dds"}));
  batch_cmd->add_option("--shard", batch_opts.shard, "I/N: the runs whose index is I modulo N (0 <= I < N)");
  batch_cmd->add_flag_function(
      "--progress,!--no-progress", [&](std::int64_t n) { batch_opts.progress = n > 0 ? 1 : 0; },
      "progress bar (default when stdout is a terminal) or one JSON line per finished run");
  auto* merge_cmd = batch_cmd->add_subcommand("merge", "build DIR/manifest.{csv,h5} from every shard's runs");
  merge_cmd->add_option("dir", merge_dir, "the batch's directory")->required();
  std::string summarize_dir;
  auto* summarize_cmd = batch_cmd->add_subcommand(
      "summarize", "plots of DIR's complete runs into DIR/summary/: ground effect beside Cheeseman-Bennett, ranging per "
                   "channel, tracking error (a JSON summary on stdout)");
  summarize_cmd->add_option("dir", summarize_dir, "the batch's directory")->required();
  run_cmd->add_option("--flightgear", run_opts.flightgear,
                      "HOST:PORT: send the truth to FlightGear as native-FDM packets (docs/flightgear.md)");
  run_cmd->add_option("--flightgear-rate", run_opts.flightgear_rate_hz, "FlightGear packets per simulated second")
      ->check(CLI::Range(30.0, 60.0));
  run_cmd->add_option("--pilot", run_opts.pilot,
                      "DEVICE: a pilot in the loop: /dev/input/eventN, a FIFO or a recording of struct input_event "
                      "(real time; docs/pilot.md)");
  run_cmd->add_option("--pilot-map", run_opts.pilot_map, "the sticks' mapping (TOML; default deploy/pilot/transmitter.toml)");
  run_cmd->add_option("--origin", run_opts.origin, "the view's NED origin: LAT,LON (deg),ALT (m above sea level)")
      ->delimiter(',')
      ->expected(3);

  std::string plot_dataset, plot_signals, plot_frames, plot_out;
  auto* plot_cmd = app.add_subcommand("plot", "signals of a run's dataset against simulated time (matplotlib)");
  plot_cmd->add_option("dataset", plot_dataset, "the recorder's HDF5 file")->required();
  plot_cmd->add_option("--signals", plot_signals, "TABLE.NAME,...: truth.p, sensors.gyro_p, truth.position_ned_m[2]")
      ->required();
  plot_cmd->add_option("--frames", plot_frames, "A:B, frames A to B (default all)");
  plot_cmd->add_option("--out", plot_out, "the picture, .png or .svg")->required();

  helisim::cli::LabKeysOptions keys_opts;
  auto* lab_cmd = app.add_subcommand("lab", "a lab of several machines: its DDS Security material");
  lab_cmd->require_subcommand(1);
  auto* keys_cmd = lab_cmd->add_subcommand(
      "keys", "identity and permissions CAs, one certificate and signed permissions per service, signed governance");
  keys_cmd->add_option("--out", keys_opts.out, "the directory to make (new or empty)")->required();
  keys_cmd->add_option("--services", keys_opts.services,
                       "identities, one per service: dynamics,sensors,terrain,controller,recorder[,viewer][,pilot]")
      ->required();
  keys_cmd->add_option("--hosts", keys_opts.hosts,
                       "NAME=HOST,...: the host a service runs on, in its certificate (subject OU, subjectAltName)");
  keys_cmd->add_option("--outside", keys_opts.outside,
                       "ROLE,...: an identity outside-ROLE for an outside participant (helisim run --without ROLE)");
  keys_cmd->add_option("--expired", keys_opts.expired, "NAME:ROLE,...: an identity whose certificate expired yesterday (tests)");
  keys_cmd->add_option("--revoked", keys_opts.revoked, "NAME:ROLE,...: an identity revoked in ca/crl.pem (tests)");
  keys_cmd->add_option("--days", keys_opts.days, "validity of the CAs, certificates, permissions and CRL [days]");
  keys_cmd->add_option("--data-protection", keys_opts.data_protection,
                       "the topics' data: encrypt (AES-GCM, default) or sign (GMAC only: authenticated, readable on "
                       "the wire)");

  auto* contract_cmd = app.add_subcommand(
      "contract", "print the participant contract's generated part (docs/contract.md): roles, topics, QoS, IDL");

  std::string thesis_out = "thesis";
  auto* thesis_cmd = app.add_subcommand(
      "thesis", "regenerate the thesis's Chapter 5, 7 and 8 tables and figures with a report beside the printed values");
  thesis_cmd->add_option("--out", thesis_out, "output directory (default ./thesis)");

  helisim::cli::ValidateOptions validate_opts;
  auto* validate_cmd = app.add_subcommand("validate", "model validation against a flight record: name what the model misses");
  helisim::cli::add_vehicle_options(validate_cmd, common);
  validate_cmd->add_option("--data", validate_opts.data,
                           "flight record: CSV (t, coll_mr, b1, a1, coll_tr, u, ..., psi), HDF5 dataset or PX4 ULog (.ulg)")
      ->required();
  validate_cmd->add_option("--ulog-map", validate_opts.ulog_map,
                           "TOML mapping of a .ulg's topics onto the record (default deploy/ulog/px4.toml)");
  validate_cmd->add_option("--report", validate_opts.report_dir, "directory for plots and the extended parameter file");
  validate_cmd->add_flag("--suggest-test", validate_opts.suggest_test,
                         "print the simulate --input line that separates the first finding from its alternatives");
  validate_cmd->add_option("--compare", validate_opts.compare,
                           "validate --json output of an earlier record: replay this test flight with each of its "
                           "findings and alternatives, fitting nothing, and name the one that predicts it best");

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

  if (*keys_cmd) return helisim::cli::lab_keys_command(keys_opts, std::cout, std::cerr);
  if (*plot_cmd) {
    // The script checks the signals against the file and exits 2, listing the available ones, for a bad name.
    std::fflush(nullptr);
    const pid_t child = fork();
    if (child == 0) {
      execl("/usr/bin/python3", "python3", HELISIM_PLOT_DATASET_SCRIPT, plot_dataset.c_str(), plot_signals.c_str(),
            plot_frames.c_str(), plot_out.c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
    int status = 0;
    if (child < 0 || waitpid(child, &status, 0) != child || !WIFEXITED(status) || WEXITSTATUS(status) == 127) {
      std::cerr << "helisim plot: /usr/bin/python3 (with h5py and matplotlib) did not run\n";
      return 1;
    }
    return WEXITSTATUS(status);
  }

  if (*run_cmd) {
    try {
      if (run_opts.executor == "fused")
        for (const char* option : {"--join-timeout", "--frame-timeout", "--restart-delay"})
          if (run_cmd->count(option))
            throw helisim::cli::RunInputError(std::string("--executor fused: ") + option +
                                              " needs the distributed run (--executor dds)");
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
        from_file.compression = run_opts.compression;  // no scenario key: the command line's, or the default
        if (run_cmd->count("--without")) from_file.without = run_opts.without;
        if (run_cmd->count("--omit")) from_file.omit = run_opts.omit;
        from_file.join_timeout_s = run_opts.join_timeout_s;
        from_file.frame_timeout_s = run_opts.frame_timeout_s;
        if (run_cmd->count("--params")) from_file.params = run_opts.params;
        if (run_cmd->count("--set")) from_file.overrides = run_opts.overrides;
        if (run_cmd->count("--domain")) from_file.domain = run_opts.domain;
        if (run_cmd->count("--config")) from_file.config = run_opts.config;
        if (run_cmd->count("--security")) from_file.security = run_opts.security;
        if (run_cmd->count("--restart")) from_file.restarts = run_opts.restarts;
        from_file.restart_delay_s = run_opts.restart_delay_s;
        if (run_cmd->count("--terrain")) from_file.terrain = run_opts.terrain;
        if (run_cmd->count("--terrain-backend")) from_file.terrain_backend = run_opts.terrain_backend;
        from_file.flightgear = run_opts.flightgear;
        from_file.flightgear_rate_hz = run_opts.flightgear_rate_hz;
        from_file.origin = run_opts.origin;
        from_file.pilot = run_opts.pilot;
        from_file.pilot_map = run_opts.pilot_map;
        from_file.json = run_opts.json;
        from_file.shared_memory = run_opts.shared_memory;
        from_file.stall_probe = run_opts.stall_probe;
        from_file.executor = run_opts.executor;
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
  if (*merge_cmd) return helisim::cli::batch_merge_command(merge_dir, std::cout, std::cerr);
  if (*summarize_cmd) {
    if (!std::filesystem::is_regular_file(std::filesystem::path(summarize_dir) / "manifest.csv")) {
      std::cerr << "helisim batch summarize: " << summarize_dir << ": no manifest.csv (helisim batch --out DIR)\n";
      return 2;
    }
    const pid_t pid = fork();
    if (pid == 0) {
      execl("/usr/bin/python3", "python3", HELISIM_BATCH_SUMMARIZE_SCRIPT, summarize_dir.c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
    int status = 0;
    return pid > 0 && waitpid(pid, &status, 0) == pid && WIFEXITED(status) && WEXITSTATUS(status) == 0 ? 0 : 1;
  }
  if (*batch_cmd) {
    if (batch_opts.plan.empty()) {
      std::cerr << "helisim batch: a plan is required (helisim batch PLAN.toml, or helisim batch merge DIR)\n";
      return 2;
    }
    try {
      return helisim::cli::batch_command(batch_opts, std::cout, std::cerr);
    } catch (const std::exception& e) {
      std::cerr << "helisim batch: " << e.what() << "\n";
      return 1;
    }
  }
  if (*contract_cmd) {
    unsetenv("HELISIM_STREAM_HISTORY");  // the contract's history, not this shell's shared-memory setting
    std::cout << helisim::runtime::contract_doc(HELISIM_IDL_DIR);
    return 0;
  }
  if (*range_cmd) return helisim::cli::run_range_command(range_opts, std::cout, std::cerr);
  if (*thesis_cmd) {
    try {
      return helisim::cli::run_thesis(thesis_out);
    } catch (const InputError& e) {
      std::cerr << "helisim thesis: " << e.what() << "\n";
      return 2;
    } catch (const std::exception& e) {
      std::cerr << "helisim thesis: " << e.what() << "\n";
      return 1;
    }
  }
  try {
    if (*params_cmd && list_keys) {
      for (const auto& k : helisim::section_keys()) std::cout << k << "\n";
      return 0;
    }
    if (*sim_cmd) {
      sim.target = trim_target(common, trim_opts);
      if (sim_cmd->count("--altitude-agl")) sim.altitude_agl_m = trim_opts.altitude_agl;
      helisim::cli::SimulateGiven given;
      given.duration = sim_cmd->count("--duration") > 0;
      given.seed = sim_cmd->count("--seed") > 0;
      given.params = sim_cmd->count("--params") > 0;
      given.overrides = sim_cmd->count("--set") > 0;
      given.altitude = sim_cmd->count("--altitude") + sim_cmd->count("--altitude-agl") > 0;
      given.terrain = sim_cmd->count("--terrain") > 0;
      given.terrain_backend = sim_cmd->count("--terrain-backend") > 0;
      return helisim::cli::simulate_command(sim, common, given, std::cout);
    }
    const helisim::VehicleConfig config = helisim::cli::load_config(common);
    if (*validate_cmd) {
      validate_opts.json = common.json;
      validate_opts.params_name = common.params;
      validate_opts.plot_script = HELISIM_VALIDATE_PLOT_SCRIPT;
      validate_opts.default_ulog_map = std::string(HELISIM_DEPLOY_DIR) + "/ulog/px4.toml";
      // A record states its own units ("# units: english") and height (h_agl), the report draws the plots, and the
      // configuration's plant is what is fitted.
      for (const char* o : {"--units", "--plot", "--terrain", "--terrain-backend", "--bare"})
        if (validate_cmd->count(o))
          throw InputError(std::string("validate: ") + o +
                           " does not apply (the record's '# units:' line and h_agl; --report DIR; the tables)");
      try {
        return helisim::cli::validate_command(validate_opts, config, std::cout, std::cerr);
      } catch (const helisim::cli::ValidateInputError& e) {
        throw InputError(e.what());
      }
    }
    if (*params_cmd) {
      if (common.json) {
        json out = json::object();
        for (int i = 0; i < helisim::kParamCount; ++i) {
          const auto& info = helisim::parameter_table()[i];
          out[std::string(info.name)] = {{"value", config.airframe.values[i]}, {"unit", std::string(info.unit)}};
        }
        out["tables"] = helisim::to_sections_text(config.sections);
        std::cout << out.dump(2) << "\n";
      } else {
        std::cout << helisim::to_vehicle_text(config, "helisim vehicle (" + common.params + ")");
      }
      return 0;
    }
    helisim::cli::LoadedPlant loaded = helisim::cli::load_plant(common, config);
    const helisim::plant::PlantModel& plant = loaded.model;
    helisim::TrimTarget target = trim_target(common, trim_opts);
    const bool agl = (trim_cmd->count("--altitude-agl") + table_cmd->count("--altitude-agl") +
                      lin_cmd->count("--altitude-agl") + bode_cmd->count("--altitude-agl")) > 0;
    if (agl) target.altitude_m = terrain_height_up_m(*loaded.terrain) + trim_opts.altitude_agl;
    if (*trim_cmd) {
      const auto t = helisim::plant::trim(plant, target);
      json j = trim_json(common, t, plant);
      if (agl) {
        j["ground_effect"]["height_agl_m"] = trim_opts.altitude_agl;
        j["ground_effect"]["terrain_height_m"] = terrain_height_up_m(*loaded.terrain);
      }
      if (common.json) std::cout << j.dump(2) << "\n";
      else print_trim_text(common, t);
      return t.trim.converged ? 0 : 2;
    }
    if (*table_cmd) {
      json rows = json::array();
      bool all = true;
      for (double v : parse_range(speeds)) {
        TrimOptions o = trim_opts;
        (axis == "forward" ? o.speed : o.sideslip) = v;
        helisim::TrimTarget row_target = trim_target(common, o);
        row_target.altitude_m = target.altitude_m;
        const auto t = helisim::plant::trim(plant, row_target);
        all = all && t.trim.converged;
        json row = trim_json(common, t, plant);
        row["speed"] = v;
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
    if ((*lin_cmd || *bode_cmd) && plant.config.sections.rotor_speed.enabled)
      throw InputError("rotor_speed.enabled: the linear model holds the rotor speed at its nominal value (an ideal "
                       "governor); linearize the vehicle without [rotor_speed], or fly it with simulate");
    const helisim::plant::PlantTrim trimmed = helisim::plant::trim(plant, target);
    if (!trimmed.trim.converged) throw InputError("trim: " + trimmed.trim.message);
    if (*lin_cmd) {
      helisim::LinearModel lin = helisim::plant::linearize(plant, trimmed);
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
                  {"trim", trim_json(common, trimmed, plant)}};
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
      // The output is an airframe state; the response has the actuators' exact delays and lags.
      const helisim::StateSelection airframe = helisim::plant::airframe_states(plant, trimmed);
      const int input = control_index(bode_input);
      int output = -1;
      for (int i = 0; i < airframe.count; ++i)
        if (bode_output == airframe.name[i]) output = i;
      if (output < 0) throw InputError("unknown output '" + bode_output + "' for this model's states");
      if (w_max <= w_min) throw InputError("--wmax must exceed --wmin");
      const auto r = helisim::plant::frequency_response(plant, trimmed, input, output,
                                                        helisim::log_frequencies(w_min, w_max, points), delay);
      // In the requested units: a velocity output per rad scales with length.
      const double gain_offset_db = 20.0 * std::log10(state_scale(common, bode_output));
      std::vector<double> gain_db = r.gain_db;
      for (double& g : gain_db) g += gain_offset_db;
      json out = {{"input", bode_input}, {"output", bode_output}, {"delay_s", delay}, {"units", common.units},
                  {"freq_rad_s", r.freq_rad_s}, {"gain_db", gain_db}, {"phase_deg", r.phase_deg}};
      if (common.json) {
        std::cout << out.dump(2) << "\n";
      } else {
        std::cout << "freq_rad_s  gain_db  phase_deg   (" << bode_output << " / " << bode_input << ")\n";
        for (std::size_t k = 0; k < r.freq_rad_s.size(); k += std::max<std::size_t>(1, r.freq_rad_s.size() / 20))
          std::cout << std::setw(10) << r.freq_rad_s[k] << std::setw(10) << gain_db[k] << std::setw(10)
                    << r.phase_deg[k] << "\n";
      }
      run_plot("bode", out, common.plot);
      return 0;
    }
  } catch (const InputError& e) {
    std::cerr << "helisim: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "helisim: internal error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
