#pragma once
/// @file registry.hpp
/// The roles of a run, once: each role's name, service id, the topics it reads and writes, and how a lockstep frame
/// waits for it. `helisim run` builds its service command lines from it, the dynamics its start-up check and its
/// frame waits, `helisim-contract` the contract's tables. A role is played by its helisim service, by an outside
/// participant (`helisim run --without ROLE`), or by nobody (`--omit ROLE`).
#include <string>
#include <vector>

#include "helisim/realtime/frame_account.hpp"
#include "topics.hpp"

namespace helisim::runtime {

/// How a lockstep frame waits for a role.
enum class LockstepWait {
  clock,     ///< the dynamics: it drives the frames
  frame,     ///< frame k+1 starts once the role has answered frame k: its output sample of frame k is its frame_done
  observer,  ///< frame_done at least every kObserverAckFrames frames and in the last one; frame k waits until the
             ///< newest is at most --observer-lag-frames behind, the last frame until it is frame_done(k)
};

/// An observer (the recorder) acknowledges at least every this many frames (frame_done of every frame k with
/// (k + 1) % kObserverAckFrames == 0, and of the last frame); --observer-lag-frames must be at least this.
inline constexpr int kObserverAckFrames = helisim::realtime::kObserverAckFrames;

struct Role {
  std::string name;            ///< the role, and its service helisim-<name>
  helisim_msg_ServiceId id;    ///< its key in frame_done, health and participant
  /// Topics a participant in the role must read and write (sensors and terrain write frame_done only for a frame
  /// they do not answer; it is in their list so that the writer may exist, and is matched before frame 0).
  std::vector<std::string> reads, writes;
  LockstepWait wait;
  const char* answer;          ///< LockstepWait::frame: the topic whose sample of frame k finishes frame k
  bool answers_with_command;   ///< its answer is the command the frame flies (actuators)
};

/// Every role, in service-id order.
inline const std::vector<Role>& roles() {
  using namespace names;
  static const std::vector<Role> r = {
      {"dynamics", helisim_msg_SERVICE_DYNAMICS, {kSensors, kRanging, kActuators, kFrameDone, kParticipant},
       {kParticipant, kTruth, kFrameClock, kEnvironment, kHealth}, LockstepWait::clock, nullptr, false},
      {"sensors", helisim_msg_SERVICE_SENSORS, {kTruth, kFrameClock}, {kParticipant, kSensors, kFrameDone},
       LockstepWait::frame, kSensors, false},
      {"terrain", helisim_msg_SERVICE_TERRAIN, {kTruth, kFrameClock}, {kParticipant, kRanging, kFrameDone},
       LockstepWait::frame, kRanging, false},
      {"controller", helisim_msg_SERVICE_CONTROLLER, {kSensors, kFrameClock}, {kParticipant, kActuators},
       LockstepWait::frame, kActuators, true},
      {"recorder", helisim_msg_SERVICE_RECORDER,
       {kTruth, kSensors, kRanging, kActuators, kEnvironment, kFrameClock, kFrameDone}, {kParticipant, kFrameDone},
       LockstepWait::observer, nullptr, false},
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
