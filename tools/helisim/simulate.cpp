#include "simulate.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

#include "helisim/config_io/config_io.hpp"
#include "helisim/flight_model/units.hpp"
#include "helisim/cores/plant_messages.hpp"
#include "recorder_rows.hpp"
#include "run.hpp"
#include "scenario.hpp"

namespace helisim::cli {

namespace {

using json = nlohmann::json;

/// A CSV of input deviations: t, coll_mr, b1, a1, coll_tr per row, time increasing.
InputTable read_input_table(const std::string& path) {
  std::istringstream in(config_io::read_text_file(path));
  InputTable table;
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
    if (d.cwiseAbs().maxCoeff() > 0.5) throw InputError(path + ":" + std::to_string(number) + ": deviation beyond 0.5 rad");
    table.time_s.push_back(t);
    table.deviation.push_back(d);
  }
  if (table.time_s.empty()) throw InputError(path + ": no input rows");
  return table;
}

/// The scenario file's values for what the command line did not give; refuses what an in-process, open-loop
/// simulation cannot fly. Returns the scenario's wind file (empty: none).
std::string apply_scenario(SimulateOptions& o, VehicleOptions& v, const SimulateGiven& given) {
  RunOptions r;
  apply_scenario_text(config_io::read_text_file(o.scenario), o.scenario, r);
  for (const auto& [key, line] : r.scenario_keys) {
    const std::string where = o.scenario + ":" + std::to_string(line) + ": " + key + ": ";
    if (key.rfind("services.", 0) == 0)
      throw InputError(where + "simulate flies in-process: the services' deployment is helisim run's");
    if (key == "controller.law" && r.controller != "open-loop")
      throw InputError(where + "simulate flies open loop (the trim plus the inputs): only law = \"open-loop\"");
    if (key.rfind("controller.", 0) == 0 && key != "controller.law")
      throw InputError(where + "a controller's setting: simulate flies open loop (helisim run flies controllers)");
    if (key == "run.mode" && r.realtime)
      throw InputError(where + "simulate runs as fast as it can; real time is helisim run's");
  }
  if (!given.duration && r.scenario_keys.count("run.duration_s")) o.duration_s = r.duration_s;
  if (!given.seed && r.scenario_keys.count("run.seed")) o.seed = r.seed;
  if (!given.params && r.scenario_keys.count("aircraft.params")) v.params = r.params;
  if (!given.overrides && r.scenario_keys.count("aircraft.set")) v.overrides = r.overrides;
  if (!given.altitude && r.scenario_keys.count("initial.altitude_m")) o.target.altitude_m = r.altitude_m;
  if (!given.terrain && r.scenario_keys.count("terrain.spec")) v.terrain = r.terrain;
  if (!given.terrain_backend && r.scenario_keys.count("terrain.backend")) v.terrain_backend = r.terrain_backend;
  o.inputs.insert(o.inputs.begin(), r.inputs.begin(), r.inputs.end());
  return r.wind_from;
}

/// The dataset `simulate --out` writes: the recorder's tables and rows (services/recorder/recorder_rows.hpp).
struct Dataset {
  recorder::DatasetWriter writer;
  recorder::TableHandle truth{}, actuators{}, environment{}, sensors{};
  std::string path;
};

Dataset open_dataset(const std::string& out, const SimulateOptions& o, const VehicleConfig& config,
                     const VehicleOptions& v) {
  const std::string path = recorder::next_free_path(out);
  recorder::Metadata meta;
  meta.text = {{"software", "helisim 0.1.0"},
               {"scenario", o.scenario.empty() ? std::string("simulate") : o.scenario},
               {"mode", "simulate"},
               {"parameters", to_vehicle_text(config, "the vehicle of this simulation: " + v.params)},
               {"parameter_source", v.params},
               {"run_id", std::to_string(run_id_of_seed(o.seed))}};
  meta.numbers = {{"seed", static_cast<double>(o.seed)}};
  Dataset d{recorder::DatasetWriter::create(path, meta), {}, {}, {}, {}, path};
  const recorder::TableOptions chunks{100, 1};
  d.truth = d.writer.add_table(recorder::TruthRow::kTable, recorder::TruthRow::schema(), sizeof(recorder::TruthRow), chunks);
  d.actuators = d.writer.add_table(recorder::ActuatorRow::kTable, recorder::ActuatorRow::schema(),
                                   sizeof(recorder::ActuatorRow), chunks);
  d.environment = d.writer.add_table(recorder::EnvironmentRow::kTable, recorder::EnvironmentRow::schema(),
                                     sizeof(recorder::EnvironmentRow), chunks);
  if (o.sensors)
    d.sensors = d.writer.add_table(recorder::SensorRow::kTable, recorder::SensorRow::schema(),
                                   sizeof(recorder::SensorRow), chunks);
  return d;
}

constexpr const char* kCsvHeader = "t,coll_mr,b1,a1,coll_tr,u,v,w,p,q,r,phi,theta,psi";
constexpr const char* kCsvSensorHeader =
    ",gyro_p,gyro_q,gyro_r,accel_x,accel_y,accel_z,ahrs_phi,ahrs_theta,ahrs_psi,mag_x,mag_y,mag_z,gps_north,gps_east,"
    "gps_down,gps_v_north,gps_v_east,gps_v_down,gps_valid";

json state_json(bool english, const StateVector& x) {
  static const char* names[] = {"u", "v", "w", "p", "q", "r", "phi", "theta", "psi", "north", "east", "down",
                                "beta_c_cr", "beta_s_cr", "a1s", "b1s"};
  const double length = english ? 1.0 / units::kFoot : 1.0;
  json j;
  for (int i = 0; i < kStateCount; ++i) j[names[i]] = x[i] * ((i <= 2 || (i >= 9 && i <= 11)) ? length : 1.0);
  return j;
}

}  // namespace

