#pragma once
// The NN controller tests' shared setup: the R-50 vehicle, its bare airframe trimmed in hover at 10 m and linearized
// there (the controller's knowledge), the controller configured from them; and the Figure 8.3 experiment flown with
// the NN off, then on.
#include "helisim/nn_control/nn_experiment.hpp"

namespace helisim::test {

struct Hover {
  VehicleConfig vehicle = *preset_vehicle("r50");
  NnNominalHover nominal = nn_nominal_hover(vehicle, 10.0);
  const TrimResult& trim_result = nominal.trim;
  const LinearModel& linear = nominal.linear;
  const NnControllerConfig& config = nominal.config;
};

inline const Hover& hover() {
  static const Hover h;
  return h;
}

struct OffAndOn {
  NnExperimentResult off, on;
};

/// The experiment `o` with the NN off, then on (everything else the same), with controller configuration `c`.
inline OffAndOn fly_off_and_on(const Hover& h, const NnControllerConfig& c, NnExperimentOptions o) {
  o.nn_enabled = false;
  OffAndOn r;
  r.off = run_nn_experiment(h.vehicle, h.nominal, c, o);
  o.nn_enabled = true;
  r.on = run_nn_experiment(h.vehicle, h.nominal, c, o);
  return r;
}

}  // namespace helisim::test
