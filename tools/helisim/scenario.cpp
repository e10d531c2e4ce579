#include "scenario.hpp"

#include <cmath>
#include <map>
#include <set>
#include <sstream>
#include <toml++/toml.h>

#include "helisim/analysis/analysis.hpp"

namespace helisim::cli {

namespace {

[[noreturn]] void fail(const std::string& source, const toml::node* node, const std::string& key,
                       const std::string& reason) {
  std::ostringstream s;
  s << source;
  if (node) s << ":" << node->source().begin.line;
  s << ": " << key << ": " << reason;
  throw RunInputError(s.str());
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

void apply_scenario_text(std::string_view content, const std::string& source, RunOptions& o) {
  toml::table root;
  try {
    root = toml::parse(content, source);
  } catch (const toml::parse_error& e) {
    std::ostringstream s;
    s << source << ":" << e.source().begin.line << ": not valid TOML: " << e.description();
    throw RunInputError(s.str());
  }
  static const std::map<std::string, std::set<std::string>> known = {
      {"run", {"duration_s", "mode", "seed"}},
      {"aircraft", {"params", "set"}},
      {"initial", {"altitude_m"}},
      {"inputs", {"signals"}},
      {"services", {"without"}},
      {"terrain", {"spec", "backend"}}};
  for (const auto& [table_key, table_node] : root) {
    const std::string table_name(table_key.str());
    const auto k = known.find(table_name);
    if (k == known.end() || !table_node.is_table())
      fail(source, &table_node, table_name, "unknown table (run, aircraft, initial, inputs, services)");
    for (const auto& [key, node] : *table_node.as_table()) {
      const std::string name(key.str()), full = table_name + "." + name;
      if (!k->second.count(name)) fail(source, &node, full, "unknown key");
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
      }
    }
  }
  o.inputs_set = true;
}

}  // namespace helisim::cli
