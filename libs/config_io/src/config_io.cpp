#include "helisim/config_io/config_io.hpp"

#include <fstream>
#include <sstream>

namespace helisim::config_io {

std::string read_text_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot be read");
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

VehicleConfig load_vehicle(const VehicleSource& source) {
  VehicleConfig config;
  if (auto p = preset_vehicle(source.params)) {
    config = *p;
  } else {
    const VehicleLoad load = parse_vehicle_text(read_text_file(source.params), source.params, source.dt_s);
    if (load.error) throw InputError(*load.error);
    config = load.config;
  }
  if (!source.wind_from.empty()) config.sections.wind = load_scenario_wind(source.wind_from);
  for (const auto& assignment : source.overrides)
    if (auto e = apply_vehicle_override(config, assignment, source.dt_s)) throw InputError(*e);
  return config;
}

disturbances::WindConfig load_scenario_wind(const std::string& path) {
  const std::string text = read_text_file(path);
  const SectionLoad load = parse_sections(text, path);
  if (load.error) throw InputError(*load.error);
  // Only [wind] may differ from the defaults: the rest of the vehicle is the parameter file's.
  SimulationSections only_wind;
  only_wind.wind = load.sections.wind;
  if (to_sections_text(only_wind) != to_sections_text(load.sections))
    throw InputError(path + ": a scenario sets [wind] only; the vehicle's tables belong in the parameter file");
  return load.sections.wind;
}

std::string vehicle_source_text(const std::string& params) {
  if (auto p = preset_vehicle(params)) return to_vehicle_text(*p, "preset " + params);
  return read_text_file(params);
}

}  // namespace helisim::config_io
