#pragma once
/// @file topics.hpp
/// Every topic of the simulation in one place: its name, IDL type and QoS. This is the contract an outside participant
/// (a real sensor, a flight computer) implements to play a role (the thesis's Fig. 6.3); who writes and reads each
/// topic is in registry.hpp. docs/contract.md's topic table is generated from both (`helisim-contract --topics`) and
/// a test keeps the two equal.
///
/// Reliable with 1024 samples (10.24 s) of transient-local writer history: a reader that falls further behind than
/// that loses the oldest samples (in lockstep none can, since no frame advances before every required service
/// finished it), and a recorder restarted within 10 s receives every frame it missed. Over iceoryx shared memory
/// Cyclone serves a late joiner only the durability-service history (1 sample) and repairs no lost sample, so
/// `helisim run --shm` keeps the recorder off iceoryx (`--no-shared-memory`, docs/runtime.md).

#include <cstdlib>
#include <optional>

#include "actuators.h"
#include "clock.h"
#include "contract.h"
#include "dds.hpp"
#include "environment.h"
#include "health.h"
#include "pilot.h"
#include "ranging.h"
#include "sensors.h"
#include "vehicle_state.h"

namespace helisim::runtime {

namespace names {
inline constexpr const char* kFrameClock = "helisim/frame_clock";
inline constexpr const char* kTruth = "helisim/truth";
inline constexpr const char* kSensors = "helisim/sensors";
inline constexpr const char* kRanging = "helisim/ranging";
inline constexpr const char* kActuators = "helisim/actuators";
inline constexpr const char* kEnvironment = "helisim/environment";
inline constexpr const char* kFrameDone = "helisim/frame_done";
inline constexpr const char* kHealth = "helisim/health";
inline constexpr const char* kParticipant = "helisim/participant";
inline constexpr const char* kPilot = "helisim/pilot";
}  // namespace names

/// Samples of history of the data topics: 10.24 s at 100 Hz; HELISIM_STREAM_HISTORY overrides it (`helisim run --shm`
/// sets 64, well inside the 256 chunks an iceoryx subscriber may hold).
inline int stream_history() {
  const char* v = std::getenv("HELISIM_STREAM_HISTORY");
  const int n = v ? std::atoi(v) : 0;
  return n >= 1 && n <= 100000 ? n : 1024;
}

/// Every QoS policy helisim sets on a topic's writers and readers; every other policy is the DDS default.
struct QosSpec {
  bool reliable;            ///< reliable, else best effort
  int max_blocking_ms;      ///< reliable: the longest a write blocks on a full history [ms]
  bool transient_local;     ///< transient local, else volatile
  int depth;                ///< keep last `depth` samples per instance; 0: stream_history()
  /// The deadline writers offer [s]; 0: infinite. A finite one keeps a topic off iceoryx shared memory (Cyclone 0.10
  /// carries only topics with an infinite deadline there); the readers of such a topic keep all samples, which keeps
  /// them off it too, and request no deadline, so that a writer offering none still matches.
  int writer_deadline_s;
};

namespace qos_spec {
// Transient local: a reader that matches a writer late (discovery is pairwise and takes its time) still gets what was
// written before, so no service misses frame 0, and a restarted recorder gets back what it missed.
inline constexpr QosSpec kStream{true, 200, true, 0, 0};
inline constexpr QosSpec kLatest{true, 200, true, 1, 0};
// Keyed by service. Kept off shared memory by the writers' deadline of an hour, which no run notices: Cyclone 0.10
// leaks the iceoryx chunks of a keyed keep-last reader (TOO_MANY_CHUNKS_HELD_IN_PARALLEL after a minute or two).
inline constexpr QosSpec kDone{true, 200, true, 8, 3600};
inline constexpr QosSpec kHealth{false, 0, false, 1, 0};
// Keyed by role; one announcement per participant, kept for readers that join later (the dynamics starts last). Off
// shared memory like frame_done: Cyclone 0.10 gives a reader that joins an iceoryx writer late none of its history.
inline constexpr QosSpec kParticipant{true, 200, true, 1, 3600};
}  // namespace qos_spec

/// One topic of the contract.
struct TopicSpec {
  const char* name;
  const dds_topic_descriptor_t* type;
  QosSpec qos;
  const char* what;  ///< one line: what a sample is
};

/// The topics, in the order of the contract's table.
inline constexpr TopicSpec kTopics[] = {
    {names::kParticipant, &helisim_msg_ParticipantAnnouncement_desc, qos_spec::kParticipant,
     "a participant joins: its role, contract version, run id; the dynamics' also the mode, period and safe command"},
    {names::kFrameClock, &helisim_msg_FrameClock_desc, qos_spec::kLatest,
     "frame k has started (after truth(k)); stopping: the last frame"},
    {names::kTruth, &helisim_msg_VehicleTruth_desc, qos_spec::kStream, "the vehicle's state at t_k"},
    {names::kSensors, &helisim_msg_SensorSample_desc, qos_spec::kStream,
     "the sensors' answer to truth(k), and their completion of frame k"},
    {names::kRanging, &helisim_msg_Ranging_desc, qos_spec::kStream,
     "the terrain's answer to truth(k), and its completion of frame k"},
    {names::kActuators, &helisim_msg_ActuatorCommand_desc, qos_spec::kStream,
     "the controller's answer to sensors(k): the command flown over [t_k, t_k+1), and its completion of frame k"},
    {names::kEnvironment, &helisim_msg_EnvironmentSample_desc, qos_spec::kStream, "the air over [t_k, t_k+1)"},
    {names::kFrameDone, &helisim_msg_FrameDone_desc, qos_spec::kDone,
     "the recorder has every frame up to k (every 8th frame and the last); sensors or terrain: no answer to frame k"},
    {names::kHealth, &helisim_msg_ServiceHealth_desc, qos_spec::kHealth,
     "a participant's health, once per 100 frames (every helisim service writes it; optional for others)"},
    {names::kPilot, &helisim_msg_PilotCommand_desc, qos_spec::kStream,
     "helisim-pilot's sticks at clock(k) (optional; a controller started with --pilot-map reads it)"},
};

/// The DDS QoS of a spec: for a topic's writers, or (`reader`) its readers, which request no deadline.
inline void apply(const QosSpec& s, dds::Qos& q, bool reader) {
  if (s.reliable)
    q.reliable(std::chrono::milliseconds(s.max_blocking_ms));
  else
    q.best_effort();
  if (s.transient_local)
    q.transient_local();
  else
    q.volatile_durability();
  if (reader && s.writer_deadline_s > 0)
    q.keep_all().no_deadline();
  else
    q.keep_last(s.depth > 0 ? s.depth : stream_history());
  if (!reader && s.writer_deadline_s > 0) q.deadline(std::chrono::seconds(s.writer_deadline_s));
}

/// The QoS of each topic (qos_spec): `done` and `participant` for those topics' writers, `done_in` and `participant_in`
/// for their readers.
struct TopicQos {
  dds::Qos stream, latest, done, done_in, health, participant, participant_in;
  TopicQos() {
    apply(qos_spec::kStream, stream, false);
    apply(qos_spec::kLatest, latest, false);
    apply(qos_spec::kDone, done, false);
    apply(qos_spec::kDone, done_in, true);
    apply(qos_spec::kHealth, health, false);
    apply(qos_spec::kParticipant, participant, false);
    apply(qos_spec::kParticipant, participant_in, true);
  }
};

/// A topic created on its first use. A participant thereby creates only the topics it reads or writes: under DDS
/// Security a participant may create only those its permissions name (docs/security.md).
template <class T>
class LazyTopic {
 public:
  LazyTopic(const dds::Participant& p, const char* name, const dds_topic_descriptor_t* descriptor, const dds::Qos& qos)
      : p_(p), name_(name), descriptor_(descriptor), qos_(qos) {}
  LazyTopic(const LazyTopic&) = delete;
  LazyTopic& operator=(const LazyTopic&) = delete;
  operator const dds::Topic<T>&() const {
    if (!topic_) topic_.emplace(p_, name_, descriptor_, qos_);
    return *topic_;
  }

