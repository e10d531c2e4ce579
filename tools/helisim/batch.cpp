// `helisim batch`: plans a batch (libs/batch), checks every run's configuration before any starts, then runs them as
// `helisim run --lockstep` children, --jobs at a time. A run's dataset is written as runs/.<id>.tmp.h5, its
// resolved scenario and result embedded as attributes, and renamed to runs/<id>.h5 only when complete, so a file with
// the final name is always complete. After every finished run the manifest is rewritten (temporary file, rename).
#include "batch.hpp"

#include <fcntl.h>
#include <hdf5.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/statvfs.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <limits>
#include <map>
#include <set>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "dataset_writer.hpp"
#include "helisim/batch/plan.hpp"
#include "helisim/config_io/config_io.hpp"
#include "helisim/flight_model/parameters.hpp"
#include "helisim/parameter_file/sections.hpp"
#include "record_hdf5.hpp"
#include "recording.hpp"
#include "run.hpp"
#include "scenario.hpp"

namespace helisim::cli {

namespace {

namespace fs = std::filesystem;
namespace hb = helisim::batch;
using json = nlohmann::json;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// Bad input to the batch: exit 2 before any run starts.
struct BatchInputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// The disk is full: the batch stops (exit 3).
struct DiskFull : std::runtime_error {
  using std::runtime_error::runtime_error;
};

std::string read_text(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw BatchInputError(path.string() + ": cannot be read");
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

bool is_enospc(int e) { return e == ENOSPC || e == EDQUOT; }

/// The temporary file beside `path` that this process writes before its rename: named by host and pid, so that the
/// tasks of one Slurm array writing the same shared file (batch.json) never open, truncate or rename each other's.
std::string host_name() {
  char host[256] = "host";
  gethostname(host, sizeof host - 1);
  return host;
}

fs::path temporary_beside(const fs::path& path) {
  return path.parent_path() /
         ("." + path.filename().string() + "." + host_name() + "." + std::to_string(getpid()) + ".tmp");
}

/// Writes `text` to `path` through a temporary file and a rename: readers see the old file or the new one.
void write_atomically(const fs::path& path, const std::string& text) {
  const fs::path tmp = temporary_beside(path);
  const int fd = open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw std::runtime_error(tmp.string() + ": " + std::strerror(errno));
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = write(fd, text.data() + done, text.size() - done);
    if (n < 0) {
      const int e = errno;
      close(fd);
      unlink(tmp.c_str());
      if (is_enospc(e)) throw DiskFull("writing " + path.string() + ": " + std::strerror(e));
      throw std::runtime_error("writing " + tmp.string() + ": " + std::strerror(e));
    }
    done += static_cast<std::size_t>(n);
  }
  if (fsync(fd) != 0 || close(fd) != 0) {
    const int e = errno;
    unlink(tmp.c_str());
    if (is_enospc(e)) throw DiskFull("writing " + path.string() + ": " + std::strerror(e));
    throw std::runtime_error("writing " + tmp.string() + ": " + std::strerror(e));
  }
  if (rename(tmp.c_str(), path.c_str()) != 0) throw std::runtime_error("renaming " + tmp.string() + ": " + std::strerror(errno));
}

/// Removes what a batch of this shard killed before left behind (kill -9, a lost node):
/// - the temporary datasets (`.<id>.tmp.h5`, or `.<id>.tmp.<k>.h5` when a recorder found the name taken), outputs
///   and errors of the runs that were in flight;
/// - the temporaries of write_atomically() cut short before their rename (`.<name>.<host>.<pid>.tmp`). Those of
///   the files only this shard writes (its runs' scenarios, logs and failure records, its manifest) go whatever
///   their host. A shared file's (batch.json, which every shard writes) goes only when its writer was this host and
///   its pid is gone: a writer on another node may be alive.
void remove_leftovers(const fs::path& dir, const fs::path& runs_dir, const std::vector<hb::RunSpec>& runs,
                      const std::string& stem) {
  const auto starts = [](const std::string& s, const std::string& p) { return s.compare(0, p.size(), p) == 0; };
  const auto ends = [](const std::string& s, const std::string& p) {
    return s.size() >= p.size() && s.compare(s.size() - p.size(), p.size(), p) == 0;
  };
  std::set<std::string> owned = {stem + ".csv", stem + ".h5"}, run_ids;
  for (const auto& r : runs) {
    run_ids.insert(r.id);
    for (const char* suffix : {".toml", ".log", ".failed.json"}) owned.insert(r.id + suffix);
  }
  const auto leftover = [&](const std::string& name) {
    if (name.size() < 2 || name[0] != '.') return false;
    // `.<id>.out`, `.<id>.err`, `.<id>.tmp.h5`, `.<id>.tmp.<k>.h5`
    const std::size_t dot = name.find('.', 1);
    if (dot != std::string::npos && run_ids.count(name.substr(1, dot - 1))) {
      const std::string rest = name.substr(dot);
      if (rest == ".out" || rest == ".err" || (starts(rest, ".tmp.") && ends(rest, ".h5"))) return true;
    }
    if (!ends(name, ".tmp")) return false;
    for (const auto& o : owned)
      if (starts(name, "." + o + ".")) return true;
    // `.<shared name>.<host>.<pid>.tmp` of a writer on this host that is gone
    const std::string body = name.substr(0, name.size() - 4);
    const std::size_t pid_at = body.rfind('.');
    if (pid_at == std::string::npos || pid_at + 1 >= body.size()) return false;
    const std::string pid_text = body.substr(pid_at + 1);
    if (pid_text.find_first_not_of("0123456789") != std::string::npos) return false;
    const std::string own_host = "." + host_name() + ".";
    if (pid_at < own_host.size() - 1 || body.compare(pid_at + 1 - own_host.size(), own_host.size(), own_host) != 0)
      return false;
    const pid_t pid = static_cast<pid_t>(std::stol(pid_text));
    return pid != getpid() && kill(pid, 0) != 0 && errno == ESRCH;
  };
  for (const fs::path& d : {dir, runs_dir}) {
    std::error_code ec;
    for (const auto& entry : fs::directory_iterator(d, ec))
      if (entry.is_regular_file(ec) && leftover(entry.path().filename().string())) fs::remove(entry.path(), ec);
  }
}

// ---- HDF5 attributes of a run's dataset -------------------------------------------------------------------------

bool write_string_attributes(const fs::path& file, const std::vector<std::pair<std::string, std::string>>& attrs) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  if (f < 0) return false;
  bool ok = true;
  const hid_t scalar = H5Screate(H5S_SCALAR), type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, H5T_VARIABLE);
  H5Tset_cset(type, H5T_CSET_UTF8);
  for (const auto& [name, value] : attrs) {
    if (H5Aexists(f, name.c_str()) > 0) H5Adelete(f, name.c_str());
    const hid_t a = H5Acreate2(f, name.c_str(), type, scalar, H5P_DEFAULT, H5P_DEFAULT);
    const char* text = value.c_str();
    ok = ok && a >= 0 && H5Awrite(a, type, &text) >= 0;
    if (a >= 0) H5Aclose(a);
  }
  H5Tclose(type);
  H5Sclose(scalar);
  ok = H5Fclose(f) >= 0 && ok;
  return ok;
}

