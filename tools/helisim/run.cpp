// `helisim run`: starts the services as separate processes on one DDS domain, runs the scenario, stops
// everything cleanly (bounded waits, then SIGTERM, then SIGKILL), and prints the summary. run_command's steps:
// check the options, lease a domain and prepare the DDS configuration, build the service command lines from the role
// registry (services/common/registry.hpp), start, supervise, collect the summary, print it.
#include "run.hpp"

#include "fused.hpp"

#include "helisim/config_io/config_io.hpp"
#include "dataset_writer.hpp"
#include "helisim/pilot_input/pilot_input.hpp"
#include "helisim/realtime/stalls.hpp"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/file.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <iostream>
#include <map>
#include <sstream>
#include <thread>

#include "helisim/terrain_io/terrain_io.hpp"
#include "lab_keys.hpp"
#include "registry.hpp"

extern char** environ;

namespace helisim::cli {

namespace {

namespace fs = std::filesystem;
using helisim::runtime::LockstepWait;
using helisim::runtime::Role;

struct Process {
  std::string name;
  pid_t pid = -1;
  int exit_code = -1;  ///< -1 while running; 128 + signal when killed
  std::string summary_path;
  std::vector<std::string> command;  ///< launch prefix, program, arguments (without --summary)
  std::vector<std::string> env;      ///< NAME=VALUE set for it on top of this process's environment
  int generation = 0;                ///< 0: the first process; n: the n-th restart
  double cpu_user_s = 0.0, cpu_system_s = 0.0;  ///< CPU time of the processes reaped (every generation)
};

fs::path executable_dir() { return fs::read_symlink("/proc/self/exe").parent_path(); }

/// Starts `program`; a non-empty `output` gets its stdout and stderr ("/dev/null": quiet; the summary owns stdout).
pid_t spawn(const std::string& program, const std::vector<std::string>& args, const std::string& output = {},
            const std::vector<std::string>& env = {}) {
  std::vector<char*> envp;
  for (const auto& e : env) envp.push_back(const_cast<char*>(e.c_str()));
  for (char** e = environ; *e; ++e) {
    const std::string name = std::string(*e).substr(0, std::string(*e).find('=') + 1);
    if (std::none_of(env.begin(), env.end(), [&](const std::string& x) { return x.rfind(name, 0) == 0; }))
      envp.push_back(*e);
  }
  envp.push_back(nullptr);
  std::vector<char*> argv;
  argv.push_back(const_cast<char*>(program.c_str()));
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  if (!output.empty()) {
    posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, output.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  }
  pid_t pid = -1;
  const int rc = posix_spawnp(&pid, program.c_str(), &actions, nullptr, argv.data(), envp.data());
  posix_spawn_file_actions_destroy(&actions);
  return rc == 0 ? pid : -1;
}

/// Waits for `p` at most `timeout`; true when it has exited.
bool wait_for(Process& p, std::chrono::duration<double> timeout) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (p.exit_code < 0) {
    int status = 0;
    struct rusage usage {};
    const pid_t r = wait4(p.pid, &status, WNOHANG, &usage);
    if (r == p.pid) {
      p.cpu_user_s += usage.ru_utime.tv_sec + 1e-6 * usage.ru_utime.tv_usec;
      p.cpu_system_s += usage.ru_stime.tv_sec + 1e-6 * usage.ru_stime.tv_usec;
      p.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      return true;
    }
    if (std::chrono::steady_clock::now() >= until) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

void stop(Process& p) {
  if (p.exit_code >= 0) return;
  kill(p.pid, SIGTERM);
  if (!wait_for(p, std::chrono::seconds(2))) {
    kill(p.pid, SIGKILL);
    wait_for(p, std::chrono::seconds(2));
  }
}

nlohmann::json read_json(const std::string& path) {
  std::ifstream in(path);
  if (!in) return nlohmann::json::object();
  try {
    return nlohmann::json::parse(in);
  } catch (const std::exception&) {
    return nlohmann::json::object();
  }
}

/// Starts generation `p.generation` of a service: its command with this generation's summary file.
bool start(Process& p, const fs::path& work, const std::vector<std::string>& extra = {}) {
  p.summary_path = (work / (p.name + (p.generation ? "." + std::to_string(p.generation) : "") + ".json")).string();
  std::vector<std::string> args(p.command.begin() + 1, p.command.end());
  args.insert(args.end(), {"--summary", p.summary_path});
  args.insert(args.end(), extra.begin(), extra.end());
  p.exit_code = -1;
  p.pid = spawn(p.command.front(), args, {}, p.env);
  return p.pid > 0;
}

/// The built-in default scenario: the R-50 in hover at 10 m, a doublet in each axis on top of the hover controller.
const std::vector<std::string> kDefaultInputs = {"doublet:b1:0.02:2:1", "doublet:a1:0.02:6:1",
                                                 "doublet:coll_mr:0.01:10:1", "doublet:coll_tr:0.005:14:1"};

/// The dynamics' deadline misses beside the stall probe's log (libs/realtime/stalls.hpp).
nlohmann::json classify_deadline_misses(const nlohmann::json& dynamics, const nlohmann::json& probe) {
  using namespace helisim::realtime;
  std::vector<Stall> stalls;
  double longest_s = 0.0;
  std::size_t over_10ms = 0;
  for (const auto& s : probe.value("stalls", nlohmann::json::array())) {
    stalls.push_back({s.value("cpu", -1), s.value("start_s", 0.0), s.value("end_s", 0.0)});
    longest_s = std::max(longest_s, stalls.back().end_s - stalls.back().start_s);
    over_10ms += stalls.back().end_s - stalls.back().start_s > 10e-3 ? 1 : 0;
  }
  std::vector<DeadlineMiss> misses;
  nlohmann::json log = nlohmann::json::array();
  const double period_s = dynamics.value("period_s", 0.01);
  for (const auto& m : dynamics.value("deadline_miss_log", nlohmann::json::array())) {
    DeadlineMiss miss{m.value("frame", 0ULL), m.value("deadline_s", 0.0), m.value("woke_s", 0.0), m.value("cpu", -1),
                      m.value("previous_work_s", 0.0)};
    misses.push_back(miss);
    log.push_back({{"frame", miss.frame},
                   {"late_ms", 1e3 * (miss.woke_s - miss.deadline_s)},
                   {"cpu", miss.cpu},
                   {"previous_work_ms", 1e3 * miss.previous_work_s},
                   {"stalled_ms", 1e3 * stalled_seconds(stalls, miss.deadline_s - period_s, miss.woke_s)},
                   {"cause", to_string(classify_miss(miss, stalls, period_s))}});
  }
  const MissCauses causes = classify_misses(misses, stalls, period_s);
  return {{"probe", {{"period_us", probe.value("period_us", 0.0)}, {"threshold_us", probe.value("threshold_us", 0.0)},
                     {"cpus", probe.value("cpus", nlohmann::json::array())}, {"warning", probe.value("warning", "")}}},
          {"stalls", stalls.size()},
          {"stalls_over_10ms", over_10ms},
          {"longest_stall_ms", 1e3 * longest_s},
          {"deadline_miss_causes", {{"platform_stall", causes.platform_stall},
                                    {"previous_frame_overrun", causes.previous_frame_overrun},
                                    {"unexplained", causes.unexplained}}},
          {"deadline_misses", log}};
}

/// How a role is played in this run.
enum class Played { service, outside, nobody };

Played played(const RunOptions& o, const std::string& role) {
  if (std::find(o.omit.begin(), o.omit.end(), role) != o.omit.end()) return Played::nobody;
  if (std::find(o.without.begin(), o.without.end(), role) != o.without.end()) return Played::outside;
  return Played::service;
}

/// The identities (`helisim lab keys` names) of the processes a secured run starts: one per service, the viewer's, the pilot's.
std::vector<std::string> security_identities(const RunOptions& o) {
  std::vector<std::string> names;
  for (const Role& r : helisim::runtime::roles())
    if (played(o, r.name) == Played::service) names.push_back(r.name);
  if (!o.flightgear.empty()) names.push_back("viewer");
  if (!o.pilot.empty()) names.push_back("pilot");
  return names;
}

/// Step 1: the options checked, with the built-in scenario's settings applied. Throws RunInputError.
RunOptions checked_options(const RunOptions& given) {
  RunOptions o = given;
  if (o.scenario.rfind("builtin:", 0) == 0) {
    if (o.scenario != "builtin:default" && o.scenario != "builtin:hover" && o.scenario != "builtin:nn-doublets")
      throw RunInputError("--scenario '" + o.scenario +
                          "': built-in scenarios are builtin:default, builtin:hover and builtin:nn-doublets");
    if (o.scenario == "builtin:default") o.inputs = kDefaultInputs;
    if (o.scenario == "builtin:nn-doublets" && o.controller.empty()) o.controller = "nn";
    // Figure 8.3's conditions besides the sensors' noise and bias: servo lag and delay, and Dryden turbulence.
    if (o.scenario == "builtin:nn-doublets")
      o.overrides.insert(o.overrides.begin(), {"actuators.enabled=true", "wind.turbulence.enabled=true"});
  } else if (!o.inputs_set) {
    throw RunInputError("--scenario '" + o.scenario + "': not read (internal)");
  }
  if (!o.waypoints.empty()) {  // waypoint sequencing is the NN controller's outer loop
    if (o.controller.empty()) o.controller = "nn";
    if (o.controller != "nn" && o.controller != "inversion")
      throw RunInputError("[controller] waypoints: need --controller nn or inversion, not '" + o.controller + "'");
  }
  for (const auto* list : {&o.without, &o.omit})
    for (const auto& w : *list) {
      const Role* r = helisim::runtime::find_role(w);
      if (!r || r->wait == LockstepWait::clock)
        throw RunInputError(std::string(list == &o.without ? "--without '" : "--omit '") + w + "': one of " +
                            helisim::runtime::participant_role_names());
    }
  if (o.flightgear.empty() && (!o.origin.empty() || o.flightgear_rate_hz != 0.0))
    throw RunInputError("--origin and --flightgear-rate place and pace the FlightGear view: they need --flightgear");
  if (!o.flightgear.empty()) {
    if (o.flightgear.rfind(':') == std::string::npos)
      throw RunInputError("--flightgear '" + o.flightgear + "': expected HOST:PORT");
    if (o.origin.empty()) o.origin = {35.0, 139.0, 0.0};
    if (o.flightgear_rate_hz == 0.0) o.flightgear_rate_hz = 50.0;
    if (o.origin.size() != 3 || std::abs(o.origin[0]) > 89.0 || std::abs(o.origin[1]) > 180.0)
      throw RunInputError("--origin: LAT,LON,ALT with |LAT| <= 89 and |LON| <= 180 degrees");
  }
  if (o.pilot.empty() && !o.pilot_map.empty()) throw RunInputError("--pilot-map maps the sticks of --pilot DEVICE: give --pilot");
  if (!o.pilot.empty()) {
    if (!o.realtime)
      throw RunInputError("--pilot: a pilot flies in real time (--realtime); lockstep does not wait for the sticks");
    if (o.executor != "dds") throw RunInputError("--pilot: needs the distributed run (--executor dds)");
    const auto named = [&](const std::vector<std::string>& v) { return std::find(v.begin(), v.end(), "controller") != v.end(); };
    if (named(o.without) || named(o.omit))
      throw RunInputError("--pilot: the sticks are flown by helisim-controller; it cannot be --without or --omit");
    if (!fs::exists(o.pilot)) throw RunInputError("--pilot '" + o.pilot + "': no such device or file");
    if (o.pilot_map.empty()) o.pilot_map = (fs::path(HELISIM_DEPLOY_DIR) / "pilot" / "transmitter.toml").string();
    std::ifstream in(o.pilot_map);
    if (!in) throw RunInputError("--pilot-map '" + o.pilot_map + "': cannot be read");
    std::stringstream text;
    text << in.rdbuf();
    helisim::pilot::PilotMap map;
    helisim::pilot::MapError error;
    if (!helisim::pilot::parse_pilot_map(text.str(), o.pilot_map, map, error)) throw RunInputError(error.message());
    if (map.rate && ((o.controller != "nn" && o.controller != "inversion") || !o.waypoints.empty()))
      throw RunInputError(o.pilot_map + ": rate: the sticks command the NN law's body rates (thesis Ch. 8): needs "
                          "--controller nn or inversion without waypoints");
  }
  for (const auto& w : o.without)
    if (std::find(o.omit.begin(), o.omit.end(), w) != o.omit.end())
      throw RunInputError("'" + w + "' is given to both --without (an outside participant) and --omit (nobody)");
  // A bad terrain fails here with its reason (exit 2) rather than as a service that never appears.
  try {
    helisim::terrain::parse_backend(o.terrain_backend);
    helisim::terrain::load_terrain_source(o.terrain);
  } catch (const helisim::terrain::TerrainInputError& e) {
    throw RunInputError(std::string("terrain: ") + e.what());
  }
  // The vehicle before any process starts: a bad parameter file, table, override or scenario wind is bad input.
  try {
    helisim::config_io::load_vehicle({o.params, o.wind_from, o.overrides});
  } catch (const helisim::InputError& e) {
    throw RunInputError(e.what());
  }
  if (o.compression == "lz4" && !helisim::recorder::lz4_available())
    throw RunInputError("--compression lz4: the LZ4 filter (HDF5 plugin 32004, Debian package hdf5-filter-plugin) is "
                        "not installed");
  if (!o.config.empty() && !fs::is_regular_file(o.config))
    throw RunInputError("--config '" + o.config + "': no such file");
  if (!o.security.empty()) {
    if (o.executor == "fused") throw RunInputError("--security: the fused executor has no DDS (use --executor dds)");
    if (o.shared_memory)
      throw RunInputError("--security with --shm: Cyclone DDS 0.10 carries secured topics over the network only");
    if (o.security.find_first_of(",<>&\"'") != std::string::npos)
      throw RunInputError("--security '" + o.security + "': no ',', '<', '>', '&' or quotes in the path");
    if (!fs::is_directory(o.security)) throw RunInputError("--security '" + o.security + "': no such directory");
    if (security_plugin_dir().empty())
      throw RunInputError("--security: Cyclone DDS's security plugins (libdds_security_{auth,ac,crypto}.so, Debian "
                          "package libddsc0debian) are not found; HELISIM_DDS_SECURITY_DIR names their directory");
    for (const std::string& name : security_identities(o))
      for (const std::string& f : security_files(name))
        if (!fs::is_regular_file(fs::path(o.security) / f))
          throw RunInputError("--security '" + o.security + "': missing " + f + " (the identity of " + name +
                              "; helisim lab keys --out DIR --services ...)");
  }
  return o;
}


/// A DDS domain held by this run: one lock file per domain (flock, released when the process ends), so that two
/// runs on one machine never share a domain. The lock's descriptor is not inherited by the services.
class DomainLease {
 public:
  DomainLease() = default;
  DomainLease(const DomainLease&) = delete;
  DomainLease& operator=(const DomainLease&) = delete;
  ~DomainLease() {
    if (fd_ >= 0) close(fd_);
  }
  /// `requested` >= 0: that domain, or RunInputError naming the run that holds it; else the lowest free one from
  /// kDefaultDomain.
  void take(int requested) {
    const fs::path dir = fs::temp_directory_path() / "helisim-domains";
    std::error_code ec;
    fs::create_directories(dir, ec);
    fs::permissions(dir, fs::perms::all | fs::perms::sticky_bit, ec);
    for (int d = requested >= 0 ? requested : kDefaultDomain; d <= (requested >= 0 ? requested : kMaxDomain); ++d) {
      const std::string path = (dir / ("domain-" + std::to_string(d) + ".lock")).string();
      const int fd = open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0666);
      if (fd < 0) continue;
      if (flock(fd, LOCK_EX | LOCK_NB) == 0) {
        const std::string pid = std::to_string(getpid()) + "\n";
        if (ftruncate(fd, 0) == 0 && write(fd, pid.data(), pid.size()) < 0) {
        }
        fd_ = fd, domain_ = d;
        return;
      }
      std::ifstream in(path);
      std::string holder;
      std::getline(in, holder);
      close(fd);
      if (requested >= 0)
        throw RunInputError("--domain " + std::to_string(d) + ": in use by another helisim run on this machine (pid " +
                            holder + ")");
    }
    throw std::runtime_error("no free DDS domain between " + std::to_string(kDefaultDomain) + " and " +
                             std::to_string(kMaxDomain));
  }
  int domain() const { return domain_; }

 private:
  int fd_ = -1, domain_ = -1;
};

/// A run id no other run shares (time and process id, mixed), below 2^63: samples of other runs are ignored by it.
unsigned long long new_run_id() {
  timespec now{};
  clock_gettime(CLOCK_REALTIME, &now);
  unsigned long long z = static_cast<unsigned long long>(now.tv_sec) * 1000000000ULL + now.tv_nsec +
                         (static_cast<unsigned long long>(getpid()) << 40);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;  // splitmix64's finalizer
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  z ^= z >> 31;
  return (z >> 1) | 1ULL;
}

/// Step 2: the DDS configuration every participant of the run uses (CYCLONEDDS_URI, set for the services), and
/// iox-roudi for --shm (started here when none runs; `roudi` then owns it). Returns the configuration's URI.
std::string prepare_dds(const RunOptions& o, Process& roudi) {
  roudi.name = "iox-roudi";
  if (o.shared_memory) {
    // iceoryx's broker: use a running one, else start one for this run (and stop it after). The services start
    // only once it has said "RouDi is ready for clients" (bounded), so that none of them waits for it.
    if (!fs::exists("/dev/shm/iceoryx_mgmt")) {
      const std::string log = (fs::temp_directory_path() / ("helisim-roudi-" + std::to_string(getpid()) + ".log")).string();
      roudi.pid = spawn("/usr/bin/iox-roudi", {}, log);
      if (roudi.pid < 0) throw std::runtime_error("--shm: cannot start /usr/bin/iox-roudi (Debian package iceoryx)");
      const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
      bool ready = false;
      while (!ready && std::chrono::steady_clock::now() < until && !wait_for(roudi, std::chrono::milliseconds(20))) {
        std::ifstream in(log);
        const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        ready = text.find("RouDi is ready for clients") != std::string::npos;
      }
      std::error_code ec;
      fs::remove(log, ec);
      if (!ready) {
        stop(roudi);
        throw std::runtime_error("--shm: iox-roudi did not become ready within 10 s");
      }
    }
    const fs::path config = fs::path(HELISIM_DEPLOY_DIR) / "cyclonedds-shm.xml";
    setenv("HELISIM_STREAM_HISTORY", "64", 0);  // well inside iceoryx's 256 chunks held per subscriber
    setenv("CYCLONEDDS_URI", ("file://" + config.string()).c_str(), 1);
  } else if (!std::getenv("CYCLONEDDS_URI")) {
    // One machine: loopback, unicast discovery (deploy/cyclonedds-local.xml).
    const fs::path config = fs::path(HELISIM_DEPLOY_DIR) / "cyclonedds-local.xml";
    setenv("CYCLONEDDS_URI", ("file://" + config.string()).c_str(), 1);
  }
  return o.config.empty() ? std::getenv("CYCLONEDDS_URI") : "file://" + fs::absolute(o.config).string();
}

/// Step 3b (--security): each process's CYCLONEDDS_URI is the run's configuration followed by its identity's
/// <Security> section (lab_keys.hpp), written to the run's work directory.
void secure(const RunOptions& o, const std::string& dds_config, const fs::path& work, std::vector<Process>& processes) {
  const std::string plugins = security_plugin_dir();
  for (Process& p : processes) {
    const fs::path xml = work / ("security-" + p.name + ".xml");
    std::ofstream(xml) << security_xml(o.security, p.name, plugins);
    p.env.push_back("CYCLONEDDS_URI=" + dds_config + ",file://" + xml.string());
  }
}

/// Step 3: the command line of every service the run starts (registry order, the dynamics, which is the clock,
/// last), each with its launch prefix; the dynamics requires every role that is played, in-house or outside.
std::vector<Process> service_commands(const RunOptions& o, int domain, unsigned long long run_id) {
  const fs::path bin = executable_dir();
  std::vector<std::string> common = {"--domain", std::to_string(domain), "--run-id", std::to_string(run_id),
                                     "--mode", o.realtime ? "realtime" : "lockstep",
                                     "--join-timeout", std::to_string(o.join_timeout_s)};
  if (!o.config.empty() && o.security.empty())
    common.insert(common.end(), {"--config", fs::absolute(o.config).string()});
  std::vector<std::string> model_args = {"--params", o.params};
  for (const auto& s : o.overrides) model_args.insert(model_args.end(), {"--set", s});
  // A scenario's [wind] table replaces the parameter file's: in the dynamics (which flies it), in an open-loop
  // controller (which flies the plant's trim) and in the recorder's metadata.
  std::vector<std::string> wind_args;
  if (!o.wind_from.empty()) wind_args = {"--wind-from", fs::absolute(o.wind_from).string()};

  std::map<std::string, std::vector<std::string>> extra;
  extra["sensors"] = model_args;  // the [sensors] table of the parameter file; the run's seed
  extra["sensors"].insert(extra["sensors"].end(), {"--seed", std::to_string(o.seed)});
  auto& controller = extra["controller"];
  controller = model_args;
  controller.insert(controller.end(), {"--altitude", std::to_string(o.altitude_m)});
  for (const auto& i : o.inputs) controller.insert(controller.end(), {"--input", i});
  if (o.descend_to_m >= 0.0)
    controller.insert(controller.end(), {"--descend-to", std::to_string(o.descend_to_m), "--descent-rate",
                                         std::to_string(o.descent_rate_m_s), "--descent-start",
                                         std::to_string(o.descent_start_s)});
  if (!o.controller.empty()) controller.insert(controller.end(), {"--controller", o.controller});
  if (o.controller == "open-loop") {  // it trims the plant the dynamics flies: the same terrain and wind
    controller.insert(controller.end(), {"--terrain", o.terrain, "--terrain-backend", o.terrain_backend});
    controller.insert(controller.end(), wind_args.begin(), wind_args.end());
  }
  if (!o.waypoints.empty())
    controller.insert(controller.end(), {"--waypoints", o.waypoints, "--waypoint-radius",
                                         std::to_string(o.waypoint_radius_m), "--waypoint-hold",
                                         std::to_string(o.waypoint_hold_s)});
  if (!o.pilot.empty()) controller.insert(controller.end(), {"--pilot-map", fs::absolute(o.pilot_map).string()});
  if (o.scenario == "builtin:nn-doublets")  // Figure 8.3: pitch-rate doublets, inversion model diagonal x 5
    controller.insert(controller.end(), {"--inversion-error", "fig8.3", "--pitch-doublets"});
  if (played(o, "recorder") == Played::service) {
    fs::path path = o.out.empty() ? fs::path("out") / "helisim-run.h5" : fs::path(o.out);
    if (path.has_parent_path()) fs::create_directories(path.parent_path());
    extra["recorder"] = {"--out", path.string(), "--seed", std::to_string(o.seed), "--scenario", o.scenario,
                         "--compression", o.compression};
    extra["recorder"].insert(extra["recorder"].end(), model_args.begin(), model_args.end());
    extra["recorder"].insert(extra["recorder"].end(), wind_args.begin(), wind_args.end());
    for (const char* role : {"sensors", "terrain", "controller"})
      if (played(o, role) != Played::nobody) extra["recorder"].insert(extra["recorder"].end(), {"--expect", role});
    // --shm: the recorder joins without iceoryx (the run's configuration, or the user's --config, with its
    // <SharedMemory> turned off), so that its samples come by reliable DDSI, whose writers send again what it
    // missed. Cyclone 0.10 repairs nothing over iceoryx: under CPU load the recorder there lost 2-10 consecutive
    // frames of every stream but the truth in 3 of 250 runs (docs/faults.md). A reader that only keeps off iceoryx
    // in a shared-memory participant is no better: it sends its acknowledgements to the writer's iceoryx locator, so
    // the first sample it missed is never sent again.
    if (o.shared_memory) extra["recorder"].push_back("--no-shared-memory");
  }
  extra["terrain"] = {"--terrain", o.terrain, "--backend", o.terrain_backend, "--seed", std::to_string(o.seed)};
  // Each answering service announces once the played roles that read its answers (the dynamics among them: an
  // answer is its role's frame_done) are matched with it (services/common/service.hpp), so that none of them
  // receives the first answers late, as history.
  const std::map<std::string, const char*> output_topic = {{"sensors", helisim::runtime::names::kSensors},
                                                           {"terrain", helisim::runtime::names::kRanging},
                                                           {"controller", helisim::runtime::names::kActuators}};
  for (const auto& [name, topic] : output_topic) {
    int output_readers = 0;
    for (const Role& r : helisim::runtime::roles()) {
      if (r.wait != LockstepWait::clock && played(o, r.name) == Played::nobody) continue;
      output_readers += std::find(r.reads.begin(), r.reads.end(), topic) != r.reads.end() ? 1 : 0;
    }
    extra[name].insert(extra[name].end(), {"--expect-readers", std::to_string(output_readers)});
  }
  auto& dynamics = extra["dynamics"];
  dynamics = model_args;
  dynamics.insert(dynamics.end(), wind_args.begin(), wind_args.end());
  dynamics.insert(dynamics.end(), {"--terrain", o.terrain, "--terrain-backend", o.terrain_backend, "--seed",
                                   std::to_string(o.seed), "--altitude", std::to_string(o.altitude_m), "--duration",
                                   std::to_string(o.duration_s), "--frame-timeout", std::to_string(o.frame_timeout_s)});
  std::vector<std::string> required;
  for (const Role& r : helisim::runtime::roles())
    if (r.wait != LockstepWait::clock && played(o, r.name) != Played::nobody) required.push_back(r.name);
  if (!required.empty()) dynamics.push_back("--required");
  dynamics.insert(dynamics.end(), required.begin(), required.end());

  if (!o.flightgear.empty()) {
    extra["viewer"] = model_args;
    extra["viewer"].insert(extra["viewer"].end(),
                           {"--flightgear", o.flightgear, "--rate-hz", std::to_string(o.flightgear_rate_hz),
                            "--origin-lat", std::to_string(o.origin[0]), "--origin-lon", std::to_string(o.origin[1]),
                            "--origin-alt", std::to_string(o.origin[2])});
  }

  std::vector<Process> processes;
  auto add = [&](const std::string& name) {
    Process p;
    p.name = name;
    const auto prefix = o.launch.find(name);
    if (prefix != o.launch.end()) p.command = prefix->second;
    p.command.push_back((bin / ("helisim-" + name)).string());
    p.command.insert(p.command.end(), common.begin(), common.end());
    p.command.insert(p.command.end(), extra[name].begin(), extra[name].end());
    processes.push_back(p);
  };
  for (const Role& r : helisim::runtime::roles())
    if (r.wait != LockstepWait::clock && played(o, r.name) == Played::service) add(r.name);
  if (!o.flightgear.empty()) add("viewer");  // an observer of truth: no frame waits for it
  if (!o.pilot.empty()) {  // read by the controller when its samples come; no frame waits for it
    extra["pilot"] = {"--device", fs::absolute(o.pilot).string(), "--map", fs::absolute(o.pilot_map).string()};
    add("pilot");
  }
  add("dynamics");
  return processes;
}

/// What supervision saw: the faults (a service that died, and its restart), the datasets of dead recorders.
struct Supervision {
  nlohmann::json faults = nlohmann::json::array();
  std::vector<std::string> dataset_parts;
  bool interrupted = false;
};

/// Step 5: supervises until the dynamics (the clock) ends. A service that dies is reported and, within the restart
/// budget, started again; it rejoins the running frame (the late-join rule of services/common/service.hpp). A
/// restarted recorder continues the dataset of the one before it (--continue-from). Bounded: lockstep fails a frame
/// after --frame-timeout, so the dynamics ends by then; real time takes the duration.
Supervision supervise(const RunOptions& o, std::vector<Process>& processes, const fs::path& work,
                      const std::chrono::steady_clock::time_point& wall_start, std::ostream& err) {
  auto since_start_s = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  };
  Supervision s;
  Process& dynamics = processes.back();
  const int restarts_allowed = o.restarts >= 0 ? o.restarts : (o.realtime ? 3 : 0);
  const double budget_s = 30.0 + o.join_timeout_s + (o.realtime ? o.duration_s * 1.2 : o.duration_s * 2.0);
  std::map<std::string, int> restarts_used;
  std::vector<double> restart_at(processes.size(), -1.0);  // when a dead service is due to start again
  std::vector<std::size_t> pending_fault(processes.size(), 0);
  std::vector<bool> reported_dead(processes.size(), false);  // this generation's death is in `faults` already
  // SIGINT or SIGTERM to `helisim run`: stop the dynamics first, which ends every other service through its clock.
  static std::atomic<bool> interrupted{false};
  struct sigaction sa {};
  sa.sa_handler = [](int) { interrupted.store(true); };
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  bool stopping = false;
  double stopping_since_s = 0.0;
  while (!wait_for(dynamics, std::chrono::milliseconds(20))) {
    if (interrupted.load() && !stopping) {
      err << "helisim run: interrupted; stopping the services\n";
      kill(dynamics.pid, SIGTERM);
      stopping = true;
      stopping_since_s = since_start_s();
      std::fill(restart_at.begin(), restart_at.end(), -1.0);
    }
    if (stopping) {
      if (since_start_s() - stopping_since_s > 5.0) {  // bounded: then SIGTERM/SIGKILL
        stop(dynamics);
        break;
      }
      continue;
    }
    if (since_start_s() > budget_s) {
      err << "helisim run: the dynamics did not finish within " << budget_s << " s; stopping\n";
      stop(dynamics);
      break;
    }
    for (std::size_t i = 0; i < processes.size(); ++i) {
      Process& p = processes[i];
      if (&p == &dynamics) continue;
      if (restart_at[i] >= 0.0 && since_start_s() >= restart_at[i]) {
        // Its restart is due: a recorder continues the file of the one before it.
        restart_at[i] = -1.0;
        std::vector<std::string> more;
        if (p.name == "recorder") {
          const std::string earlier = read_json(p.summary_path).value("dataset", "");
          if (!earlier.empty()) {
            more = {"--continue-from", earlier};
            s.dataset_parts.push_back(earlier);
          }
        }
        ++p.generation;
        reported_dead[i] = false;
        nlohmann::json& fault = s.faults[pending_fault[i]];
        fault["restarted"] = start(p, work, more);
        fault["restarted_at_s"] = since_start_s();
        err << "helisim run: " << p.name << " restarted (" << restarts_used[p.name] << " of " << restarts_allowed
            << ")\n";
        continue;
      }
      if (reported_dead[i] || restart_at[i] >= 0.0 || p.exit_code == 0 || !wait_for(p, std::chrono::seconds(0)))
        continue;
      if (p.exit_code == 0) continue;  // finished its last frame: the run is ending
      reported_dead[i] = true;         // one report per death (a restart clears it)
      nlohmann::json fault = {{"service", p.name}, {"exit_code", p.exit_code}, {"at_s", since_start_s()},
                              {"generation", p.generation}, {"restarted", false}};
      err << "helisim run: " << p.name << " exited with " << p.exit_code
          << (p.exit_code > 128 ? " (signal " + std::to_string(p.exit_code - 128) + ")" : "") << " at "
          << fault["at_s"].get<double>() << " s";
      if (restarts_used[p.name] < restarts_allowed) {
        ++restarts_used[p.name];
        restart_at[i] = since_start_s() + o.restart_delay_s;
        pending_fault[i] = s.faults.size();
        err << "; restarting in " << o.restart_delay_s << " s\n";
      } else {
        err << "; not restarted (" << restarts_allowed << " restarts allowed)\n";
      }
      s.faults.push_back(fault);
    }
  }
  // The dynamics is the clock, so it is not restarted: killed, it ends the run. The others notice no frame for
  // their idle timeout and end on their own.
  if (dynamics.exit_code > 128 && !stopping) {
    s.faults.push_back({{"service", "dynamics"}, {"exit_code", dynamics.exit_code}, {"at_s", since_start_s()},
                        {"generation", 0}, {"restarted", false}});
    err << "helisim run: dynamics exited with " << dynamics.exit_code << " (signal " << dynamics.exit_code - 128
        << ") at " << since_start_s() << " s; not restarted (it is the clock): the run ends\n";
  }
  if (interrupted.load()) {
    // Interrupted: a service that had joined ends through the clock's end within a moment; one still waiting to join
    // would wait its join timeout, one after another. After 2 s for all of them together, the rest get SIGTERM.
    const auto grace_end = std::chrono::steady_clock::now() + std::chrono::seconds(2);
    for (auto& p : processes) wait_for(p, std::max(std::chrono::steady_clock::duration::zero(),
                                                    grace_end - std::chrono::steady_clock::now()));
    for (auto& p : processes)
      if (p.exit_code < 0 && p.pid > 0) kill(p.pid, SIGTERM);
  }
  for (auto& p : processes) {
    if (!wait_for(p, std::chrono::seconds(10))) {
      err << "helisim run: " << p.name << " did not exit within 10 s of the end; stopping it\n";
      stop(p);
    }
  }
  s.interrupted = interrupted.load();
  return s;
}

/// Step 6: the run's summary from the services' own summaries, the dynamics' account of every role, the faults and
/// the stall probe's log.
nlohmann::json collect_summary(const RunOptions& o, const std::vector<Process>& processes, Supervision& sv,
                               const fs::path& work, int domain, unsigned long long run_id,
                               const std::string& dds_config, double wall_s, const nlohmann::json& stall_json) {
  nlohmann::json services = nlohmann::json::object();
  // Each cause that makes the run not ok, in words (the summary's `failures`; stderr repeats them).
  std::vector<std::string> failures;
  for (const auto& p : processes) {
    nlohmann::json s = read_json(p.summary_path);
    s["exit_code"] = p.exit_code;
    s["restarts"] = p.generation;
    // Whole-process CPU time (every thread, DDS's included; all generations), from wait4.
    s["process_cpu_s"] = {{"user", p.cpu_user_s}, {"system", p.cpu_system_s}};
    if (p.exit_code != 0) failures.push_back(p.name + " exited with " + std::to_string(p.exit_code));
    services[p.name] = s;
  }
  // How long each restarted service took to rejoin: from its restart to its first answered frame.
  for (auto& f : sv.faults) {
    if (!f.value("restarted", false)) continue;
    const std::string name = f["service"];
    const int generation = f["generation"].get<int>() + 1;
    const fs::path summary = work / (name + "." + std::to_string(generation) + ".json");
    f["rejoined_after_s"] = read_json(summary.string()).value("joined_after_s", -1.0);
  }
  const nlohmann::json& d = services["dynamics"];
  std::string dataset;
  if (services.contains("recorder")) dataset = services["recorder"].value("dataset", "");
  if (!dataset.empty()) sv.dataset_parts.push_back(dataset);
  const long long frames = d.value("frames", 0LL);
  // Every role, whoever plays it: the dynamics' account of its answers. An outside role that left more than
  // kMaxUnansweredShare of the frames unanswered fails the run (an in-house one fails it by its exit status).
  nlohmann::json roles = nlohmann::json::object();
  const nlohmann::json accounts = d.value("roles", nlohmann::json::object());
  for (const Role& r : helisim::runtime::roles()) {
    if (r.wait == LockstepWait::clock) continue;
    const Played how = played(o, r.name);
    nlohmann::json role = accounts.value(r.name, nlohmann::json::object());
    role["played_by"] = how == Played::service ? "helisim-" + r.name : how == Played::outside ? "outside" : "nobody";
    const double share = frames > 0 ? role.value("unanswered", 0LL) / static_cast<double>(frames) : 0.0;
    role["unanswered_share"] = share;
    if (how == Played::outside && (share > kMaxUnansweredShare || !role.value("joined", false)))
    {
      char pct[32];
      std::snprintf(pct, sizeof pct, "%.3g %%", 100.0 * share);
      failures.push_back("the outside " + std::string(r.name) + " left " + pct + " of the frames unanswered" +
                         (role.value("joined", false) ? "" : " (it never joined)"));
    }
    roles[r.name] = role;
  }
  // The dataset's streams: in lockstep every frame of a played role's stream is in it, or the run failed to record.
  nlohmann::json missing = nlohmann::json::object();
  // An outside role's stream is what the participant sent (a refused or skipped answer is not a loss): reported only.
  if (services.contains("recorder") && services["recorder"].is_object() &&
      services["recorder"].value("missing_frames", nlohmann::json()).is_object()) {
    const nlohmann::json& m = services["recorder"]["missing_frames"];
    for (const auto& [stream, role] : {std::pair{"sensors", "sensors"}, {"ranging", "terrain"}, {"actuators", "controller"}}) {
      if (played(o, role) == Played::nobody) continue;
      const long long n = m.value(stream, 0LL);
      missing[stream] = n;
      if (!o.realtime && n > 0 && played(o, role) == Played::service)
        failures.push_back("the dataset misses " + std::to_string(n) + (n == 1 ? " frame" : " frames") + " of " +
                           stream + " (dataset_missing_frame_runs say which)");
    }
  }
  // Which frames: the missing ones per stream, and those that flew no fresh command (the recorder's runs).
  nlohmann::json missing_runs = nlohmann::json::object(), not_fresh = nlohmann::json::object();
  if (services.contains("recorder") && services["recorder"].is_object()) {
    const nlohmann::json& r = services["recorder"];
    const nlohmann::json runs = r.value("missing_frame_runs", nlohmann::json::object());
    for (const auto& [stream, n] : missing.items())
      if (runs.is_object() && runs.contains(stream)) missing_runs[stream] = runs[stream];
    not_fresh = r.value("not_fresh_command_frames", nlohmann::json::object());
  }
  nlohmann::json summary = {{"mode", o.realtime ? "realtime" : "lockstep"},
                            {"scenario", o.scenario},
                            {"seed", o.seed},
                            {"domain", domain},
                            {"run_id", run_id},
                            {"dds_config", dds_config},
                            {"security", o.security.empty() ? "" : fs::absolute(o.security).string()},
                            {"contract_version", d.value("contract_version", 0)},
                            {"duration_s", o.duration_s},
                            {"wall_s", wall_s},
                            {"real_time_factor", d.value("real_time_factor", 0.0)},
                            {"frames", frames},
                            {"deadline_misses", d.value("deadline_misses", 0)},
                            {"jitter_us", d.value("jitter_us", nlohmann::json::object())},
                            {"latency_us", d.value("latency_us", nlohmann::json::object())},
                            {"roles", roles},
                            {"max_unanswered_share", kMaxUnansweredShare},
                            {"services", services},
                            {"dataset", dataset},
                            {"dataset_parts", sv.dataset_parts},
                            {"dataset_missing_frames", missing},
                            {"dataset_missing_frame_runs", missing_runs},
                            {"not_fresh_command_frames", not_fresh},
                            {"faults", sv.faults},
                            {"shared_memory", o.shared_memory},
                            {"interrupted", sv.interrupted},
                            {"failures", failures},
                            {"ok", failures.empty()}};
  // Per service, frames missed: the dynamics' frames that started more than a period late; another service's frames
  // it did not answer, or answered more than a period after the frame arrived.
  nlohmann::json unanswered = nlohmann::json::object();
  for (auto& [name, s] : services.items())
    unanswered[name] = name == "dynamics" ? s.value("deadline_misses", 0LL)
                                          : frames - s.value("frames_done", 0LL) + s.value("deadline_misses", 0LL);
  summary["missed_frames"] = unanswered;
  summary["late_commands"] = d.value("late_commands", 0LL);  // real time: actuators(k) not in within half a frame
  if (!stall_json.is_null()) summary["platform"] = classify_deadline_misses(d, stall_json);
  if (services.contains("controller") && services["controller"].contains("waypoints"))
    summary["waypoints"] = services["controller"]["waypoints"];
  if (services.contains("controller") && services["controller"].contains("tracking")) {
    summary["tracking"] = services["controller"]["tracking"];
    summary["off_axis"] = services["controller"].value("off_axis", nlohmann::json::object());
    summary["nn"] = services["controller"].value("nn", nlohmann::json::object());
  }
  // The pilot in the loop: the hand-over and its faults, as the controller flew them and the pilot read them.
  if (services.contains("controller") && services["controller"].contains("pilot")) {
    nlohmann::json pilot = services["controller"]["pilot"];
    if (services.contains("pilot")) {
      const nlohmann::json& ps = services["pilot"];
      pilot["device"] = ps.value("device", nlohmann::json::object());
      pilot["events"] = ps.value("events", 0ULL);
      pilot["switch_changes"] = ps.value("switch_changes", 0ULL);
      pilot["faults"] = ps.value("faults", nlohmann::json::object());
      pilot["faults"]["stale_frames"] = pilot.value("stale_frames", 0ULL);
      pilot["faults"]["fallback_frames"] = pilot.value("fallback_frames", 0ULL);
    }
    summary["pilot"] = pilot;
  }
  return summary;
}

/// Step 7: the summary as JSON, or as text.
void print_summary(const nlohmann::json& summary, bool json, std::ostream& out) {
  if (json) {
    out << summary.dump(2) << "\n";
    return;
  }
  out << "helisim run: " << summary["mode"].get<std::string>() << ", " << summary["duration_s"].get<double>()
      << " s simulated in " << summary["wall_s"].get<double>() << " s wall (loop real-time factor "
      << summary["real_time_factor"].get<double>() << "), " << summary["frames"].get<long long>() << " frames, "
      << summary["deadline_misses"].get<long long>() << " deadline misses; DDS domain "
      << summary["domain"].get<int>() << ", run id " << summary["run_id"].get<unsigned long long>() << "\n";
  if (summary.contains("platform") && summary["platform"].contains("deadline_miss_causes")) {
    const auto& c = summary["platform"]["deadline_miss_causes"];
    out << "  deadline misses by cause: " << c["platform_stall"].get<long long>() << " platform stall, "
        << c["previous_frame_overrun"].get<long long>() << " previous frame overran, "
        << c["unexplained"].get<long long>() << " unexplained; platform stalls over 10 ms: "
        << summary["platform"]["stalls_over_10ms"].get<long long>() << " (longest "
        << summary["platform"]["longest_stall_ms"].get<double>() << " ms)\n";
  }
  for (auto& [name, r] : summary["roles"].items())
    out << "  role " << name << " (" << r["played_by"].get<std::string>() << "): answered "
        << r.value("answered", 0ULL) << ", late " << r.value("late", 0ULL) << ", unanswered "
        << r.value("unanswered", 0LL) << ", rejected " << r.value("rejected", 0ULL) << ", stale "
        << r.value("stale", 0ULL) << ", safe " << r.value("safe", 0ULL) << "\n";
  for (auto& [name, s] : summary["services"].items())
    out << "  " << name << ": exit " << s["exit_code"].get<int>() << ", frames "
        << s.value("frames_done", s.value("frames", 0LL))
        << (s.value("failure", std::string()).empty() ? "" : ", " + s.value("failure", std::string())) << "\n";
  for (const auto& f : summary["faults"])
    out << "  fault: " << f["service"].get<std::string>() << " exited with " << f["exit_code"].get<int>() << " at "
        << f["at_s"].get<double>() << " s"
        << (f.value("restarted", false)
                ? ", restarted, rejoined after " + std::to_string(f.value("rejoined_after_s", -1.0)) + " s"
                : "")
        << "\n";
  if (summary.contains("pilot")) {
    const auto& p = summary["pilot"];
    const auto f = p.value("faults", nlohmann::json::object());
    out << "  pilot: " << p.value("pilot_frames", 0ULL) << " frames flown by the pilot, " << p.value("blend_frames", 0ULL)
        << " blending (" << p.value("blend_s", 0.0) << " s), " << p.value("handovers_to_pilot", 0ULL) << " hand-overs to the pilot, "
        << p.value("handovers_to_controller", 0ULL) << " back; faults: device lost " << f.value("device_lost", 0ULL)
        << " (reconnected " << f.value("reconnects", 0ULL) << ", reopen attempts failed " << f.value("reopen_failures", 0ULL)
        << "), axis frozen " << f.value("axis_frozen", 0ULL) << ", stale " << f.value("stale_frames", 0ULL)
        << " frames, fallback " << f.value("fallback_frames", 0ULL) << " frames\n";
  }
  if (!summary["dataset"].get<std::string>().empty()) out << "  dataset: " << summary["dataset"].get<std::string>() << "\n";
  for (const auto& [stream, n] : summary["dataset_missing_frames"].items())
    if (n.get<long long>() > 0) out << "  dataset: " << n.get<long long>() << " frames of " << stream << " missing\n";
}

}  // namespace

