// `helisim run`: starts the five services as separate processes on one DDS domain, runs the scenario, stops
// everything cleanly (bounded waits, then SIGTERM, then SIGKILL), and prints the summary.
#include "run.hpp"

#include "helisim/parameter_file/sections.hpp"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <thread>

extern char** environ;

namespace helisim::cli {

namespace {

namespace fs = std::filesystem;

struct Process {
  std::string name;
  pid_t pid = -1;
  int exit_code = -1;  ///< -1 while running; 128 + signal when killed
  std::string summary_path;
};

fs::path executable_dir() { return fs::read_symlink("/proc/self/exe").parent_path(); }

/// Starts `program`; `quiet` sends its stdout and stderr to /dev/null (the summary owns stdout).
pid_t spawn(const std::string& program, const std::vector<std::string>& args, bool quiet = false) {
  std::vector<char*> argv;
  argv.push_back(const_cast<char*>(program.c_str()));
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  if (quiet) {
    posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, "/dev/null", O_WRONLY, 0);
  }
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, program.c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  return rc == 0 ? pid : -1;
}

/// Waits for `p` at most `timeout`; true when it has exited.
bool wait_for(Process& p, std::chrono::duration<double> timeout) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (p.exit_code < 0) {
    int status = 0;
    const pid_t r = waitpid(p.pid, &status, WNOHANG);
    if (r == p.pid) {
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

/// The built-in default scenario: the R-50 in hover at 10 m, a doublet in each axis on top of the hover controller.
const std::vector<std::string> kDefaultInputs = {"doublet:b1:0.02:2:1", "doublet:a1:0.02:6:1",
                                                 "doublet:coll_mr:0.01:10:1", "doublet:coll_tr:0.005:14:1"};

}  // namespace

int run_command(const RunOptions& given, std::ostream& out, std::ostream& err) {
  RunOptions o = given;
  if (o.scenario.rfind("builtin:", 0) == 0) {
    if (o.scenario != "builtin:default" && o.scenario != "builtin:hover")
      throw RunInputError("--scenario '" + o.scenario + "': built-in scenarios are builtin:default and builtin:hover");
    if (o.scenario == "builtin:default") o.inputs = kDefaultInputs;
  } else if (!o.inputs_set) {
    throw RunInputError("--scenario '" + o.scenario + "': not read (internal)");
  }
  for (const auto& w : o.without)
    if (w != "sensors" && w != "terrain" && w != "controller" && w != "recorder")
      throw RunInputError("--without '" + w + "': one of sensors, terrain, controller, recorder");
  // The parameter file's [sensors]/[actuators]/[wind] tables before any process starts: a bad one is bad input.
  if (!preset(o.params)) {
    std::ifstream in(o.params);
    if (!in) throw RunInputError(o.params + ": cannot be read");
    std::stringstream text;
    text << in.rdbuf();
    const auto sections = parse_sections(text.str(), o.params);
    if (sections.error) throw RunInputError(sections.error->message());
  }
  const fs::path bin = executable_dir();
  Process roudi;
  roudi.name = "iox-roudi";
  if (o.shared_memory) {
    // iceoryx's broker: use a running one, else start one for this run (and stop it after).
    if (!fs::exists("/dev/shm/iceoryx_mgmt")) {
      roudi.pid = spawn("/usr/bin/iox-roudi", {}, true);
      if (roudi.pid < 0) throw std::runtime_error("--shm: cannot start /usr/bin/iox-roudi (Debian package iceoryx)");
      const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
      while (!fs::exists("/dev/shm/iceoryx_mgmt") && std::chrono::steady_clock::now() < until)
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      std::this_thread::sleep_for(std::chrono::milliseconds(600));  // the file appears before RouDi serves
    }
    const fs::path config = fs::path(HELISIM_DEPLOY_DIR) / "cyclonedds-shm.xml";
    setenv("CYCLONEDDS_URI", ("file://" + config.string()).c_str(), 1);
  } else if (!std::getenv("CYCLONEDDS_URI")) {
    // One machine: loopback, unicast discovery (deploy/cyclonedds-local.xml).
    const fs::path config = fs::path(HELISIM_DEPLOY_DIR) / "cyclonedds-local.xml";
    setenv("CYCLONEDDS_URI", ("file://" + config.string()).c_str(), 1);
  }
  const int domain = o.domain >= 0 ? o.domain : 1 + static_cast<int>(getpid() % 200);
  const unsigned long long run_id = 1000003ULL * static_cast<unsigned long long>(o.seed) + 17ULL;
  const fs::path work = fs::temp_directory_path() / ("helisim-run-" + std::to_string(getpid()));
  fs::create_directories(work);

  std::string dataset;
  std::vector<std::string> common = {"--domain", std::to_string(domain), "--run-id", std::to_string(run_id),
                                     "--mode", o.realtime ? "realtime" : "lockstep"};
  std::vector<std::string> model_args = {"--params", o.params};
  for (const auto& s : o.overrides) model_args.insert(model_args.end(), {"--set", s});

  std::vector<std::string> required;
  std::map<std::string, std::vector<std::string>> extra;
  auto wanted = [&](const std::string& s) {
    for (const auto& w : o.without)
      if (w == s) return false;
    return true;
  };
  for (const std::string s : {"sensors", "terrain", "controller", "recorder"})
    if (wanted(s)) required.push_back(s);
  extra["sensors"] = model_args;  // the [sensors] table of the parameter file; the run's seed
  extra["sensors"].insert(extra["sensors"].end(), {"--seed", std::to_string(o.seed)});
  extra["controller"] = model_args;
  extra["controller"].insert(extra["controller"].end(), {"--altitude", std::to_string(o.altitude_m)});
  for (const auto& i : o.inputs) extra["controller"].insert(extra["controller"].end(), {"--input", i});
  if (wanted("recorder")) {
    fs::path path = o.out.empty() ? fs::path("out") / "helisim-run.h5" : fs::path(o.out);
    if (path.has_parent_path()) fs::create_directories(path.parent_path());
    extra["recorder"] = {"--out", path.string(), "--seed", std::to_string(o.seed), "--scenario", o.scenario,
                         "--params", o.params};
  }
  std::vector<std::string> dynamics_args = model_args;
  dynamics_args.insert(dynamics_args.end(), {"--altitude", std::to_string(o.altitude_m), "--duration",
                                             std::to_string(o.duration_s), "--required"});
  dynamics_args.insert(dynamics_args.end(), required.begin(), required.end());
  if (required.empty()) dynamics_args.pop_back();
  extra["dynamics"] = dynamics_args;

  std::vector<Process> processes;
  const auto wall_start = std::chrono::steady_clock::now();
  for (const std::string s : {"recorder", "sensors", "terrain", "controller", "dynamics"}) {
    if (s != "dynamics" && !wanted(s)) continue;
    Process p;
    p.name = s;
    p.summary_path = (work / (s + ".json")).string();
    std::vector<std::string> args = common;
    args.insert(args.end(), {"--summary", p.summary_path});
    args.insert(args.end(), extra[s].begin(), extra[s].end());
    const std::string program = (bin / ("helisim-" + s)).string();
    p.pid = spawn(program, args);
    if (p.pid < 0) {
      for (auto& q : processes) stop(q);
      throw std::runtime_error("cannot start " + program);
    }
    processes.push_back(p);
  }
  // Bounded: lockstep fails a frame after 2 s, so the dynamics ends by then; real time takes the duration.
  Process& dynamics = processes.back();
  const double budget_s = 30.0 + (o.realtime ? o.duration_s * 1.2 : o.duration_s * 2.0);
  if (!wait_for(dynamics, std::chrono::duration<double>(budget_s))) {
    err << "helisim run: the dynamics did not finish within " << budget_s << " s; stopping\n";
    stop(dynamics);
  }
  for (auto& p : processes) {
    if (!wait_for(p, std::chrono::seconds(10))) {
      err << "helisim run: " << p.name << " did not exit within 10 s of the end; stopping it\n";
      stop(p);
    }
  }
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  if (roudi.pid > 0) stop(roudi);

  nlohmann::json services = nlohmann::json::object();
  bool ok = true;
  for (auto& p : processes) {
    nlohmann::json s = read_json(p.summary_path);
    s["exit_code"] = p.exit_code;
    ok = ok && p.exit_code == 0;
    services[p.name] = s;
  }
  const nlohmann::json& d = services["dynamics"];
  if (services.contains("recorder")) dataset = services["recorder"].value("dataset", "");
  nlohmann::json summary = {{"mode", o.realtime ? "realtime" : "lockstep"},
                            {"scenario", o.scenario},
                            {"seed", o.seed},
                            {"duration_s", o.duration_s},
                            {"wall_s", wall_s},
                            {"real_time_factor", d.value("real_time_factor", 0.0)},
                            {"frames", d.value("frames", 0)},
                            {"deadline_misses", d.value("deadline_misses", 0)},
                            {"jitter_us", d.value("jitter_us", nlohmann::json::object())},
                            {"latency_us", d.value("latency_us", nlohmann::json::object())},
                            {"services", services},
                            {"dataset", dataset},
                            {"shared_memory", o.shared_memory},
                            {"ok", ok}};
  if (o.json) {
    out << summary.dump(2) << "\n";
  } else {
    out << "helisim run: " << summary["mode"].get<std::string>() << ", " << o.duration_s << " s simulated in "
        << wall_s << " s wall (loop real-time factor " << summary["real_time_factor"].get<double>() << "), "
        << summary["frames"].get<long long>() << " frames, " << summary["deadline_misses"].get<long long>()
        << " deadline misses\n";
    for (auto& [name, s] : services.items())
      out << "  " << name << ": exit " << s["exit_code"].get<int>() << ", frames " << s.value("frames_done", s.value("frames", 0LL))
          << (s.value("failure", std::string()).empty() ? "" : ", " + s.value("failure", std::string())) << "\n";
    if (!dataset.empty()) out << "  dataset: " << dataset << "\n";
  }
  std::error_code ec;
  fs::remove_all(work, ec);
  return ok ? 0 : 1;
}

}  // namespace helisim::cli
