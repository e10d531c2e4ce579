// The robustness table of issue 6: the Figure 8.3 experiment (pitch-rate doublets, noise, bias, turbulence; the plant
// of libs/plant) flown with inversion-model errors (scale of the diagonal-only model), extra servo delay the controller
// does not know about, and payload, each with the NN off and on. Prints a markdown table of the RMS rate-tracking
// error [rad/s].
// Usage: nn_robustness [duration_s=60] [seed=1] [KEY=VALUE ...] (gamma_w, gamma_v, kappa, dead_zone, u_input, rate_p|q|r)
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "helisim/nn_control/nn_experiment.hpp"

int main(int argc, char** argv) {
  using namespace helisim;
  const double duration_s = argc > 1 ? std::atof(argv[1]) : 60.0;
  if (!(duration_s > 10.0 && duration_s <= 3600.0)) {
    std::fprintf(stderr, "nn_robustness: duration_s must be in (10, 3600], got '%s'\n", argv[1]);
    return 2;
  }
  char* seed_end = nullptr;
  const unsigned long long seed = argc > 2 ? std::strtoull(argv[2], &seed_end, 10) : 1ull;
  if (argc > 2 && (seed_end == argv[2] || *seed_end != '\0' || argv[2][0] == '-')) {
    std::fprintf(stderr, "nn_robustness: seed must be a non-negative integer, got '%s'\n", argv[2]);
    return 2;
  }
  const VehicleConfig vehicle = *preset_vehicle("r50");
  const NnNominalHover nominal = nn_nominal_hover(vehicle, 10.0);
  NnControllerConfig config = nominal.config;
  // KEY=VALUE arguments after the seed change the controller's NN settings (for the tuning studies of docs/nn_control.md).
  for (int i = 3; i < argc; ++i) {
    const std::string a = argv[i];
    const auto eq = a.find('=');
    const std::string key = a.substr(0, eq);
    char* end = nullptr;
    const double v = eq == std::string::npos ? NAN : std::strtod(a.c_str() + eq + 1, &end);
    if (!std::isfinite(v) || *end != '\0') {
      std::fprintf(stderr, "nn_robustness: argument '%s': expected KEY=NUMBER\n", argv[i]);
      return 2;
    }
    if (key == "gamma_w") config.gamma_w = v;
    else if (key == "gamma_v") config.gamma_v = v;
    else if (key == "kappa") config.kappa = v;
    else if (key == "dead_zone") config.adaptation_dead_zone_rad_s = v;
    else if (key == "u_input") config.pseudo_control_input = v != 0.0;
    else if (key == "rate_p") config.axis_learning_rate[0] = v;
    else if (key == "rate_q") config.axis_learning_rate[1] = v;
    else if (key == "rate_r") config.axis_learning_rate[2] = v;
    else {
      std::fprintf(stderr, "nn_robustness: unknown key '%s' (gamma_w, gamma_v, kappa, dead_zone, u_input, rate_p|q|r)\n",
                   key.c_str());
      return 2;
    }
  }
  if (const std::string why = check_nn_controller_config(config); !why.empty()) {
    std::fprintf(stderr, "nn_robustness: %s\n", why.c_str());
    return 2;
  }

  struct Case {
    const char* name;
    bool diagonal;
    double scale, extra_delay_s, payload;
    bool quasi_steady_rotor = false;
  };
  const Case cases[] = {
      {"quasi-steady flybar, full A2, B", false, 1.0, 0.0, 1.0, true},
      {"quasi-steady flybar, diagonal", true, 1.0, 0.0, 1.0, true},
      {"quasi-steady flybar, diagonal x0.5", true, 0.5, 0.0, 1.0, true},
      {"quasi-steady flybar, diagonal x2", true, 2.0, 0.0, 1.0, true},
      {"rate rows (flybar dropped), full A2, B", false, 1.0, 0.0, 1.0},
      {"diagonal, x1", true, 1.0, 0.0, 1.0},
      {"diagonal, x2", true, 2.0, 0.0, 1.0},
      {"diagonal, x5 (Fig. 8.3)", true, 5.0, 0.0, 1.0},
      {"diagonal, x10", true, 10.0, 0.0, 1.0},
      {"diagonal, x0.5", true, 0.5, 0.0, 1.0},
      {"x5, +40 ms unknown delay", true, 5.0, 0.04, 1.0},
      {"x5, +80 ms unknown delay", true, 5.0, 0.08, 1.0},
      {"x5, payload +20 % mass and inertia", true, 5.0, 0.0, 1.2},
      {"x5, payload +40 %", true, 5.0, 0.0, 1.4},
  };
  std::printf("Figure 8.3 experiment, %.0f s, seed %llu: RMS rate-tracking error [rad/s] (NN off | NN on); "
              "'div' = diverged (attitude > 1.2 rad)\n\n",
              duration_s, seed);
  std::printf("| model error | p off | q off | r off | p on | q on | r on | q on/off | steps at a servo rate limit, off / on |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|\n");
  long rate_limited = 0;
  unsigned long long refused = 0;
  for (const Case& k : cases) {
    NnExperimentResult r[2];
    for (int nn = 0; nn < 2; ++nn) {
      NnExperimentOptions o;
      o.nn_enabled = nn == 1;
      o.duration_s = duration_s;
      o.seed = seed;
      o.diagonal_only = k.diagonal;
      o.model_scale = k.scale;
      o.quasi_steady_rotor = k.quasi_steady_rotor;
      o.payload_mass_ratio = k.payload;
      // Unknown delay: the servos' delay grows, the PCH model keeps the nominal 20 ms.
      o.pch_model_error = o.actuator_delay_s / (o.actuator_delay_s + k.extra_delay_s);
      o.actuator_delay_s += k.extra_delay_s;
      r[nn] = run_nn_experiment(vehicle, nominal, config, o);
      rate_limited += r[nn].servo_rate_limited_steps;
      refused += r[nn].plant_rejected_commands;
    }
    std::printf("| %s |", k.name);
    for (int nn = 0; nn < 2; ++nn)
      for (int i = 0; i < 3; ++i) {
        if (r[nn].finite)
          std::printf(" %.3f |", r[nn].tracking_rms_rad_s[i]);
        else
          std::printf(" div %.0f s |", r[nn].diverged_at_s);
      }
    if (r[0].finite && r[1].finite)
      std::printf(" %.2f |", r[1].tracking_rms_rad_s[1] / r[0].tracking_rms_rad_s[1]);
    else
      std::printf(" - |");
    std::printf(" %ld / %ld |\n", r[0].servo_rate_limited_steps, r[1].servo_rate_limited_steps);
  }
  std::printf("\nSteps with a servo at its rate limit: %ld; commands the plant refused: %llu\n", rate_limited, refused);
  return 0;
}
