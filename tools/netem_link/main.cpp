// helisim-netem-link: a user-space impaired link between network namespaces, for kernels without sch_netem (the
// fault campaign, tests/runtime/fault_campaign_test.py). It opens a TUN device named lab0 in each namespace given
// (/run/netns/NAME, entered with setns), gives it its IPv4 address on one /24, and forwards every IP packet read from
// one device to the device whose address is the packet's destination, after:
//   - loss: each packet dropped with probability --loss (Bernoulli, seeded);
//   - delay: held --delay-ms + U(-jitter, +jitter) ms (uniform, seeded), so that packets overtake each other
//     (reordering, as netem's delay with jitter does);
//   - a partition: every packet to or from host --partition dropped for --partition-ms, from --partition-at-s after
//     start, or once that host has sent --partition-after-packets packets (a point in a run whatever its speed), or
//     whenever SIGUSR1 arrives.
// Loss and delay apply to the packets sent by the hosts of --impair-from (netem on those hosts' egress; default
// every host). SIGTERM or SIGINT ends it; the log (--log, JSON) counts every packet by fate and gives the partition's
// start and end (CLOCK_REALTIME [s], the clock of the datasets' receive_wall_time_s). Needs root (CAP_SYS_ADMIN for
// setns, CAP_NET_ADMIN for the devices); exits 3 when it cannot set up, 2 on bad options.
#include <arpa/inet.h>
#include <fcntl.h>
#include <linux/if_tun.h>
#include <net/if.h>
#include <netinet/in.h>
#include <poll.h>
#include <sched.h>
#include <signal.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <queue>
#include <random>
#include <string>
#include <vector>

