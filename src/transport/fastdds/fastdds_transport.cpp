// csc-teleop — Fast DDS backend of the transport seam.
#include "transport/fastdds/fastdds_transport.hpp"

#include <pthread.h>
#include <semaphore.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <stdexcept>
#include <thread>
#include <utility>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/log/Log.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>
#include <fastrtps/attributes/LibrarySettingsAttributes.h>
#include <fastrtps/utils/IPLocator.h>
#include <fastrtps/xmlparser/XMLProfileManager.h>

#include "csc_msgs.h"
#include "csc_msgsPubSubTypes.h"
#include "transport/fastdds/fastdds_qos.hpp"
#include "transport/fastdds/keyed_type.hpp"
#include "transport/fastdds/wire_decode.hpp"
#include "transport/spsc_ring.hpp"
#include "transport/text_checks.hpp"

namespace csc::transport {

namespace dds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;
using ReturnCode = eprosima::fastrtps::types::ReturnCode_t;

namespace fastdds_detail {

namespace {

constexpr std::size_t kNodeNameMax = 64;     // sample node (key), NodeStatus.node, TrialCommand.from
constexpr int kMaxTakesPerCallback = 1024;   // bound of one listener's take loop

/// Keeps the last few error entries Fast DDS logs about security (category "SECURITY*"), so
/// a participant the plugins refuse can say why: create_participant() only returns null.
/// Registered once per process next to Fast DDS's default console consumer (which still prints).
class SecurityErrorLog final : public dds::LogConsumer {
 public:
  static SecurityErrorLog& install() {
    static SecurityErrorLog* self = [] {
      auto c = std::make_unique<SecurityErrorLog>();
      SecurityErrorLog* raw = c.get();
      dds::Log::RegisterConsumer(std::move(c));  // the Log owns it for the process's lifetime
      return raw;
    }();
    return *self;
  }
  void Consume(const dds::Log::Entry& e) override {
    if (e.kind != dds::Log::Kind::Error) return;
    const std::string cat = e.context.category ? e.context.category : "";
    if (cat.find("SECURITY") == std::string::npos) return;
    std::lock_guard<std::mutex> l(mu_);
    lines_.push_back(e.message);
    if (lines_.size() > 8) lines_.erase(lines_.begin());
  }
  /// Entries so far (after flushing Fast DDS's log queue), then forgets them.
  std::vector<std::string> take() {
    dds::Log::Flush();
    std::lock_guard<std::mutex> l(mu_);
    return std::exchange(lines_, {});
  }

