// Writes a synthetic flight record as CSV for the command-line tests of `helisim validate`:
//   validation_record_writer FILE EFFECT|none TRUTH_PRESET SEED RATE_HZ DURATION_S
#include <fstream>
#include <iostream>
#include <random>
#include <string>

#include "helisim/validation/synthetic.hpp"

namespace hv = helisim::validation;

int main(int argc, char** argv) {
  if (argc != 7) {
    std::cerr << "usage: validation_record_writer FILE EFFECT|none TRUTH_PRESET SEED RATE_HZ DURATION_S\n";
    return 2;
  }
  const auto base = helisim::preset(argv[3]);
  if (!base) return 2;
  std::mt19937 rng(std::stoul(argv[4]));
  hv::ExtensionValues ext = hv::nominal_extension(*base);
  hv::Effect e;
  if (std::string(argv[2]) != "none") {
    if (!hv::find_effect(argv[2], e)) return 2;
    ext = hv::draw_effect(e, *base, rng);
  }
  hv::SyntheticSettings s;
  s.seed = std::stoul(argv[4]);
  s.sample_hz = std::stod(argv[5]);
  s.duration_s = std::stod(argv[6]);
  std::string err;
  const auto r = hv::generate_record(*base, {}, ext, s, &err);
  if (!err.empty()) {
    std::cerr << err << "\n";
    return 1;
  }
  std::ofstream out(argv[1]);
  out << "# synthetic record, hidden effect " << argv[2] << "\n";
  const auto& t = hv::extension_param_table();
  for (int i = 0; i < hv::kExtensionParamCount; ++i) out << "# truth " << t[i].key << " = " << ext[i] << "\n";
  out << "t,coll_mr,b1,a1,coll_tr,u,v,w,p,q,r,phi,theta,psi\n";
  out.precision(9);
  for (std::size_t k = 0; k < r.size(); ++k) {
    out << r.time_s[k];
    for (int i = 0; i < helisim::kControlCount; ++i) out << ',' << r.input_rad[i][k];
    for (int c = 0; c <= hv::ch::psi; ++c) out << ',' << r.output[c][k];
    out << '\n';
  }
  return 0;
}
