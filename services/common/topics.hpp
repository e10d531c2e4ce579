#pragma once
/// @file topics.hpp
/// Every topic of the simulation in one place: its name, IDL type and QoS, and who publishes it. This is the contract
/// an outside participant (a real sensor, a flight computer) implements to replace a service (the thesis's Fig. 6.3).
///
/// | topic                 | type              | publisher  | QoS                                              |
/// |-----------------------|-------------------|------------|--------------------------------------------------|
/// | helisim/frame_clock   | FrameClock        | dynamics   | reliable, keep last 1, transient local           |
/// | helisim/truth         | VehicleTruth      | dynamics   | reliable, keep last 1024, transient local        |
/// | helisim/sensors       | SensorSample      | sensors    | reliable, keep last 1024, transient local        |
/// | helisim/ranging       | Ranging           | terrain    | reliable, keep last 1024, transient local        |
/// | helisim/actuators     | ActuatorCommand   | controller | reliable, keep last 1024, transient local        |
/// | helisim/environment   | EnvironmentSample | dynamics   | reliable, keep last 1024, transient local        |
/// | helisim/frame_done    | FrameDone         | every one  | reliable, keep last 8 per service (keyed), t. l. |
/// | helisim/health        | ServiceHealth     | every one  | best effort, keep last 1 per service (keyed)     |
///
/// Reliable with 1024 samples (10.24 s) of transient-local writer history: a reader that falls further behind than
/// that loses the oldest samples (in lockstep none can, since no frame advances before every required service
/// finished it), and a recorder restarted within 10 s receives every frame it missed. Over iceoryx shared memory
/// Cyclone serves a late joiner only the durability-service history (1 sample): there a restarted recorder loses the
/// frames it was down for (docs/runtime.md).

#include <cstdlib>

#include "actuators.h"
#include "clock.h"
#include "dds.hpp"
#include "environment.h"
#include "health.h"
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
}  // namespace names

/// Samples of history of the data topics: 10.24 s at 100 Hz; HELISIM_STREAM_HISTORY overrides it (`helisim run --shm`
/// sets 64, well inside the 256 chunks an iceoryx subscriber may hold).
inline int stream_history() {
  const char* v = std::getenv("HELISIM_STREAM_HISTORY");
  const int n = v ? std::atoi(v) : 0;
  return n >= 1 && n <= 100000 ? n : 1024;
}

/// The QoS of each topic (the table above).
struct TopicQos {
  dds::Qos stream, latest, done, health, environment;
  TopicQos() {
    // Transient local: a reader that matches a writer late (discovery is pairwise and takes its time) still gets
    // what was written before, so no service misses frame 0, and a restarted recorder gets back what it missed.
    stream.reliable(std::chrono::milliseconds(200)).keep_last(stream_history()).transient_local();
    latest.reliable(std::chrono::milliseconds(200)).keep_last(1).transient_local();
    // Keyed by service. Kept off shared memory (a deadline of an hour, which no run notices): Cyclone 0.10 leaks
    // the iceoryx chunks of a keyed keep-last reader (TOO_MANY_CHUNKS_HELD_IN_PARALLEL after a minute or two).
    done.reliable(std::chrono::milliseconds(200)).keep_last(8).transient_local().deadline(std::chrono::seconds(3600));
    health.best_effort().keep_last(1).volatile_durability();
    environment.reliable(std::chrono::milliseconds(200)).keep_last(1).transient_local();
  }
};

/// All topics, created on one participant.
struct Topics {
  explicit Topics(const dds::Participant& p)
      : frame_clock(p, names::kFrameClock, &helisim_msg_FrameClock_desc, qos.latest),
        truth(p, names::kTruth, &helisim_msg_VehicleTruth_desc, qos.stream),
        sensors(p, names::kSensors, &helisim_msg_SensorSample_desc, qos.stream),
        ranging(p, names::kRanging, &helisim_msg_Ranging_desc, qos.stream),
        actuators(p, names::kActuators, &helisim_msg_ActuatorCommand_desc, qos.stream),
        environment(p, names::kEnvironment, &helisim_msg_EnvironmentSample_desc, qos.environment),
        frame_done(p, names::kFrameDone, &helisim_msg_FrameDone_desc, qos.done),
        health(p, names::kHealth, &helisim_msg_ServiceHealth_desc, qos.health) {}
  TopicQos qos;
  dds::Topic<helisim_msg_FrameClock> frame_clock;
  dds::Topic<helisim_msg_VehicleTruth> truth;
  dds::Topic<helisim_msg_SensorSample> sensors;
  dds::Topic<helisim_msg_Ranging> ranging;
  dds::Topic<helisim_msg_ActuatorCommand> actuators;
  dds::Topic<helisim_msg_EnvironmentSample> environment;
  dds::Topic<helisim_msg_FrameDone> frame_done;
  dds::Topic<helisim_msg_ServiceHealth> health;
};

}  // namespace helisim::runtime