namespace {

std::atomic<bool> g_stop{false}, g_partition{false};

double now_s(clockid_t clock) {
  timespec t{};
  clock_gettime(clock, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

struct Host {
  std::string name;
  in_addr_t addr = 0;  // network byte order
  int fd = -1;
  bool impaired = true;
};

/// A packet held until `release_s`; `seq` orders arrivals, to count the packets that overtook others.
struct Held {
  double release_s;
  unsigned long long seq;
  int to, from;
  std::size_t slot, length;
};
struct Later {
  bool operator()(const Held& a, const Held& b) const { return a.release_s > b.release_s; }
};

constexpr std::size_t kSlot = 2048;      // > the TUN MTU (1500) with headers
constexpr std::size_t kSlots = 16384;    // packets in flight at once (preallocated)

void fail_setup(const std::string& what) {
  std::fprintf(stderr, "helisim-netem-link: %s: %s\n", what.c_str(), std::strerror(errno));
  std::exit(3);
}

/// The TUN device lab0 in namespace `name`, up with `addr`/`prefix`; lo up there too. Returns its descriptor.
int open_tun(const std::string& name, in_addr_t addr, int prefix) {
  const int self = open("/proc/self/ns/net", O_RDONLY | O_CLOEXEC);
  const std::string path = "/run/netns/" + name;
  const int ns = open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (self < 0 || ns < 0) fail_setup("open " + path);
  if (setns(ns, CLONE_NEWNET) != 0) fail_setup("setns " + path);
  const int fd = open("/dev/net/tun", O_RDWR | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) fail_setup("open /dev/net/tun");
  ifreq ifr{};
  ifr.ifr_flags = IFF_TUN | IFF_NO_PI;
  std::strncpy(ifr.ifr_name, "lab0", IFNAMSIZ - 1);
  if (ioctl(fd, TUNSETIFF, &ifr) != 0) fail_setup("TUNSETIFF lab0 in " + name);
  const int s = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (s < 0) fail_setup("socket");
  auto set_addr = [&](unsigned long request, in_addr_t a, const char* what) {
    ifreq r{};
    std::strncpy(r.ifr_name, "lab0", IFNAMSIZ - 1);
    auto* sin = reinterpret_cast<sockaddr_in*>(&r.ifr_addr);
    sin->sin_family = AF_INET;
    sin->sin_addr.s_addr = a;
    if (ioctl(s, request, &r) != 0) fail_setup(std::string(what) + " lab0 in " + name);
  };
  set_addr(SIOCSIFADDR, addr, "SIOCSIFADDR");
  set_addr(SIOCSIFNETMASK, htonl(prefix == 0 ? 0 : ~0u << (32 - prefix)), "SIOCSIFNETMASK");
  for (const char* dev : {"lab0", "lo"}) {
    ifreq r{};
    std::strncpy(r.ifr_name, dev, IFNAMSIZ - 1);
    if (ioctl(s, SIOCGIFFLAGS, &r) != 0) fail_setup(std::string("SIOCGIFFLAGS ") + dev);
    r.ifr_flags |= IFF_UP | IFF_RUNNING;
    if (ioctl(s, SIOCSIFFLAGS, &r) != 0) fail_setup(std::string("SIOCSIFFLAGS ") + dev);
  }
  close(s);
  if (setns(self, CLONE_NEWNET) != 0) fail_setup("setns back");
  close(ns);
  close(self);
  return fd;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"helisim-netem-link: loss, delay with jitter and a partition between network namespaces (TUN)"};
  std::vector<std::string> host_specs, impair_from;
  unsigned long long partition_after_packets = 0;
  double loss = 0.0, delay_ms = 0.0, jitter_ms = 0.0, partition_ms = 0.0, partition_at_s = -1.0, max_s = 600.0;
  std::string partition, log_path;
  unsigned long long seed = 1;
  int prefix = 24;
  app.add_option("--host", host_specs, "NAME=IPV4: a namespace (/run/netns/NAME) and its lab0 address")->required();
  app.add_option("--prefix-len", prefix, "the lab network's prefix length")->check(CLI::Range(8, 30));
  app.add_option("--loss", loss, "probability that a packet is dropped")->check(CLI::Range(0.0, 1.0));
  app.add_option("--delay-ms", delay_ms, "mean one-way delay [ms]")->check(CLI::Range(0.0, 1000.0));
  app.add_option("--jitter-ms", jitter_ms, "delay spread: uniform in [delay - jitter, delay + jitter] [ms]")
      ->check(CLI::Range(0.0, 1000.0));
  app.add_option("--impair-from", impair_from, "hosts whose sent packets get loss and delay (default: every host)");
  app.add_option("--partition", partition, "host cut off (every packet to or from it dropped) during a partition");
  app.add_option("--partition-ms", partition_ms, "length of a partition [ms]")->check(CLI::Range(0.0, 60000.0));
  app.add_option("--partition-at-s", partition_at_s, "start a partition this long after start [s] (also: SIGUSR1)");
  app.add_option("--partition-after-packets", partition_after_packets,
                 "start a partition once the --partition host has sent this many packets");
  app.add_option("--seed", seed, "seed of the loss and delay draws");
  app.add_option("--log", log_path, "JSON log of the packets' fates, written at exit");
  app.add_option("--max-s", max_s, "exit after this long at the latest [s]")->check(CLI::Range(1.0, 86400.0));
  CLI11_PARSE(app, argc, argv);
  if (jitter_ms > delay_ms) {
    std::fprintf(stderr, "helisim-netem-link: --jitter-ms %g exceeds --delay-ms %g (a delay below 0)\n", jitter_ms,
                 delay_ms);
    return 2;
  }
  if (partition.empty() != (partition_ms <= 0.0) ||
      (partition.empty() && (partition_at_s >= 0.0 || partition_after_packets > 0)) ||
      (partition_at_s >= 0.0 && partition_after_packets > 0)) {
    std::fprintf(stderr, "helisim-netem-link: --partition and --partition-ms (> 0) go together; --partition-at-s or "
                         "--partition-after-packets (one of them) needs them\n");
    return 2;
  }
  std::vector<Host> hosts;
  for (const auto& spec : host_specs) {
    const auto eq = spec.find('=');
    Host h;
    h.name = spec.substr(0, eq);
    if (eq == std::string::npos || h.name.empty() || inet_pton(AF_INET, spec.c_str() + eq + 1, &h.addr) != 1) {
      std::fprintf(stderr, "helisim-netem-link: --host '%s': expected NAME=IPV4\n", spec.c_str());
      return 2;
    }
    hosts.push_back(h);
  }
  auto find_host = [&](const std::string& name) {
    for (std::size_t i = 0; i < hosts.size(); ++i)
      if (hosts[i].name == name) return static_cast<int>(i);
    return -1;
  };
  int cut = -1;
  if (!partition.empty() && (cut = find_host(partition)) < 0) {
    std::fprintf(stderr, "helisim-netem-link: --partition '%s': not one of the --host names\n", partition.c_str());
    return 2;
  }
  if (!impair_from.empty()) {
    for (auto& h : hosts) h.impaired = false;
    for (const auto& n : impair_from) {
      const int i = find_host(n);
      if (i < 0) {
        std::fprintf(stderr, "helisim-netem-link: --impair-from '%s': not one of the --host names\n", n.c_str());
        return 2;
      }
      hosts[static_cast<std::size_t>(i)].impaired = true;
    }
  }
  for (auto& h : hosts) h.fd = open_tun(h.name, h.addr, prefix);

  struct sigaction sa {};
  sa.sa_handler = [](int sig) { (sig == SIGUSR1 ? g_partition : g_stop).store(true); };
  sigemptyset(&sa.sa_mask);
  for (int sig : {SIGTERM, SIGINT, SIGUSR1}) sigaction(sig, &sa, nullptr);  // no SA_RESTART: ppoll wakes

  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<unsigned char> pool(kSlot * kSlots);
  std::vector<std::size_t> free_slots(kSlots);
  for (std::size_t i = 0; i < kSlots; ++i) free_slots[i] = kSlots - 1 - i;
  std::vector<Held> heap_storage;
  heap_storage.reserve(kSlots);
  std::priority_queue<Held, std::vector<Held>, Later> held(Later{}, std::move(heap_storage));
  const std::size_t n = hosts.size();
  std::vector<unsigned long long> last_seq(n * n, 0);  // per (from, to): the newest arrival released
  std::vector<pollfd> fds(n);
  for (std::size_t i = 0; i < n; ++i) fds[i] = {hosts[i].fd, POLLIN, 0};

  unsigned long long received = 0, forwarded = 0, lost = 0, delayed = 0, reordered = 0, cut_packets = 0,
                     unroutable = 0, queue_full = 0, write_errors = 0, seq = 0;
  std::vector<unsigned long long> sent_by(n, 0), cut_by(n, 0);
  nlohmann::json partitions = nlohmann::json::array();
  double cut_until_s = -1.0;
  const double start_s = now_s(CLOCK_MONOTONIC);
  bool scheduled_done = partition_at_s < 0.0 && partition_after_packets == 0;
  std::printf("ready\n");
  std::fflush(stdout);

  auto release = [&](const Held& h) {
    const unsigned char* p = pool.data() + h.slot * kSlot;
    if (write(hosts[static_cast<std::size_t>(h.to)].fd, p, h.length) < 0) ++write_errors;
    else ++forwarded;
    unsigned long long& last = last_seq[static_cast<std::size_t>(h.from) * n + static_cast<std::size_t>(h.to)];
    if (h.seq < last) ++reordered;
    last = std::max(last, h.seq);
    free_slots.push_back(h.slot);
  };

  std::array<unsigned char, kSlot> scratch{};
  while (!g_stop.load()) {
    double now = now_s(CLOCK_MONOTONIC);
    if (now - start_s > max_s) break;
    const bool due = partition_after_packets > 0 ? sent_by[static_cast<std::size_t>(std::max(cut, 0))] >= partition_after_packets
                                                 : now - start_s >= partition_at_s;
    const bool trigger = g_partition.exchange(false) || (!scheduled_done && due);
    if (trigger && cut >= 0) {
      scheduled_done = true;
      cut_until_s = now + 1e-3 * partition_ms;
      const double wall = now_s(CLOCK_REALTIME);
      partitions.push_back({{"host", hosts[static_cast<std::size_t>(cut)].name}, {"start_wall_s", wall},
                            {"end_wall_s", wall + 1e-3 * partition_ms}, {"length_ms", partition_ms}});
      std::fprintf(stderr, "helisim-netem-link: partition of %s for %g ms\n", partition.c_str(), partition_ms);
    }
    while (!held.empty() && held.top().release_s <= now) {
      release(held.top());
      held.pop();
    }
    double wait_s = 0.05;
    if (!held.empty()) wait_s = std::min(wait_s, held.top().release_s - now);
    if (!scheduled_done && partition_at_s >= 0.0) wait_s = std::min(wait_s, start_s + partition_at_s - now);
    wait_s = std::max(wait_s, 0.0);
    timespec timeout{static_cast<time_t>(wait_s), static_cast<long>((wait_s - std::floor(wait_s)) * 1e9)};
    const int ready = ppoll(fds.data(), n, &timeout, nullptr);
    if (ready <= 0) continue;
    now = now_s(CLOCK_MONOTONIC);
    const bool cutting = now < cut_until_s;
    for (std::size_t i = 0; i < n; ++i) {
      if (!(fds[i].revents & POLLIN)) continue;
      for (;;) {  // every packet waiting on this device
        const bool have_slot = !free_slots.empty();
        unsigned char* buf = have_slot ? pool.data() + free_slots.back() * kSlot : scratch.data();
        const ssize_t len = read(hosts[i].fd, buf, kSlot);
        if (len <= 0) break;
        ++received;
        ++sent_by[i];
        if (len < 20 || (buf[0] >> 4) != 4) {
          ++unroutable;
          continue;
        }
        in_addr_t dst;
        std::memcpy(&dst, buf + 16, 4);
        int to = -1;
        for (std::size_t j = 0; j < n; ++j)
          if (hosts[j].addr == dst) to = static_cast<int>(j);
        if (to < 0 || to == static_cast<int>(i)) {
          ++unroutable;
          continue;
        }
        if (cutting && (static_cast<int>(i) == cut || to == cut)) {
          ++cut_packets;
          ++cut_by[i];
          continue;
        }
        const bool impaired = hosts[i].impaired;
        if (impaired && loss > 0.0 && unit(rng) < loss) {
          ++lost;
          continue;
        }
        double d_s = 0.0;
        if (impaired && delay_ms > 0.0) d_s = 1e-3 * (delay_ms + jitter_ms * (2.0 * unit(rng) - 1.0));
        if (!have_slot) {
          ++queue_full;
          continue;
        }
        const std::size_t slot = free_slots.back();
        free_slots.pop_back();
        const Held h{now + d_s, ++seq, to, static_cast<int>(i), slot, static_cast<std::size_t>(len)};
        if (d_s > 0.0) {
          ++delayed;
          held.push(h);
        } else {
          release(h);
        }
      }
    }
  }
  while (!held.empty()) {  // what is in flight still arrives
    release(held.top());
    held.pop();
  }
  nlohmann::json by_host = nlohmann::json::object();
  for (std::size_t i = 0; i < n; ++i) by_host[hosts[i].name] = {{"sent", sent_by[i]}, {"cut", cut_by[i]}};
  const nlohmann::json log = {{"link", "user-space TUN (helisim-netem-link)"},
                              {"seed", seed},
                              {"loss", loss},
                              {"delay_ms", delay_ms},
                              {"jitter_ms", jitter_ms},
                              {"received", received},
                              {"forwarded", forwarded},
                              {"lost", lost},
                              {"delayed", delayed},
                              {"reordered", reordered},
                              {"partition_dropped", cut_packets},
                              {"unroutable", unroutable},
                              {"queue_full", queue_full},
                              {"write_errors", write_errors},
                              {"by_host", by_host},
                              {"partitions", partitions}};
  if (!log_path.empty()) std::ofstream(log_path) << log.dump(2) << "\n";
  for (auto& h : hosts) close(h.fd);
  return 0;
}