/// A string attribute of the file's root group; empty when the file or the attribute is not there.
std::string read_string_attribute(const fs::path& file, const std::string& name) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (f < 0) return "";
  std::string out;
  if (H5Aexists(f, name.c_str()) > 0) {
    const hid_t a = H5Aopen(f, name.c_str(), H5P_DEFAULT);
    const hid_t type = H5Tcopy(H5T_C_S1);
    H5Tset_size(type, H5T_VARIABLE);
    H5Tset_cset(type, H5T_CSET_UTF8);
    char* text = nullptr;
    if (a >= 0 && H5Aread(a, type, &text) >= 0 && text) {
      out = text;
      H5free_memory(text);
    }
    H5Tclose(type);
    if (a >= 0) H5Aclose(a);
  }
  H5Fclose(f);
  return out;
}

// ---- the manifest ---------------------------------------------------------------------------------------------------

/// A planned run as the manifest needs it (from the plan, or from batch.json in `merge`).
struct Planned {
  int index = 0;
  std::string id, hash;
  long seed = 1;
  std::vector<hb::Value> swept;
};

/// What became of a run.
struct Result {
  std::string status = "pending";  ///< pending, complete, failed
  double wall_time_s = kNaN;
  json figures = json::object();
  std::string reason;
};

/// The run summary's key figures, each a manifest column: name, unit, meaning.
struct Figure {
  const char* name;
  const char* unit;
  const char* meaning;
};
const Figure kFigures[] = {
    {"frames", "-", "frames flown"},
    {"safe_frames", "-", "frames flown on the safe command (no valid actuators sample)"},
    {"rejected_commands", "-", "actuators samples refused (not finite, beyond 1 rad)"},
    {"min_hub_height_agl_m", "m", "lowest rotor-hub height above the terrain (helisim_truth)"},
    {"final_hub_height_agl_m", "m", "rotor-hub height above the terrain at the last frame"},
    {"max_tilt_rad", "rad", "largest |roll| or |pitch| (helisim_truth.euler_rad)"},
    {"tracking_p_rms_rad_s", "rad/s", "NN controller: roll-rate tracking error, RMS (nan for other laws)"},
    {"tracking_q_rms_rad_s", "rad/s", "NN controller: pitch-rate tracking error, RMS"},
    {"tracking_r_rms_rad_s", "rad/s", "NN controller: yaw-rate tracking error, RMS"},
};

double figure(const Result& r, const std::string& name) {
  const auto it = r.figures.find(name);
  return it != r.figures.end() && it->is_number() ? it->get<double>() : kNaN;
}

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

std::string number_text(double x) {
  if (std::isnan(x)) return "nan";
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", x);
  return buf;
}

/// One manifest column: numbers (float64), integers (int64) or text (fixed-length UTF-8).
struct Column {
  std::string name;
  enum Kind { integer, number, text } kind = number;
  std::vector<double> numbers;
  std::vector<long long> integers;
  std::vector<std::string> texts;
};

