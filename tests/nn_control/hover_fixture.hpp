#pragma once
// The NN controller tests' shared setup: the R-50 trimmed in hover at 10 m, its linearization, and the controller
// configured from them; and the Figure 8.3 experiment flown with the NN off, then on.
#include "helisim/nn_control/nn_experiment.hpp"

namespace helisim::test {

struct Hover {
  Model model = build_model(*preset("r50"));
  Environment env = default_environment(model);
  TrimResult trim_result = trim(model, env, TrimTarget{0.0, 0.0, 0.0, 0.0, 10.0});
  LinearModel linear = linearize(model, env, trim_result.state, trim_result.controls);
  NnControllerConfig config = make_nn_controller_config(trim_result, linear);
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
  r.off = run_nn_experiment(h.model, h.env, h.trim_result, h.linear, c, o);
  o.nn_enabled = true;
  r.on = run_nn_experiment(h.model, h.env, h.trim_result, h.linear, c, o);
  return r;
}

}  // namespace helisim::test
