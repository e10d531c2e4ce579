#include "scenario.hpp"

#include <cmath>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>
#include <toml++/toml.h>

#include "helisim/analysis/analysis.hpp"
#include "helisim/parameter_file/parameter_file.hpp"
#include "helisim/parameter_file/sections.hpp"
#include "helisim/flight_model/constants.hpp"

namespace helisim::cli {

namespace {

namespace fs = std::filesystem;

const std::set<std::string> kServiceNames = {"dynamics", "sensors", "terrain", "controller", "recorder"};

[[noreturn]] void fail(const std::string& source, const toml::node* node, const std::string& key,
                       const std::string& reason) {
  throw RunInputError(ParameterError{source, node ? static_cast<int>(node->source().begin.line) : 0, key, reason}.message());
}

double number(const std::string& source, const toml::node& node, const std::string& key) {
  if (const auto* f = node.as_floating_point()) {
    if (!std::isfinite(f->get())) fail(source, &node, key, "not finite");
    return f->get();
  }
  if (const auto* i = node.as_integer()) return static_cast<double>(i->get());
  fail(source, &node, key, "must be a number");
}

std::string text(const std::string& source, const toml::node& node, const std::string& key) {
  if (const auto* s = node.as_string()) return s->get();
  fail(source, &node, key, "must be a string");
}

std::vector<std::string> texts(const std::string& source, const toml::node& node, const std::string& key) {
  const auto* a = node.as_array();
  if (!a) fail(source, &node, key, "must be an array of strings");
  std::vector<std::string> out;
  for (const auto& item : *a) out.push_back(text(source, item, key));
  return out;
}

}  // namespace

const std::map<std::string, std::set<std::string>>& scenario_tables() {
  static const std::map<std::string, std::set<std::string>> known = {
      {"run", {"duration_s", "mode", "seed"}},
      {"aircraft", {"params", "set"}},
      {"initial", {"altitude_m"}},
      {"controller", {"law", "descend_to_m", "descent_rate_m_s", "descent_start_s", "waypoints", "waypoint_radius_m",
                      "waypoint_hold_s"}},
      {"wind", {}},  // the parameter file's [wind] keys (parse_sections checks them)
      {"inputs", {"signals"}},
      {"services", {"without", "config", "security", "restarts", "launch"}},
      {"terrain", {"spec", "backend"}}};
  return known;
}

void apply_scenario_text(std::string_view content, const std::string& source, RunOptions& o) {
  toml::table root;
  try {
    root = toml::parse(content, source);
  } catch (const toml::parse_error& e) {
    std::ostringstream s;
    s << source << ":" << e.source().begin.line << ": not valid TOML: " << e.description();
    throw RunInputError(s.str());
  }
  const auto& known = scenario_tables();
  for (const auto& [table_key, table_node] : root) {
    const std::string table_name(table_key.str());
    const auto k = known.find(table_name);
    if (k == known.end() || !table_node.is_table())
      fail(source, &table_node, table_name,
           "unknown table (run, aircraft, initial, controller, inputs, wind, services, terrain)");
    if (table_name == "wind") {
      // The weather of the scenario: the parameter file's [wind] keys, replacing its [wind] table in every service.
      const SectionLoad wind = parse_sections(content, source);
      if (wind.error) throw RunInputError(wind.error->message());
      o.wind_from = source;
      o.scenario_keys["wind"] = static_cast<int>(table_node.source().begin.line);
      continue;
    }
    for (const auto& [key, node] : *table_node.as_table()) {
      const std::string name(key.str()), full = table_name + "." + name;
      if (!k->second.count(name)) fail(source, &node, full, "unknown key");
      o.scenario_keys[full] = static_cast<int>(node.source().begin.line);
      if (full == "run.duration_s") {
        o.duration_s = number(source, node, full);
        if (o.duration_s < 0.0 || o.duration_s > 1e6) fail(source, &node, full, "must be in [0, 1e6] s");
      } else if (full == "run.mode") {
        const std::string mode = text(source, node, full);
        if (mode != "lockstep" && mode != "realtime") fail(source, &node, full, "must be \"lockstep\" or \"realtime\"");
        o.realtime = mode == "realtime";
      } else if (full == "run.seed") {
        o.seed = static_cast<long>(number(source, node, full));
      } else if (full == "aircraft.params") {
        o.params = text(source, node, full);
      } else if (full == "aircraft.set") {
        o.overrides = texts(source, node, full);
      } else if (full == "initial.altitude_m") {
        o.altitude_m = number(source, node, full);
        if (o.altitude_m < 0.0 || o.altitude_m > 5000.0) fail(source, &node, full, "must be in [0, 5000] m");
      } else if (full == "controller.law") {
        o.controller = text(source, node, full);
        if (o.controller != "hover" && o.controller != "nn" && o.controller != "inversion" && o.controller != "open-loop")
          fail(source, &node, full, "must be \"hover\", \"nn\", \"inversion\" or \"open-loop\"");
      } else if (full == "controller.descend_to_m") {
        o.descend_to_m = number(source, node, full);
        if (o.descend_to_m < 0.0 || o.descend_to_m > 5000.0) fail(source, &node, full, "must be in [0, 5000] m");
      } else if (full == "controller.descent_rate_m_s") {
        o.descent_rate_m_s = number(source, node, full);
        if (o.descent_rate_m_s < 0.01 || o.descent_rate_m_s > 10.0) fail(source, &node, full, "must be in [0.01, 10] m/s");
      } else if (full == "controller.descent_start_s") {
        o.descent_start_s = number(source, node, full);
        if (o.descent_start_s < 0.0) fail(source, &node, full, "must be >= 0 s");
      } else if (full == "controller.waypoints") {
        // [[north_m, east_m, altitude_m, heading_rad], ...] -> "n,e,alt,psi;..." for the controller service.
        const auto* list = node.as_array();
        if (!list || list->empty() || list->size() > 32)
          fail(source, &node, full, "must be an array of 1 to 32 [north_m, east_m, altitude_m, heading_rad]");
        std::ostringstream w;
        w.precision(17);
        for (const auto& item : *list) {
          const auto* wp = item.as_array();
          if (!wp || wp->size() != 4) fail(source, &item, full, "each waypoint is [north_m, east_m, altitude_m, heading_rad]");
          const double n = number(source, *wp->get(0), full), e = number(source, *wp->get(1), full),
                       alt = number(source, *wp->get(2), full), psi = number(source, *wp->get(3), full);
          if (std::abs(n) > 1e5 || std::abs(e) > 1e5) fail(source, &item, full, "north/east beyond 100 km");
          if (alt < 0.0 || alt > 5000.0) fail(source, &item, full, "altitude_m must be in [0, 5000] m");
          if (std::abs(psi) > kTwoPi) fail(source, &item, full, "heading_rad must be in [-2 pi, 2 pi]");
          if (w.tellp() > 0) w << ';';
          w << n << ',' << e << ',' << alt << ',' << psi;
        }
        o.waypoints = w.str();
      } else if (full == "controller.waypoint_radius_m") {
        o.waypoint_radius_m = number(source, node, full);
        if (!(o.waypoint_radius_m > 0.0 && o.waypoint_radius_m <= 100.0)) fail(source, &node, full, "must be in (0, 100] m");
      } else if (full == "controller.waypoint_hold_s") {
        o.waypoint_hold_s = number(source, node, full);
        if (!(o.waypoint_hold_s >= 0.0 && o.waypoint_hold_s <= 600.0)) fail(source, &node, full, "must be in [0, 600] s");
      } else if (full == "inputs.signals") {
        o.inputs = texts(source, node, full);
        for (const auto& spec : o.inputs) {
          helisim::InputSignal s;
          const std::string why = helisim::parse_input_signal(spec, s);
          if (!why.empty()) fail(source, &node, full, why);
        }
      } else if (full == "terrain.spec") {
        o.terrain = text(source, node, full);
      } else if (full == "terrain.backend") {
        o.terrain_backend = text(source, node, full);
        if (o.terrain_backend != "embree" && o.terrain_backend != "octomap")
          fail(source, &node, full, "must be \"embree\" or \"octomap\"");
      } else if (full == "services.without") {
        o.without = texts(source, node, full);
      } else if (full == "services.config") {
        // Relative to the scenario file, so that a lab's files travel together.
        fs::path path = text(source, node, full);
        if (path.is_relative()) path = fs::path(source).parent_path() / path;
        if (!fs::is_regular_file(path)) fail(source, &node, full, "no such file: " + path.string());
        o.config = path.string();
      } else if (full == "services.security") {
        // A `helisim lab keys` directory, relative to the scenario file like services.config.
        fs::path path = text(source, node, full);
        if (path.is_relative()) path = fs::path(source).parent_path() / path;
        if (!fs::is_directory(path))
          fail(source, &node, full, "no such directory: " + path.string() + " (make it with helisim lab keys --out)");
        o.security = path.string();
      } else if (full == "services.restarts") {
        const double n = number(source, node, full);
        if (n < 0 || n > 100 || n != std::floor(n)) fail(source, &node, full, "must be an integer in [0, 100]");
        o.restarts = static_cast<int>(n);
      } else if (full == "services.launch") {
        const auto* t = node.as_table();
        if (!t) fail(source, &node, full, "must be a table: service = [\"command\", \"prefix\", ...]");
        for (const auto& [service_key, prefix] : *t) {
          const std::string service(service_key.str());
          if (!kServiceNames.count(service))
            fail(source, &prefix, full + "." + service, "unknown service (dynamics, sensors, terrain, controller, recorder)");
          o.launch[service] = texts(source, prefix, full + "." + service);
          if (o.launch[service].empty()) fail(source, &prefix, full + "." + service, "an empty command prefix");
        }
      }
    }
  }
  o.inputs_set = true;
}

}  // namespace helisim::cli
