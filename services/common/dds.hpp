#pragma once
/// @file dds.hpp
/// A thin RAII layer over Cyclone DDS's C API (0.10): participant, topic, writer, reader, waitset, QoS. Services use
/// only this; every entity is deleted with its owner, every call's error is turned into an exception that names it.

#include <dds/dds.h>
#include <dds/ddsc/dds_loan_api.h>
#include <dds/ddsi/ddsi_serdata.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstring>
#include <functional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace helisim::dds {

/// A DDS call failed: which call, and Cyclone's reason.
class Error : public std::runtime_error {
 public:
  Error(const std::string& what, dds_return_t rc)
      : std::runtime_error(what + ": " + dds_strretcode(rc)), code(rc) {}
  dds_return_t code;
};

inline dds_entity_t check(dds_entity_t e, const char* what) {
  if (e < 0) throw Error(what, e);
  return e;
}

/// A participant's identity on the network (the first 12 bytes of its entities' GUIDs).
struct ParticipantKey {
  dds_guid_t guid{};
  bool operator==(const ParticipantKey& o) const { return std::memcmp(guid.v, o.guid.v, sizeof guid.v) == 0; }
};

/// The participants of the endpoints matched with `entity`: its writers' participants when `entity` is a reader
/// (matched publications), its readers' when it is a writer.
inline std::vector<ParticipantKey> matched_participants(dds_entity_t entity, bool reader) {
  dds_instance_handle_t handles[64];
  const dds_return_t n = reader ? dds_get_matched_publications(entity, handles, 64)
                                : dds_get_matched_subscriptions(entity, handles, 64);
  std::vector<ParticipantKey> keys;
  for (dds_return_t i = 0; i < std::min<dds_return_t>(n, 64); ++i) {
    dds_builtintopic_endpoint_t* e = reader ? dds_get_matched_publication_data(entity, handles[i])
                                            : dds_get_matched_subscription_data(entity, handles[i]);
    if (!e) continue;
    keys.push_back({e->participant_key});
    dds_builtintopic_free_endpoint(e);
  }
  return keys;
}

/// The QoS policy named by a DDS policy id (for the incompatible-QoS statuses).
inline const char* qos_policy_name(uint32_t id) {
  switch (id) {
    case DDS_DURABILITY_QOS_POLICY_ID: return "durability";
    case DDS_DEADLINE_QOS_POLICY_ID: return "deadline";
    case DDS_LATENCYBUDGET_QOS_POLICY_ID: return "latency budget";
    case DDS_OWNERSHIP_QOS_POLICY_ID: return "ownership";
    case DDS_LIVELINESS_QOS_POLICY_ID: return "liveliness";
    case DDS_RELIABILITY_QOS_POLICY_ID: return "reliability";
    case DDS_DESTINATIONORDER_QOS_POLICY_ID: return "destination order";
    case DDS_PRESENTATION_QOS_POLICY_ID: return "presentation";
    case DDS_PARTITION_QOS_POLICY_ID: return "partition";
    case DDS_DATA_REPRESENTATION_QOS_POLICY_ID: return "data representation";
    default: return "another policy";
  }
}

/// Owns one DDS entity handle; deleting it deletes its children.
class Entity {
 public:
  Entity() = default;
  explicit Entity(dds_entity_t e) : handle_(e) {}
  Entity(const Entity&) = delete;
  Entity& operator=(const Entity&) = delete;
  Entity(Entity&& o) noexcept : handle_(std::exchange(o.handle_, 0)) {}
  Entity& operator=(Entity&& o) noexcept {
    if (this != &o) {
      reset();
      handle_ = std::exchange(o.handle_, 0);
    }
    return *this;
  }
  ~Entity() { reset(); }
  dds_entity_t get() const { return handle_; }

 private:
  void reset() {
    if (handle_ > 0) dds_delete(handle_);
    handle_ = 0;
  }
  dds_entity_t handle_ = 0;
};