std::vector<Column> manifest_columns(const std::vector<std::string>& swept_keys, const std::vector<Planned>& runs,
                                     const std::map<int, Result>& results, const std::string& runs_dir) {
  std::vector<Column> cols;
  auto add = [&](const std::string& name, Column::Kind kind) -> Column& {
    cols.push_back({name, kind, {}, {}, {}});
    return cols.back();
  };
  add("index", Column::integer);
  add("id", Column::text);
  for (std::size_t k = 0; k < swept_keys.size(); ++k) {
    bool numeric = true;
    for (const auto& r : runs) numeric = numeric && !std::holds_alternative<std::string>(r.swept[k]);
    add(swept_keys[k], numeric ? Column::number : Column::text);
  }
  add("seed", Column::integer);
  add("config_hash", Column::text);
  add("status", Column::text);
  add("wall_time_s", Column::number);
  for (const auto& f : kFigures) add(f.name, Column::number);
  add("reason", Column::text);
  add("dataset", Column::text);
  for (const auto& run : runs) {
    const auto it = results.find(run.index);
    const Result r = it == results.end() ? Result{} : it->second;
    std::size_t c = 0;
    cols[c++].integers.push_back(run.index);
    cols[c++].texts.push_back(run.id);
    for (const auto& v : run.swept) {
      Column& col = cols[c++];
      if (col.kind == Column::text) col.texts.push_back(hb::to_text(v));
      else col.numbers.push_back(std::holds_alternative<bool>(v) ? double(std::get<bool>(v)) : std::get<double>(v));
    }
    cols[c++].integers.push_back(run.seed);
    cols[c++].texts.push_back(run.hash);
    cols[c++].texts.push_back(r.status);
    cols[c++].numbers.push_back(r.wall_time_s);
    for (const auto& f : kFigures) cols[c++].numbers.push_back(figure(r, f.name));
    cols[c++].texts.push_back(r.reason);
    cols[c++].texts.push_back(r.status == "complete" ? runs_dir + "/" + run.id + ".h5" : "");
  }
  return cols;
}

std::string manifest_csv(const std::vector<Column>& cols) {
  std::ostringstream s;
  for (std::size_t c = 0; c < cols.size(); ++c) s << (c ? "," : "") << csv_field(cols[c].name);
  s << "\n";
  const std::size_t rows = cols.front().integers.size();
  for (std::size_t i = 0; i < rows; ++i) {
    for (std::size_t c = 0; c < cols.size(); ++c) {
      if (c) s << ",";
      const Column& col = cols[c];
      if (col.kind == Column::integer) s << col.integers[i];
      else if (col.kind == Column::number) s << number_text(col.numbers[i]);
      else s << csv_field(col.texts[i]);
    }
    s << "\n";
  }
  return s.str();
}

