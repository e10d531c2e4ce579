#pragma once
/// @file contract_doc.hpp
/// The generated part of docs/contract.md, from the code that implements the contract: the roles (registry.hpp),
/// every topic's name, type, key and QoS (topics.hpp, read back from the DDS QoS objects the services use), and the
/// IDL files. `helisim contract` prints it; tests/runtime/contract_doc_test.py keeps the document equal to it.
#include <dds/dds.h>

#include <fstream>
#include <stdexcept>
#include <sstream>
#include <string>

#include "registry.hpp"
#include "topics.hpp"

namespace helisim::runtime {

namespace detail {

inline std::string duration_text(dds_duration_t d) {
  if (d == DDS_INFINITY) return "infinite";
  std::ostringstream s;
  if (d % DDS_NSECS_IN_SEC == 0)
    s << d / DDS_NSECS_IN_SEC << " s";
  else
    s << d / DDS_NSECS_IN_MSEC << " ms";
  return s.str();
}

/// One QoS as the table's cells: reliability | durability | history | deadline.
inline std::string qos_cells(const dds::Qos& q) {
  std::ostringstream s;
  dds_reliability_kind_t rk;
  dds_duration_t blocking = 0;
  if (dds_qget_reliability(q.get(), &rk, &blocking))
    s << (rk == DDS_RELIABILITY_RELIABLE ? "reliable, max blocking " + duration_text(blocking) : "best effort");
  dds_durability_kind_t dk;
  s << " | ";
  if (dds_qget_durability(q.get(), &dk))
    s << (dk == DDS_DURABILITY_TRANSIENT_LOCAL ? "transient local" : dk == DDS_DURABILITY_VOLATILE ? "volatile" : "other");
  dds_history_kind_t hk;
  int32_t depth = 0;
  s << " | ";
  if (dds_qget_history(q.get(), &hk, &depth))
    s << (hk == DDS_HISTORY_KEEP_LAST ? "keep last " + std::to_string(depth) : "keep all");
  dds_duration_t deadline = DDS_INFINITY;
  dds_qget_deadline(q.get(), &deadline);
  s << " | " << duration_text(deadline);
  return s.str();
}

inline std::string joined(const std::vector<std::string>& names) {
  std::string s;
  for (const auto& n : names) s += (s.empty() ? "" : ", ") + ("`" + n + "`");
  return s.empty() ? "-" : s;
}

}  // namespace detail

/// The generated contract text (markdown); `idl_dir` holds the IDL files.
inline std::string contract_doc(const std::string& idl_dir) {
  std::ostringstream s;
  s << "Contract version **" << helisim_msg_CONTRACT_VERSION
    << "** (`CONTRACT_VERSION` in idl/contract.idl; every participant announces it).\n\n";
  s << "#### Roles\n\n| role | `ServiceId` | reads | writes | a lockstep frame waits for it |\n|---|---|---|---|---|\n";
  const char* ids[] = {"SERVICE_DYNAMICS", "SERVICE_SENSORS", "SERVICE_TERRAIN", "SERVICE_CONTROLLER",
                       "SERVICE_RECORDER"};
  for (const Role& r : roles()) {
    s << "| " << r.name << " | " << ids[r.id] << " (" << r.id << ") | " << detail::joined(r.reads) << " | "
      << detail::joined(r.writes) << " | "
      << (r.wait == LockstepWait::clock      ? "(it is the clock)"
          : r.wait == LockstepWait::frame
              ? (r.answers_with_command ? std::string("actuators(k) (valid or refused)")
                                        : std::string(r.answer).substr(8) + "(k) or frame_done(k)")
              : "frame_done(j) with j >= k - lag (every " + std::to_string(kObserverAckFrames) +
                    "th frame and the last), the last frame frame_done(k)")
      << " |\n";
  }
  s << "\n#### Topics\n\n| topic | type | key | written by | read by | a sample |\n|---|---|---|---|---|---|\n";
  for (const TopicSpec& t : kTopics) {
    std::vector<std::string> writers, readers;
    for (const Role& r : roles()) {
      for (const auto& n : r.writes)
        if (n == t.name) writers.push_back(r.name);
      for (const auto& n : r.reads)
        if (n == t.name) readers.push_back(r.name);
    }
    std::string key;
    for (uint32_t i = 0; i < t.type->m_nkeys; ++i) key += (key.empty() ? "" : ", ") + std::string(t.type->m_keys[i].m_name);
    auto list = [](const std::vector<std::string>& v) {
      std::string out;
      for (const auto& n : v) out += (out.empty() ? "" : ", ") + n;
      return out.empty() ? std::string("-") : out;
    };
    s << "| `" << t.name << "` | `" << t.type->m_typename << "` | " << (key.empty() ? "-" : key) << " | "
      << list(writers) << " | " << list(readers) << " | " << t.what << " |\n";
  }
  s << "\n#### QoS\n\n"
    << "| topic | endpoint | reliability | durability | history | deadline |\n|---|---|---|---|---|---|\n";
  for (const TopicSpec& t : kTopics) {
    dds::Qos writer, reader;
    apply(t.qos, writer, false);
    apply(t.qos, reader, true);
    s << "| `" << t.name << "` | writers | " << detail::qos_cells(writer) << " |\n";
    s << "| `" << t.name << "` | readers | " << detail::qos_cells(reader) << " |\n";
  }
  s << "\nEvery other policy is the DDS default: liveliness automatic with an infinite lease, ownership shared, "
       "destination order by reception timestamp, no partition (the default one), no lifespan, no resource limits, "
       "presentation per instance without coherent or ordered access, no time-based filter.\n";
  s << "\n#### IDL\n";
  for (const char* file : {"stamp.idl", "clock.idl", "contract.idl", "vehicle_state.idl", "sensors.idl", "ranging.idl",
                           "actuators.idl", "environment.idl", "health.idl", "pilot.idl"}) {
    std::ifstream in(idl_dir + "/" + file);
    if (!in) throw std::runtime_error(idl_dir + "/" + file + ": cannot be read");
    std::stringstream text;
    text << in.rdbuf();
    s << "\n`idl/" << file << "`:\n\n```idl\n" << text.str() << "```\n";
  }
  return s.str();
}

}  // namespace helisim::runtime