/// QoS of a topic, chosen per topic and documented in idl/README.md.
class Qos {
 public:
  Qos() : qos_(dds_create_qos()) {}
  Qos(const Qos&) = delete;
  Qos& operator=(const Qos&) = delete;
  ~Qos() { dds_delete_qos(qos_); }
  Qos& reliable(std::chrono::milliseconds max_blocking = std::chrono::milliseconds(100)) {
    dds_qset_reliability(qos_, DDS_RELIABILITY_RELIABLE, DDS_MSECS(max_blocking.count()));
    return *this;
  }
  Qos& best_effort() {
    dds_qset_reliability(qos_, DDS_RELIABILITY_BEST_EFFORT, 0);
    return *this;
  }
  /// A finite deadline. Besides its DDS meaning it keeps a topic off iceoryx shared memory (Cyclone 0.10 carries only
  /// topics with an infinite deadline there).
  Qos& deadline(std::chrono::seconds period) {
    dds_qset_deadline(qos_, DDS_SECS(period.count()));
    return *this;
  }
  Qos& keep_last(int depth) {
    dds_qset_history(qos_, DDS_HISTORY_KEEP_LAST, depth);
    return *this;
  }
  Qos& keep_all() {
    dds_qset_history(qos_, DDS_HISTORY_KEEP_ALL, 0);
    return *this;
  }
  Qos& volatile_durability() {
    dds_qset_durability(qos_, DDS_DURABILITY_VOLATILE);
    return *this;
  }
  Qos& transient_local() {
    dds_qset_durability(qos_, DDS_DURABILITY_TRANSIENT_LOCAL);
    return *this;
  }
  Qos& deadline(std::chrono::milliseconds period) {
    dds_qset_deadline(qos_, DDS_MSECS(period.count()));
    return *this;
  }
  /// An infinite deadline, set explicitly (an entity takes the policies it does not set from its topic).
  Qos& no_deadline() {
    dds_qset_deadline(qos_, DDS_INFINITY);
    return *this;
  }
  Qos& liveliness_automatic(std::chrono::milliseconds lease) {
    dds_qset_liveliness(qos_, DDS_LIVELINESS_AUTOMATIC, DDS_MSECS(lease.count()));
    return *this;
  }
  const dds_qos_t* get() const { return qos_; }

 private:
  dds_qos_t* qos_;
};

/// A domain created with an explicit Cyclone configuration (XML text or `file://` URIs, as in CYCLONEDDS_URI).
/// Participants created afterwards on the same domain id join it. Throws Error when Cyclone rejects the
/// configuration (Cyclone prints the offending element and line on stderr).
class Domain {
 public:
  Domain(dds_domainid_t id, const std::string& config)
      : entity_(check(dds_create_domain(id, config.c_str()), "dds_create_domain (configuration rejected)")) {}
  dds_entity_t get() const { return entity_.get(); }

 private:
  Entity entity_;
};

class Participant {
 public:
  explicit Participant(dds_domainid_t domain)
      : entity_(check(dds_create_participant(domain, nullptr, nullptr), "dds_create_participant")) {}
  dds_entity_t get() const { return entity_.get(); }

 private:
  Entity entity_;
};

/// A topic of the IDL type T, whose idlc descriptor is `descriptor`.
template <class T>
class Topic {
 public:
  Topic(const Participant& p, const char* name, const dds_topic_descriptor_t* descriptor, const Qos& qos)
      : entity_(check(dds_create_topic(p.get(), descriptor, name, qos.get(), nullptr), name)), name_(name) {}
  dds_entity_t get() const { return entity_.get(); }
  const std::string& name() const { return name_; }

 private:
  Entity entity_;
  std::string name_;
};