 private:
  std::mutex mu_;
  std::vector<std::string> lines_;
};

template <typename T>
std::string to_text(const T& v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

// Intraprocess delivery (process-wide Fast DDS library setting). Off unless the user chose.
std::mutex g_intraprocess_mu;
int g_intraprocess_choice = -1;  // -1: not chosen, 0: off, 1: on

void apply_intraprocess_nts(bool enabled) {
  // Load the XML profiles first so that a later lazy load cannot overwrite the setting.
  dds::DomainParticipantFactory::get_instance()->load_profiles();
  eprosima::fastrtps::LibrarySettingsAttributes ls =
      eprosima::fastrtps::xmlparser::XMLProfileManager::library_settings();
  ls.intraprocess_delivery =
      enabled ? eprosima::fastrtps::INTRAPROCESS_FULL : eprosima::fastrtps::INTRAPROCESS_OFF;
  eprosima::fastrtps::xmlparser::XMLProfileManager::library_settings(ls);
}

void set_intraprocess(bool enabled, bool explicit_choice) {
  std::lock_guard<std::mutex> lock(g_intraprocess_mu);
  if (!explicit_choice && g_intraprocess_choice >= 0) return;
  g_intraprocess_choice = enabled ? 1 : 0;
  apply_intraprocess_nts(enabled);
}

FastDdsLocator to_locator(const rtps::Locator_t& l) {
  FastDdsLocator out;
  switch (l.kind) {
    case LOCATOR_KIND_UDPv4: out.kind = "UDPv4"; break;
    case LOCATOR_KIND_UDPv6: out.kind = "UDPv6"; break;
    case LOCATOR_KIND_TCPv4: out.kind = "TCPv4"; break;
    case LOCATOR_KIND_TCPv6: out.kind = "TCPv6"; break;
    case LOCATOR_KIND_SHM: out.kind = "SHM"; break;
    default: out.kind = "kind" + std::to_string(l.kind); break;
  }
  if (l.kind == LOCATOR_KIND_UDPv4 || l.kind == LOCATOR_KIND_TCPv4) {
    out.address = rtps::IPLocator::toIPv4string(l);
    out.multicast = rtps::IPLocator::isMulticast(l);
  } else if (l.kind == LOCATOR_KIND_UDPv6 || l.kind == LOCATOR_KIND_TCPv6) {
    out.address = rtps::IPLocator::toIPv6string(l);
    out.multicast = rtps::IPLocator::isMulticast(l);
  }
  out.port = l.port;
  return out;
}

template <typename List>
std::vector<FastDdsLocator> to_locators(const List& list) {
  std::vector<FastDdsLocator> out;
  for (const auto& l : list) out.push_back(to_locator(l));
  return out;
}

const char* type_name_of(StreamKind k) {
  return k == StreamKind::Composite ? "csc::msg::CompositeSample" : "csc::msg::ForceSample";
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Core: the participant, its DDS publisher/subscriber (carrying the partition) and topics.

struct Core {
  class ParticipantListener final : public dds::DomainParticipantListener {
   public:
    explicit ParticipantListener(Core& c) : core_(c) {}
    void on_participant_discovery(dds::DomainParticipant*,
                                  rtps::ParticipantDiscoveryInfo&& info) override {
      core_.on_discovery(info);
    }

   private:
    Core& core_;
  };

  NetworkSettings settings;
  std::string name;
  int participant_id = -1;
  std::int64_t created_ns = 0;
  ParticipantListener listener{*this};
  dds::DomainParticipant* participant = nullptr;
  dds::Publisher* publisher = nullptr;
  dds::Subscriber* subscriber = nullptr;

  mutable std::mutex peers_mu;
  std::vector<FastDdsPeer> peers;

  struct TopicEntry {
    dds::Topic* topic = nullptr;
    std::string type;
    int refs = 0;
  };
  std::mutex topics_mu;
  std::map<std::string, TopicEntry> topics;
  std::set<std::string> types;

  // One sender thread per participant drains every publisher's ring. The loop wakes it
  // with an event count: a publish posts the semaphore only when the sender announced it is
  // going to sleep, so a tick that publishes three streams costs at most one futex wake.
  std::mutex senders_mu;  // sender thread and (un)registration only, never the RT loop
  std::set<PublisherImpl*> senders;
  int sender_priority = 0;  // 0: inherited from the thread that created the first publisher
  std::thread tx;
  sem_t tx_wake{};
  bool tx_sem_ready = false;
  std::atomic<bool> tx_sleeping{false};
  std::atomic<bool> tx_stop{false};

  /// Real-time side: wake the sender if it sleeps. Lock-free; at most one sem_post.
  void notify_sender() noexcept {
    if (tx_sleeping.exchange(false, std::memory_order_acq_rel)) sem_post(&tx_wake);
  }
  void start_sender();   // with senders_mu held
  void stop_sender() noexcept;
  void run_sender() noexcept;

  Core(const NetworkSettings& s, const std::string& participant_name)
      : settings(s), name(participant_name) {
    validate(settings);
    if (const char* e = std::getenv("ROS_DISCOVERY_SERVER"); e != nullptr && *e != '\0')
      throw std::runtime_error(
          "fastdds: ROS_DISCOVERY_SERVER is set: Fast DDS would turn the participant into a "
          "discovery-server client instead of the confined unicast discovery; unset it");
    set_intraprocess(false, /*explicit_choice=*/false);
    participant_id = acquire_participant_id(settings.domain, settings.interfaces);
    try {
      auto* factory = dds::DomainParticipantFactory::get_instance();
      const bool secured = settings.security.enabled();
      if (secured) SecurityErrorLog::install().take();  // only this creation's errors count
      participant = factory->create_participant(
          static_cast<dds::DomainId_t>(settings.domain),
          participant_qos(settings, name, participant_id), &listener, dds::StatusMask::none());
      if (participant == nullptr && secured) {
        std::string why;
        for (const auto& l : SecurityErrorLog::install().take()) why += (why.empty() ? "" : "; ") + l;
        if (const std::string d = diagnose_security(settings.security); !d.empty())
          why += (why.empty() ? "" : "; ") + d;
        throw SecurityRefused("fastdds: DDS-Security refused the credentials of participant '" + name +
                                 "' on domain " + std::to_string(settings.domain) + " (" + settings.security.describe() +
                                 "): " + (why.empty() ? std::string("no reason logged") : why));
      }
      if (participant == nullptr)
        throw std::runtime_error("fastdds: cannot create participant '" + name + "' on domain " +
                                 std::to_string(settings.domain));
      created_ns = monotonic_ns();
      publisher = participant->create_publisher(publisher_qos(settings.partition));
      subscriber = participant->create_subscriber(subscriber_qos(settings.partition));
      if (publisher == nullptr || subscriber == nullptr)
        throw std::runtime_error("fastdds: cannot create publisher/subscriber for partition '" +
                                 settings.partition + "'");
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

  void destroy() noexcept {
    if (participant != nullptr) {
      participant->delete_contained_entities();
      dds::DomainParticipantFactory::get_instance()->delete_participant(participant);
      participant = nullptr;
    }
    if (participant_id >= 0) release_participant_id(settings.domain, participant_id);
    participant_id = -1;
  }

  void on_discovery(const rtps::ParticipantDiscoveryInfo& info) {
    using Status = rtps::ParticipantDiscoveryInfo::DISCOVERY_STATUS;
    const std::string guid = to_text(info.info.m_guid);
    std::lock_guard<std::mutex> lock(peers_mu);
    auto it = std::find_if(peers.begin(), peers.end(),
                           [&](const FastDdsPeer& p) { return p.guid == guid; });
    switch (info.status) {
      case Status::DISCOVERED_PARTICIPANT:
      case Status::CHANGED_QOS_PARTICIPANT: {
        if (it == peers.end()) {
          peers.emplace_back();
          it = std::prev(peers.end());
          it->guid = guid;
          it->discovered_ns = monotonic_ns();
        }
        it->name = info.info.m_participantName.to_string();
        it->alive = true;
        it->metatraffic_unicast = to_locators(info.info.metatraffic_locators.unicast);
        it->metatraffic_multicast = to_locators(info.info.metatraffic_locators.multicast);
        it->default_unicast = to_locators(info.info.default_locators.unicast);
        it->default_multicast = to_locators(info.info.default_locators.multicast);
        break;
      }
      case Status::REMOVED_PARTICIPANT:
      case Status::DROPPED_PARTICIPANT:
        if (it != peers.end()) it->alive = false;
        break;
      default:
        break;
    }
  }

  /// Topic `topic_name` of `type` (registered on first use); throws on a type clash.
  dds::Topic* acquire_topic(const std::string& topic_name, const std::string& type,
                            dds::TopicDataType* (*make)()) {
    std::lock_guard<std::mutex> lock(topics_mu);
    auto it = topics.find(topic_name);
    if (it != topics.end()) {
      if (it->second.type != type)
        throw std::invalid_argument("fastdds: topic '" + topic_name + "' already carries " +
                                    it->second.type + ", not " + type);
      ++it->second.refs;
      return it->second.topic;
    }
    if (types.count(type) == 0) {
      dds::TypeSupport ts(make());
      if (ts.register_type(participant) != ReturnCode::RETCODE_OK)
        throw std::runtime_error("fastdds: cannot register type " + type);
      types.insert(type);
    }
    dds::Topic* t = participant->create_topic(topic_name, type, dds::TOPIC_QOS_DEFAULT);
    if (t == nullptr) throw std::runtime_error("fastdds: cannot create topic '" + topic_name + "'");
    topics[topic_name] = TopicEntry{t, type, 1};
    return t;
  }

  void release_topic(const std::string& topic_name) noexcept {
    std::lock_guard<std::mutex> lock(topics_mu);
    auto it = topics.find(topic_name);
    if (it == topics.end()) return;
    if (--it->second.refs > 0) return;
    participant->delete_topic(it->second.topic);
    topics.erase(it);
  }
};

namespace {

/// SCHED_FIFO `priority` (0: SCHED_OTHER) on `t`; false if not permitted.
bool apply_priority(std::thread& t, int priority) noexcept {
  sched_param sp{};
  sp.sched_priority = priority;
  return pthread_setschedparam(t.native_handle(), priority > 0 ? SCHED_FIFO : SCHED_OTHER, &sp) == 0;
}

// Keyed types: one type support serves every writer and reader of the participant (keyed_type.hpp).
dds::TopicDataType* make_composite_type() {
  return new fastdds_detail::SerializedKeyType<csc::msg::CompositeSamplePubSubType>();
}
dds::TopicDataType* make_force_type() { return new fastdds_detail::SerializedKeyType<csc::msg::ForceSamplePubSubType>(); }
dds::TopicDataType* make_status_type() { return new fastdds_detail::SerializedKeyType<csc::msg::NodeStatusPubSubType>(); }
dds::TopicDataType* make_command_type() {
  return new fastdds_detail::SerializedKeyType<csc::msg::TrialCommandPubSubType>();
}

dds::Topic* acquire_stream_topic(Core& core, const TopicSpec& spec) {
  return core.acquire_topic(spec.topic, type_name_of(spec.kind),
                            spec.kind == StreamKind::Composite ? &make_composite_type
                                                               : &make_force_type);
}

void check_spec(const TopicSpec& spec) {
  if (spec.topic.empty()) throw std::invalid_argument("fastdds: empty topic name");
  for (const std::string* n : {&spec.node, &spec.instance})
    if (n->size() > kNodeNameMax)
      throw std::invalid_argument("fastdds: node name '" + *n + "' is longer than " +
                                  std::to_string(kNodeNameMax) + " characters");
}

void to_wire(const Sample& s, csc::msg::Header& h) {
  h.source(s.h.source);
  h.fingerprint(s.h.fingerprint);
  h.incarnation(s.h.incarnation);
  h.seq(s.h.seq);
  h.stamp_ns(s.h.stamp_ns);
  h.echo_stamp_ns(s.h.echo_stamp_ns);
  h.echo_hold_ns(s.h.echo_hold_ns);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Publisher: RT loop → SpscRing → sender thread → DataWriter::write.

struct PublisherImpl {
  std::shared_ptr<Core> core;
  TopicSpec spec;
  SpscRing<Sample> ring;
  dds::Topic* topic = nullptr;
  dds::DataWriter* writer = nullptr;
  csc::msg::CompositeSample composite;  // sender-thread buffers (capacity reserved up front)
  csc::msg::ForceSample force;
  alignas(64) std::atomic<std::uint64_t> dropped{0};   // RT side
  std::atomic<std::uint64_t> rejected{0};              // RT side
  alignas(64) std::atomic<std::uint64_t> written{0};   // sender side
  std::atomic<std::uint64_t> write_errors{0};          // sender side

  PublisherImpl(std::shared_ptr<Core> c, const TopicSpec& s)
      : core(std::move(c)), spec(s), ring(s.queue_capacity) {
    check_spec(spec);
    composite.s().reserve(kMaxPrimary);
    composite.state().reserve(kMaxState);
    composite.node(spec.node);  // the instance key: every sample of this writer is one instance
    force.f().reserve(kMaxPrimary);
    force.node(spec.node);
    try {
      topic = acquire_stream_topic(*core, spec);
      writer = core->publisher->create_datawriter(topic, stream_writer_qos(), nullptr,
                                                  dds::StatusMask::none());
      if (writer == nullptr)
        throw std::runtime_error("fastdds: cannot create writer on '" + spec.topic + "'");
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
      std::lock_guard<std::mutex> lock(core->senders_mu);
      core->senders.erase(this);
    }
    if (writer != nullptr) core->publisher->delete_datawriter(writer);
    writer = nullptr;
    if (topic != nullptr) core->release_topic(spec.topic);
    topic = nullptr;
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

  /// Sender thread: writes what the loop queued. True if anything was sent.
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
    bool ok = false;
    try {
      if (spec.kind == StreamKind::Composite) {
        to_wire(s, composite.h());
        composite.s().assign(s.v, s.v + s.n);
        composite.state().assign(s.v + s.n, s.v + s.n + s.n_extra);
        ok = writer->write(&composite);
      } else {
        to_wire(s, force.h());
        force.f().assign(s.v, s.v + s.n);
        ok = writer->write(&force);
      }
    } catch (...) {
      ok = false;
    }
    (ok ? written : write_errors).fetch_add(1, std::memory_order_relaxed);
  }
};

void Core::start_sender() {
  if (tx.joinable()) return;
  if (sem_init(&tx_wake, 0, 0) != 0) throw std::runtime_error("fastdds: sem_init failed");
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
  pthread_setname_np(pthread_self(), "csc-dds-tx");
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
    if (any_queued() && tx_sleeping.exchange(false, std::memory_order_acq_rel)) continue;  // no sleep after all
    // Either nothing is queued, or a publisher took the flag and posts: wait for that post.
    while (sem_wait(&tx_wake) != 0 && errno == EINTR) {
    }
  }
  drain_all();
}

// ---------------------------------------------------------------------------------------------
// Subscriber: DDS listener thread → take → Sample (arrival_ns) → SpscRing → RT loop.

struct SubscriberImpl final : public dds::DataReaderListener {
  std::shared_ptr<Core> core;
  TopicSpec spec;
  SpscRing<Sample> ring;
  dds::Topic* topic = nullptr;
  dds::DataReader* reader = nullptr;
  // Several receive threads (one per whitelisted interface and port, plus intraprocess
  // writers) may call the listener: the mutex keeps the ring single-producer.
  std::mutex take_mu;
  csc::msg::CompositeSample composite;
  csc::msg::ForceSample force;
  dds::SampleInfo info;
  alignas(64) std::atomic<std::uint64_t> dropped{0};
  std::atomic<std::uint64_t> rejected{0};
  std::atomic<std::uint64_t> received{0};
  std::atomic<std::uint64_t> foreign{0};  // valid samples of instances other than spec.instance
  // Distinct instance handles seen (under take_mu; bounded like the reader's instance limit).
  std::array<dds::InstanceHandle_t, static_cast<std::size_t>(kStreamInstances)> seen{};
  int n_seen = 0;

  SubscriberImpl(std::shared_ptr<Core> c, const TopicSpec& s)
      : core(std::move(c)), spec(s), ring(s.queue_capacity) {
    check_spec(spec);
    composite.s().reserve(kMaxPrimary);
    composite.state().reserve(kMaxState);
    force.f().reserve(kMaxPrimary);
    try {
      topic = acquire_stream_topic(*core, spec);
      reader = core->subscriber->create_datareader(topic, stream_reader_qos(), this,
                                                   dds::StatusMask::data_available());
      if (reader == nullptr)
        throw std::runtime_error("fastdds: cannot create reader on '" + spec.topic + "'");
    } catch (...) {
      teardown();
      throw;
    }
  }

  ~SubscriberImpl() override { teardown(); }
  SubscriberImpl(const SubscriberImpl&) = delete;
  SubscriberImpl& operator=(const SubscriberImpl&) = delete;

  void teardown() noexcept {
    if (reader != nullptr) {
      // Fast DDS 2.9 calls listeners with the RTPS reader's mutex held and waits for it when
      // removing the reader: once delete_datareader returns, no callback is in flight.
      reader->set_listener(nullptr);
      core->subscriber->delete_datareader(reader);
      reader = nullptr;
    }
    if (topic != nullptr) core->release_topic(spec.topic);
    topic = nullptr;
  }

  /// Records `h` among the instances seen (with take_mu held).
  void note_instance(const dds::InstanceHandle_t& h) noexcept {
    for (int i = 0; i < n_seen; ++i)
      if (seen[static_cast<std::size_t>(i)] == h) return;
    if (n_seen < static_cast<int>(seen.size())) seen[static_cast<std::size_t>(n_seen++)] = h;
  }

  void on_data_available(dds::DataReader* r) override {
    std::lock_guard<std::mutex> lock(take_mu);
    const bool is_composite = spec.kind == StreamKind::Composite;
    void* data = is_composite ? static_cast<void*>(&composite) : static_cast<void*>(&force);
    for (int i = 0; i < kMaxTakesPerCallback; ++i) {
      if (r->take_next_sample(data, &info) != ReturnCode::RETCODE_OK) break;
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
// Control channel.

namespace {

using StatusHandler = std::function<void(const NodeStatus&, std::int64_t)>;
using CommandHandler = std::function<void(const TrialCommand&, std::int64_t)>;

void to_wire(const NodeStatus& s, const std::string& default_node, csc::msg::NodeStatus& m) {
  m.node(s.node.empty() ? default_node : s.node);
  m.role(s.role);
  m.fingerprint(s.fingerprint);
  m.incarnation(s.incarnation);
  m.state(static_cast<std::uint8_t>(s.state));
  m.stamp_ns(s.stamp_ns);
  m.trial_time_s(s.trial_time_s);
  m.ticks(s.ticks);
  m.overruns(s.overruns);
  m.rate_hz(s.rate_hz);
  m.period_error_p99_us(s.period_error_p99_us);
  m.latency_ms(s.latency_ms);
  m.position().assign(s.position.begin(),
                      s.position.begin() + static_cast<std::ptrdiff_t>(
                                               std::min(s.position.size(), kMaxPosition)));
  m.message(s.message);
}

NodeStatus from_wire(const csc::msg::NodeStatus& m) {
  NodeStatus s;
  s.node = m.node().to_string();
  s.role = m.role().to_string();
  s.fingerprint = m.fingerprint();
  s.incarnation = m.incarnation();
  s.state = static_cast<NodeState>(m.state());
  s.stamp_ns = m.stamp_ns();
  s.trial_time_s = m.trial_time_s();
  s.ticks = m.ticks();
  s.overruns = m.overruns();
  s.rate_hz = m.rate_hz();
  s.period_error_p99_us = m.period_error_p99_us();
  s.latency_ms = m.latency_ms();
  s.position = m.position();
  s.message = m.message().to_string();
  sanitize(s);  // peer text: bounded, no control characters (text_checks.hpp)
  return s;
}

void to_wire(const TrialCommand& c, const std::string& default_from, csc::msg::TrialCommand& m) {
  m.from(c.from.empty() ? default_from : c.from);
  m.kind(static_cast<std::uint8_t>(c.kind));
  m.fingerprint(c.fingerprint);
  m.stamp_ns(c.stamp_ns);
  m.start_delay_ns(c.start_delay_ns);
  m.reason(c.reason);
}

TrialCommand from_wire(const csc::msg::TrialCommand& m) {
  TrialCommand c;
  c.from = m.from().to_string();
  c.kind = static_cast<CommandKind>(m.kind());
  c.fingerprint = m.fingerprint();
  c.stamp_ns = m.stamp_ns();
  c.start_delay_ns = m.start_delay_ns();
  c.reason = m.reason().to_string();
  sanitize(c);  // peer text: bounded, no control characters (text_checks.hpp)
  return c;
}

/// Listener of one control reader: takes every sample, converts, calls the current handler.
/// The mutex is recursive: with intraprocess delivery, a handler that publishes on a topic this
/// participant also reads re-enters the listener on the same thread.
template <typename Wire, typename Value, typename Handler>
class ControlListener final : public dds::DataReaderListener {
 public:
  void set(Handler h) {
    auto p = h ? std::make_shared<const Handler>(std::move(h)) : nullptr;
    std::lock_guard<std::mutex> lock(handler_mu_);
    handler_ = std::move(p);
  }

  void on_data_available(dds::DataReader* r) override {
    std::lock_guard<std::recursive_mutex> lock(take_mu_);
    for (int i = 0; i < kMaxTakesPerCallback; ++i) {
      if (r->take_next_sample(&wire_, &info_) != ReturnCode::RETCODE_OK) break;
      const std::int64_t now = monotonic_ns();
      if (!info_.valid_data) continue;
      std::shared_ptr<const Handler> h;
      {
        std::lock_guard<std::mutex> hl(handler_mu_);
        h = handler_;
      }
      if (h) {
        try {
          const Value v = from_wire(wire_);  // before the handler: a nested call reuses wire_
          (*h)(v, now);
        } catch (...) {
          // A throwing handler must not unwind into Fast DDS's receive thread.
        }
      }
    }
  }

 private:
  std::recursive_mutex take_mu_;
  Wire wire_;
  dds::SampleInfo info_;
  std::mutex handler_mu_;
  std::shared_ptr<const Handler> handler_;
};

}  // namespace

struct ControlImpl {
  std::shared_ptr<Core> core;
  std::string node;
  ControlListener<csc::msg::NodeStatus, NodeStatus, StatusHandler> status_listener;
  ControlListener<csc::msg::TrialCommand, TrialCommand, CommandHandler> command_listener;
  dds::Topic* status_topic = nullptr;
  dds::Topic* command_topic = nullptr;
  dds::DataWriter* status_writer = nullptr;
  dds::DataWriter* command_writer = nullptr;
  dds::DataReader* status_reader = nullptr;
  dds::DataReader* command_reader = nullptr;

  static constexpr std::int32_t kStatusInstances = 64;  // nodes (keyed by NodeStatus.node)

  ControlImpl(std::shared_ptr<Core> c, const std::string& n) : core(std::move(c)), node(n) {
    if (node.size() > kNodeNameMax)
      throw std::invalid_argument("fastdds: node name '" + node + "' is longer than " +
                                  std::to_string(kNodeNameMax) + " characters");
    try {
      status_topic = core->acquire_topic(kStatusTopic, "csc::msg::NodeStatus", &make_status_type);
      command_topic =
          core->acquire_topic(kCommandTopic, "csc::msg::TrialCommand", &make_command_type);
      status_writer = core->publisher->create_datawriter(
          status_topic, control_writer_qos(kStatusDepth, kStatusInstances), nullptr,
          dds::StatusMask::none());
      command_writer = core->publisher->create_datawriter(
          command_topic, control_writer_qos(kCommandDepth, 1), nullptr, dds::StatusMask::none());
      status_reader = core->subscriber->create_datareader(
          status_topic, control_reader_qos(kStatusDepth, kStatusInstances), &status_listener,
          dds::StatusMask::data_available());
      command_reader = core->subscriber->create_datareader(
          command_topic, control_reader_qos(kCommandDepth, 1), &command_listener,
          dds::StatusMask::data_available());
      if (!status_writer || !command_writer || !status_reader || !command_reader)
        throw std::runtime_error("fastdds: cannot create the control endpoints");
    } catch (...) {
      teardown();
      throw;
    }
  }

  ~ControlImpl() { teardown(); }
  ControlImpl(const ControlImpl&) = delete;
  ControlImpl& operator=(const ControlImpl&) = delete;

  void teardown() noexcept {
    for (dds::DataReader** r : {&status_reader, &command_reader}) {
      if (*r == nullptr) continue;
      (*r)->set_listener(nullptr);
      core->subscriber->delete_datareader(*r);
      *r = nullptr;
    }
    for (dds::DataWriter** w : {&status_writer, &command_writer}) {
      if (*w == nullptr) continue;
      core->publisher->delete_datawriter(*w);
      *w = nullptr;
    }
    if (status_topic != nullptr) core->release_topic(kStatusTopic);
    if (command_topic != nullptr) core->release_topic(kCommandTopic);
    status_topic = command_topic = nullptr;
  }
};

}  // namespace fastdds_detail

using fastdds_detail::Core;

namespace {
int matched_readers(dds::DataWriter* w) {
  dds::PublicationMatchedStatus st;
  if (w == nullptr || w->get_publication_matched_status(st) != ReturnCode::RETCODE_OK) return 0;
  return st.current_count;
}
int matched_writers(dds::DataReader* r) {
  dds::SubscriptionMatchedStatus st;
  if (r == nullptr || r->get_subscription_matched_status(st) != ReturnCode::RETCODE_OK) return 0;
  return st.current_count;
}
}  // namespace

// --- FastDdsPublisher ------------------------------------------------------------------------
FastDdsPublisher::FastDdsPublisher(std::unique_ptr<fastdds_detail::PublisherImpl> impl)
    : impl_(std::move(impl)) {}
FastDdsPublisher::~FastDdsPublisher() = default;
bool FastDdsPublisher::publish(const Sample& s) noexcept { return impl_->publish(s); }
std::uint64_t FastDdsPublisher::dropped() const noexcept {
  return impl_->dropped.load(std::memory_order_relaxed);
}
std::uint64_t FastDdsPublisher::rejected() const noexcept {
  return impl_->rejected.load(std::memory_order_relaxed);
}
std::uint64_t FastDdsPublisher::written() const noexcept {
  return impl_->written.load(std::memory_order_relaxed);
}
std::uint64_t FastDdsPublisher::write_errors() const noexcept {
  return impl_->write_errors.load(std::memory_order_relaxed);
}
int FastDdsPublisher::matched() const { return matched_readers(impl_->writer); }

// --- FastDdsSubscriber -----------------------------------------------------------------------
FastDdsSubscriber::FastDdsSubscriber(std::unique_ptr<fastdds_detail::SubscriberImpl> impl)
    : impl_(std::move(impl)) {}
FastDdsSubscriber::~FastDdsSubscriber() = default;
bool FastDdsSubscriber::pop(Sample& out) noexcept { return impl_->ring.pop(out); }
std::uint64_t FastDdsSubscriber::dropped() const noexcept {
  return impl_->dropped.load(std::memory_order_relaxed);
}
std::uint64_t FastDdsSubscriber::rejected() const noexcept {
  return impl_->rejected.load(std::memory_order_relaxed);
}
std::uint64_t FastDdsSubscriber::received() const noexcept {
  return impl_->received.load(std::memory_order_relaxed);
}
int FastDdsSubscriber::matched() const { return matched_writers(impl_->reader); }
std::uint64_t FastDdsSubscriber::foreign() const noexcept {
  return impl_->foreign.load(std::memory_order_relaxed);
}
int FastDdsSubscriber::instances() const {
  std::lock_guard<std::mutex> lock(impl_->take_mu);
  return impl_->n_seen;
}

// --- FastDdsControlChannel -------------------------------------------------------------------
FastDdsControlChannel::FastDdsControlChannel(std::unique_ptr<fastdds_detail::ControlImpl> impl)
    : impl_(std::move(impl)) {}
FastDdsControlChannel::~FastDdsControlChannel() = default;

void FastDdsControlChannel::publish_status(const NodeStatus& s) {
  csc::msg::NodeStatus m;  // off the loop: a fresh object keeps concurrent callers apart
  fastdds_detail::to_wire(s, impl_->node, m);
  if (!impl_->status_writer->write(&m))
    throw std::runtime_error("fastdds: status write refused on " +
                             std::string(fastdds_detail::kStatusTopic));
}

void FastDdsControlChannel::send_command(const TrialCommand& c) {
  csc::msg::TrialCommand m;
  fastdds_detail::to_wire(c, impl_->node, m);
  if (!impl_->command_writer->write(&m))
    throw std::runtime_error("fastdds: command write refused on " +
                             std::string(fastdds_detail::kCommandTopic));
}

void FastDdsControlChannel::on_status(
    std::function<void(const NodeStatus&, std::int64_t arrival_ns)> h) {
  impl_->status_listener.set(std::move(h));
}

void FastDdsControlChannel::on_command(
    std::function<void(const TrialCommand&, std::int64_t arrival_ns)> h) {
  impl_->command_listener.set(std::move(h));
}

int FastDdsControlChannel::status_matched() const { return matched_readers(impl_->status_writer); }
int FastDdsControlChannel::command_matched() const {
  return matched_readers(impl_->command_writer);
}

// --- FastDdsTransport ------------------------------------------------------------------------
FastDdsTransport::FastDdsTransport(const NetworkSettings& settings,
                                   const std::string& participant_name)
    : core_(std::make_shared<Core>(settings, participant_name)) {}

FastDdsTransport::~FastDdsTransport() = default;

std::unique_ptr<Publisher> FastDdsTransport::make_publisher(const TopicSpec& spec) {
  return open_publisher(spec);
}
std::unique_ptr<Subscriber> FastDdsTransport::make_subscriber(const TopicSpec& spec) {
  return open_subscriber(spec);
}
std::unique_ptr<ControlChannel> FastDdsTransport::make_control_channel(const std::string& node) {
  return open_control_channel(node);
}

std::unique_ptr<FastDdsPublisher> FastDdsTransport::open_publisher(const TopicSpec& spec) {
  return std::make_unique<FastDdsPublisher>(
      std::make_unique<fastdds_detail::PublisherImpl>(core_, spec));
}
std::unique_ptr<FastDdsSubscriber> FastDdsTransport::open_subscriber(const TopicSpec& spec) {
  return std::make_unique<FastDdsSubscriber>(
      std::make_unique<fastdds_detail::SubscriberImpl>(core_, spec));
}
std::unique_ptr<FastDdsControlChannel> FastDdsTransport::open_control_channel(
    const std::string& node) {
  return std::make_unique<FastDdsControlChannel>(
      std::make_unique<fastdds_detail::ControlImpl>(core_, node));
}

std::string FastDdsTransport::describe() const {
  const auto& s = core_->settings;
  return "fastdds domain=" + std::to_string(s.domain) + " partition=" + s.partition +
         " interfaces=[" + fastdds_detail::join(s.interfaces) + "] peers=[" +
         fastdds_detail::join(s.peers) + "] shm=" + (s.shared_memory ? "on" : "off") +
         (s.security.enabled() ? " security=builtin.PKI-DH+builtin.Access-Permissions+builtin.AES-GCM-GMAC certificate=" +
                                     s.security.certificate
                               : "");
}

FastDdsParticipantInfo FastDdsTransport::participant_info() const {
  FastDdsParticipantInfo out;
  const auto& q = core_->participant->get_qos();
  out.domain = core_->settings.domain;
  out.participant_id = core_->participant_id;
  out.guid = fastdds_detail::to_text(core_->participant->guid());
  out.created_ns = core_->created_ns;
  out.builtin_transports = q.transport().use_builtin_transports;
  out.user_transports = q.transport().user_transports.size();
  for (const auto& t : q.transport().user_transports) {
    if (auto udp = std::dynamic_pointer_cast<eprosima::fastdds::rtps::UDPv4TransportDescriptor>(t))
      out.udp_whitelist.insert(out.udp_whitelist.end(), udp->interfaceWhiteList.begin(),
                               udp->interfaceWhiteList.end());
    if (std::dynamic_pointer_cast<eprosima::fastdds::rtps::SharedMemTransportDescriptor>(t))
      out.shm_transport = true;
  }
  const auto& wp = q.wire_protocol();
  out.metatraffic_unicast = fastdds_detail::to_locators(wp.builtin.metatrafficUnicastLocatorList);
  out.metatraffic_multicast =
      fastdds_detail::to_locators(wp.builtin.metatrafficMulticastLocatorList);
  out.default_unicast = fastdds_detail::to_locators(wp.default_unicast_locator_list);
  out.default_multicast = fastdds_detail::to_locators(wp.default_multicast_locator_list);
  out.initial_peers = fastdds_detail::to_locators(wp.builtin.initialPeersList);
  return out;
}

std::vector<FastDdsPeer> FastDdsTransport::discovered() const {
  std::lock_guard<std::mutex> lock(core_->peers_mu);
  return core_->peers;
}

bool FastDdsTransport::set_sender_priority(int fifo_priority) {
  if (fifo_priority < 0 || fifo_priority > 99)
    throw std::invalid_argument("fastdds: sender priority " + std::to_string(fifo_priority) +
                                " is outside 0..99");
  std::lock_guard<std::mutex> lock(core_->senders_mu);
  core_->sender_priority = fifo_priority;
  bool ok = true;
  if (core_->tx.joinable()) ok = fastdds_detail::apply_priority(core_->tx, fifo_priority);
  return ok;
}

void FastDdsTransport::validate(const NetworkSettings& settings) {
  fastdds_detail::validate(settings);
}

void FastDdsTransport::set_intraprocess_delivery(bool enabled) {
  fastdds_detail::set_intraprocess(enabled, /*explicit_choice=*/true);
}

}  // namespace csc::transport