int simulate_command(SimulateOptions o, VehicleOptions v, const SimulateGiven& given, std::ostream& out) {
  if (o.linear && (o.sensors || !o.out.empty()))
    throw InputError("--linear: the linear model has no sensors and no dataset (--sensors, --out fly the plant)");
  const std::string wind_from = o.scenario.empty() ? std::string() : apply_scenario(o, v, given);
  std::vector<InputSignal> signals;
  for (const auto& spec : o.inputs) {
    InputSignal s;
    const std::string why = parse_input_signal(spec, s);
    if (!why.empty()) throw InputError("--input: " + why);
    signals.push_back(s);
  }
  std::optional<InputTable> table;
  if (!o.input_file.empty()) table = read_input_table(o.input_file);
  const VehicleConfig config = load_config(v, wind_from, o.dt_s);
  LoadedPlant loaded = load_plant(v, config, o.dt_s);
  if (o.linear && loaded.model.config.sections.rotor_speed.enabled)
    throw InputError("--linear: the linear model holds the rotor speed constant; rotor_speed.enabled flies the plant");
  loaded.model.rk4_substeps = o.substeps;
  const plant::PlantModel& model = loaded.model;
  if (o.altitude_agl_m >= 0.0) {  // the CG above the terrain under the origin
    const Eigen::Vector3d probe(0.0, 0.0, loaded.terrain->bounds().min_ned_m.z() - 1.0);
    const auto below = terrain::height_above_terrain(*loaded.terrain, probe, 1e5);
    if (!below.valid) throw InputError("--altitude-agl: no terrain below the origin");
    o.target.altitude_m = -(probe.z() + below.height_m) + o.altitude_agl_m;
  }
  const plant::PlantTrim trimmed = plant::trim(model, o.target);
  if (!trimmed.trim.converged) throw InputError("trim: " + trimmed.trim.message);
  const TrimResult& trim = trimmed.trim;
  auto command_at = [&](double t) {
    ControlVector u = trim.controls;
    for (const InputSignal& s : signals) u[s.channel] += s.value(t);
    if (table) u += table->value(t);
    return u;
  };

  std::ofstream csv;
  if (!o.csv.empty()) {
    csv.open(o.csv);
    if (!csv) throw InputError(o.csv + ": cannot be written");
    csv << kCsvHeader << (o.sensors ? kCsvSensorHeader : "") << "\n" << std::setprecision(17);
  }
  std::optional<Dataset> dataset;
  if (!o.out.empty()) {
    try {
      dataset.emplace(open_dataset(o.out, o, config, v));
    } catch (const recorder::DatasetError& e) {
      throw InputError(o.out + ": " + e.what());
    }
  }
  const unsigned long long run_id = run_id_of_seed(o.seed);
  const long steps = static_cast<long>(std::llround(o.duration_s / o.dt_s));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  StateVector peak = StateVector::Zero();
  bool diverged = false;
  double diverged_at_s = 0.0;
  long done = 0;
  unsigned long long rejected = 0;

  // The linear model, when asked for: the plant's, with its actuator states (plant::linearize).
  LinearModel lin;
  Eigen::VectorXd dz;
  ControlVector last_valid = trim.controls;
  if (o.linear) {
    lin = plant::linearize(model, trimmed);
    dz = Eigen::VectorXd::Zero(lin.states.count);
  }
  plant::PlantState state;
  plant::reset(model, state, trim.state, trim.controls, static_cast<std::uint64_t>(o.seed));
  double omega_min = state.rotor_speed.omega_rad_s, omega_max = omega_min;
  plant::PlantTruth truth;
  plant::SensorOutputState sensor_state;
  const bool need_truth = o.sensors || dataset.has_value();
  StateVector x = trim.state;
  for (long k = 0;; ++k) {
    const double t = static_cast<double>(k) * o.dt_s;
    const ControlVector u = command_at(t);
    if (!o.linear) {
      plant::prepare(model, state);
      x = state.x;
    }
    for (int i = 0; i < kStateCount; ++i) peak[i] = std::max(peak[i], std::abs(x[i] - trim.state[i]));
    sensors::SensorReadings readings;
    if (need_truth && !o.linear) {
      plant::truth(model, state, truth);
      if (o.sensors) readings = plant::measure(model, sensor_state, plant::sensor_input(truth), t, o.seed);
    }
    if (csv.is_open()) {
      csv << t;
      for (int i = 0; i < kControlCount; ++i) csv << ',' << u[i];
      for (int i = 0; i <= sx::psi; ++i) csv << ',' << x[i];
      if (o.sensors) {
        for (const auto* r : {&readings.gyro, &readings.accel, &readings.ahrs, &readings.mag, &readings.gps_position,
                              &readings.gps_velocity})
          for (int i = 0; i < 3; ++i) csv << ',' << r->value[i];
        csv << ',' << (readings.gps_position.fresh && readings.gps_position.valid ? 1 : 0);
      }
      csv << '\n';
    }
    if (dataset) {
      const auto frame = static_cast<unsigned long long>(k);
      recorder::TruthRow tr{};
      const helisim_msg_VehicleTruth truth_sample =
          runtime::truth_message(truth, frame, o.dt_s, frame > 0 ? frame - 1 : helisim_msg_COMMAND_FRAME_SAFE, run_id);
      tr.fill(truth_sample, nan);
      dataset->writer.append_record(dataset->truth, tr);
      recorder::EnvironmentRow er{};
      er.fill(runtime::environment_message(state.env, frame, o.dt_s, run_id), nan);
      dataset->writer.append_record(dataset->environment, er);
      if (o.sensors) {
        recorder::SensorRow sr{};
        sr.fill(runtime::sensor_message(readings, truth_sample.stamp, run_id), nan);
        dataset->writer.append_record(dataset->sensors, sr);
      }
      helisim_msg_ActuatorCommand c{};
      c.stamp = runtime::stamp(frame, o.dt_s, helisim_msg_FRAME_NONE);
      c.coll_mr_rad = u[cx::coll_mr], c.b1_rad = u[cx::b1], c.a1_rad = u[cx::a1], c.coll_tr_rad = u[cx::coll_tr];
      c.source = helisim_msg_SOURCE_CONTROLLER;
      c.run_id = run_id;
      recorder::ActuatorRow ar{};
      ar.fill(c, nan);
      dataset->writer.append_record(dataset->actuators, ar);
    }
    if (k == steps || diverged) break;
    if (o.linear) {
      ControlVector du = u - trim.controls;
      if (!check_controls(u).empty()) {  // never integrate a bad command: count it and hold the last valid one
        ++rejected;
        du = last_valid - trim.controls;
      } else {
        last_valid = u;
      }
      const double h = o.dt_s;
      auto f = [&](const Eigen::VectorXd& z) -> Eigen::VectorXd { return lin.F * z + lin.G * du; };
      const Eigen::VectorXd k1 = f(dz), k2 = f(dz + 0.5 * h * k1), k3 = f(dz + 0.5 * h * k2), k4 = f(dz + h * k3);
      dz += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
      for (int i = 0; i < lin.states.count; ++i)
        if (lin.states.index[i] >= 0) x[lin.states.index[i]] = trim.state[lin.states.index[i]] + dz[i];
    } else {
      plant::advance(model, state, u);
      x = state.x;
      omega_min = std::min(omega_min, state.rotor_speed.omega_rad_s);
      omega_max = std::max(omega_max, state.rotor_speed.omega_rad_s);
    }
    ++done;
    // Beyond the model's validity: reported and not integrated on.
    if (state.diverged || !x.allFinite() || std::abs(x[sx::theta]) > 1.4 || std::abs(x[sx::phi]) > 1.4 ||
        x.segment<3>(sx::u).norm() > 150.0) {
      diverged = true;
      diverged_at_s = static_cast<double>(k + 1) * o.dt_s;
    }
  }
  if (dataset) {
    dataset->writer.flush();
    dataset->writer.close();
  }
  if (!o.linear) rejected = state.faults.rejected_commands;
  const bool english = v.units == "english";
  json summary = {{"steps", done},
                  {"duration_s", o.duration_s},
                  {"linear", o.linear},
                  {"bare", v.bare},
                  {"diverged", diverged},
                  {"rejected_inputs", rejected},
                  {"final_state", state_json(english, x)},
                  {"peak_excursion", state_json(english, peak)},
                  {"trim_controls", {{"coll_mr", trim.controls[0]}, {"b1", trim.controls[1]},
                                     {"a1", trim.controls[2]}, {"coll_tr", trim.controls[3]}}},
                  {"ground_effect_ratio", trimmed.ground.ratio},
                  {"seed", o.seed},
                  {"units", v.units}};
  if (model.config.sections.rotor_speed.enabled && !o.linear)
    summary["rotor_speed"] = {{"nominal_rad_s", model.config.sections.rotor_speed.nominal_rad_s},
                              {"min_rad_s", omega_min},
                              {"max_rad_s", omega_max},
                              {"final_rad_s", state.rotor_speed.omega_rad_s},
                              {"final_throttle", state.rotor_speed.throttle},
                              {"governor_active", state.rotor_speed.governor_active}};
  if (diverged) summary["diverged_at_s"] = diverged_at_s;
  if (!o.csv.empty()) summary["csv"] = o.csv;
  if (dataset) summary["dataset"] = dataset->path;
  if (v.json) {
    out << summary.dump(2) << "\n";
  } else {
    out << "simulated " << done << " steps (" << o.duration_s << " s, " << (o.linear ? "linear" : "nonlinear")
        << (v.bare ? ", bare airframe" : ", whole plant") << ")" << (diverged ? ", DIVERGED" : "") << "\n";
    const auto& pk = summary["peak_excursion"];
    out << std::setprecision(4) << "  peak excursion: u " << pk["u"].get<double>() << " v " << pk["v"].get<double>()
        << " w " << pk["w"].get<double>() << " (" << (english ? "ft/s" : "m/s") << "), p " << pk["p"].get<double>()
        << " q " << pk["q"].get<double>() << " r " << pk["r"].get<double>() << " rad/s, phi "
        << pk["phi"].get<double>() << " theta " << pk["theta"].get<double>() << " psi " << pk["psi"].get<double>()
        << " rad\n";
    if (summary.contains("rotor_speed")) {
      const auto& rs = summary["rotor_speed"];
      out << "  rotor speed: nominal " << rs["nominal_rad_s"].get<double>() << " rad/s, min "
          << rs["min_rad_s"].get<double>() << ", max " << rs["max_rad_s"].get<double>() << ", final "
          << rs["final_rad_s"].get<double>() << (rs["governor_active"].get<bool>() ? "" : " (governor off)") << "\n";
    }
    if (rejected) out << "  " << rejected << " inputs rejected (not finite or beyond +-1 rad): the last valid held\n";
    if (!o.csv.empty()) out << "  wrote " << o.csv << "\n";
    if (dataset) out << "  wrote " << dataset->path << "\n";
  }
  return diverged ? 1 : 0;
}

}  // namespace helisim::cli
