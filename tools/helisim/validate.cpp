// `helisim validate --data FILE`: reads the record, runs libs/validation on the vehicle's configuration, prints the
// verdict (text or the JSON contract of issue 5) and writes the report (plots and the extended configuration as a
// complete parameter file).
#include "validate.hpp"

#include "record_hdf5.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iomanip>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <toml++/toml.h>

#include "helisim/flight_log/ulog_record.hpp"
#include "helisim/parameter_file/sections.hpp"
#include "helisim/validation/validate.hpp"

namespace helisim::cli {

namespace {

using json = nlohmann::json;
namespace hv = helisim::validation;

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ValidateInputError(path + ": cannot be read");
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

bool ends_with(const std::string& s, const std::string& tail) {
  return s.size() > tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
}

/// The ULog through its mapping; every error is "MAP:line: key: reason" or "LOG:offset: reason".
validation::FlightRecord read_record_ulog(const std::string& path, const std::string& map_path) {
  namespace fl = helisim::flight_log;
  const auto m = fl::parse_ulog_map(read_file(map_path), map_path);
  if (m.error)
    throw ValidateInputError(map_path + ":" + std::to_string(m.error->line) + ": " +
                             (m.error->key.empty() ? "" : m.error->key + ": ") + m.error->reason);
  const std::string bytes = read_file(path);
  const auto log = fl::parse_ulog(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
  if (log.error) throw ValidateInputError(path + ":" + std::to_string(log.error->offset) + ": " + log.error->reason);
  auto r = fl::ulog_to_record(log.log, m.map);
  if (r.error) throw ValidateInputError(path + ":" + std::to_string(r.error->offset) + ": " + r.error->reason);
  return std::move(r.record);
}

json number_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json named(const std::vector<hv::NamedValue>& v) {
  json j = json::object();
  for (const auto& n : v) j[n.key] = number_or_null(n.value);
  return j;
}

/// A TOML value as JSON (numbers, booleans, strings, arrays of them).
json toml_json(const toml::node& n) {
  if (auto v = n.as_boolean()) return v->get();
  if (auto v = n.as_integer()) return static_cast<double>(v->get());
  if (auto v = n.as_floating_point()) return number_or_null(v->get());
  if (auto v = n.as_string()) return v->get();
  json a = json::array();
  if (auto arr = n.as_array())
    for (const auto& e : *arr) a.push_back(toml_json(e));
  return a;
}

/// Every table key of a configuration with its value: the defaults, overlaid with what to_sections_text() writes
/// (the keys that differ from them). Arrays of tables (failures, gusts) are left out: validate changes none.
std::map<std::string, json> table_values(const SimulationSections& s) {
  std::map<std::string, json> out;
  for (const auto& k : section_key_list())
    out[k.name] = toml_json(*toml::parse("v = " + k.default_value).get("v"));
  const toml::table t = toml::parse(to_sections_text(s));
  std::function<void(const toml::table&, const std::string&)> walk = [&](const toml::table& tab, const std::string& prefix) {
    for (const auto& [key, node] : tab) {
      const std::string name = prefix + std::string(key.str());
      if (auto sub = node.as_table()) walk(*sub, name + ".");
      else if (!node.is_array_of_tables()) out[name] = toml_json(node);
    }
  };
  walk(t, "");
  return out;
}

json result_json(const hv::ValidationResult& r, const VehicleConfig& base) {
  auto finding_list = [](const std::vector<hv::Finding>& list) {
  json findings = json::array();
  for (const auto& f : list) {
    json unknown = json::array();
    for (const auto& u : f.not_identifiable) unknown.push_back({{"parameter", u.parameter}, {"reason", u.reason}});
    json alternatives = json::array();
    for (const auto& a : f.alternatives)
      alternatives.push_back({{"effect", a.effect},
                              {"reason", a.reason},
                              {"cost", a.cost},
                              {"delta_bic", a.delta_bic},
                              {"delta_bic_effective", a.delta_bic_effective},
                              {"parameters", named(a.parameters)},
                              {"separating_input", a.separating_input},
                              {"separation_sigma", a.separation}});
    json contests = json::array();
    for (const auto& k : f.contested_by)
      contests.push_back({{"effect", k.effect},
                          {"channel", k.channel},
                          {"channel_cost", k.channel_cost},
                          {"rival_channel_cost", k.rival_channel_cost},
                          {"rival_cost", k.rival_cost},
                          {"parameters", named(k.parameters)}});
    findings.push_back({{"effect", f.name},
                        {"parameters", named(f.parameters)},
                        {"uncertainty", named(f.uncertainty)},
                        {"uncertainty_independent_segments", named(f.uncertainty_independent_segments)},
                        {"uncertainty_calibrated", named(f.uncertainty_calibrated)},
                        {"systematic_floor", named(f.systematic_floor)},
                        {"history_information_share", named(f.history_information_share)},
                        {"not_identifiable", unknown},
                        {"alternatives", alternatives},
                        {"cost_before", f.cost_before},
                        {"cost_after", f.cost_after},
                        {"gain", f.gain},
                        {"delta_bic", f.delta_bic},
                        {"channel_cost_reduction", named(f.channel_cost_reduction)},
                        {"trim_share", f.trim_share},
                        {"misfit_share", f.misfit_share},
                        {"contested_by", contests},
                        {"evidence", f.evidence}});
  }
  return findings;
  };
  const json findings = finding_list(r.findings), tentative = finding_list(r.tentative);
  json segments = json::array();
  for (const auto& sg : r.residual.segments)
    segments.push_back({{"start_s", sg.start_s}, {"end_s", sg.end_s}, {"cost", sg.cost}});
  json coherent = json::array();
  for (const auto& c : r.residual.coherent)
    coherent.push_back({{"channel", c.channel}, {"peak_hz", c.peak_hz}, {"peak_to_median", c.peak_to_median}});
  const json residual = {{"channels", r.residual.channels},
                         {"coherent", coherent},
                         {"peak_hz", r.residual.peak_hz},
                         {"band_hz", {r.residual.band_low_hz, r.residual.band_high_hz}},
                         {"segments", segments},
                         {"evidence", r.residual.text}};
  json changed = json::object();
  for (int i = 0; i < kParamCount; ++i)
    if (r.extended.airframe.values[i] != base.airframe.values[i])
      changed[std::string(parameter_table()[i].name)] = r.extended.airframe.values[i];
  // The table keys the extension changed, as dotted names (the parameter file's keys).
  json tables = json::object();
  const auto before = table_values(base.sections), after = table_values(r.extended.sections);
  for (const auto& [key, value] : after) {
    const auto was = before.find(key);
    if (was == before.end() || was->second != value) tables[key] = value;
  }
  // Candidates the record cannot show (ground effect without height changes near the ground), with the reason.
  json unidentifiable = json::object();
  for (const auto& u : r.not_identifiable_effects) unidentifiable[u.name] = u.reason;
  json candidates = json::array();
  for (const auto& c : r.candidates)
    candidates.push_back({{"effect", c.name}, {"cost", c.cost}, {"gain", c.gain}, {"delta_bic", c.delta_bic}});
  json channels = json::array();
  for (const auto& c : r.channels)
    channels.push_back({{"channel", c.channel},
                        {"theil_before", number_or_null(c.theil_before)},
                        {"theil_after", number_or_null(c.theil_after)},
                        {"cost_before", c.cost_before},
                        {"cost_after", c.cost_after},
                        {"noise_sigma", c.noise_sigma},
                        {"noise_ratio", c.noise_ratio},
                        {"noise_resolved", c.noise_resolved}});
  json axes = json::array();
  for (const auto& a : r.axes) {
    json ax = {{"input", a.input}, {"output", a.output}, {"coherent_bins", a.coherent_bins},
               {"cifer_before", number_or_null(a.cifer_before)}, {"cifer_after", number_or_null(a.cifer_after)}};
    if (a.fod_valid)
      ax["first_order_delay"] = {{"measured", {{"a_1_s", a.fod_a_1_s}, {"b", a.fod_b}, {"delay_s", a.fod_delay_s}}},
                                 {"model", {{"a_1_s", a.fod_model_a_1_s}, {"b", a.fod_model_b}, {"delay_s", a.fod_model_delay_s}}}};
    axes.push_back(ax);
  }
  auto pickup_line = [](const helisim::validation::PickupLine& l) {
    return json{{"frequency_hz", l.frequency_hz},
                {"amplitude_rad_s", {l.amplitude_rad_s[0], l.amplitude_rad_s[1], l.amplitude_rad_s[2]}},
                {"statistic", {l.statistic[0], l.statistic[1], l.statistic[2]}},
                {"motion_ratio", {number_or_null(l.motion_ratio[0]), number_or_null(l.motion_ratio[1]),
                                  number_or_null(l.motion_ratio[2])}}};
  };
  json pickup_lines = json::array();
  for (const auto& l : r.gyro_pickup.lines) pickup_lines.push_back(pickup_line(l));
  const json gyro_pickup = {{"detected", r.gyro_pickup.detected}, {"lines", pickup_lines},
                            {"strongest", pickup_line(r.gyro_pickup.strongest)}};
  const auto& c = r.compatibility;
  json compat = {{"valid", c.valid},
                 {"bias_rad_s", {c.bias_rad_s[0], c.bias_rad_s[1], c.bias_rad_s[2]}},
                 {"bias_sigma_rad_s", {c.bias_sigma_rad_s[0], c.bias_sigma_rad_s[1], c.bias_sigma_rad_s[2]}},
                 {"scale", {number_or_null(c.scale_identifiable[0] ? c.scale[0] : NAN),
                            number_or_null(c.scale_identifiable[1] ? c.scale[1] : NAN),
                            number_or_null(c.scale_identifiable[2] ? c.scale[2] : NAN)}},
                 {"scale_sigma", {number_or_null(c.scale_identifiable[0] ? c.scale_sigma[0] : NAN),
                                  number_or_null(c.scale_identifiable[1] ? c.scale_sigma[1] : NAN),
                                  number_or_null(c.scale_identifiable[2] ? c.scale_sigma[2] : NAN)}},
                 {"filter_time_constant_s", c.filter_time_constant_s},
                 {"filter_sigma_s", c.filter_sigma_s},
                 {"cost_before_rad2", c.cost_before},
                 {"cost_after_rad2", c.cost_after}};
  return {{"verdict", r.verdict},
          {"message", r.message},
          {"baseline", {{"cost", r.baseline_cost}, {"channels", channels}, {"trim_offset", named(r.trim_offset_before)}}},
          {"final", {{"cost", r.final_cost}, {"trim_offset", named(r.trim_offset_after)}}},
          {"residual", residual},
          {"findings", findings},
          {"tentative_findings", tentative},
          {"misfit_channels", r.misfit_channels},
          {"unresolved_noise_channels", r.unresolved_noise_channels},
          {"candidates", candidates},
          {"selection_stop", {{"reason", r.selection_stop.reason}, {"effect", r.selection_stop.effect},
                              {"detail", r.selection_stop.detail}}},
          {"not_identifiable_effects", unidentifiable},
          {"extended_params", {{"parameters", changed}, {"tables", tables}}},
          {"compatibility", compat},
          {"gyro_pickup", gyro_pickup},
          {"frequency_domain", axes},
          {"record", {{"sample_interval_s", r.record_interval_s},
                      {"input_interpolation_share", {{"coll_mr", r.input_interpolation_share[0]},
                                                     {"b1", r.input_interpolation_share[1]},
                                                     {"a1", r.input_interpolation_share[2]},
                                                     {"coll_tr", r.input_interpolation_share[3]}}}}},
          {"residual_count", r.residual_count},
          {"replays", r.replays}};
}

void write_report(const ValidateOptions& o, const hv::ValidationResult& r, const json& summary, std::ostream& err) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(o.report_dir, ec);
  if (ec) throw ValidateInputError(o.report_dir + ": cannot be created (" + ec.message() + ")");
  std::ofstream(o.report_dir + "/validation.json") << summary.dump(2) << "\n";
  // The whole extended configuration, every finding a key that --params reads.
  std::ofstream(o.report_dir + "/extended_params.toml")
      << to_vehicle_text(r.extended, "extended by helisim validate from " + o.data + " over " + o.params_name + " (" +
                                         r.verdict + ")");
  json plot = {{"t", r.grid_time_s}};
  json traces = json::array();
  for (const auto& t : r.traces)
    traces.push_back({{"channel", t.channel}, {"measured", t.measured}, {"before", t.before}, {"after", t.after}});
  plot["traces"] = traces;
  json axes = json::array();
  for (const auto& a : r.axes)
    axes.push_back({{"input", a.input}, {"output", a.output}, {"freq_hz", a.freq_hz}, {"coherence", a.coherence},
                    {"gain_db", a.gain_db}, {"phase_deg", a.phase_deg}, {"model_gain_db", a.model_gain_db},
                    {"model_phase_deg", a.model_phase_deg}, {"final_gain_db", a.final_gain_db},
                    {"final_phase_deg", a.final_phase_deg}});
  plot["axes"] = axes;
  const std::string data_path = o.report_dir + "/plot_data.json";
  std::ofstream(data_path) << plot.dump();
  const std::string cmd = "/usr/bin/python3 '" + o.plot_script + "' '" + data_path + "' '" + o.report_dir + "'";
  if (std::system(cmd.c_str()) != 0) err << "helisim validate: plotting failed (needs /usr/bin/python3 with matplotlib)\n";
}

/// The explanations an earlier validation (its --json output) offers, and the channels its final model did not fit.
struct EarlierValidation {
  std::vector<hv::Explanation> explanations;
  std::vector<std::string> unread;  ///< its misfit_channels and unresolved_noise_channels
};

EarlierValidation read_earlier(const std::string& path) {
  json j;
  try {
    j = json::parse(read_file(path));
  } catch (const json::parse_error& e) {
    throw ValidateInputError(path + ": not JSON (" + e.what() + ")");
  }
  if (!j.is_object() || !j.contains("findings"))
    throw ValidateInputError(path + ": findings: missing (expected the output of helisim validate --json)");
  EarlierValidation out;
  auto add = [&](const json& e, const std::string& where) {
    if (!e.is_object() || !e.contains("effect") || !e["effect"].is_string())
      throw ValidateInputError(path + ": " + where + ".effect: missing or not a string");
    if (!e.contains("parameters") || !e["parameters"].is_object())
      throw ValidateInputError(path + ": " + where + ".parameters: missing or not an object");
    hv::Explanation x;
    x.name = e["effect"].get<std::string>();
    for (const auto& [key, value] : e["parameters"].items()) {
      if (!value.is_number() && !value.is_null())
        throw ValidateInputError(path + ": " + where + ".parameters." + key + ": not a number or null");
      x.parameters.push_back({key, value.is_null() ? std::nan("") : value.get<double>()});
    }
    for (const auto& y : out.explanations)
      if (y.name == x.name) return;  // the first of an effect: a finding before an alternative's single fit
    out.explanations.push_back(x);
  };
  for (const char* list : {"findings", "tentative_findings"}) {
    if (!j.contains(list)) continue;
    if (!j[list].is_array()) throw ValidateInputError(path + ": " + list + ": not an array");
    for (std::size_t i = 0; i < j[list].size(); ++i) {
      const std::string where = std::string(list) + "[" + std::to_string(i) + "]";
      const json& f = j[list][i];
      // The sensor side (a gyro's bias, scale or filter) is estimated from this record's own kinematics.
      hv::Effect e{};
      if (f.is_object() && f.contains("effect") && f["effect"].is_string() &&
          hv::find_effect(f["effect"].get<std::string>(), e) && hv::effect_info(e).sensor_side)
        continue;
      add(f, where);
      if (f.contains("alternatives") && f["alternatives"].is_array())
        for (std::size_t k = 0; k < f["alternatives"].size(); ++k)
          add(f["alternatives"][k], where + ".alternatives[" + std::to_string(k) + "]");
    }
  }
  if (out.explanations.empty())
    throw ValidateInputError(path + ": no finding, tentative finding or alternative to compare");
  for (const char* list : {"misfit_channels", "unresolved_noise_channels"})
    if (j.contains(list) && j[list].is_array())
      for (const auto& c : j[list])
        if (c.is_string()) out.unread.push_back(c.get<std::string>());
  return out;
}

/// --compare: the record replayed with each earlier explanation; the best in the channels read.
int compare_command(const ValidateOptions& o, const hv::FlightRecord& record, const VehicleConfig& vehicle,
                    std::ostream& out) {
  const EarlierValidation earlier = read_earlier(o.compare);
  const hv::ValidationOptions settings;
  hv::ExplanationComparison c;
  try {
    c = hv::compare_explanations(record, vehicle, earlier.explanations, earlier.unread, settings);
  } catch (const std::runtime_error& e) {
    throw ValidateInputError(o.compare + ": " + e.what());
  }
  const auto& costs = c.explanations;
  const auto null_if_nan = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
  if (o.json) {
    json list = json::array();
    for (std::size_t i = 0; i < costs.size(); ++i) {
      const auto& e = costs[i];
      json channels = json::object(), effective = json::object();
      for (std::size_t k = 0; k < e.channels.size(); ++k) {
        channels[e.channels[k].channel] = e.channels[k].cost_before;
        effective[e.channels[k].channel] = e.samples / std::max(e.correlation_steps[k], 1.0);
      }
      list.push_back({{"name", e.name}, {"trimmed", e.trimmed}, {"cost", e.cost}, {"cost_read", c.cost_read[i]},
                      {"channels", channels}, {"effective_samples", effective}});
    }
    out << json{{"comparison",
                 {{"earlier", o.compare},
                  {"read_channels", c.read_channels},
                  {"explanations", list},
                  {"best", costs[c.best].name},
                  {"runner_up_ratio", null_if_nan(c.runner_up_ratio)},
                  {"evidence", null_if_nan(c.evidence)},
                  {"decisive", c.decisive},
                  {"base_is_better", c.base_is_better}}}}
                .dump(2)
        << "\n";
    return 0;
  }
  std::string channels;
  for (const auto& ch : c.read_channels) channels += (channels.empty() ? "" : " ") + ch;
  out << "the record replayed with each explanation of " << o.compare << ", fitting nothing (cost in " << channels
      << "; noise level 1):\n" << std::setprecision(4);
  for (std::size_t i = 0; i < costs.size(); ++i)
    out << "  " << std::setw(14) << costs[i].name << std::setw(10) << c.cost_read[i] << "  (all channels "
        << costs[i].cost << (costs[i].trimmed ? "" : ", does not trim") << ")" << (i == c.best ? "  <- best" : "")
        << "\n";
  out << "best: " << costs[c.best].name;
  if (c.second)
    out << " (" << costs[c.second].name << "'s cost " << c.runner_up_ratio << " times its; evidence " << c.evidence
        << " over the residuals' effective numbers: " << (c.decisive ? "decisive" : "not decisive, below ")
        << (c.decisive ? "" : std::to_string(static_cast<int>(settings.alternative_bic))) << ")";
  if (c.base_is_better) out << "; the base model predicts it better than any";
  out << "\n";
  return 0;
}

}  // namespace

int validate_command(const ValidateOptions& o, const VehicleConfig& vehicle, std::ostream& out, std::ostream& err) {
  if (const std::string why = hv::replay_refusal(vehicle); !why.empty())
    throw ValidateInputError(o.params_name + ": " + why);
  const bool hdf5 = ends_with(o.data, ".h5") || ends_with(o.data, ".hdf5");
  const bool ulog = ends_with(o.data, ".ulg");
  if (!o.ulog_map.empty() && !ulog) throw ValidateInputError("--ulog-map applies to a ULog record (.ulg) only");
  hv::RecordParse parse;
  if (ulog) {
    parse.record = read_record_ulog(o.data, o.ulog_map.empty() ? o.default_ulog_map : o.ulog_map);
  } else if (hdf5) {
    try {
      parse.record = read_record_hdf5(o.data, build_model(vehicle.airframe, vehicle.sections.model).hub.above_m);
    } catch (const std::runtime_error& e) {
      throw ValidateInputError(e.what());
    }
  } else {
    parse = hv::parse_record_csv(read_file(o.data));
  }
  if (parse.error) {
    std::ostringstream m;
    m << o.data;
    if (parse.error->line) m << ":" << parse.error->line;
    if (parse.error->column) m << ":" << parse.error->column;
    m << ": " << parse.error->reason;
    throw ValidateInputError(m.str());
  }
  if (!o.compare.empty()) {
    if (o.suggest_test || !o.report_dir.empty())
      throw ValidateInputError("--compare replays the record and fits nothing: --suggest-test and --report do not apply");
    return compare_command(o, parse.record, vehicle, out);
  }
  const hv::ValidationResult r = hv::validate(parse.record, vehicle);
  json summary = result_json(r, vehicle);
  // --suggest-test: the simulate inputs that separate each finding, and each tentative one (an ambiguity is what
  // makes most of them tentative), from its alternatives.
  std::vector<std::pair<const hv::Finding*, const char*>> ambiguous;  // the finding, and "" or " (tentative)"
  for (const auto& f : r.findings)
    if (!f.alternatives.empty()) ambiguous.push_back({&f, ""});
  for (const auto& f : r.tentative)
    if (!f.alternatives.empty()) ambiguous.push_back({&f, " (tentative)"});
  std::vector<std::string> suggested;
  for (const auto& [f, kind] : ambiguous)
    for (const auto& a : f->alternatives) suggested.push_back(a.separating_input);
  if (o.suggest_test) summary["suggested_inputs"] = suggested;
  if (o.json) {
    out << summary.dump(2) << "\n";
  } else {
    out << "verdict: " << r.verdict << " (" << r.message << ")\n";
    out << std::setprecision(4) << "baseline cost " << r.baseline_cost << ", final " << r.final_cost
        << " (1 = noise level)\n";
    // A tentative finding's values and evidence too: what made it tentative, and its alternatives, are said there.
    auto print = [&](const hv::Finding& f, const char* kind) {
      out << "  " << kind << f.name << ": gain " << f.gain << ", cost " << f.cost_before << " -> " << f.cost_after
          << "\n";
      for (std::size_t i = 0; i < f.parameters.size(); ++i)
        out << "    " << f.parameters[i].key << " = " << f.parameters[i].value << " +- " << f.uncertainty[i].value
            << " (calibrated +- " << f.uncertainty_calibrated[i].value << ")\n";
      out << "    evidence: " << f.evidence << "\n";
    };
    for (const auto& f : r.findings) print(f, "");
    for (const auto& f : r.tentative) print(f, "tentative (unexplained record): ");
    out << "  channel  Theil before  after\n";
    for (const auto& c : r.channels)
      out << "  " << std::setw(7) << c.channel << std::setw(12) << c.theil_before << std::setw(8) << c.theil_after << "\n";
    for (const auto& c : r.channels)
      if (!c.noise_resolved)
        out << "  " << c.channel << ": the record's sampling does not resolve its noise (the estimate on every second "
            << "sample is " << c.noise_ratio << " times the one on every sample): its cost is a lower bound\n";
  }
  if (o.suggest_test && !o.json) {
    for (const auto& [f, kind] : ambiguous)
      for (const auto& a : f->alternatives)
        out << "# separates " << f->name << kind << " from " << a.effect
            << " (responses " << a.separation << " noise sigmas apart)\n--input " << a.separating_input << "\n";
    if (ambiguous.empty()) out << "# no alternative beside a finding or a tentative finding: no separating test needed\n";
  }
  if (!o.report_dir.empty()) write_report(o, r, summary, err);
  return 0;
}

}  // namespace helisim::cli
