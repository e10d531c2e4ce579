// Diagnosis of a time-delay record (issue 13, independent_batch_test): the output-error cost of `helisim validate`
// (r50, its default ValidationOptions, after its sensor side) over each channel's delay with the others at the truth,
// per-channel costs at the truth and at validate's own time_delay and actuator_lag fits, and a coordinate descent
// over the 0.01 s grid of all four delays from five equal starts (is the delay fit at its global minimum?).
//   delay_profile RECORD.csv D_COLL_MR D_B1 D_A1 D_COLL_TR   (the truth's delays, s)
// It compiles validate.cpp's internals into itself (they have no public API); diagnosis only, not a test.
#include "../libs/validation/src/validate.cpp"

#include <cstdio>
#include <fstream>
#include <sstream>

using namespace helisim;
using namespace helisim::validation;

int main(int argc, char** argv) {
  if (argc != 6) {
    std::fprintf(stderr, "usage: delay_profile RECORD.csv D_COLL_MR D_B1 D_A1 D_COLL_TR\n");
    return 2;
  }
  std::ifstream in(argv[1]);
  std::stringstream text;
  text << in.rdbuf();
  const RecordParse parse = parse_record_csv(text.str());
  if (parse.error) {
    std::fprintf(stderr, "%s:%d: %s\n", argv[1], parse.error->line, parse.error->reason.c_str());
    return 2;
  }
  const VehicleConfig base = *preset_vehicle("r50");
  const ValidationOptions o;
  Prepared prep;
  if (const std::string why = prepare_checked(parse.record, o, prep); !why.empty()) {
    std::fprintf(stderr, "%s: %s\n", argv[1], why.c_str());
    return 2;
  }
  const ExtensionValues nominal = nominal_extension(base);
  ExtensionValues ext = nominal;
  std::vector<Finding> sensor_findings;
  sensor_side(parse.record, prep, o, nominal, ext, sensor_findings);
  const Problem pr{&prep, &base, &o, ext, 0, {}};
  std::vector<double> res(prep.residual_count);
  auto cost = [&](const ExtensionValues& e) {
    replay(prep, base, e, o, res.data(), nullptr);
    return mean_square(res);
  };
  auto channels = [&](const char* what, const ExtensionValues& e) {
    const double total = cost(e);
    const std::vector<double> c = channel_costs(prep, res);
    std::printf("%-14s cost %.3f:", what, total);
    for (std::size_t i = 0; i < c.size(); ++i) std::printf(" %s %.2f", channel_names()[kCompared[prep.compared[i]]], c[i]);
    std::printf("\n");
  };
  ExtensionValues truth = ext;
  for (int i = 0; i < 4; ++i) truth[ep::delay_coll_mr_s + i] = std::atof(argv[2 + i]);
  channels("nominal", ext);
  channels("truth delays", truth);
  const char* names[] = {"coll_mr", "b1", "a1", "coll_tr"};
  std::printf("profile over one channel's delay (0-0.40 s, 0.01 s steps), the others at the truth:\n");
  for (int c = 0; c < 4; ++c) {
    std::printf("  %-8s", names[c]);
    for (int s = 0; s <= 40; ++s) {
      ExtensionValues e = truth;
      e[ep::delay_coll_mr_s + c] = 0.01 * s;
      std::printf(" %.2f", cost(e));
    }
    std::printf("\n");
  }
  for (Effect e : {Effect::kTimeDelay, Effect::kActuatorLag}) {
    const Fit screened = fit_effects(pr, {e}, ext, true, false);
    const Fit fit = fit_effects(pr, screened.effects, screened.ext, false, true);
    std::printf("validate's %s fit: screened %.4f, refined %.4f at", effect_info(e).name, screened.cost, fit.cost);
    for (int j : fit.params) std::printf(" %s %.4f", extension_param_table()[j].key, fit.ext[j]);
    std::printf("\n");
    channels(effect_info(e).name, fit.ext);
  }
  for (double d0 : {0.0, 0.05, 0.1, 0.2, 0.3}) {
    ExtensionValues e = ext;
    for (int i = 0; i < 4; ++i) e[ep::delay_coll_mr_s + i] = d0;
    double best = cost(e);
    for (int sweep = 0; sweep < 3; ++sweep)
      for (int c = 0; c < 4; ++c)
        for (int s = 0; s <= 40; ++s) {
          ExtensionValues trial = e;
          trial[ep::delay_coll_mr_s + c] = 0.01 * s;
          if (const double v = cost(trial); v < best) best = v, e = trial;
        }
    std::printf("grid descent from %.2f s: cost %.4f at delays %.2f %.2f %.2f %.2f s\n", d0, best,
                e[ep::delay_coll_mr_s], e[ep::delay_b1_s], e[ep::delay_a1_s], e[ep::delay_coll_tr_s]);
  }
  return 0;
}