/// The manifest as one HDF5 compound table "manifest" (one row per run) in `path`, through a temporary file.
void write_manifest_h5(const fs::path& path, const std::vector<Column>& cols, const std::string& plan) {
  const fs::path tmp = temporary_beside(path);
  fs::remove(tmp);
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  const std::size_t rows = cols.front().integers.size();
  std::vector<std::size_t> offset, size;
  std::vector<hid_t> types;
  std::size_t record = 0;
  for (const auto& c : cols) {
    hid_t t;
    std::size_t n = 8;
    if (c.kind == Column::integer) t = H5Tcopy(H5T_STD_I64LE);
    else if (c.kind == Column::number) t = H5Tcopy(H5T_IEEE_F64LE);
    else {
      n = 1;
      for (const auto& s : c.texts) n = std::max(n, s.size());
      t = H5Tcopy(H5T_C_S1);
      H5Tset_size(t, n);
      H5Tset_strpad(t, H5T_STR_NULLPAD);
      H5Tset_cset(t, H5T_CSET_UTF8);
    }
    offset.push_back(record);
    size.push_back(n);
    types.push_back(t);
    record += n;
  }
  const hid_t compound = H5Tcreate(H5T_COMPOUND, record);
  for (std::size_t c = 0; c < cols.size(); ++c) H5Tinsert(compound, cols[c].name.c_str(), offset[c], types[c]);
  std::vector<unsigned char> buffer(std::max<std::size_t>(1, rows * record), 0);
  for (std::size_t i = 0; i < rows; ++i)
    for (std::size_t c = 0; c < cols.size(); ++c) {
      unsigned char* at = buffer.data() + i * record + offset[c];
      if (cols[c].kind == Column::integer) {
        const std::int64_t v = cols[c].integers[i];
        std::memcpy(at, &v, 8);
      } else if (cols[c].kind == Column::number) {
        std::memcpy(at, &cols[c].numbers[i], 8);
      } else {
        std::memcpy(at, cols[c].texts[i].data(), cols[c].texts[i].size());
      }
    }
  const hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
  H5Pset_libver_bounds(fapl, H5F_LIBVER_EARLIEST, H5F_LIBVER_V18);
  const hid_t f = H5Fcreate(tmp.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl);
  H5Pclose(fapl);
  bool ok = f >= 0;
  if (ok) {
    const hsize_t dims[1] = {rows};
    const hid_t space = H5Screate_simple(1, dims, nullptr);
    const hid_t ds = H5Dcreate2(f, "manifest", compound, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    ok = ds >= 0 && (rows == 0 || H5Dwrite(ds, compound, H5S_ALL, H5S_ALL, H5P_DEFAULT, buffer.data()) >= 0);
    const hid_t scalar = H5Screate(H5S_SCALAR), st = H5Tcopy(H5T_C_S1);
    H5Tset_size(st, H5T_VARIABLE);
    H5Tset_cset(st, H5T_CSET_UTF8);
    const char* text = plan.c_str();
    const hid_t a = ds >= 0 ? H5Acreate2(ds, "plan", st, scalar, H5P_DEFAULT, H5P_DEFAULT) : -1;
    ok = ok && a >= 0 && H5Awrite(a, st, &text) >= 0;
    if (a >= 0) H5Aclose(a);
    H5Tclose(st);
    H5Sclose(scalar);
    if (ds >= 0) H5Dclose(ds);
    H5Sclose(space);
    ok = H5Fclose(f) >= 0 && ok;
  }
  H5Tclose(compound);
  for (hid_t t : types) H5Tclose(t);
  if (!ok) {
    fs::remove(tmp);
    struct statvfs v {};
    if (statvfs(path.parent_path().c_str(), &v) == 0 && v.f_bavail * v.f_frsize < (1u << 20))
      throw DiskFull("writing " + path.string() + ": no space left on device");
    throw std::runtime_error("writing " + path.string() + ": HDF5 error");
  }
  if (rename(tmp.c_str(), path.c_str()) != 0) throw std::runtime_error("renaming " + tmp.string() + ": " + std::strerror(errno));
}

void write_manifest(const fs::path& dir, const std::string& stem, const std::vector<std::string>& keys,
                    const std::vector<Planned>& runs, const std::map<int, Result>& results, const std::string& plan) {
  const auto cols = manifest_columns(keys, runs, results, "runs");
  write_atomically(dir / (stem + ".csv"), manifest_csv(cols));
  write_manifest_h5(dir / (stem + ".h5"), cols, plan);
}

// ---- batch.json: the plan's runs, for resume and merge --------------------------------------------------------------

json value_json(const hb::Value& v) {
  if (const auto* d = std::get_if<double>(&v)) return *d;
  if (const auto* b = std::get_if<bool>(&v)) return *b;
  return std::get<std::string>(v);
}

hb::Value json_value(const json& j) {
  if (j.is_boolean()) return j.get<bool>();
  if (j.is_number()) return j.get<double>();
  return j.get<std::string>();
}

json batch_json(const std::string& plan, const std::string& executor, const std::vector<std::string>& keys,
                const std::vector<hb::RunSpec>& runs) {
  json list = json::array();
  for (const auto& r : runs) {
    json swept = json::array();
    for (const auto& [k, v] : r.swept) swept.push_back(value_json(v));
    list.push_back({{"index", r.index}, {"id", r.id}, {"hash", r.hash}, {"seed", r.seed}, {"swept", swept}});
  }
  return {{"plan", plan}, {"executor", executor.empty() ? "dds" : executor}, {"swept_keys", keys}, {"runs", list}};
}

std::vector<Planned> planned_from(const json& batch) {
  std::vector<Planned> out;
  for (const auto& r : batch.at("runs")) {
    Planned p;
    p.index = r.at("index").get<int>();
    p.id = r.at("id").get<std::string>();
    p.hash = r.at("hash").get<std::string>();
    p.seed = r.at("seed").get<long>();
    for (const auto& v : r.at("swept")) p.swept.push_back(json_value(v));
    out.push_back(std::move(p));
  }
  return out;
}

/// What the run directory says about a run: complete (its dataset, with this hash), failed (its record), or nothing.
std::optional<Result> recorded_result(const fs::path& runs_dir, const Planned& run) {
  const fs::path dataset = runs_dir / (run.id + ".h5");
  if (fs::exists(dataset) && read_string_attribute(dataset, "batch_config_hash") == run.hash) {
    Result r;
    try {
      const json j = json::parse(read_string_attribute(dataset, "batch_result"));
      r.status = "complete";
      r.wall_time_s = j.value("wall_time_s", kNaN);
      r.figures = j.value("figures", json::object());
      return r;
    } catch (const std::exception&) {
    }
  }
  const fs::path failed = runs_dir / (run.id + ".failed.json");
  if (fs::exists(failed)) {
    try {
      const json j = json::parse(read_text(failed));
      if (j.value("hash", "") == run.hash) {
        Result r;
        r.status = "failed";
        r.wall_time_s = j.value("wall_time_s", kNaN);
        r.reason = j.value("reason", "");
        return r;
      }
    } catch (const std::exception&) {
    }
  }
  return std::nullopt;
}

// ---- the runs ------------------------------------------------------------------------------------------------------

/// The catalog of keys a plan may name: the scenario's tables and keys, [wind]'s keys, and every parameter key.
hb::KeyCatalog key_catalog() {
  hb::KeyCatalog k;
  for (const auto& [table, keys] : scenario_tables())
    for (const auto& key : keys) k.scenario_keys.insert(table + "." + key);
  for (const auto& line : helisim::section_keys()) {
    const std::string key = line.substr(0, line.find(' '));
    k.parameter_keys.insert(key);
    if (key.rfind("wind.", 0) == 0) k.scenario_keys.insert(key);
  }
  for (int i = 0; i < helisim::kParamCount; ++i) k.parameter_keys.insert(std::string(helisim::parameter_table()[i].name));
  return k;
}

struct Child {
  pid_t pid = -1;
  int attempt = 1;
  std::size_t run = 0;  ///< index into the runs being run
  std::chrono::steady_clock::time_point start;
};

std::atomic<bool> g_interrupted{false};

pid_t start_child(const std::vector<std::string>& args, const fs::path& out, const fs::path& err) {
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid != 0) return pid;
  // The child: it ends with the batch (kill -9 of the batch ends the run it was doing, which stops its services).
  prctl(PR_SET_PDEATHSIG, SIGTERM);
  if (getppid() != parent) _exit(127);
  signal(SIGINT, SIG_DFL);
  signal(SIGTERM, SIG_DFL);
  const int o = open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644), e = open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (o < 0 || e < 0) _exit(126);
  dup2(o, STDOUT_FILENO);
  dup2(e, STDERR_FILENO);
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  execv(argv[0], argv.data());
  _exit(127);
}

