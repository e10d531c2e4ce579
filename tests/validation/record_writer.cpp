// Writes a synthetic flight record as CSV for the command-line tests of `helisim validate`:
//   validation_record_writer FILE EFFECT[+EFFECT...]|none TRUTH_PRESET SEED RATE_HZ DURATION_S
// Each effect is drawn (draw_effect) from one stream seeded with SEED, in the order given. The file starts with
// the hidden truth as comments ("# truth KEY = VALUE", the keys of extensions.hpp).
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>

#include "helisim/validation/synthetic.hpp"

namespace hv = helisim::validation;

int main(int argc, char** argv) {
  if (argc != 7) {
    std::cerr << "usage: validation_record_writer FILE EFFECT[+EFFECT...]|none TRUTH_PRESET SEED RATE_HZ DURATION_S\n";
    return 2;
  }
  const auto base = helisim::preset_vehicle(argv[3]);
  if (!base) return 2;
  helisim::random::NormalRng rng(std::stoull(argv[4]));
  hv::ExtensionValues ext = hv::nominal_extension(*base);
  hv::SyntheticSettings s;
  if (std::string(argv[2]) != "none") {
    std::istringstream names(argv[2]);
    for (std::string name; std::getline(names, name, '+');) {
      hv::Effect e;
      if (!hv::find_effect(name, e)) {
        std::cerr << "unknown effect " << name << "\n";
        return 2;
      }
      const auto drawn = hv::draw_effect(e, *base, rng);
      for (int j : hv::effect_info(e).params) ext[j] = drawn[j];
      hv::adapt_flight(e, s);
    }
  }
  s.seed = std::stoull(argv[4]);
  s.sample_hz = std::stod(argv[5]);
  s.duration_s = std::stod(argv[6]);
  std::string err;
  const auto r = hv::generate_record(*base, ext, s, &err);
  if (!err.empty()) {
    std::cerr << err << "\n";
    return 1;
  }
  std::ofstream out(argv[1]);
  out << "# synthetic record, hidden effect " << argv[2] << "\n";
  const auto& t = hv::extension_param_table();
  out.precision(9);
  for (int i = 0; i < hv::kExtensionParamCount; ++i) out << "# truth " << t[i].key << " = " << ext[i] << "\n";
  out << "t,coll_mr,b1,a1,coll_tr,u,v,w,p,q,r,phi,theta,psi,h_agl\n";
  for (std::size_t k = 0; k < r.size(); ++k) {
    out << r.time_s[k];
    for (int i = 0; i < helisim::kControlCount; ++i) out << ',' << r.input_rad[i][k];
    for (int c = 0; c <= hv::ch::psi; ++c) out << ',' << r.output[c][k];
    out << ',' << r.output[hv::ch::h_agl][k] << '\n';
  }
  return 0;
}
