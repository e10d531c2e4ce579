#include "helisim/parameter_file/vehicle.hpp"

namespace helisim {

std::optional<VehicleConfig> preset_vehicle(std::string_view name) {
  const auto p = preset(std::string(name));
  if (!p) return std::nullopt;
  VehicleConfig c;
  c.airframe = *p;
  return c;
}

VehicleLoad parse_vehicle_text(std::string_view text, const std::string& source, double dt_s) {
  VehicleLoad load;
  const ParameterLoad airframe = parse_parameter_text(text, source);
  if (airframe.error) {
    load.error = airframe.error;
    return load;
  }
  const SectionLoad tables = parse_sections(text, source, dt_s);
  if (tables.error) {
    load.error = tables.error;
    return load;
  }
  load.config.airframe = airframe.params;
  load.config.sections = tables.sections;
  return load;
}

std::optional<ParameterError> apply_vehicle_override(VehicleConfig& c, std::string_view assignment, double dt_s) {
  const auto dot = assignment.find('.'), eq = assignment.find('=');
  if (dot != std::string_view::npos && dot < eq && is_section_name(assignment.substr(0, dot)))
    return apply_section_override(c.sections, assignment, dt_s);
  if (auto e = apply_override(c.airframe, assignment)) return e;
  return validate_parameters(c.airframe, "--set");
}

std::string to_vehicle_text(const VehicleConfig& c, const std::string& header_comment) {
  return to_parameter_text(c.airframe, header_comment) + to_sections_text(c.sections);
}

}  // namespace helisim
