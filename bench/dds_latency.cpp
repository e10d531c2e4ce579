// DDS hop latency as the services use it: the helisim RAII layer, the VehicleTruth type (the largest sample of a
// frame), reliable transient-local QoS of services/common/topics.hpp, a waitset wake-up on each side. A ping process
// and a pong process (fork) on one domain; one hop = half a round trip. Prints the median, p99 and max in us.
// Usage: dds_latency [samples=5000] [domain=99] [period_us=0]; run by bench/dds_latency.sh beside Cyclone's ddsperf.
// period_us > 0 paces the pings (10000: the 100 Hz frame), so that both sides sleep between samples as the services
// do; back to back (0) the threads stay awake and a hop costs less.
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "topics.hpp"

namespace {

using Clock = std::chrono::steady_clock;

int pong(int domain, int samples) {
  const helisim::dds::Participant p(domain);
  const helisim::runtime::TopicQos qos;
  const helisim::dds::Topic<helisim_msg_VehicleTruth> ping_topic(p, "bench/ping", &helisim_msg_VehicleTruth_desc, qos.stream);
  const helisim::dds::Topic<helisim_msg_VehicleTruth> pong_topic(p, "bench/pong", &helisim_msg_VehicleTruth_desc, qos.stream);
  const helisim::dds::Reader<helisim_msg_VehicleTruth> in(p, ping_topic, qos.stream);
  const helisim::dds::Writer<helisim_msg_VehicleTruth> out(p, pong_topic, qos.stream);
  helisim::dds::WaitSet ws(p);
  ws.attach(in);
  helisim_msg_VehicleTruth s;
  int echoed = 0;
  const auto give_up = Clock::now() + std::chrono::seconds(60);
  while (echoed < samples && Clock::now() < give_up) {
    ws.wait(std::chrono::milliseconds(100));
    while (in.take(&s, 1) == 1) {
      out.write(s);
      ++echoed;
    }
  }
  return echoed == samples ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  const int samples = argc > 1 ? std::atoi(argv[1]) : 5000;
  const int domain = argc > 2 ? std::atoi(argv[2]) : 99;
  const int period_us = argc > 3 ? std::atoi(argv[3]) : 0;
  const pid_t child = fork();
  if (child == 0) _exit(pong(domain, samples));
  std::vector<double> hop_us;
  {
    const helisim::dds::Participant p(domain);
    const helisim::runtime::TopicQos qos;
    const helisim::dds::Topic<helisim_msg_VehicleTruth> ping_topic(p, "bench/ping", &helisim_msg_VehicleTruth_desc, qos.stream);
    const helisim::dds::Topic<helisim_msg_VehicleTruth> pong_topic(p, "bench/pong", &helisim_msg_VehicleTruth_desc, qos.stream);
    const helisim::dds::Writer<helisim_msg_VehicleTruth> out(p, ping_topic, qos.stream);
    const helisim::dds::Reader<helisim_msg_VehicleTruth> in(p, pong_topic, qos.stream);
    helisim::dds::WaitSet ws(p);
    ws.attach(in);
    const auto deadline = Clock::now() + std::chrono::seconds(20);
    while ((out.matched_readers() < 1 || in.matched_writers() < 1) && Clock::now() < deadline) usleep(10000);
    usleep(200000);  // let the pong side see us too
    helisim_msg_VehicleTruth s{}, back;
    for (int i = 0; i < samples; ++i) {
      s.stamp.frame = static_cast<unsigned long long>(i);
      if (period_us > 0) usleep(static_cast<useconds_t>(period_us));
      const auto t0 = Clock::now();
      out.write(s);
      bool got = false;
      while (!got) {
        if (ws.wait(std::chrono::seconds(2)) == 0) break;
        while (in.take(&back, 1) == 1) got = got || back.stamp.frame == s.stamp.frame;
      }
      if (!got) break;
      hop_us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count() / 2.0);
    }
  }
  int status = 0;
  waitpid(child, &status, 0);
  if (hop_us.size() < static_cast<std::size_t>(samples)) {
    std::fprintf(stderr, "dds_latency: only %zu of %d round trips\n", hop_us.size(), samples);
    return 1;
  }
  std::sort(hop_us.begin(), hop_us.end());
  std::printf("helisim RAII layer, VehicleTruth (%zu bytes), %s, one hop: median %.1f us, p99 %.1f us, max %.1f us (%d samples)\n",
              sizeof(helisim_msg_VehicleTruth), period_us > 0 ? "paced" : "back to back", hop_us[hop_us.size() / 2], hop_us[hop_us.size() * 99 / 100],
              hop_us.back(), samples);
  return 0;
}