 private:
  const dds::Participant& p_;
  const char* name_;
  const dds_topic_descriptor_t* descriptor_;
  const dds::Qos& qos_;
  mutable std::optional<dds::Topic<T>> topic_;
};

/// All topics of one participant, each created when a reader or writer first uses it.
struct Topics {
  explicit Topics(const dds::Participant& p)
      : frame_clock(p, names::kFrameClock, &helisim_msg_FrameClock_desc, qos.latest),
        truth(p, names::kTruth, &helisim_msg_VehicleTruth_desc, qos.stream),
        sensors(p, names::kSensors, &helisim_msg_SensorSample_desc, qos.stream),
        ranging(p, names::kRanging, &helisim_msg_Ranging_desc, qos.stream),
        actuators(p, names::kActuators, &helisim_msg_ActuatorCommand_desc, qos.stream),
        environment(p, names::kEnvironment, &helisim_msg_EnvironmentSample_desc, qos.stream),
        frame_done(p, names::kFrameDone, &helisim_msg_FrameDone_desc, qos.done_in),
        health(p, names::kHealth, &helisim_msg_ServiceHealth_desc, qos.health),
        participant(p, names::kParticipant, &helisim_msg_ParticipantAnnouncement_desc, qos.participant_in),
        pilot(p, names::kPilot, &helisim_msg_PilotCommand_desc, qos.stream) {}
  TopicQos qos;
  LazyTopic<helisim_msg_FrameClock> frame_clock;
  LazyTopic<helisim_msg_VehicleTruth> truth;
  LazyTopic<helisim_msg_SensorSample> sensors;
  LazyTopic<helisim_msg_Ranging> ranging;
  LazyTopic<helisim_msg_ActuatorCommand> actuators;
  LazyTopic<helisim_msg_EnvironmentSample> environment;
  LazyTopic<helisim_msg_FrameDone> frame_done;
  LazyTopic<helisim_msg_ServiceHealth> health;
  LazyTopic<helisim_msg_ParticipantAnnouncement> participant;
  LazyTopic<helisim_msg_PilotCommand> pilot;
};

}  // namespace helisim::runtime
