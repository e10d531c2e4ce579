// Detection statistics of helisim validate over seeded batches of synthetic records with a hidden effect, and a
// record writer for the command-line tests and the thesis demonstration.
//
//   validation_batch --write-csv FILE [--effect NAME|none] [--truth PRESET] [--seed N] [--rate HZ] [--duration S]
//   validation_batch --batch N [--effect NAME|all] [--seed N] [--rate HZ] [--duration S]
//
// The batch prints, per effect: records, detection rate (the effect is among the findings), false findings (other
// effects named), and the 50/90th percentiles of the relative error of each parameter.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "helisim/validation/synthetic.hpp"
#include "helisim/validation/validate.hpp"

namespace hv = helisim::validation;

namespace {

int write_csv(const hv::FlightRecord& r, const std::string& path) {
  std::ofstream out(path);
  if (!out) return 2;
  out << "# synthetic record (validation_batch)\nt,coll_mr,b1,a1,coll_tr,u,v,w,p,q,r,phi,theta,psi,h_agl\n";
  out.precision(9);
  for (std::size_t k = 0; k < r.size(); ++k) {
    out << r.time_s[k];
    for (int i = 0; i < helisim::kControlCount; ++i) out << ',' << r.input_rad[i][k];
    for (int c = 0; c <= hv::ch::psi; ++c) out << ',' << r.output[c][k];
    out << ',' << r.output[hv::ch::h_agl][k] << '\n';
  }
  return 0;
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * (v.size() - 1) + 0.5))];
}

}  // namespace

int main(int argc, char** argv) {
  std::string csv, effect_name = "all", truth = "r50";
  int batch = 0;
  unsigned seed = 1;
  double rate = 100.0, duration = 40.0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::cerr << a << ": missing value\n";
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--write-csv") csv = next();
    else if (a == "--effect") effect_name = next();
    else if (a == "--truth") truth = next();
    else if (a == "--batch") batch = std::stoi(next());
    else if (a == "--seed") seed = static_cast<unsigned>(std::stoul(next()));
    else if (a == "--rate") rate = std::stod(next());
    else if (a == "--duration") duration = std::stod(next());
    else {
      std::cerr << "unknown option " << a << "\n";
      return 2;
    }
  }
  const auto truth_base = helisim::preset(truth);
  const auto model_base = helisim::preset("r50");
  if (!truth_base) {
    std::cerr << "--truth: unknown preset " << truth << "\n";
    return 2;
  }
  std::vector<hv::Effect> effects;
  bool none = effect_name == "none";
  if (effect_name == "all") {
    for (const auto& e : hv::effect_table()) effects.push_back(e.effect);
  } else if (!none) {
    hv::Effect e;
    if (!hv::find_effect(effect_name, e)) {
      std::cerr << "--effect: unknown effect " << effect_name << "\n";
      return 2;
    }
    effects.push_back(e);
  }
  hv::SyntheticSettings s;
  s.sample_hz = rate;
  s.duration_s = duration;
  s.seed = seed;
  if (!csv.empty()) {
    std::mt19937 rng(seed);
    hv::ExtensionValues ext = hv::nominal_extension(*truth_base);
    if (!none && effects.size() == 1) ext = hv::draw_effect(effects[0], *truth_base, rng);
    std::string err;
    const auto rec = hv::generate_record(*truth_base, {}, ext, s, &err);
    if (!err.empty()) {
      std::cerr << err << "\n";
      return 1;
    }
    return write_csv(rec, csv);
  }
  if (batch <= 0) {
    std::cerr << "give --write-csv FILE or --batch N\n";
    return 2;
  }
  if (none) effects.clear();
  std::printf("effect,records,detected,false_findings,no_discrepancy,median_s,param,err50,err90\n");
  std::vector<int> list;
  for (hv::Effect e : effects) list.push_back(static_cast<int>(e));
  if (none) list.push_back(-1);
  for (int ei : list) {
    int detected = 0, false_findings = 0, clean = 0, n = 0;
    std::map<std::string, std::vector<double>> errors;
    std::vector<double> times;
    for (int b = 0; b < batch; ++b) {
      std::mt19937 rng(seed * 1000 + b * 17 + ei * 7919 + 3);
      hv::ExtensionValues ext = hv::nominal_extension(*model_base);
      if (ei >= 0) ext = hv::draw_effect(static_cast<hv::Effect>(ei), *model_base, rng);
      hv::SyntheticSettings sb = s;
      sb.seed = rng();
      sb.sample_hz = (b % 2 == 0) ? 100.0 : 10.0;
      std::string err;
      const auto rec = hv::generate_record(*model_base, {}, ext, sb, &err);
      if (!err.empty()) continue;
      ++n;
      const auto t0 = std::chrono::steady_clock::now();
      const auto res = hv::validate(rec, *model_base, {});
      times.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      bool found = false;
      for (const auto& f : res.findings) {
        if (ei >= 0 && f.effect == static_cast<hv::Effect>(ei)) {
          found = true;
          for (const auto& p : f.parameters) {
            for (int j : hv::effect_info(f.effect).params)
              if (p.key == hv::extension_param_table()[j].key) {
                const double truth_v = ext[j];
                const double scale = std::max(std::abs(truth_v), 1e-3);
                errors[p.key].push_back(std::abs(p.value - truth_v) / scale);
              }
          }
        } else {
          ++false_findings;
          std::fprintf(stderr, "%s record %d: false finding %s gain %.3f\n",
                       ei >= 0 ? hv::effect_table()[ei].name : "none", b, f.name.c_str(), f.gain);
        }
      }
      if (found) ++detected;
      if (res.verdict == "no_significant_discrepancy") ++clean;
    }
    const std::string name = ei >= 0 ? hv::effect_table()[ei].name : "none";
    if (errors.empty()) errors["-"] = {};
    for (const auto& [key, v] : errors)
      std::printf("%s,%d,%d,%d,%d,%.2f,%s,%.3f,%.3f\n", name.c_str(), n, detected, false_findings, clean,
                  percentile(times, 0.5), key.c_str(), percentile(v, 0.5), percentile(v, 0.9));
    std::fflush(stdout);
  }
  return 0;
}