template <class T>
class Writer {
 public:
  Writer(const Participant& p, const Topic<T>& t, const Qos& qos)
      : entity_(check(dds_create_writer(p.get(), t.get(), qos.get(), nullptr), "dds_create_writer")) {}
  /// Publishes one sample; a reliable writer may block up to the QoS's max_blocking_time, then this throws.
  void write(const T& sample) const {
    const dds_return_t rc = dds_write(entity_.get(), &sample);
    if (rc < 0) throw Error("dds_write", rc);
  }
  /// Number of matched readers (for start-up barriers).
  int matched_readers() const {
    dds_publication_matched_status_t s{};
    if (dds_get_publication_matched_status(entity_.get(), &s) < 0) return 0;
    return static_cast<int>(s.current_count);
  }
  /// The participants of the matched readers.
  std::vector<ParticipantKey> reader_participants() const { return matched_participants(entity_.get(), false); }
  /// Readers that requested a QoS this writer does not offer (they never match), and the last policy at fault.
  std::pair<uint32_t, uint32_t> incompatible_qos() const {
    dds_offered_incompatible_qos_status_t s{};
    if (dds_get_offered_incompatible_qos_status(entity_.get(), &s) < 0) return {0, 0};
    return {s.total_count, s.last_policy_id};
  }
  dds_entity_t get() const { return entity_.get(); }

 private:
  Entity entity_;
};

template <class T>
class Reader {
 public:
  Reader(const Participant& p, const Topic<T>& t, const Qos& qos)
      : entity_(check(dds_create_reader(p.get(), t.get(), qos.get(), nullptr), "dds_create_reader")) {}
  /// Takes up to `capacity` samples into `out` (valid data only); returns how many.
  int take(T* out, int capacity) const {
    int taken = 0;
    while (taken < capacity) {
      void* sample = &out[taken];
      dds_sample_info_t info;
      const dds_return_t n = dds_take(entity_.get(), &sample, &info, 1, 1);
      if (n < 0) throw Error("dds_take", n);
      if (n == 0) break;
      if (info.valid_data) ++taken;
    }
    return taken;
  }
  /// Takes one valid sample with its sample info; false when none is waiting.
  bool take(T& out, dds_sample_info_t& info) const {
    for (;;) {
      void* sample = &out;
      const dds_return_t n = dds_take(entity_.get(), &sample, &info, 1, 1);
      if (n < 0) throw Error("dds_take", n);
      if (n == 0) return false;
      if (info.valid_data) return true;
    }
  }
  /// Takes one valid sample like take(), and tells whether it came in the size and encoding a well-formed sample of T
  /// has (`well_formed`). Cyclone deserializes a payload longer than the type (a writer of another struct under this
  /// type name) into its leading fields and drops one that is too short; this refuses the longer one too. The
  /// reference is T's own serialization (the first sample's sertype, Cyclone's default encoding: XCDR1 for helisim's
  /// final types), made once. A sample delivered over shared memory has no serialized form and is of T's size.
  bool take_checked(T& out, dds_sample_info_t& info, bool& well_formed) const {
    for (;;) {
      ddsi_serdata* d = nullptr;
      const dds_return_t n = dds_takecdr(entity_.get(), &d, 1, &info, DDS_ANY_STATE);
      if (n < 0) throw Error("dds_takecdr", n);
      if (n == 0) return false;
      const bool data = info.valid_data && ddsi_serdata_to_sample(d, &out, nullptr, nullptr);
      well_formed = data && (d->iox_chunk != nullptr || encoded_like_reference(d));
      ddsi_serdata_unref(d);
      if (data) return true;
    }
  }
  /// Takes everything waiting and keeps the newest valid sample; false when nothing was waiting.
  bool take_latest(T& latest) const {
    T buffer;
    bool any = false;
    while (take(&buffer, 1) == 1) {
      latest = buffer;
      any = true;
    }
    return any;
  }
  /// Whether Cyclone delivers this reader's samples over iceoryx shared memory.
  bool shared_memory() const { return dds_is_shared_memory_available(entity_.get()); }
  int matched_writers() const {
    dds_subscription_matched_status_t s{};
    if (dds_get_subscription_matched_status(entity_.get(), &s) < 0) return 0;
    return static_cast<int>(s.current_count);
  }
  /// The participants of the matched writers.
  std::vector<ParticipantKey> writer_participants() const { return matched_participants(entity_.get(), true); }
  /// The participant of the matched writer that published a sample (its info's publication_handle); false when that
  /// writer is no longer matched.
  bool writer_participant(dds_instance_handle_t publication, ParticipantKey& key) const {
    dds_builtintopic_endpoint_t* e = dds_get_matched_publication_data(entity_.get(), publication);
    if (!e) return false;
    key.guid = e->participant_key;
    dds_builtintopic_free_endpoint(e);
    return true;
  }
  /// Writers that offered a QoS this reader does not accept (they never match), and the last policy at fault.
  std::pair<uint32_t, uint32_t> incompatible_qos() const {
    dds_requested_incompatible_qos_status_t s{};
    if (dds_get_requested_incompatible_qos_status(entity_.get(), &s) < 0) return {0, 0};
    return {s.total_count, s.last_policy_id};
  }
  dds_entity_t get() const { return entity_.get(); }

