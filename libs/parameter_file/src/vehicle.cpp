#include "helisim/parameter_file/vehicle.hpp"

namespace helisim {

namespace {

// The R-50 as it flew Chapter 7's tests: the avionics-box airframe plus the Chapter 7 findings. Each pure delay
// delay_s is the channel's Table 7.2 delay Td (the flight's first-order-plus-delay fit) less the rest of the
// sensor-to-actuator chain at low frequency: the gyro's Bessel filter (1.36165 / (2 pi 10 Hz) = 0.0217 s), its
// latency (0.01 s) and the servo lag (time constant 0.05 s), 0.0817 s in all.
constexpr std::string_view kR50FlightText = R"(base = "r50-avionics"   # Table 7.1: 25 lbm box, CG 3 in aft and 7 in down (docs/model.md, Finding 5)
[actuators]
enabled = true
[actuators.a1]
delay_s = 0.0303            # Table 7.2 roll Td 0.112 s - 0.0817 s
[actuators.b1]
delay_s = 0.0333            # Table 7.2 pitch Td 0.115 s - 0.0817 s
[actuators.coll_tr]
delay_s = 0.0173            # Table 7.2 yaw Td 0.099 s - 0.0817 s
[actuators.yaw_damper]
enabled = true              # Sec. 7.2.2: "In the yaw channel of the R-50 a yaw damper is present"
gain_rad_per_rad_s = 0.0024 # moves Appendix D's N_r -1.4638 to Table 7.2's -1.838 1/s: (1.838 - 1.4638) / 156.16
[sensors.gyro]
filter_enabled = true       # Sec. 7.2.2: "a Bessel anti-aliasing filter for the rate sensor"
filter_cutoff_hz = 10.0     # not printed; f_s / 10 at the 100 Hz on-board rate (Sec. 7.1)
sample_rate_hz = 100.0      # Sec. 7.1: "the sampling rate is limited to a minimum of 100Hz"
latency_s = 0.01            # one 100 Hz frame of processing (Sec. 7.1)
)";

}  // namespace

std::string_view r50_flight_text() { return kR50FlightText; }

std::optional<VehicleConfig> preset_vehicle(std::string_view name) {
  if (name == "r50-flight") {
    const VehicleLoad load = parse_vehicle_text(kR50FlightText, "preset r50-flight");
    if (load.error) throw InputError(*load.error);
    return load.config;
  }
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
