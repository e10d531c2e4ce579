// Detection statistics of helisim validate over seeded batches of synthetic records with a hidden effect, and a
// record writer for the command-line tests and the thesis demonstration.
//
//   validation_batch --write-csv FILE [--effect NAME|none] [--truth PRESET] [--seed N] [--rate HZ] [--duration S]
//   validation_batch --batch N [--effect NAME|none|combinations|all] [--seed N] [--duration S] [--jobs N] [--json]
//                    [--verbose] [--first B]   (records B..N-1 only: the same records as in the full batch)
//
// The batch prints, per case (each effect, nothing hidden, and with `all` three two-effect combinations): records
// (alternately 100 and 10 Hz), detections (every hidden effect among the findings), false findings (other effects
// named), no_significant_discrepancy verdicts, the 50/90/100th percentiles of each parameter's relative error, and
// the coverage of the reported uncertainty (fraction of records with the truth inside +-2 sigma). Records run on
// `--jobs` threads.
#include <algorithm>
#include <atomic>
#include <mutex>
#include <thread>
#include <chrono>
#include <cstdint>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <map>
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
  int batch = 0, jobs = 1, first = 0;  // records first..batch-1 of each case
  bool json = false, verbose = false;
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
    else if (a == "--jobs") jobs = std::max(1, std::stoi(next()));
    else if (a == "--json") json = true;
    else if (a == "--verbose") verbose = true;
    else if (a == "--first") first = std::max(0, std::stoi(next()));
    else {
      std::cerr << "unknown option " << a << "\n";
      return 2;
    }
  }
  const auto truth_base = helisim::preset_vehicle(truth);
  const auto model_base = helisim::preset_vehicle("r50");
  if (!truth_base) {
    std::cerr << "--truth: unknown preset " << truth << "\n";
    return 2;
  }
  std::vector<hv::Effect> effects;
  bool none = effect_name == "none";
  if (effect_name == "all") {
    for (const auto& e : hv::effect_table()) effects.push_back(e.effect);
  } else if (effect_name == "combinations") {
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
    helisim::random::NormalRng rng(seed);
    hv::ExtensionValues ext = hv::nominal_extension(*truth_base);
    if (!none && effects.size() == 1) {
      ext = hv::draw_effect(effects[0], *truth_base, rng);
      hv::adapt_flight(effects[0], s);
    }
    std::string err;
    const auto rec = hv::generate_record(*truth_base, ext, s, &err);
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
  // The cases: each effect alone, nothing hidden, and two-effect combinations (with --effect all).
  struct Case { std::string name; std::vector<hv::Effect> hidden; };
  std::vector<Case> cases;
  for (hv::Effect e : effects) cases.push_back({hv::effect_info(e).name, {e}});
  if (none || effect_name == "all") cases.push_back({"none", {}});
  if (effect_name == "all" || effect_name == "combinations") {
    const std::pair<hv::Effect, hv::Effect> pairs[] = {{hv::Effect::kTimeDelay, hv::Effect::kPayload},
                                                       {hv::Effect::kYawDamper, hv::Effect::kSensorBias},
                                                       {hv::Effect::kInertia, hv::Effect::kWind}};
    for (const auto& [a, b] : pairs)
      cases.push_back({std::string(hv::effect_info(a).name) + "+" + hv::effect_info(b).name, {a, b}});
  }
  // One job per record; records are independent, `jobs` threads share them (validate() itself on one thread).
  struct Outcome {
    bool valid = false, detected = false, clean = false;
    int false_findings = 0;
    double seconds = 0;
    std::vector<std::pair<std::string, double>> errors;   // relative error per parameter
    std::vector<std::pair<std::string, bool>> covered;    // truth within the reported +-2 sigma
    std::string verdict;
  };
  std::vector<std::pair<int, int>> jobs_list;
  // Interleaved (record b of every case before record b + 1), so that a batch cut short covers every case alike.
  for (int b = first; b < batch; ++b)
    for (std::size_t c = 0; c < cases.size(); ++c) jobs_list.push_back({static_cast<int>(c), b});
  std::vector<Outcome> outcomes(jobs_list.size());
  std::atomic<std::size_t> next{0};
  std::mutex log_mutex;
  auto worker = [&]() {
    for (std::size_t i = next++; i < jobs_list.size(); i = next++) {
      const Case& cs = cases[jobs_list[i].first];
      const int b = jobs_list[i].second;
      int case_key = 0;
      for (hv::Effect e : cs.hidden) case_key = case_key * 16 + static_cast<int>(e) + 1;
      helisim::random::NormalRng rng(helisim::random::stream_seed(seed, static_cast<std::uint64_t>(b) * 4096 + case_key));
      hv::ExtensionValues ext = hv::nominal_extension(*model_base);
      for (hv::Effect e : cs.hidden) {
        const auto drawn = hv::draw_effect(e, *model_base, rng);
        for (int j : hv::effect_info(e).params) ext[j] = drawn[j];
      }
      hv::SyntheticSettings sb = s;
      sb.seed = helisim::random::stream_seed(seed, static_cast<std::uint64_t>(b) * 4096 + case_key + 2048);
      sb.sample_hz = (b % 2 == 0) ? 100.0 : 10.0;
      for (hv::Effect e : cs.hidden) hv::adapt_flight(e, sb);
      std::string err;
      const auto rec = hv::generate_record(*model_base, ext, sb, &err);
      Outcome& o = outcomes[i];
      if (!err.empty()) {
        if (verbose) {
          std::lock_guard<std::mutex> lock(log_mutex);
          std::fprintf(stderr, "%s record %d: not generated: %s\n", cs.name.c_str(), b, err.c_str());
        }
        continue;
      }
      o.valid = true;
      hv::ValidationOptions vo;
      vo.threads = 1;
      const auto t0 = std::chrono::steady_clock::now();
      const auto res = hv::validate(rec, *model_base, vo);
      o.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      o.verdict = res.verdict;
      int found = 0;
      for (const auto& f : res.findings) {
        if (std::find(cs.hidden.begin(), cs.hidden.end(), f.effect) == cs.hidden.end()) {
          ++o.false_findings;
          std::lock_guard<std::mutex> lock(log_mutex);
          std::fprintf(stderr, "%s record %d: false finding %s gain %.3f\n", cs.name.c_str(), b, f.name.c_str(), f.gain);
          continue;
        }
        ++found;
        for (std::size_t q = 0; q < f.parameters.size(); ++q)
          for (int j : hv::effect_info(f.effect).params)
            if (f.parameters[q].key == hv::extension_param_table()[j].key) {
              const double truth_v = ext[j], est = f.parameters[q].value;
              const double scale = std::max(std::abs(truth_v), 1e-3);
              o.errors.push_back({f.parameters[q].key, std::abs(est - truth_v) / scale});
              const double sg = q < f.uncertainty.size() ? f.uncertainty[q].value : NAN;
              o.covered.push_back({f.parameters[q].key, std::isfinite(sg) && std::abs(est - truth_v) <= 2.0 * sg});
            }
      }
      o.detected = found == static_cast<int>(cs.hidden.size()) && found > 0;
      if (verbose) {
        std::lock_guard<std::mutex> lock(log_mutex);
        std::fprintf(stderr, "%s record %d (%.0f Hz): %s, cost %.2f -> %.2f, %.1f s, detected %d, false %d\n",
                     cs.name.c_str(), b, sb.sample_hz, res.verdict.c_str(), res.baseline_cost, res.final_cost,
                     o.seconds, o.detected ? 1 : 0, o.false_findings);
        for (const auto& f : res.findings) {
          std::fprintf(stderr, "   %s gain %.3f:", f.name.c_str(), f.gain);
          for (std::size_t q = 0; q < f.parameters.size(); ++q) {
            double truth_v = NAN;
            for (int j = 0; j < hv::kExtensionParamCount; ++j)
              if (f.parameters[q].key == hv::extension_param_table()[j].key) truth_v = ext[j];
            std::fprintf(stderr, " %s=%.4g+-%.2g (truth %.4g)", f.parameters[q].key.c_str(), f.parameters[q].value,
                         q < f.uncertainty.size() ? f.uncertainty[q].value : NAN, truth_v);
          }
          std::fprintf(stderr, "\n");
        }
      }
      o.clean = res.verdict == "no_significant_discrepancy";
    }
  };
  {
    std::vector<std::thread> pool;
    for (int w = 1; w < jobs; ++w) pool.emplace_back(worker);
    worker();
    for (auto& t : pool) t.join();
  }
  // Per case: detection rate, false findings, parameter-error percentiles and the +-2 sigma coverage.
  if (!json) std::printf("%-24s %7s %9s %7s %9s %8s  %-28s %7s %7s %7s %8s\n", "case", "records", "detected", "false",
                         "no_discr", "median_s", "parameter", "err50", "err90", "err_max", "cover2s");
  std::string js = "{\"seed\": " + std::to_string(seed) + ", \"duration_s\": " + std::to_string(duration) +
                   ", \"records_per_case\": " + std::to_string(batch) + ", \"cases\": [";
  int total_cover = 0, total_params = 0;
  for (std::size_t c = 0; c < cases.size(); ++c) {
    int n = 0, detected = 0, false_findings = 0, clean = 0, false_records = 0;
    std::map<std::string, std::vector<double>> errors;
    std::map<std::string, std::pair<int, int>> cover;
    std::vector<double> times;
    for (std::size_t i = 0; i < jobs_list.size(); ++i) {
      if (jobs_list[i].first != static_cast<int>(c) || !outcomes[i].valid) continue;
      const Outcome& o = outcomes[i];
      ++n;
      detected += o.detected;
      false_findings += o.false_findings;
      false_records += o.false_findings > 0;
      clean += o.clean;
      times.push_back(o.seconds);
      for (const auto& [k, v] : o.errors) errors[k].push_back(v);
      for (const auto& [k, v] : o.covered) {
        cover[k].first += v, cover[k].second += 1;
        total_cover += v, total_params += 1;
      }
    }
    if (errors.empty()) errors["-"] = {};
    js += std::string(c ? ", " : "") + "{\"case\": \"" + cases[c].name + "\", \"records\": " + std::to_string(n) +
          ", \"detected\": " + std::to_string(detected) + ", \"false_findings\": " + std::to_string(false_findings) +
          ", \"records_with_false_findings\": " + std::to_string(false_records) +
          ", \"no_significant_discrepancy\": " + std::to_string(clean) +
          ", \"median_s\": " + std::to_string(percentile(times, 0.5)) + ", \"parameters\": {";
    bool first_param = true;
    for (const auto& [key, v] : errors) {
      const auto cv = cover[key];
      const double cov_frac = cv.second ? static_cast<double>(cv.first) / cv.second : NAN;
      if (!json)
        std::printf("%-24s %7d %9d %7d %9d %8.2f  %-28s %7.3f %7.3f %7.3f %8.2f\n", cases[c].name.c_str(), n, detected,
                    false_findings, clean, percentile(times, 0.5), key.c_str(), percentile(v, 0.5),
                    percentile(v, 0.9), percentile(v, 1.0), cov_frac);
      if (key == "-") continue;
      char buf[256];
      std::snprintf(buf, sizeof buf, "%s\"%s\": {\"err50\": %.4f, \"err90\": %.4f, \"err_max\": %.4f, \"coverage_2sigma\": %.3f}",
                    first_param ? "" : ", ", key.c_str(), percentile(v, 0.5), percentile(v, 0.9), percentile(v, 1.0),
                    std::isfinite(cov_frac) ? cov_frac : -1.0);
      js += buf;
      first_param = false;
    }
    js += "}}";
  }
  char buf[128];
  std::snprintf(buf, sizeof buf, "], \"coverage_2sigma_all\": %.3f}", total_params ? double(total_cover) / total_params : -1.0);
  js += buf;
  if (json) std::printf("%s\n", js.c_str());
  else std::printf("coverage of +-2 sigma over all estimated parameters: %d of %d (%.3f)\n", total_cover, total_params,
                   total_params ? double(total_cover) / total_params : NAN);
  return 0;
}
