#pragma once
/// @file registry.hpp
/// The roles of a run, once: each role's name, service id, the topics it reads and writes, and how a lockstep frame
/// waits for it. `helisim run` builds its service command lines from it, the dynamics its start-up check and its
/// frame waits, `helisim-contract` the contract's tables. A role is played by its helisim service, by an outside
/// participant (`helisim run --without ROLE`), or by nobody (`--omit ROLE`).
#include <string>
#include <vector>

#include "topics.hpp"

namespace helisim::runtime {

/// How a lockstep frame waits for a role.
enum class LockstepWait {
  clock,     ///< the dynamics: it drives the frames
  frame,     ///< frame k+1 starts once the role has finished frame k
  observer,  ///< the role may finish up to --observer-lag-frames behind; the last frame waits for it
};

struct Role {
  std::string name;            ///< the role, and its service helisim-<name>
  helisim_msg_ServiceId id;    ///< its key in frame_done, health and participant
  std::vector<std::string> reads, writes;  ///< topics a participant in the role must read and write
  LockstepWait wait;
  bool answers_with_command;   ///< its answer is the command the frame flies (actuators)
};

/// Every role, in service-id order.
inline const std::vector<Role>& roles() {
  using namespace names;
  static const std::vector<Role> r = {
      {"dynamics", helisim_msg_SERVICE_DYNAMICS, {kActuators, kFrameDone, kParticipant},
       {kParticipant, kTruth, kFrameClock, kEnvironment, kHealth}, LockstepWait::clock, false},
      {"sensors", helisim_msg_SERVICE_SENSORS, {kTruth, kFrameClock}, {kParticipant, kSensors, kFrameDone},
       LockstepWait::frame, false},
      {"terrain", helisim_msg_SERVICE_TERRAIN, {kTruth, kFrameClock}, {kParticipant, kRanging, kFrameDone},
       LockstepWait::frame, false},
      {"controller", helisim_msg_SERVICE_CONTROLLER, {kSensors, kFrameClock}, {kParticipant, kActuators, kFrameDone},
       LockstepWait::frame, true},
      {"recorder", helisim_msg_SERVICE_RECORDER,
       {kTruth, kSensors, kRanging, kActuators, kEnvironment, kFrameClock, kFrameDone}, {kParticipant, kFrameDone},
       LockstepWait::observer, false},
  };
  return r;
}

/// The role of that name, or nullptr.
inline const Role* find_role(const std::string& name) {
  for (const auto& r : roles())
    if (r.name == name) return &r;
  return nullptr;
}

/// The role of that id (every id has one).
inline const Role& role(int id) {
  for (const auto& r : roles())
    if (r.id == id) return r;
  return roles().front();
}

/// The roles besides the dynamics (those `--without` and `--omit` may name), joined by ", ".
inline std::string participant_role_names() {
  std::string s;
  for (const auto& r : roles())
    if (r.wait != LockstepWait::clock) s += (s.empty() ? "" : ", ") + r.name;
  return s;
}

}  // namespace helisim::runtime
