#include "record_hdf5.hpp"

#include <hdf5.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

namespace helisim::cli {

namespace {

struct TruthSample {
  double t;
  double velocity[3], rates[3], euler[3], controls[4];
};

herr_t find_truth(hid_t, const char* name, const H5L_info_t*, void* out) {
  std::string n(name);
  if (n.find("truth") != std::string::npos) {
    *static_cast<std::string*>(out) = n;
    return 1;
  }
  return 0;
}

/// Row k takes the controls of row k+1 (the command applied over [t_k, t_k+1)).
void rows_controls_from_next_row(std::vector<TruthSample>& rows) {
  for (std::size_t k = 0; k + 1 < rows.size(); ++k)
    for (int i = 0; i < 4; ++i) rows[k].controls[i] = rows[k + 1].controls[i];
}

}  // namespace

validation::FlightRecord read_record_hdf5(const std::string& path, double hub_above_cg_m) {
  namespace hv = helisim::validation;
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (file < 0) throw std::runtime_error(path + ": not an HDF5 file or cannot be read");
  std::string table;
  H5Literate(file, H5_INDEX_NAME, H5_ITER_NATIVE, nullptr, find_truth, &table);
  if (table.empty()) {
    H5Fclose(file);
    throw std::runtime_error(path + ": no table named '*truth*' (the recorder's helisim_truth)");
  }
  const hid_t ds = H5Dopen2(file, table.c_str(), H5P_DEFAULT);
  const hid_t mem = H5Tcreate(H5T_COMPOUND, sizeof(TruthSample));
  const hsize_t d3[1] = {3}, d4[1] = {4};
  const hid_t a3 = H5Tarray_create2(H5T_NATIVE_DOUBLE, 1, d3), a4 = H5Tarray_create2(H5T_NATIVE_DOUBLE, 1, d4);
  H5Tinsert(mem, "sim_time_s", HOFFSET(TruthSample, t), H5T_NATIVE_DOUBLE);
  H5Tinsert(mem, "velocity_body_m_s", HOFFSET(TruthSample, velocity), a3);
  H5Tinsert(mem, "rates_body_rad_s", HOFFSET(TruthSample, rates), a3);
  H5Tinsert(mem, "euler_rad", HOFFSET(TruthSample, euler), a3);
  H5Tinsert(mem, "controls_applied_rad", HOFFSET(TruthSample, controls), a4);
  const hid_t space = H5Dget_space(ds);
  hssize_t n = space >= 0 ? H5Sget_simple_extent_npoints(space) : -1;
  // A record of more rows than 1e7 (28 h at 100 Hz, 1.3 GB here) is refused before anything is allocated: a file of a
  // few bytes can declare any number of rows (unwritten chunks read as the fill value).
  constexpr hssize_t kMaxRows = 10'000'000;
  if (n > kMaxRows) {
    if (space >= 0) H5Sclose(space);
    if (ds >= 0) H5Dclose(ds);
    H5Tclose(a3);
    H5Tclose(a4);
    H5Tclose(mem);
    H5Fclose(file);
    throw std::runtime_error(path + ": table '" + table + "' has " + std::to_string(n) +
                             " rows, more than the 10000000 a record may have");
  }
  std::vector<TruthSample> rows(n > 0 ? static_cast<std::size_t>(n) : 0);
  const herr_t rc = n > 0 ? H5Dread(ds, mem, H5S_ALL, H5S_ALL, H5P_DEFAULT, rows.data()) : -1;
  H5Tclose(a3);
  H5Tclose(a4);
  H5Tclose(mem);
  if (space >= 0) H5Sclose(space);
  if (ds >= 0) H5Dclose(ds);
  if (n <= 0 || rc < 0) H5Fclose(file);
  if (n <= 0) throw std::runtime_error(path + ": table '" + table + "' is empty");
  if (rc < 0)
    throw std::runtime_error(path + ": table '" + table +
                             "' lacks sim_time_s, velocity_body_m_s, rates_body_rad_s, euler_rad or controls_applied_rad");
  // Optional: the hub height above the terrain (the recorder writes it since the terrain issue), read alone.
  std::vector<double> hub(rows.size(), std::numeric_limits<double>::quiet_NaN());
  bool have_hub = false;
  {
    const hid_t ds2 = H5Dopen2(file, table.c_str(), H5P_DEFAULT);
    const hid_t one = H5Tcreate(H5T_COMPOUND, sizeof(double));
    H5Tinsert(one, "hub_height_agl_m", 0, H5T_NATIVE_DOUBLE);
    have_hub = ds2 >= 0 && H5Dread(ds2, one, H5S_ALL, H5S_ALL, H5P_DEFAULT, hub.data()) >= 0;
    H5Tclose(one);
    if (ds2 >= 0) H5Dclose(ds2);
  }
  H5Fclose(file);
  hv::FlightRecord r;
  for (int c = hv::ch::u; c <= hv::ch::psi; ++c) r.present[c] = true;
  // h_agl is the CG's height: the hub's minus the hub above the CG. Absent when any sample has no terrain below.
  if (have_hub && std::all_of(hub.begin(), hub.end(), [](double h) { return std::isfinite(h); })) {
    r.present[hv::ch::h_agl] = true;
    for (double h : hub) r.output[hv::ch::h_agl].push_back(h - hub_above_cg_m);
  }
  // Frame order (docs/runtime.md): truth(k) carries the command applied over [t_k-1, t_k); the one applied from
  // t_k on is in truth(k+1). Row k of the record takes that one, so the last truth row, whose command is not
  // recorded, is dropped.
  if (rows.size() < 2) throw std::runtime_error(path + ": table '" + table + "' has fewer than two rows");
  rows_controls_from_next_row(rows);
  rows.pop_back();
  if (r.present[hv::ch::h_agl]) r.output[hv::ch::h_agl].pop_back();
  for (const auto& s : rows) {
    r.time_s.push_back(s.t);
    for (int i = 0; i < 4; ++i) r.input_rad[i].push_back(s.controls[i]);
    for (int i = 0; i < 3; ++i) {
      r.output[hv::ch::u + i].push_back(s.velocity[i]);
      r.output[hv::ch::p + i].push_back(s.rates[i]);
      r.output[hv::ch::phi + i].push_back(s.euler[i]);
    }
  }
  return r;
}

}  // namespace helisim::cli
