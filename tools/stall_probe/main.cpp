// helisim-stall-probe: measures when the platform stops running this system. One thread per CPU, pinned, at the
// top SCHED_FIFO priority, wakes every --period-us on absolute CLOCK_MONOTONIC deadlines and records each wake-up
// later than --threshold-us (libs/realtime/stalls.hpp). `helisim run --realtime` starts it beside the services and
// tells the dynamics' deadline misses caused by such stalls from misses of helisim's own.
//
// Runs for --duration or until SIGINT/SIGTERM, then writes its JSON (stdout or --out).
#include <CLI/CLI.hpp>
#include <pthread.h>
#include <sched.h>
#include <signal.h>
#include <sys/mman.h>
#include <time.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <thread>
#include <vector>

#include "helisim/realtime/clock.hpp"
#include "helisim/realtime/stalls.hpp"

namespace {

std::atomic<bool> stop{false};

using helisim::realtime::add_ns;
using helisim::realtime::sleep_until;
using helisim::realtime::to_seconds;

struct ThreadResult {
  std::string warning;
};

void probe(helisim::realtime::StallRecorder& recorder, long long period_ns, double duration_s, int priority,
           ThreadResult& result) {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(recorder.cpu(), &set);
  if (pthread_setaffinity_np(pthread_self(), sizeof(set), &set) != 0) result.warning += "not pinned; ";
  sched_param sp{};
  sp.sched_priority = priority;
  if (pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) != 0) result.warning += "SCHED_FIFO not available; ";
  timespec next{};
  clock_gettime(CLOCK_MONOTONIC, &next);
  const double end_s = to_seconds(next) + duration_s;
  while (!stop.load(std::memory_order_relaxed)) {
    next = add_ns(next, period_ns);
    sleep_until(next);
    timespec now{};
    clock_gettime(CLOCK_MONOTONIC, &now);
    recorder.wake(to_seconds(next), to_seconds(now));
    if (to_seconds(now) >= end_s) break;
    if (to_seconds(now) - to_seconds(next) > 1e-9 * double(period_ns)) next = now;  // after a stall: the next period from now
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"helisim-stall-probe: spans in which a CPU did not run this system (hypervisor, kernel)"};
  double duration_s = 600.0, period_us = 1000.0, threshold_us = 2000.0;
  int priority = 99;
  std::string out;
  app.add_option("--duration", duration_s, "seconds to run (or until SIGINT/SIGTERM)")->check(CLI::PositiveNumber);
  app.add_option("--period-us", period_us, "wake-up period per CPU [us]")->check(CLI::Range(100.0, 100000.0));
  app.add_option("--threshold-us", threshold_us, "a wake-up later than this is a stall [us]")->check(CLI::PositiveNumber);
  app.add_option("--priority", priority, "SCHED_FIFO priority of the probe threads")->check(CLI::Range(1, 99));
  app.add_option("--out", out, "JSON file (default: stdout)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  struct sigaction sa {};
  sa.sa_handler = [](int) { stop.store(true); };
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  const bool locked = mlockall(MCL_CURRENT | MCL_FUTURE) == 0;

  cpu_set_t allowed;
  sched_getaffinity(0, sizeof(allowed), &allowed);
  std::vector<helisim::realtime::StallRecorder> recorders;
  for (int cpu = 0; cpu < CPU_SETSIZE; ++cpu)
    if (CPU_ISSET(cpu, &allowed)) recorders.emplace_back(cpu, threshold_us * 1e-6, 100000);
  std::vector<ThreadResult> results(recorders.size());
  std::vector<std::thread> threads;
  timespec started{};
  clock_gettime(CLOCK_MONOTONIC, &started);
  for (std::size_t i = 0; i < recorders.size(); ++i)
    threads.emplace_back(probe, std::ref(recorders[i]), std::llround(period_us * 1e3), duration_s, priority,
                         std::ref(results[i]));
  for (auto& t : threads) t.join();
  timespec ended{};
  clock_gettime(CLOCK_MONOTONIC, &ended);

  nlohmann::json cpus = nlohmann::json::array(), stalls = nlohmann::json::array();
  std::string warning = locked ? "" : "memory not locked; ";
  for (std::size_t i = 0; i < recorders.size(); ++i) {
    const auto& r = recorders[i];
    if (!results[i].warning.empty()) warning += "cpu " + std::to_string(r.cpu()) + ": " + results[i].warning;
    std::size_t over_10ms = 0;
    for (const auto& s : r.stalls()) {
      stalls.push_back({{"cpu", s.cpu}, {"start_s", s.start_s}, {"end_s", s.end_s}});
      over_10ms += s.end_s - s.start_s > 10e-3 ? 1 : 0;
    }
    cpus.push_back({{"cpu", r.cpu()},
                    {"wakeups", r.wakeups()},
                    {"stalls", r.stalls().size() + r.dropped()},
                    {"stalls_over_10ms", over_10ms},
                    {"late_us", {{"p50", r.late_quantile_s(0.5) * 1e6}, {"p99", r.late_quantile_s(0.99) * 1e6},
                                 {"p999", r.late_quantile_s(0.999) * 1e6}, {"max", r.max_late_s() * 1e6}}}});
  }
  const nlohmann::json j = {{"period_us", period_us}, {"threshold_us", threshold_us}, {"priority", priority},
                            {"started_s", to_seconds(started)}, {"ended_s", to_seconds(ended)},
                            {"duration_s", to_seconds(ended) - to_seconds(started)}, {"warning", warning}, {"cpus", cpus},
                            {"stalls", stalls}};
  if (!warning.empty()) std::fprintf(stderr, "helisim-stall-probe: warning: %s\n", warning.c_str());
  if (out.empty()) {
    std::cout << j.dump(2) << "\n";
  } else {
    std::ofstream f(out);
    f << j.dump(2) << "\n";
    if (!f) {
      std::fprintf(stderr, "helisim-stall-probe: %s: cannot be written\n", out.c_str());
      return 2;
    }
  }
  return 0;
}
