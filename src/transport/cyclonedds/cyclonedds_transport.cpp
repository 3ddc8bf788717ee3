// csc-teleop — Cyclone DDS backend of the transport seam.
#include "transport/cyclonedds/cyclonedds_transport.hpp"

#include <pthread.h>
#include <semaphore.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <map>
#include <mutex>
#include <set>
#include <stdexcept>
#include <thread>
#include <utility>

#include <dds/dds.h>

#include "csc_msgs.h"  // idlc output (C)
#include "transport/cyclonedds/cyclonedds_qos.hpp"
#include "transport/cyclonedds/wire_decode.hpp"
#include "transport/spsc_ring.hpp"
#include "transport/text_checks.hpp"

namespace csc::transport {

namespace cyclonedds_detail {

namespace {

constexpr int kMaxTakesPerCallback = 1024;  // bound of one take loop

std::string rc_text(dds_return_t rc) { return dds_strretcode(rc); }

[[noreturn]] void fail(const std::string& what, dds_return_t rc) {
  throw std::runtime_error("cyclonedds: " + what + ": " + rc_text(rc));
}

const dds_topic_descriptor_t* descriptor_of(StreamKind k) {
  return k == StreamKind::Composite ? &csc_msg_CompositeSample_desc : &csc_msg_ForceSample_desc;
}

/// Copies at most `max` characters of `s` into the bounded C string `dst` (max + 1 bytes).
template <std::size_t N>
void copy_bounded(char (&dst)[N], const std::string& s) {
  const std::size_t n = std::min(s.size(), N - 1);
  std::memcpy(dst, s.data(), n);
  dst[n] = '\0';
}

template <std::size_t N>
std::string from_bounded(const char (&src)[N]) {
  return std::string(src, strnlen(src, N));
}

/// A sequence over caller-owned storage: Cyclone reads into it without allocating
/// (_release false) and serialises from it.
void bind_sequence(dds_sequence_double& seq, double* storage, std::size_t capacity) {
  seq._maximum = static_cast<std::uint32_t>(capacity);
  seq._length = 0;
  seq._buffer = storage;
  seq._release = false;
}

std::vector<CycloneDdsEndpoint> endpoints_of(dds_entity_t entity, bool writer) {
  std::vector<CycloneDdsEndpoint> out;
  if (entity <= 0) return out;
  dds_instance_handle_t handles[64];
  const dds_return_t n = writer ? dds_get_matched_subscriptions(entity, handles, 64)
                                : dds_get_matched_publications(entity, handles, 64);
  if (n <= 0) return out;
  for (dds_return_t i = 0; i < std::min<dds_return_t>(n, 64); ++i) {
    dds_builtintopic_endpoint_t* ep = writer ? dds_get_matched_subscription_data(entity, handles[i])
                                             : dds_get_matched_publication_data(entity, handles[i]);
    if (ep == nullptr) continue;
    CycloneDdsEndpoint e;
    e.guid = guid_text(ep->key);
    e.participant_guid = guid_text(ep->participant_key);
    e.topic = ep->topic_name ? ep->topic_name : "";
    e.type = ep->type_name ? ep->type_name : "";
    dds_builtintopic_free_endpoint(ep);
    out.push_back(std::move(e));
  }
  return out;
}

int matched_readers(dds_entity_t w) {
  dds_publication_matched_status_t st{};
  if (w <= 0 || dds_get_publication_matched_status(w, &st) != DDS_RETCODE_OK) return 0;
  return static_cast<int>(st.current_count);
}

int matched_writers(dds_entity_t r) {
  dds_subscription_matched_status_t st{};
  if (r <= 0 || dds_get_subscription_matched_status(r, &st) != DDS_RETCODE_OK) return 0;
  return static_cast<int>(st.current_count);
}

bool apply_priority(std::thread& t, int priority) noexcept {
  sched_param sp{};
  sp.sched_priority = priority;
  return pthread_setschedparam(t.native_handle(), priority > 0 ? SCHED_FIFO : SCHED_OTHER, &sp) == 0;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Core: the domain instance, its participant, the DDS publisher/subscriber (partition), topics,
// discovery bookkeeping and the sender thread.

struct Core {
  NetworkSettings settings;
  std::string name;
  int participant_index = -1;
  dds_domainid_t local_domain = 0;
  std::string xml;
  std::int64_t created_ns = 0;
  dds_entity_t domain = 0;
  dds_entity_t participant = 0;
  dds_entity_t publisher = 0;
  dds_entity_t subscriber = 0;
  dds_entity_t participant_reader = 0;  // builtin DCPSParticipant
  std::string guid;

  mutable std::mutex peers_mu;
  std::vector<CycloneDdsPeer> peers;

  struct TopicEntry {
    dds_entity_t topic = 0;
    const dds_topic_descriptor_t* desc = nullptr;
    int refs = 0;
  };
  std::mutex topics_mu;
  std::map<std::string, TopicEntry> topics;

  // One sender thread per participant drains every publisher's ring; the loop wakes it with
  // an event count (a publish posts only when the sender announced it is going to sleep).
  std::mutex senders_mu;  // sender thread and (un)registration only, never the RT loop
  std::set<PublisherImpl*> senders;
  int sender_priority = 0;
  std::thread tx;
  sem_t tx_wake{};
  bool tx_sem_ready = false;
  std::atomic<bool> tx_sleeping{false};
  std::atomic<bool> tx_stop{false};

  void notify_sender() noexcept {
    if (tx_sleeping.exchange(false, std::memory_order_acq_rel)) sem_post(&tx_wake);
  }
  void start_sender();  // with senders_mu held
  void stop_sender() noexcept;
  void run_sender() noexcept;

  Core(const NetworkSettings& s, const std::string& participant_name)
      : settings(s), name(participant_name) {
    validate(settings);
    try {
      create_domain();
      Qos pq(dds_create_qos());
      dds_qset_entity_name(pq.get(), name.c_str());
      participant = dds_create_participant(local_domain, pq.get(), nullptr);
      if (participant < 0 && settings.security.enabled())
        throw SecurityRefused("cyclonedds: DDS-Security refused the credentials of participant '" + name +
                              "' on domain " + std::to_string(settings.domain) + " (" + settings.security.describe() +
                              "): " + rc_text(participant) + "; Cyclone DDS's security plugins log the reason above");
      if (participant < 0) fail("cannot create participant '" + name + "'", participant);
      created_ns = monotonic_ns();
      dds_guid_t g{};
      if (dds_get_guid(participant, &g) == DDS_RETCODE_OK) guid = guid_text(g);
      publisher = dds_create_publisher(participant, partition_qos(settings.partition).get(), nullptr);
      if (publisher < 0) fail("cannot create publisher for partition '" + settings.partition + "'", publisher);
      subscriber = dds_create_subscriber(participant, partition_qos(settings.partition).get(), nullptr);
      if (subscriber < 0) fail("cannot create subscriber for partition '" + settings.partition + "'", subscriber);
      dds_listener_t* l = dds_create_listener(this);
      dds_lset_data_available(l, &Core::on_participant_data);
      participant_reader = dds_create_reader(participant, DDS_BUILTIN_TOPIC_DCPSPARTICIPANT, nullptr, l);
      dds_delete_listener(l);
      if (participant_reader < 0) fail("cannot read the DCPSParticipant builtin topic", participant_reader);
    } catch (...) {
      destroy();
      throw;
    }
  }

  ~Core() {
    stop_sender();
    destroy();
  }
  Core(const Core&) = delete;
  Core& operator=(const Core&) = delete;

  /// Lowest free participant index, then the domain with the confined configuration; an index
  /// taken meanwhile by another process makes dds_create_domain fail: try the next one.
  void create_domain() {
    dds_return_t last = DDS_RETCODE_OK;
    for (int first = 0; first < kParticipantIndexRange;) {
      const int idx = acquire_participant_index(settings.domain, first);
      if (idx < 0) break;
      const std::string x = config_xml(settings, idx);
      // Cyclone 0.10's access control matches the governance and permissions domains against
      // the *local* domain id, not Discovery/ExternalDomainId: a secured participant's local
      // domain is the trial's (so one secured participant per domain and process).
      const bool secured = settings.security.enabled();
      const dds_domainid_t local =
          secured ? static_cast<dds_domainid_t>(settings.domain) : next_local_domain_id();
      const dds_entity_t d = dds_create_domain(local, x.c_str());
      if (d < 0 && secured && d == DDS_RETCODE_PRECONDITION_NOT_MET) {
        release_participant_index(settings.domain, idx);
        throw std::runtime_error("cyclonedds: a secured participant of domain " + std::to_string(settings.domain) +
                                 " exists in this process already (one per domain and process)");
      }
      if (d >= 0) {
        participant_index = idx;
        local_domain = local;
        xml = x;
        domain = d;
        return;
      }
      release_participant_index(settings.domain, idx);
      last = d;
      first = idx + 1;
    }
    throw std::runtime_error(
        "cyclonedds: no free participant index in 0.." + std::to_string(kParticipantIndexRange - 1) +
        " for domain " + std::to_string(settings.domain) + " (ports in use by other participants)" +
        (last != DDS_RETCODE_OK ? ", last error: " + rc_text(last) : std::string()));
  }

  void destroy() noexcept {
    if (domain > 0) dds_delete(domain);  // participant, endpoints, listeners: all of it
    domain = participant = publisher = subscriber = participant_reader = 0;
    if (participant_index >= 0) release_participant_index(settings.domain, participant_index);
    participant_index = -1;
  }

  static void on_participant_data(dds_entity_t rd, void* arg) {
    static_cast<Core*>(arg)->take_participants(rd);
  }

  void take_participants(dds_entity_t rd) {
    constexpr int kBatch = 16;
    for (int round = 0; round < kMaxTakesPerCallback / kBatch; ++round) {
      void* buf[kBatch] = {};
      dds_sample_info_t info[kBatch];
      const dds_return_t n = dds_take(rd, buf, info, kBatch, kBatch);
      if (n <= 0) break;
      const std::int64_t now = monotonic_ns();
      {
        std::lock_guard<std::mutex> lock(peers_mu);
        for (dds_return_t i = 0; i < n; ++i) {
          const auto* p = static_cast<const dds_builtintopic_participant_t*>(buf[i]);
          const std::string g = guid_text(p->key);
          if (g == guid) continue;  // ourselves
          auto it = std::find_if(peers.begin(), peers.end(),
                                 [&](const CycloneDdsPeer& x) { return x.guid == g; });
          const bool alive = info[i].instance_state == DDS_IST_ALIVE;
          if (it == peers.end()) {
            if (!alive) continue;
            peers.emplace_back();
            it = std::prev(peers.end());
            it->guid = g;
            it->discovered_ns = now;
          }
          it->alive = alive;
          char* nm = nullptr;
          if (info[i].valid_data && p->qos != nullptr && dds_qget_entity_name(p->qos, &nm) && nm) {
            it->name = nm;
            dds_free(nm);
          }
        }
      }
      dds_return_loan(rd, buf, n);
      if (n < kBatch) break;
    }
  }

  /// Topic `topic_name` of `desc` (created on first use); throws on a type clash.
  dds_entity_t acquire_topic(const std::string& topic_name, const dds_topic_descriptor_t* desc) {
    std::lock_guard<std::mutex> lock(topics_mu);
    auto it = topics.find(topic_name);
    if (it != topics.end()) {
      if (it->second.desc != desc)
        throw std::invalid_argument("cyclonedds: topic '" + topic_name + "' already carries " +
                                    it->second.desc->m_typename + ", not " + desc->m_typename);
      ++it->second.refs;
      return it->second.topic;
    }
    const dds_entity_t t = dds_create_topic(participant, desc, topic_name.c_str(), nullptr, nullptr);
    if (t < 0) fail("cannot create topic '" + topic_name + "'", t);
    topics[topic_name] = TopicEntry{t, desc, 1};
    return t;
  }

  void release_topic(const std::string& topic_name) noexcept {
    std::lock_guard<std::mutex> lock(topics_mu);
    auto it = topics.find(topic_name);
    if (it == topics.end()) return;
    if (--it->second.refs > 0) return;
    dds_delete(it->second.topic);
    topics.erase(it);
  }
};

namespace {

void check_spec(const TopicSpec& spec) {
  if (spec.topic.empty()) throw std::invalid_argument("cyclonedds: empty topic name");
  for (const std::string* n : {&spec.node, &spec.instance})
    if (n->size() > kNodeNameMax)
      throw std::invalid_argument("cyclonedds: node name '" + *n + "' is longer than " +
                                  std::to_string(kNodeNameMax) + " characters");
}

void to_wire(const Sample& s, csc_msg_Header& h) {
  h.source = s.h.source;
  h.fingerprint = s.h.fingerprint;
  h.incarnation = s.h.incarnation;
  h.seq = s.h.seq;
  h.stamp_ns = s.h.stamp_ns;
  h.echo_stamp_ns = s.h.echo_stamp_ns;
  h.echo_hold_ns = s.h.echo_hold_ns;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Publisher: RT loop → SpscRing → sender thread → dds_write.

struct PublisherImpl {
  std::shared_ptr<Core> core;
  TopicSpec spec;
  SpscRing<Sample> ring;
  dds_entity_t topic = 0;
  dds_entity_t writer = 0;
  // Sender-thread buffers: the wire structs point into these arrays.
  csc_msg_CompositeSample composite{};
  csc_msg_ForceSample force{};
  double primary[kMaxPrimary] = {};
  double state[kMaxState] = {};
  alignas(64) std::atomic<std::uint64_t> dropped{0};   // RT side
  std::atomic<std::uint64_t> rejected{0};              // RT side
  alignas(64) std::atomic<std::uint64_t> written{0};   // sender side
  std::atomic<std::uint64_t> write_errors{0};          // sender side

  PublisherImpl(std::shared_ptr<Core> c, const TopicSpec& s)
      : core(std::move(c)), spec(s), ring(s.queue_capacity) {
    check_spec(spec);
    copy_bounded(composite.node, spec.node);  // the instance key: one instance per writer
    bind_sequence(composite.s, primary, kMaxPrimary);
    bind_sequence(composite.state, state, kMaxState);
    copy_bounded(force.node, spec.node);
    bind_sequence(force.f, primary, kMaxPrimary);
    try {
      topic = core->acquire_topic(spec.topic, descriptor_of(spec.kind));
      writer = dds_create_writer(core->publisher, topic, stream_qos().get(), nullptr);
      if (writer < 0) fail("cannot create writer on '" + spec.topic + "'", writer);
      std::lock_guard<std::mutex> lock(core->senders_mu);
      core->senders.insert(this);
      core->start_sender();
    } catch (...) {
      teardown();
      throw;
    }
  }

  ~PublisherImpl() { teardown(); }
  PublisherImpl(const PublisherImpl&) = delete;
  PublisherImpl& operator=(const PublisherImpl&) = delete;

  void teardown() noexcept {
    {
      std::lock_guard<std::mutex> lock(core->senders_mu);  // waits for a drain in progress
      core->senders.erase(this);
    }
    if (writer > 0) dds_delete(writer);
    writer = 0;
    if (topic > 0) core->release_topic(spec.topic);
    topic = 0;
  }

  bool publish(const Sample& s) noexcept {
    const bool fits = spec.kind == StreamKind::Composite
                          ? s.n <= kMaxPrimary && s.n_extra <= kMaxState &&
                                std::size_t{s.n} + s.n_extra <= kMaxValues
                          : s.n <= kMaxPrimary && s.n_extra == 0;
    if (!fits) {
      rejected.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    if (!ring.push(s)) {
      dropped.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    core->notify_sender();
    return true;
  }

  bool drain() noexcept {
    Sample s;
    bool any = false;
    while (ring.pop(s)) {
      send(s);
      any = true;
    }
    return any;
  }

  void send(const Sample& s) noexcept {
    dds_return_t rc;
    std::copy_n(s.v, s.n, primary);
    if (spec.kind == StreamKind::Composite) {
      to_wire(s, composite.h);
      std::copy_n(s.v + s.n, s.n_extra, state);
      composite.s._length = s.n;
      composite.state._length = s.n_extra;
      rc = dds_write(writer, &composite);
    } else {
      to_wire(s, force.h);
      force.f._length = s.n;
      rc = dds_write(writer, &force);
    }
    (rc == DDS_RETCODE_OK ? written : write_errors).fetch_add(1, std::memory_order_relaxed);
  }
};

void Core::start_sender() {
  if (tx.joinable()) return;
  if (sem_init(&tx_wake, 0, 0) != 0) throw std::runtime_error("cyclonedds: sem_init failed");
  tx_sem_ready = true;
  tx_stop.store(false);
  tx = std::thread([this] { run_sender(); });
  if (sender_priority > 0) apply_priority(tx, sender_priority);
}

void Core::stop_sender() noexcept {
  if (!tx.joinable()) return;
  tx_stop.store(true, std::memory_order_release);
  sem_post(&tx_wake);
  tx.join();
  if (tx_sem_ready) sem_destroy(&tx_wake);
  tx_sem_ready = false;
}

void Core::run_sender() noexcept {
  pthread_setname_np(pthread_self(), "csc-cyc-tx");
  auto drain_all = [this] {
    bool any = false;
    std::lock_guard<std::mutex> lock(senders_mu);
    for (auto* p : senders) any = p->drain() || any;
    return any;
  };
  auto any_queued = [this] {
    std::lock_guard<std::mutex> lock(senders_mu);
    for (auto* p : senders)
      if (p->ring.size() > 0) return true;
    return false;
  };
  while (!tx_stop.load(std::memory_order_acquire)) {
    drain_all();
    tx_sleeping.store(true, std::memory_order_seq_cst);
    if (any_queued() && tx_sleeping.exchange(false, std::memory_order_acq_rel)) continue;
    // Either nothing is queued, or a publisher took the flag and posts: wait for that post.
    while (sem_wait(&tx_wake) != 0 && errno == EINTR) {
    }
  }
  drain_all();
}

// ---------------------------------------------------------------------------------------------
// Subscriber: Cyclone receive thread (data-available listener) → take → Sample (arrival_ns)
// → SpscRing → RT loop.

struct SubscriberImpl {
  std::shared_ptr<Core> core;
  TopicSpec spec;
  SpscRing<Sample> ring;
  dds_entity_t topic = 0;
  dds_entity_t reader = 0;
  // Data from several proxy writers (and local writers, inside their dds_write) may arrive on
  // different threads: the mutex keeps the ring single-producer.
  std::mutex take_mu;
  csc_msg_CompositeSample composite{};
  csc_msg_ForceSample force{};
  double primary[kMaxPrimary] = {};
  double state[kMaxState] = {};
  alignas(64) std::atomic<std::uint64_t> dropped{0};
  std::atomic<std::uint64_t> rejected{0};
  std::atomic<std::uint64_t> received{0};
  std::atomic<std::uint64_t> foreign{0};  // valid samples of instances other than spec.instance
  // Distinct instance handles seen (under take_mu; bounded like the reader's instance limit).
  std::array<dds_instance_handle_t, static_cast<std::size_t>(kStreamInstances)> seen{};
  int n_seen = 0;

  SubscriberImpl(std::shared_ptr<Core> c, const TopicSpec& s)
      : core(std::move(c)), spec(s), ring(s.queue_capacity) {
    check_spec(spec);
    bind_sequence(composite.s, primary, kMaxPrimary);
    bind_sequence(composite.state, state, kMaxState);
    bind_sequence(force.f, primary, kMaxPrimary);
    try {
      topic = core->acquire_topic(spec.topic, descriptor_of(spec.kind));
      dds_listener_t* l = dds_create_listener(this);
      dds_lset_data_available(l, &SubscriberImpl::on_data);
      reader = dds_create_reader(core->subscriber, topic, stream_qos().get(), l);
      dds_delete_listener(l);
      if (reader < 0) fail("cannot create reader on '" + spec.topic + "'", reader);
    } catch (...) {
      teardown();
      throw;
    }
  }

  ~SubscriberImpl() { teardown(); }
  SubscriberImpl(const SubscriberImpl&) = delete;
  SubscriberImpl& operator=(const SubscriberImpl&) = delete;

  void teardown() noexcept {
    // dds_delete waits for a listener call in progress: none runs once it returns.
    if (reader > 0) dds_delete(reader);
    reader = 0;
    if (topic > 0) core->release_topic(spec.topic);
    topic = 0;
  }

  static void on_data(dds_entity_t rd, void* arg) { static_cast<SubscriberImpl*>(arg)->take_all(rd); }

  /// Records `h` among the instances seen (with take_mu held).
  void note_instance(dds_instance_handle_t h) noexcept {
    for (int i = 0; i < n_seen; ++i)
      if (seen[static_cast<std::size_t>(i)] == h) return;
    if (n_seen < static_cast<int>(seen.size())) seen[static_cast<std::size_t>(n_seen++)] = h;
  }

  void take_all(dds_entity_t rd) noexcept {
    std::lock_guard<std::mutex> lock(take_mu);
    const bool is_composite = spec.kind == StreamKind::Composite;
    void* data[1] = {is_composite ? static_cast<void*>(&composite) : static_cast<void*>(&force)};
    dds_sample_info_t info;
    for (int i = 0; i < kMaxTakesPerCallback; ++i) {
      if (dds_take(rd, data, &info, 1, 1) != 1) break;
      const std::int64_t now = monotonic_ns();
      if (!info.valid_data) continue;
      received.fetch_add(1, std::memory_order_relaxed);
      note_instance(info.instance_handle);
      // The key (writer node) selects the instance; the loop never sees another writer's.
      // wire_decode.hpp: the same code the received-sample fuzz target runs.
      Sample s;
      const Decoded d = is_composite ? decode(composite, spec.instance, s) : decode(force, spec.instance, s);
      if (d == Decoded::Foreign) {
        foreign.fetch_add(1, std::memory_order_relaxed);
        continue;
      }
      if (d == Decoded::Rejected) {
        rejected.fetch_add(1, std::memory_order_relaxed);
        continue;
      }
      s.arrival_ns = now;
      if (!ring.push(s)) dropped.fetch_add(1, std::memory_order_relaxed);
    }
  }
};

// ---------------------------------------------------------------------------------------------
// Control channel: writers and readers on "csc_status" / "csc_command", one waitset thread.

namespace {

using StatusHandler = std::function<void(const NodeStatus&, std::int64_t)>;
using CommandHandler = std::function<void(const TrialCommand&, std::int64_t)>;

void to_wire(const NodeStatus& s, const std::string& default_node, csc_msg_NodeStatus& m,
             double (&position)[kMaxPosition]) {
  copy_bounded(m.node, s.node.empty() ? default_node : s.node);
  copy_bounded(m.role, s.role);
  m.fingerprint = s.fingerprint;
  m.incarnation = s.incarnation;
  m.state = static_cast<std::uint8_t>(s.state);
  m.stamp_ns = s.stamp_ns;
  m.trial_time_s = s.trial_time_s;
  m.ticks = s.ticks;
  m.overruns = s.overruns;
  m.rate_hz = s.rate_hz;
  m.period_error_p99_us = s.period_error_p99_us;
  m.latency_ms = s.latency_ms;
  const std::size_t np = std::min(s.position.size(), kMaxPosition);
  std::copy_n(s.position.data(), np, position);
  bind_sequence(m.position, position, kMaxPosition);
  m.position._length = static_cast<std::uint32_t>(np);
  copy_bounded(m.message, s.message);
}

NodeStatus from_wire(const csc_msg_NodeStatus& m) {
  NodeStatus s;
  s.node = from_bounded(m.node);
  s.role = from_bounded(m.role);
  s.fingerprint = m.fingerprint;
  s.incarnation = m.incarnation;
  s.state = static_cast<NodeState>(m.state);
  s.stamp_ns = m.stamp_ns;
  s.trial_time_s = m.trial_time_s;
  s.ticks = m.ticks;
  s.overruns = m.overruns;
  s.rate_hz = m.rate_hz;
  s.period_error_p99_us = m.period_error_p99_us;
  s.latency_ms = m.latency_ms;
  const std::size_t np = std::min<std::size_t>(m.position._length, kMaxPosition);
  s.position.assign(m.position._buffer, m.position._buffer + np);
  s.message = from_bounded(m.message);
  sanitize(s);  // peer text: bounded, no control characters (text_checks.hpp)
  return s;
}

void to_wire(const TrialCommand& c, const std::string& default_from, csc_msg_TrialCommand& m) {
  copy_bounded(m.from, c.from.empty() ? default_from : c.from);
  m.kind = static_cast<std::uint8_t>(c.kind);
  m.fingerprint = c.fingerprint;
  m.stamp_ns = c.stamp_ns;
  m.start_delay_ns = c.start_delay_ns;
  copy_bounded(m.reason, c.reason);
}

TrialCommand from_wire(const csc_msg_TrialCommand& m) {
  TrialCommand c;
  c.from = from_bounded(m.from);
  c.kind = static_cast<CommandKind>(m.kind);
  c.fingerprint = m.fingerprint;
  c.stamp_ns = m.stamp_ns;
  c.start_delay_ns = m.start_delay_ns;
  c.reason = from_bounded(m.reason);
  sanitize(c);  // peer text: bounded, no control characters (text_checks.hpp)
  return c;
}

template <typename Handler>
class HandlerSlot {
 public:
  void set(Handler h) {
    auto p = h ? std::make_shared<const Handler>(std::move(h)) : nullptr;
    std::lock_guard<std::mutex> lock(mu_);
    h_ = std::move(p);
  }
  std::shared_ptr<const Handler> get() const {
    std::lock_guard<std::mutex> lock(mu_);
    return h_;
  }

 private:
  mutable std::mutex mu_;
  std::shared_ptr<const Handler> h_;
};

}  // namespace

struct ControlImpl {
  std::shared_ptr<Core> core;
  std::string node;
  HandlerSlot<StatusHandler> status_handler;
  HandlerSlot<CommandHandler> command_handler;
  dds_entity_t status_topic = 0, command_topic = 0;
  dds_entity_t status_writer = 0, command_writer = 0;
  dds_entity_t status_reader = 0, command_reader = 0;
  dds_entity_t waitset = 0, guard = 0;
  std::thread thread;
  std::atomic<bool> stop{false};
  // Receive buffers (channel thread only).
  csc_msg_NodeStatus rx_status{};
  double rx_position[kMaxPosition] = {};
  csc_msg_TrialCommand rx_command{};

  ControlImpl(std::shared_ptr<Core> c, const std::string& n) : core(std::move(c)), node(n) {
    if (node.size() > kNodeNameMax)
      throw std::invalid_argument("cyclonedds: node name '" + node + "' is longer than " +
                                  std::to_string(kNodeNameMax) + " characters");
    bind_sequence(rx_status.position, rx_position, kMaxPosition);
    try {
      status_topic = core->acquire_topic(kStatusTopic, &csc_msg_NodeStatus_desc);
      command_topic = core->acquire_topic(kCommandTopic, &csc_msg_TrialCommand_desc);
      const Qos sq = control_qos(kStatusDepth, kStatusInstances);
      const Qos srq = control_qos(kStatusReaderDepth, kStatusInstances);
      const Qos cq = control_qos(kCommandDepth, 1);
      status_writer = dds_create_writer(core->publisher, status_topic, sq.get(), nullptr);
      command_writer = dds_create_writer(core->publisher, command_topic, cq.get(), nullptr);
      status_reader = dds_create_reader(core->subscriber, status_topic, srq.get(), nullptr);
      command_reader = dds_create_reader(core->subscriber, command_topic, cq.get(), nullptr);
      for (dds_entity_t e : {status_writer, command_writer, status_reader, command_reader})
        if (e < 0) fail("cannot create the control endpoints", e);
      waitset = dds_create_waitset(core->participant);
      if (waitset < 0) fail("cannot create a waitset", waitset);
      guard = dds_create_guardcondition(core->participant);
      if (guard < 0) fail("cannot create a guard condition", guard);
      const dds_entity_t rs = dds_create_readcondition(status_reader, DDS_ANY_STATE);
      const dds_entity_t rc = dds_create_readcondition(command_reader, DDS_ANY_STATE);
      if (rs < 0 || rc < 0) fail("cannot create read conditions", rs < 0 ? rs : rc);
      dds_return_t r = dds_waitset_attach(waitset, guard, 0);
      if (r == DDS_RETCODE_OK) r = dds_waitset_attach(waitset, rs, 1);
      if (r == DDS_RETCODE_OK) r = dds_waitset_attach(waitset, rc, 2);
      if (r != DDS_RETCODE_OK) fail("cannot attach to the waitset", r);
      thread = std::thread([this] { run(); });
    } catch (...) {
      teardown();
      throw;
    }
  }

  ~ControlImpl() { teardown(); }
  ControlImpl(const ControlImpl&) = delete;
  ControlImpl& operator=(const ControlImpl&) = delete;

  void teardown() noexcept {
    if (thread.joinable()) {
      stop.store(true, std::memory_order_release);
      dds_set_guardcondition(guard, true);
      thread.join();
    }
    if (waitset > 0) dds_delete(waitset);
    if (guard > 0) dds_delete(guard);
    waitset = guard = 0;
    // Deleting a reader deletes its read conditions.
    for (dds_entity_t* e : {&status_reader, &command_reader, &status_writer, &command_writer}) {
      if (*e > 0) dds_delete(*e);
      *e = 0;
    }
    if (status_topic > 0) core->release_topic(kStatusTopic);
    if (command_topic > 0) core->release_topic(kCommandTopic);
    status_topic = command_topic = 0;
  }

  void run() noexcept {
    pthread_setname_np(pthread_self(), "csc-cyc-ctl");
    while (!stop.load(std::memory_order_acquire)) {
      dds_attach_t xs[3];
      (void)dds_waitset_wait(waitset, xs, 3, DDS_SECS(1));
      if (stop.load(std::memory_order_acquire)) break;
      take_status();
      take_commands();
    }
  }

  void take_status() noexcept {
    void* data[1] = {&rx_status};
    dds_sample_info_t info;
    for (int i = 0; i < kMaxTakesPerCallback; ++i) {
      if (dds_take(status_reader, data, &info, 1, 1) != 1) break;
      const std::int64_t now = monotonic_ns();
      if (!info.valid_data) continue;
      if (auto h = status_handler.get()) {
        try {
          (*h)(from_wire(rx_status), now);
        } catch (...) {
          // A throwing handler must not end the channel's thread.
        }
      }
    }
  }

  void take_commands() noexcept {
    void* data[1] = {&rx_command};
    dds_sample_info_t info;
    for (int i = 0; i < kMaxTakesPerCallback; ++i) {
      if (dds_take(command_reader, data, &info, 1, 1) != 1) break;
      const std::int64_t now = monotonic_ns();
      if (!info.valid_data) continue;
      if (auto h = command_handler.get()) {
        try {
          (*h)(from_wire(rx_command), now);
        } catch (...) {
        }
      }
    }
  }
};

}  // namespace cyclonedds_detail

using cyclonedds_detail::Core;

// --- CycloneDdsPublisher ---------------------------------------------------------------------
CycloneDdsPublisher::CycloneDdsPublisher(std::unique_ptr<cyclonedds_detail::PublisherImpl> impl)
    : impl_(std::move(impl)) {}
CycloneDdsPublisher::~CycloneDdsPublisher() = default;
bool CycloneDdsPublisher::publish(const Sample& s) noexcept { return impl_->publish(s); }
std::uint64_t CycloneDdsPublisher::dropped() const noexcept {
  return impl_->dropped.load(std::memory_order_relaxed);
}
std::uint64_t CycloneDdsPublisher::rejected() const noexcept {
  return impl_->rejected.load(std::memory_order_relaxed);
}
std::uint64_t CycloneDdsPublisher::written() const noexcept {
  return impl_->written.load(std::memory_order_relaxed);
}
std::uint64_t CycloneDdsPublisher::write_errors() const noexcept {
  return impl_->write_errors.load(std::memory_order_relaxed);
}
int CycloneDdsPublisher::matched() const { return cyclonedds_detail::matched_readers(impl_->writer); }
std::vector<CycloneDdsEndpoint> CycloneDdsPublisher::matched_endpoints() const {
  return cyclonedds_detail::endpoints_of(impl_->writer, true);
}

// --- CycloneDdsSubscriber --------------------------------------------------------------------
CycloneDdsSubscriber::CycloneDdsSubscriber(std::unique_ptr<cyclonedds_detail::SubscriberImpl> impl)
    : impl_(std::move(impl)) {}
CycloneDdsSubscriber::~CycloneDdsSubscriber() = default;
bool CycloneDdsSubscriber::pop(Sample& out) noexcept { return impl_->ring.pop(out); }
std::uint64_t CycloneDdsSubscriber::dropped() const noexcept {
  return impl_->dropped.load(std::memory_order_relaxed);
}
std::uint64_t CycloneDdsSubscriber::rejected() const noexcept {
  return impl_->rejected.load(std::memory_order_relaxed);
}
std::uint64_t CycloneDdsSubscriber::received() const noexcept {
  return impl_->received.load(std::memory_order_relaxed);
}
int CycloneDdsSubscriber::matched() const { return cyclonedds_detail::matched_writers(impl_->reader); }
std::uint64_t CycloneDdsSubscriber::foreign() const noexcept {
  return impl_->foreign.load(std::memory_order_relaxed);
}
int CycloneDdsSubscriber::instances() const {
  std::lock_guard<std::mutex> lock(impl_->take_mu);
  return impl_->n_seen;
}
std::vector<CycloneDdsEndpoint> CycloneDdsSubscriber::matched_endpoints() const {
  return cyclonedds_detail::endpoints_of(impl_->reader, false);
}

// --- CycloneDdsControlChannel ----------------------------------------------------------------
CycloneDdsControlChannel::CycloneDdsControlChannel(
    std::unique_ptr<cyclonedds_detail::ControlImpl> impl)
    : impl_(std::move(impl)) {}
CycloneDdsControlChannel::~CycloneDdsControlChannel() = default;

void CycloneDdsControlChannel::publish_status(const NodeStatus& s) {
  csc_msg_NodeStatus m{};
  double position[cyclonedds_detail::kMaxPosition] = {};
  cyclonedds_detail::to_wire(s, impl_->node, m, position);
  const dds_return_t rc = dds_write(impl_->status_writer, &m);
  if (rc != DDS_RETCODE_OK)
    throw std::runtime_error(std::string("cyclonedds: status write refused on ") +
                             cyclonedds_detail::kStatusTopic + ": " + dds_strretcode(rc));
}

void CycloneDdsControlChannel::send_command(const TrialCommand& c) {
  csc_msg_TrialCommand m{};
  cyclonedds_detail::to_wire(c, impl_->node, m);
  const dds_return_t rc = dds_write(impl_->command_writer, &m);
  if (rc != DDS_RETCODE_OK)
    throw std::runtime_error(std::string("cyclonedds: command write refused on ") +
                             cyclonedds_detail::kCommandTopic + ": " + dds_strretcode(rc));
}

void CycloneDdsControlChannel::on_status(
    std::function<void(const NodeStatus&, std::int64_t arrival_ns)> h) {
  impl_->status_handler.set(std::move(h));
}

void CycloneDdsControlChannel::on_command(
    std::function<void(const TrialCommand&, std::int64_t arrival_ns)> h) {
  impl_->command_handler.set(std::move(h));
}

int CycloneDdsControlChannel::status_matched() const {
  return cyclonedds_detail::matched_readers(impl_->status_writer);
}
int CycloneDdsControlChannel::command_matched() const {
  return cyclonedds_detail::matched_readers(impl_->command_writer);
}

// --- CycloneDdsTransport ---------------------------------------------------------------------
CycloneDdsTransport::CycloneDdsTransport(const NetworkSettings& settings,
                                         const std::string& participant_name)
    : core_(std::make_shared<Core>(settings, participant_name)) {}

CycloneDdsTransport::~CycloneDdsTransport() = default;

std::unique_ptr<Publisher> CycloneDdsTransport::make_publisher(const TopicSpec& spec) {
  return open_publisher(spec);
}
std::unique_ptr<Subscriber> CycloneDdsTransport::make_subscriber(const TopicSpec& spec) {
  return open_subscriber(spec);
}
std::unique_ptr<ControlChannel> CycloneDdsTransport::make_control_channel(const std::string& node) {
  return open_control_channel(node);
}

std::unique_ptr<CycloneDdsPublisher> CycloneDdsTransport::open_publisher(const TopicSpec& spec) {
  return std::make_unique<CycloneDdsPublisher>(
      std::make_unique<cyclonedds_detail::PublisherImpl>(core_, spec));
}
std::unique_ptr<CycloneDdsSubscriber> CycloneDdsTransport::open_subscriber(const TopicSpec& spec) {
  return std::make_unique<CycloneDdsSubscriber>(
      std::make_unique<cyclonedds_detail::SubscriberImpl>(core_, spec));
}
std::unique_ptr<CycloneDdsControlChannel> CycloneDdsTransport::open_control_channel(
    const std::string& node) {
  return std::make_unique<CycloneDdsControlChannel>(
      std::make_unique<cyclonedds_detail::ControlImpl>(core_, node));
}

std::string CycloneDdsTransport::describe() const {
  const auto& s = core_->settings;
  return "cyclonedds domain=" + std::to_string(s.domain) + " partition=" + s.partition +
         " interfaces=[" + cyclonedds_detail::join(s.interfaces) + "] peers=[" +
         cyclonedds_detail::join(s.peers) + "] index=" + std::to_string(core_->participant_index) +
         " shm=off" +
         (s.security.enabled() ? " security=dds_security_auth+dds_security_ac+dds_security_crypto certificate=" +
                                     s.security.certificate
                               : "");
}

CycloneDdsParticipantInfo CycloneDdsTransport::participant_info() const {
  CycloneDdsParticipantInfo out;
  const auto& s = core_->settings;
  out.domain = s.domain;
  out.local_domain = core_->local_domain;
  out.participant_index = core_->participant_index;
  out.guid = core_->guid;
  out.config_xml = core_->xml;
  out.discovery_port = cyclonedds_detail::discovery_unicast_port(s.domain, core_->participant_index);
  out.data_port = cyclonedds_detail::data_unicast_port(s.domain, core_->participant_index);
  out.peers = cyclonedds_detail::discovery_peers(s);
  out.created_ns = core_->created_ns;
  return out;
}

std::vector<CycloneDdsPeer> CycloneDdsTransport::discovered() const {
  std::lock_guard<std::mutex> lock(core_->peers_mu);
  return core_->peers;
}

bool CycloneDdsTransport::set_sender_priority(int fifo_priority) {
  if (fifo_priority < 0 || fifo_priority > 99)
    throw std::invalid_argument("cyclonedds: sender priority " + std::to_string(fifo_priority) +
                                " is outside 0..99");
  std::lock_guard<std::mutex> lock(core_->senders_mu);
  core_->sender_priority = fifo_priority;
  bool ok = true;
  if (core_->tx.joinable()) ok = cyclonedds_detail::apply_priority(core_->tx, fifo_priority);
  return ok;
}

void CycloneDdsTransport::validate(const NetworkSettings& settings) {
  cyclonedds_detail::validate(settings);
}

std::string CycloneDdsTransport::config_xml(const NetworkSettings& settings, int participant_index) {
  cyclonedds_detail::validate(settings);
  if (participant_index < 0 || participant_index >= cyclonedds_detail::kParticipantIndexRange)
    throw std::invalid_argument("cyclonedds: participant index " + std::to_string(participant_index) +
                                " is outside 0.." +
                                std::to_string(cyclonedds_detail::kParticipantIndexRange - 1));
  return cyclonedds_detail::config_xml(settings, participant_index);
}

}  // namespace csc::transport