 private:
  /// Whether `d` has the size and encoding header of T's own serialization (which is computed once, from `d`'s type).
  bool encoded_like_reference(ddsi_serdata* d) const {
    if (reference_size_ == 0) {
      const T zero{};
      ddsi_serdata* r = ddsi_serdata_from_sample(d->type, SDK_DATA, &zero);
      if (!r) return false;
      reference_size_ = ddsi_serdata_size(r);
      ddsi_serdata_to_ser(r, 0, sizeof reference_header_, reference_header_);
      ddsi_serdata_unref(r);
    }
    unsigned char header[sizeof reference_header_];
    if (ddsi_serdata_size(d) != reference_size_) return false;
    ddsi_serdata_to_ser(d, 0, sizeof header, header);
    return std::memcmp(header, reference_header_, 2) == 0;  // the encoding identifier (RTPS 10.5)
  }
  Entity entity_;
  mutable std::size_t reference_size_ = 0;  ///< T's serialized size (0: not yet known)
  mutable unsigned char reference_header_[4]{};
};

/// Calls `on_data` on Cyclone's delivering thread whenever a reader gets data: the service answers a sample on the
/// thread that received it, with no second thread to wake (half the wake-ups per hop of a waitset). Detached, and
/// every running callback finished, before the destructor returns.
class DataAvailableListener {
 public:
  template <class T>
  DataAvailableListener(const Reader<T>& reader, std::function<void()> on_data)
      : reader_(reader.get()), on_data_(std::move(on_data)), listener_(dds_create_listener(this)) {
    dds_lset_data_available(listener_, [](dds_entity_t, void* self) {
      static_cast<DataAvailableListener*>(self)->on_data_();
    });
    const dds_return_t rc = dds_set_listener(reader_, listener_);
    if (rc < 0) {
      dds_delete_listener(listener_);
      throw Error("dds_set_listener", rc);
    }
  }
  DataAvailableListener(const DataAvailableListener&) = delete;
  DataAvailableListener& operator=(const DataAvailableListener&) = delete;
  ~DataAvailableListener() {
    dds_set_listener(reader_, nullptr);  // waits for a callback in progress
    dds_delete_listener(listener_);
  }

 private:
  dds_entity_t reader_;
  std::function<void()> on_data_;
  dds_listener_t* listener_;
};

/// Waits, with a bound, until any attached reader has data.
class WaitSet {
 public:
  explicit WaitSet(const Participant& p) : entity_(check(dds_create_waitset(p.get()), "dds_create_waitset")) {}
  template <class T>
  void attach(const Reader<T>& r) {
    const dds_entity_t cond = check(dds_create_readcondition(r.get(), DDS_ANY_STATE), "dds_create_readcondition");
    const dds_return_t rc = dds_waitset_attach(entity_.get(), cond, static_cast<dds_attach_t>(cond));
    if (rc < 0) throw Error("dds_waitset_attach", rc);
  }
  /// Blocks at most `timeout`; returns the number of triggered conditions (0 on timeout).
  int wait(std::chrono::nanoseconds timeout) const {
    dds_attach_t triggered[16];
    const dds_return_t n = dds_waitset_wait(entity_.get(), triggered, 16, timeout.count());
    if (n < 0) throw Error("dds_waitset_wait", n);
    return static_cast<int>(n);
  }

 private:
  Entity entity_;
};

}  // namespace helisim::dds