/// A failed run's reason: the first line of its stderr after `helisim run`'s start-up line, without Cyclone's
/// timestamp prefix ("1797456073.208143 [1] ").
std::string first_error_line(const std::string& text) {
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line.rfind("helisim run: DDS domain", 0) == 0) continue;
    const auto bracket = line.find("] ");
    if (bracket != std::string::npos && !line.empty() && std::isdigit(static_cast<unsigned char>(line[0])) &&
        line.find_first_not_of("0123456789. [") == bracket)
      line = line.substr(bracket + 2);
    return line;
  }
  return "no message";
}

std::string format_duration(double s) {
  if (!std::isfinite(s) || s < 0) return "--";
  const long t = std::lround(s);
  std::ostringstream o;
  if (t >= 3600) o << t / 3600 << "h" << std::setw(2) << std::setfill('0') << (t % 3600) / 60 << "m";
  else if (t >= 60) o << t / 60 << "m" << std::setw(2) << std::setfill('0') << t % 60 << "s";
  else o << t << "s";
  return o.str();
}

/// The run's key figures: from its summary and its truth table.
json key_figures(const json& summary, const fs::path& dataset) {
  json f = json::object();
  f["frames"] = summary.value("frames", 0LL);
  long long safe = 0, rejected = 0;
  const json roles = summary.value("roles", json::object());
  for (const auto& [name, role] : roles.items()) {
    safe += role.value("safe", 0LL);
    rejected += role.value("rejected", 0LL);
  }
  f["safe_frames"] = safe;
  f["rejected_commands"] = rejected;
  const json tracking = summary.value("tracking", json::object());
  for (const char* axis : {"p", "q", "r"})
    if (tracking.contains(std::string(axis) + "_rms"))
      f[std::string("tracking_") + axis + "_rms_rad_s"] = tracking[std::string(axis) + "_rms"];
  namespace hv = helisim::validation;
  const hv::FlightRecord r = read_record_hdf5(dataset.string(), 0.0);
  if (r.present[hv::ch::h_agl] && !r.output[hv::ch::h_agl].empty()) {
    const auto& h = r.output[hv::ch::h_agl];
    f["min_hub_height_agl_m"] = *std::min_element(h.begin(), h.end());
    f["final_hub_height_agl_m"] = h.back();
  }
  double tilt = 0.0;
  for (int c : {hv::ch::phi, hv::ch::theta})
    for (double x : r.output[c]) tilt = std::max(tilt, std::abs(x));
  f["max_tilt_rad"] = tilt;
  return f;
}

/// Empty when every frame 0..frames-1 is in each of the frame's tables (frame_done: the recorder's acknowledgements,
/// once in every frame it acknowledges and in no other, recording.hpp), else
/// what is missing. A lockstep run computes every frame, but its recorder can lose the first frames of a stream whose
/// writer it matched late (Cyclone then delivers the writer's history after live samples, and the recorder keeps
/// only frames newer than the newest it wrote); such a dataset is not complete.
std::string dataset_gaps(const fs::path& file, long long frames) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (f < 0) return "not readable";
  std::string gaps;
  for (const char* table : {"helisim_truth", "helisim_sensors", "helisim_ranging", "helisim_actuators",
                            "helisim_frame_clock", "helisim_frame_done"}) {
    const hid_t ds = H5Dopen2(f, table, H5P_DEFAULT);
    std::vector<unsigned long long> rows;
    if (ds >= 0) {
      const hid_t space = H5Dget_space(ds);
      rows.resize(static_cast<std::size_t>(std::max<hssize_t>(0, H5Sget_simple_extent_npoints(space))));
      const hid_t mem = H5Tcreate(H5T_COMPOUND, sizeof(unsigned long long));
      H5Tinsert(mem, "frame", 0, H5T_NATIVE_ULLONG);
      if (!rows.empty() && H5Dread(ds, mem, H5S_ALL, H5S_ALL, H5P_DEFAULT, rows.data()) < 0) rows.clear();
      H5Tclose(mem);
      H5Sclose(space);
      H5Dclose(ds);
    }
    const bool acknowledgements = std::string(table) == "helisim_frame_done";
    std::vector<int> seen(static_cast<std::size_t>(std::max(0LL, frames)), 0);
    for (auto r : rows)
      if (r < seen.size()) ++seen[r];
    long long whole = 0;
    for (std::size_t k = 0; k < seen.size(); ++k)
      whole += seen[k] == (acknowledgements ? int(recorder::acknowledges(k, frames - 1)) : 1) ? 1 : 0;
    if (whole != frames)
      gaps += std::string(gaps.empty() ? "" : "; ") + table + " has " + std::to_string(whole) + " of " +
              std::to_string(frames) + " frames";
  }
  H5Fclose(f);
  return gaps;
}

/// Attempts of a run whose dataset came out incomplete (the recorder's late match is transient: the run is exact).
constexpr int kMaxAttempts = 3;

fs::path self_exe() { return fs::read_symlink("/proc/self/exe"); }

bool looks_like_file(const std::string& p) {
  return p.find('/') != std::string::npos || (p.size() > 5 && p.compare(p.size() - 5, 5, ".toml") == 0);
}

}  // namespace