RunOptions check_run_options(const RunOptions& options) { return checked_options(options); }

int run_command(const RunOptions& given, std::ostream& out, std::ostream& err) {
  const RunOptions o = checked_options(given);
  if (o.executor == "fused") return run_fused(o, new_run_id(), out, err);
  DomainLease lease;
  lease.take(o.domain);
  Process roudi;
  const std::string dds_config = prepare_dds(o, roudi);
  const unsigned long long run_id = new_run_id();
  std::vector<Process> processes = service_commands(o, lease.domain(), run_id);
  // What an outside participant needs to join, before anything starts (docs/contract.md).
  std::string outside;
  for (const auto& w : o.without) outside += " " + w;
  err << "helisim run: DDS domain " << lease.domain() << ", run id " << run_id << ", " << dds_config
      << (o.security.empty() ? "" : "; DDS Security: " + fs::absolute(o.security).string())
      << (outside.empty() ? "" : "; outside participants:" + outside) << "\n";

  const fs::path work = fs::temp_directory_path() / ("helisim-run-" + std::to_string(getpid()));
  fs::create_directories(work);
  if (!o.security.empty()) secure(o, dds_config, work, processes);
  // Step 4: the stall probe first, so that it watches the whole run (it ends at its duration bound if this process
  // dies); then the services, the dynamics last.
  Process probe;
  probe.name = "stall-probe";
  const std::string probe_out = (work / "stall-probe.json").string();
  if (o.realtime && o.stall_probe) {
    probe.pid = spawn((executable_dir() / "helisim-stall-probe").string(),
                      {"--duration", std::to_string(o.duration_s * 1.2 + 60.0), "--out", probe_out}, "/dev/null");
    if (probe.pid < 0) err << "helisim run: warning: helisim-stall-probe did not start; misses are not classified\n";
  }
  const auto wall_start = std::chrono::steady_clock::now();
  for (std::size_t i = 0; i < processes.size(); ++i) {
    if (!start(processes[i], work)) {
      for (std::size_t j = 0; j < i; ++j) stop(processes[j]);
      if (probe.pid > 0) stop(probe);
      if (roudi.pid > 0) stop(roudi);
      throw std::runtime_error("cannot start " + processes[i].command.front());
    }
  }
  Supervision sv = supervise(o, processes, work, wall_start, err);
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  if (roudi.pid > 0) stop(roudi);
  nlohmann::json stall_json;
  if (probe.pid > 0) {
    kill(probe.pid, SIGTERM);  // it writes its log and exits within a period
    if (!wait_for(probe, std::chrono::seconds(3))) stop(probe);
    stall_json = read_json(probe_out);
  }
  const nlohmann::json summary =
      collect_summary(o, processes, sv, work, lease.domain(), run_id, dds_config, wall_s, stall_json);
  print_summary(summary, o.json, out);
  std::error_code ec;
  fs::remove_all(work, ec);
  // A service that refused its options or configuration (exit 2) makes the run's input bad: exit 2 as well.
  bool bad_input = false;
  for (const auto& p : processes) bad_input = bad_input || p.exit_code == 2;
  if (bad_input) err << "helisim run: a service rejected its input (see its message above)\n";
  const std::string failure = summary["services"]["dynamics"].value("failure", std::string());
  if (!failure.empty()) err << "helisim run: " << failure << "\n";
  // A failed run says why on stderr too, also with --json.
  if (!bad_input)
    for (const auto& why : summary["failures"]) err << "helisim run: failed: " << why.get<std::string>() << "\n";
  return bad_input ? 2 : summary["ok"].get<bool>() ? 0 : 1;
}

}  // namespace helisim::cli