int batch_command(const BatchOptions& o, std::ostream& out, std::ostream& err) {
  // ---- plan and check everything before any run starts (exit 2) ----
  std::vector<hb::RunSpec> all;
  hb::Plan plan;
  int shard = 0, shards = 1;
  fs::path dir;
  const std::string executor = o.executor.empty() ? "" : o.executor;
  try {
    if (o.jobs < 1 || o.jobs > 256) throw BatchInputError("--jobs " + std::to_string(o.jobs) + ": must be in [1, 256]");
    if (!o.executor.empty() && o.executor != "fused" && o.executor != "dds")
      throw BatchInputError("--executor '" + o.executor + "': fused or dds");
    if (o.compression == "lz4" && !helisim::recorder::lz4_available())
      throw BatchInputError("--compression lz4: the LZ4 filter (HDF5 plugin 32004, Debian package hdf5-filter-plugin) "
                            "is not installed");
    if (!o.shard.empty()) {
      char slash = 0;
      std::istringstream s(o.shard);
      std::string rest;
      if (!(s >> shard >> slash >> shards) || slash != '/' || (s >> rest) || shards < 1 || shard < 0 || shard >= shards)
        throw BatchInputError("--shard '" + o.shard + "': I/N with 0 <= I < N");
    }
    const std::string text = read_text(o.plan);
    plan = hb::parse_plan(text, o.plan, key_catalog());
    const fs::path plan_dir = fs::absolute(o.plan).parent_path();
    std::string base_text, base_source = "(no base scenario)";
    fs::path base_dir = plan_dir;
    if (!plan.scenario.empty()) {
      const fs::path base = plan.scenario.front() == '/' ? fs::path(plan.scenario) : plan_dir / plan.scenario;
      if (!fs::is_regular_file(base)) throw BatchInputError(o.plan + ": base.scenario: no such file: " + base.string());
      base_text = read_text(base);
      base_source = base.lexically_normal().string();
      base_dir = base.parent_path();
    }
    if (!plan.params.empty() && looks_like_file(plan.params) && plan.params.front() != '/')
      plan.params = (plan_dir / plan.params).lexically_normal().string();
    all = hb::expand(plan, base_text, base_source, base_dir.lexically_normal().string(), executor, o.compression);
    // Every run's configuration as `helisim run` will read it: a value a sweep gives out of range is bad input now.
    // A scenario with a [wind] table is read again by the loader as a file: each is checked as one, in a scratch
    // directory, and the messages name the plan's run instead.
    char scratch_name[] = "/tmp/helisim-batch-check-XXXXXX";
    if (!mkdtemp(scratch_name)) throw std::runtime_error(std::string("mkdtemp: ") + std::strerror(errno));
    const fs::path scratch(scratch_name);
    struct Scratch {
      fs::path dir;
      ~Scratch() {
        std::error_code ec;
        fs::remove_all(dir, ec);
      }
    } remove_scratch{scratch};
    for (const auto& r : all) {
      RunOptions ro;
      const std::string file = (scratch / (r.id + ".toml")).string(), name = o.plan + " (" + r.id + ")";
      try {
        std::ofstream(file) << r.config;
        apply_scenario_text(r.config, file, ro);
        check_run_options(ro);
      } catch (const RunInputError& e) {
        std::string message = e.what(), values;
        for (std::size_t at; (at = message.find(file)) != std::string::npos;) message.replace(at, file.size(), name);
        for (const auto& [k, v] : r.swept) values += (values.empty() ? "" : ", ") + k + " = " + hb::to_text(v);
        throw BatchInputError(message + (values.empty() ? "" : " [" + values + "]"));
      }
    }
    dir = o.out.empty() ? fs::path("out") / ("batch-" + fs::path(o.plan).stem().string()) : fs::path(o.out);
    std::vector<std::string> keys;
    for (const auto& s : plan.sweeps) keys.push_back(s.key);
    const json batch = batch_json(fs::absolute(o.plan).lexically_normal().string(), executor, keys, all);
    fs::create_directories(dir / "runs");
    const fs::path batch_file = dir / "batch.json";
    if (fs::exists(batch_file)) {
      json earlier;
      try {
        earlier = json::parse(read_text(batch_file));
      } catch (const std::exception&) {
      }
      if (earlier.value("runs", json::array()) != batch["runs"])
        throw BatchInputError(dir.string() + ": holds another batch (its batch.json has other runs); give another --out");
    } else {
      write_atomically(batch_file, batch.dump(1) + "\n");
    }
  } catch (const hb::PlanError& e) {
    err << "helisim batch: " << e.what() << "\n";
    return 2;
  } catch (const BatchInputError& e) {
    err << "helisim batch: " << e.what() << "\n";
    return 2;
  } catch (const DiskFull& e) {
    err << "helisim batch: " << e.what() << "\n";
    return 3;
  }

  const std::vector<hb::RunSpec> runs = hb::shard_of(all, shard, shards);
  const fs::path runs_dir = dir / "runs";
  std::vector<std::string> keys;
  for (const auto& s : plan.sweeps) keys.push_back(s.key);
  std::vector<Planned> planned;
  for (const auto& r : runs) {
    Planned p{r.index, r.id, r.hash, r.seed, {}};
    for (const auto& [k, v] : r.swept) p.swept.push_back(v);
    planned.push_back(std::move(p));
  }
  const std::string stem = shards > 1 ? "manifest-shard-" + std::to_string(shard) + "-of-" + std::to_string(shards)
                                      : "manifest";
  const std::string plan_abs = fs::absolute(o.plan).lexically_normal().string();
  remove_leftovers(dir, runs_dir, runs, stem);

  std::map<int, Result> results;
  std::vector<std::size_t> todo;
  for (std::size_t i = 0; i < runs.size(); ++i) {
    if (o.resume)
      if (auto r = recorded_result(runs_dir, planned[i]); r && r->status == "complete") {
        results[runs[i].index] = *r;
        continue;
      }
    todo.push_back(i);
  }
  const std::size_t skipped = runs.size() - todo.size();
  const bool bar = o.progress == 1 || (o.progress < 0 && isatty(STDOUT_FILENO));
  struct sigaction sa {};
  sa.sa_handler = [](int) { g_interrupted.store(true); };
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  const auto t0 = std::chrono::steady_clock::now();
  const auto since = [](std::chrono::steady_clock::time_point t) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
  };
  std::size_t next = 0, done = 0, failed = 0;
  std::vector<Child> children;
  bool disk_full = false;
  std::string disk_message;
  auto save_manifest = [&] {
    try {
      write_manifest(dir, stem, keys, planned, results, plan_abs);
    } catch (const DiskFull& e) {
      disk_full = true;
      disk_message = e.what();
    }
  };
  auto draw_bar = [&] {
    if (!bar) return;
    const double elapsed = since(t0);
    const double rate = done > 0 ? done / elapsed * 60.0 : 0.0;
    const std::size_t total = todo.size();
    const double eta = done > 0 ? (total - done) * elapsed / done : kNaN;
    const int width = 30, filled = total ? static_cast<int>(width * done / total) : width;
    out << "\r\033[K[" << std::string(filled, '#') << std::string(width - filled, '.') << "] " << done << "/" << total
        << " runs, " << failed << " failed, " << std::fixed << std::setprecision(1) << rate << " runs/min, ETA "
        << format_duration(eta) << ", " << children.size() << " running " << std::flush;
  };
  save_manifest();
  if (bar) out << "helisim batch: " << runs.size() << " runs (" << skipped << " complete already) into " << dir.string()
               << ", " << o.jobs << " at a time\n";
  std::string run_exe = self_exe().string();
  std::vector<std::pair<std::size_t, int>> retry;  // (run, attempt) of runs to run again
  while (((next < todo.size() || !retry.empty()) && !g_interrupted && !disk_full) || !children.empty()) {
    while (children.size() < static_cast<std::size_t>(o.jobs) && (next < todo.size() || !retry.empty()) &&
           !g_interrupted && !disk_full) {
      std::size_t i;
      int attempt = 1;
      if (!retry.empty()) {
        std::tie(i, attempt) = retry.back();
        retry.pop_back();
      } else {
        i = todo[next++];
      }
      const auto& r = runs[i];
      const fs::path scenario = runs_dir / (r.id + ".toml");
      try {
        write_atomically(scenario, r.config);
      } catch (const DiskFull& e) {
        disk_full = true;
        disk_message = e.what();
        break;
      }
      std::vector<std::string> args = {run_exe, "run", "--lockstep", "--json", "--scenario", scenario.string(),
                                       "--out", (runs_dir / ("." + r.id + ".tmp.h5")).string()};
      if (!o.executor.empty()) args.insert(args.end(), {"--executor", o.executor});
      if (o.compression != "1") args.insert(args.end(), {"--compression", o.compression});
      Child c;
      c.run = i;
      c.attempt = attempt;
      c.start = std::chrono::steady_clock::now();
      c.pid = start_child(args, runs_dir / ("." + r.id + ".out"), runs_dir / ("." + r.id + ".err"));
      if (c.pid < 0) throw std::runtime_error(std::string("fork: ") + std::strerror(errno));
      children.push_back(c);
    }
    draw_bar();
    int status = 0;
    const pid_t pid = waitpid(-1, &status, WNOHANG);
    if (pid <= 0) {
      if (g_interrupted || disk_full)
        for (const auto& c : children) kill(c.pid, SIGTERM);
      std::this_thread::sleep_for(std::chrono::milliseconds(pid < 0 && errno == ECHILD ? 0 : 50));
      if (pid < 0 && errno == ECHILD) children.clear();
      continue;
    }
    const auto it = std::find_if(children.begin(), children.end(), [&](const Child& c) { return c.pid == pid; });
    if (it == children.end()) continue;
    const Child c = *it;
    children.erase(it);
    const auto& r = runs[c.run];
    const double wall = since(c.start);
    const int code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    const fs::path tmp = runs_dir / ("." + r.id + ".tmp.h5"), final_path = runs_dir / (r.id + ".h5");
    const fs::path out_file = runs_dir / ("." + r.id + ".out"), err_file = runs_dir / ("." + r.id + ".err");
    std::string err_text;
    try {
      err_text = read_text(err_file);
    } catch (const std::exception&) {
    }
    Result res;
    res.wall_time_s = wall;
    json summary = json::object();  // a run whose summary is missing or cut short (a full disk) has none
    try {
      summary = json::parse(read_text(out_file));
    } catch (const std::exception&) {
    }
    if (!summary.is_object()) summary = json::object();
    const bool enospc = err_text.find("No space left") != std::string::npos ||
                        err_text.find("ENOSPC") != std::string::npos || [&] {
                          struct statvfs v {};
                          return statvfs(runs_dir.c_str(), &v) == 0 && v.f_bavail * v.f_frsize < (256u << 10);
                        }();
    if ((g_interrupted || disk_full) && code != 0) {
      res.status = "pending";  // stopped by the interruption or the full disk: run again with --resume
    } else if (code == 0 && summary.value("ok", false) && fs::exists(tmp)) {
      try {
        const std::string gaps = dataset_gaps(tmp, summary.value("frames", 0LL));
        if (!gaps.empty() && c.attempt < kMaxAttempts) {
          fs::remove(tmp);
          fs::remove(out_file);
          fs::remove(err_file);
          retry.emplace_back(c.run, c.attempt + 1);
          if (!bar)
            out << json{{"id", r.id}, {"index", r.index}, {"status", "retry"}, {"attempt", c.attempt}, {"reason", gaps}}.dump()
                << "\n" << std::flush;
          continue;
        }
        if (!gaps.empty()) throw std::runtime_error("incomplete after " + std::to_string(c.attempt) + " attempts: " + gaps);
        res.figures = key_figures(summary, tmp);
        const json result = {{"id", r.id}, {"index", r.index}, {"config_hash", r.hash}, {"seed", r.seed},
                             {"wall_time_s", wall}, {"attempts", c.attempt}, {"figures", res.figures}};
        if (!write_string_attributes(tmp, {{"batch_config", r.config}, {"batch_config_hash", r.hash},
                                           {"batch_run", r.id}, {"batch_result", result.dump()}}))
          throw std::runtime_error("cannot add the batch attributes");
        if (rename(tmp.c_str(), final_path.c_str()) != 0) throw std::runtime_error(std::strerror(errno));
        res.status = "complete";
        fs::remove(runs_dir / (r.id + ".failed.json"));
      } catch (const std::exception& e) {
        res.status = "failed";
        res.reason = std::string("dataset: ") + e.what();
      }
    } else {
      res.status = "failed";
      res.reason = code == 0 ? "summary not ok" : "exit " + std::to_string(code) + ": " + first_error_line(err_text);
    }
    if (res.status == "failed" && enospc) {
      disk_full = true;
      disk_message = runs_dir.string() + ": no space left on device (" + r.id + ")";
      res.status = "pending";
    }
    fs::remove(tmp);
    fs::remove(out_file);
    if (res.status == "failed") {
      try {
        write_atomically(runs_dir / (r.id + ".log"), err_text);
        write_atomically(runs_dir / (r.id + ".failed.json"),
                         json{{"id", r.id}, {"hash", r.hash}, {"reason", res.reason}, {"wall_time_s", wall}}.dump() + "\n");
      } catch (const DiskFull& e) {
        disk_full = true;
        disk_message = e.what();
      }
    }
    fs::remove(err_file);
    if (res.status != "pending") {
      ++done;
      failed += res.status == "failed";
      results[r.index] = res;
      save_manifest();
      if (!bar) {
        json line = {{"id", r.id}, {"index", r.index}, {"status", res.status}, {"wall_time_s", wall}, {"attempts", c.attempt},
                     {"done", done}, {"total", todo.size()}, {"failed", failed}, {"config_hash", r.hash}};
        if (res.status == "complete") line["dataset"] = final_path.string();
        else line["reason"] = res.reason;
        out << line.dump() << "\n" << std::flush;
      }
    }
  }
  save_manifest();
  draw_bar();
  if (bar) out << "\n";
  const double elapsed = since(t0);
  err << "helisim batch: " << done - failed << " complete, " << failed << " failed, "
      << todo.size() - done << " not run, " << skipped << " skipped (complete already), in " << std::fixed
      << std::setprecision(1) << elapsed << " s (" << (elapsed > 0 ? (done) / elapsed * 60.0 : 0.0)
      << " runs/min); manifest " << (dir / (stem + ".csv")).string() << "\n";
  if (disk_full) {
    err << "helisim batch: stopped: " << disk_message << "; the manifest lists what is complete; free space and "
        << "run again with --resume\n";
    // The manifest is consistent on disk. HDF5's exit handlers would flush files whose close failed for want of
    // space (seen to crash the process at exit, 1 run in 3): leave without them.
    out.flush();
    err.flush();
    std::fflush(nullptr);
    std::_Exit(3);
  }
  if (g_interrupted) {
    err << "helisim batch: interrupted; run again with --resume\n";
    return 1;
  }
  return failed ? 1 : 0;
}

int batch_merge_command(const std::string& dir_name, std::ostream& out, std::ostream& err) {
  const fs::path dir(dir_name);
  json batch;
  try {
    batch = json::parse(read_text(dir / "batch.json"));
  } catch (const std::exception& e) {
    err << "helisim batch merge: " << e.what() << "\n";
    return 2;
  }
  const std::vector<Planned> planned = planned_from(batch);
  std::map<int, Result> results;
  std::size_t complete = 0, failed = 0;
  for (const auto& p : planned)
    if (auto r = recorded_result(dir / "runs", p)) {
      complete += r->status == "complete";
      failed += r->status == "failed";
      results[p.index] = *r;
    }
  try {
    write_manifest(dir, "manifest", batch.at("swept_keys").get<std::vector<std::string>>(), planned, results,
                   batch.value("plan", ""));
  } catch (const DiskFull& e) {
    err << "helisim batch merge: " << e.what() << "\n";
    return 3;
  }
  out << "helisim batch merge: " << planned.size() << " runs: " << complete << " complete, " << failed << " failed, "
      << planned.size() - complete - failed << " pending; " << (dir / "manifest.csv").string() << "\n";
  return complete == planned.size() ? 0 : 1;
}

}  // namespace helisim::cli
