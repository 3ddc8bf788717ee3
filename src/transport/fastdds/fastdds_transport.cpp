// csc-teleop — Fast DDS backend: the confined participant, stream writers and readers, control
// endpoints (the vendor calls behind transport/dds/vendor.hpp).
#include "transport/fastdds/fastdds_transport.hpp"

#include <algorithm>
#include <array>
#include <cstdlib>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <stdexcept>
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
#include "transport/clock.hpp"
#include "transport/dds/network_checks.hpp"
#include "transport/fastdds/fastdds_qos.hpp"
#include "transport/fastdds/keyed_type.hpp"
#include "transport/fastdds/wire_decode.hpp"

namespace csc::transport {

namespace fdds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;
using ReturnCode = eprosima::fastrtps::types::ReturnCode_t;

namespace fastdds_detail {

namespace {

constexpr int kMaxTakesPerCallback = 1024;  // bound of one listener's take loop

/// Keeps the last few error entries Fast DDS logs about security (category "SECURITY*"), so a
/// participant the plugins refuse can say why: create_participant() only returns null.
/// Registered once per process next to Fast DDS's default console consumer (which still prints).
class SecurityErrorLog final : public fdds::LogConsumer {
 public:
  static SecurityErrorLog& install() {
    static SecurityErrorLog* self = [] {
      auto c = std::make_unique<SecurityErrorLog>();
      SecurityErrorLog* raw = c.get();
      fdds::Log::RegisterConsumer(std::move(c));  // the Log owns it for the process's lifetime
      return raw;
    }();
    return *self;
  }
  void Consume(const fdds::Log::Entry& e) override {
    if (e.kind != fdds::Log::Kind::Error) return;
    const std::string cat = e.context.category ? e.context.category : "";
    if (cat.find("SECURITY") == std::string::npos) return;
    std::lock_guard<std::mutex> l(mu_);
    lines_.push_back(e.message);
    if (lines_.size() > 8) lines_.erase(lines_.begin());
  }
  /// Entries so far (after flushing Fast DDS's log queue), then forgets them.
  std::vector<std::string> take() {
    fdds::Log::Flush();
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

void set_intraprocess(bool enabled, bool explicit_choice) {
  std::lock_guard<std::mutex> lock(g_intraprocess_mu);
  if (!explicit_choice && g_intraprocess_choice >= 0) return;
  g_intraprocess_choice = enabled ? 1 : 0;
  // Load the XML profiles first so that a later lazy load cannot overwrite the setting.
  fdds::DomainParticipantFactory::get_instance()->load_profiles();
  eprosima::fastrtps::LibrarySettingsAttributes ls = eprosima::fastrtps::xmlparser::XMLProfileManager::library_settings();
  ls.intraprocess_delivery = enabled ? eprosima::fastrtps::INTRAPROCESS_FULL : eprosima::fastrtps::INTRAPROCESS_OFF;
  eprosima::fastrtps::xmlparser::XMLProfileManager::library_settings(ls);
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

// Keyed types: one type support serves every writer and reader of the participant (keyed_type.hpp).
fdds::TopicDataType* make_composite_type() {
  return new SerializedKeyType<csc::msg::CompositeSamplePubSubType>();
}
fdds::TopicDataType* make_force_type() { return new SerializedKeyType<csc::msg::ForceSamplePubSubType>(); }
fdds::TopicDataType* make_status_type() { return new SerializedKeyType<csc::msg::NodeStatusPubSubType>(); }
fdds::TopicDataType* make_command_type() { return new SerializedKeyType<csc::msg::TrialCommandPubSubType>(); }
fdds::TopicDataType* make_monitor_type() { return new SerializedKeyType<csc::msg::MonitorSamplePubSubType>(); }
constexpr const char* kMonitorType = "csc::msg::MonitorSample";

void to_wire(const Sample& s, csc::msg::Header& h) {
  h.source(s.h.source);
  h.fingerprint(s.h.fingerprint);
  h.incarnation(s.h.incarnation);
  h.seq(s.h.seq);
  h.stamp_ns(s.h.stamp_ns);
  h.echo_stamp_ns(s.h.echo_stamp_ns);
  h.echo_hold_ns(s.h.echo_hold_ns);
}

void to_wire(const NodeStatus& s, csc::msg::NodeStatus& m) {
  m.node(s.node);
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
  m.position(s.position);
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
  return s;
}

void to_wire(const TrialCommand& c, csc::msg::TrialCommand& m) {
  m.from(c.from);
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
  return c;
}

int matched_readers(fdds::DataWriter* w) {
  fdds::PublicationMatchedStatus st;
  if (w == nullptr || w->get_publication_matched_status(st) != ReturnCode::RETCODE_OK) return 0;
  return st.current_count;
}
int matched_writers(fdds::DataReader* r) {
  fdds::SubscriptionMatchedStatus st;
  if (r == nullptr || r->get_subscription_matched_status(st) != ReturnCode::RETCODE_OK) return 0;
  return st.current_count;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// The participant, its DDS publisher/subscriber (carrying the partition) and topics.

class FastDdsParticipant final : public dds::Participant, public std::enable_shared_from_this<FastDdsParticipant> {
 public:
  FastDdsParticipant(const NetworkSettings& s, const std::string& participant_name);
  ~FastDdsParticipant() override { destroy(); }
  FastDdsParticipant(const FastDdsParticipant&) = delete;
  FastDdsParticipant& operator=(const FastDdsParticipant&) = delete;

  std::unique_ptr<dds::StreamWriter> create_writer(const std::string& topic, StreamKind kind,
                                                   const std::string& node) override;
  std::unique_ptr<dds::StreamReader> create_reader(const std::string& topic, StreamKind kind, const std::string& node,
                                                   dds::StreamSink& sink) override;
  std::unique_ptr<dds::ControlEndpoints> create_control(dds::ControlSink& sink) override;
  std::unique_ptr<dds::MonitorWriter> create_monitor_writer(const std::string& node, std::uint64_t fingerprint) override;
  std::unique_ptr<dds::MonitorReader> create_monitor_reader(dds::MonitorSink& sink) override;
  std::string describe() const override;

  FastDdsParticipantInfo info() const;
  std::vector<FastDdsPeer> discovered() const {
    std::lock_guard<std::mutex> lock(peers_mu_);
    return peers_;
  }

  /// Topic `name` of `type` (registered on first use); throws on a type clash.
  fdds::Topic* acquire_topic(const std::string& name, const std::string& type, fdds::TopicDataType* (*make)());
  void release_topic(const std::string& name) noexcept;
  fdds::Publisher* publisher() const noexcept { return publisher_; }
  fdds::Subscriber* subscriber() const noexcept { return subscriber_; }

 private:
  class DiscoveryListener final : public fdds::DomainParticipantListener {
   public:
    explicit DiscoveryListener(FastDdsParticipant& p) : p_(p) {}
    void on_participant_discovery(fdds::DomainParticipant*, rtps::ParticipantDiscoveryInfo&& info) override {
      p_.on_discovery(info);
    }

   private:
    FastDdsParticipant& p_;
  };
  void on_discovery(const rtps::ParticipantDiscoveryInfo& info);
  void destroy() noexcept;

  NetworkSettings settings_;
  std::string name_;
  int participant_id_ = -1;
  std::int64_t created_ns_ = 0;
  DiscoveryListener listener_{*this};
  fdds::DomainParticipant* participant_ = nullptr;
  fdds::Publisher* publisher_ = nullptr;
  fdds::Subscriber* subscriber_ = nullptr;
  mutable std::mutex peers_mu_;
  std::vector<FastDdsPeer> peers_;
  struct TopicEntry {
    fdds::Topic* topic = nullptr;
    std::string type;
    int refs = 0;
  };
  std::mutex topics_mu_;
  std::map<std::string, TopicEntry> topics_;
  std::set<std::string> types_;
};

FastDdsParticipant::FastDdsParticipant(const NetworkSettings& s, const std::string& participant_name)
    : settings_(s), name_(participant_name) {
  validate(settings_);
  if (const char* e = std::getenv("ROS_DISCOVERY_SERVER"); e != nullptr && *e != '\0')
    throw std::runtime_error(
        "fastdds: ROS_DISCOVERY_SERVER is set: Fast DDS would turn the participant into a discovery-server client "
        "instead of the confined unicast discovery; unset it");
  set_intraprocess(false, /*explicit_choice=*/false);
  participant_id_ = acquire_participant_id(settings_.domain, settings_.interfaces);
  try {
    auto* factory = fdds::DomainParticipantFactory::get_instance();
    const bool secured = settings_.security.enabled();
    if (secured) SecurityErrorLog::install().take();  // only this creation's errors count
    participant_ = factory->create_participant(static_cast<fdds::DomainId_t>(settings_.domain),
                                               participant_qos(settings_, name_, participant_id_), &listener_,
                                               fdds::StatusMask::none());
    if (participant_ == nullptr && secured) {
      std::string why;
      for (const auto& l : SecurityErrorLog::install().take()) why += (why.empty() ? "" : "; ") + l;
      if (const std::string d = diagnose_security(settings_.security); !d.empty()) why += (why.empty() ? "" : "; ") + d;
      throw SecurityRefused("fastdds: DDS-Security refused the credentials of participant '" + name_ + "' on domain " +
                            std::to_string(settings_.domain) + " (" + settings_.security.describe() +
                            "): " + (why.empty() ? std::string("no reason logged") : why));
    }
    if (participant_ == nullptr)
      throw std::runtime_error("fastdds: cannot create participant '" + name_ + "' on domain " +
                               std::to_string(settings_.domain));
    created_ns_ = monotonic_ns();
    publisher_ = participant_->create_publisher(publisher_qos(settings_.partition));
    subscriber_ = participant_->create_subscriber(subscriber_qos(settings_.partition));
    if (publisher_ == nullptr || subscriber_ == nullptr)
      throw std::runtime_error("fastdds: cannot create publisher/subscriber for partition '" + settings_.partition + "'");
  } catch (...) {
    destroy();
    throw;
  }
}

void FastDdsParticipant::destroy() noexcept {
  if (participant_ != nullptr) {
    participant_->delete_contained_entities();
    fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
    participant_ = nullptr;
  }
  if (participant_id_ >= 0) release_participant_id(settings_.domain, participant_id_);
  participant_id_ = -1;
}

void FastDdsParticipant::on_discovery(const rtps::ParticipantDiscoveryInfo& info) {
  using Status = rtps::ParticipantDiscoveryInfo::DISCOVERY_STATUS;
  const std::string guid = to_text(info.info.m_guid);
  std::lock_guard<std::mutex> lock(peers_mu_);
  auto it = std::find_if(peers_.begin(), peers_.end(), [&](const FastDdsPeer& p) { return p.guid == guid; });
  switch (info.status) {
    case Status::DISCOVERED_PARTICIPANT:
    case Status::CHANGED_QOS_PARTICIPANT:
      if (it == peers_.end()) {
        peers_.emplace_back();
        it = std::prev(peers_.end());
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
    case Status::REMOVED_PARTICIPANT:
    case Status::DROPPED_PARTICIPANT:
      if (it != peers_.end()) it->alive = false;
      break;
    default:
      break;
  }
}

fdds::Topic* FastDdsParticipant::acquire_topic(const std::string& name, const std::string& type,
                                               fdds::TopicDataType* (*make)()) {
  std::lock_guard<std::mutex> lock(topics_mu_);
  if (auto it = topics_.find(name); it != topics_.end()) {
    if (it->second.type != type)
      throw std::invalid_argument("fastdds: topic '" + name + "' already carries " + it->second.type + ", not " + type);
    ++it->second.refs;
    return it->second.topic;
  }
  if (types_.count(type) == 0) {
    fdds::TypeSupport ts(make());
    if (ts.register_type(participant_) != ReturnCode::RETCODE_OK)
      throw std::runtime_error("fastdds: cannot register type " + type);
    types_.insert(type);
  }
  fdds::Topic* t = participant_->create_topic(name, type, fdds::TOPIC_QOS_DEFAULT);
  if (t == nullptr) throw std::runtime_error("fastdds: cannot create topic '" + name + "'");
  topics_[name] = TopicEntry{t, type, 1};
  return t;
}

void FastDdsParticipant::release_topic(const std::string& name) noexcept {
  std::lock_guard<std::mutex> lock(topics_mu_);
  auto it = topics_.find(name);
  if (it == topics_.end() || --it->second.refs > 0) return;
  participant_->delete_topic(it->second.topic);
  topics_.erase(it);
}

std::string FastDdsParticipant::describe() const {
  const auto& s = settings_;
  return "fastdds domain=" + std::to_string(s.domain) + " partition=" + s.partition + " interfaces=[" +
         dds::join(s.interfaces) + "] peers=[" + dds::join(s.peers) + "] shm=" + (s.shared_memory ? "on" : "off") +
         (s.security.enabled()
              ? " security=builtin.PKI-DH+builtin.Access-Permissions+builtin.AES-GCM-GMAC certificate=" + s.security.certificate
              : "");
}

FastDdsParticipantInfo FastDdsParticipant::info() const {
  FastDdsParticipantInfo out;
  const auto& q = participant_->get_qos();
  out.domain = settings_.domain;
  out.participant_id = participant_id_;
  out.guid = to_text(participant_->guid());
  out.created_ns = created_ns_;
  out.builtin_transports = q.transport().use_builtin_transports;
  out.user_transports = q.transport().user_transports.size();
  for (const auto& t : q.transport().user_transports) {
    if (auto udp = std::dynamic_pointer_cast<eprosima::fastdds::rtps::UDPv4TransportDescriptor>(t)) {
      out.udp_whitelist.insert(out.udp_whitelist.end(), udp->interfaceWhiteList.begin(), udp->interfaceWhiteList.end());
      out.receive_buffer_bytes = udp->receiveBufferSize;
    }
    if (std::dynamic_pointer_cast<eprosima::fastdds::rtps::SharedMemTransportDescriptor>(t)) out.shm_transport = true;
  }
  const auto& wp = q.wire_protocol();
  out.metatraffic_unicast = to_locators(wp.builtin.metatrafficUnicastLocatorList);
  out.metatraffic_multicast = to_locators(wp.builtin.metatrafficMulticastLocatorList);
  out.default_unicast = to_locators(wp.default_unicast_locator_list);
  out.default_multicast = to_locators(wp.default_multicast_locator_list);
  out.initial_peers = to_locators(wp.builtin.initialPeersList);
  return out;
}

// ---------------------------------------------------------------------------------------------
// Streams.

namespace {

const char* type_name_of(StreamKind k) {
  return k == StreamKind::Composite ? "csc::msg::CompositeSample" : "csc::msg::ForceSample";
}
auto type_maker_of(StreamKind k) { return k == StreamKind::Composite ? &make_composite_type : &make_force_type; }

/// A matched endpoint from its instance handle (the endpoint's GUID); its participant is the
/// GUID prefix with the participant entity id.
dds::MatchedEndpoint endpoint_of(const fdds::InstanceHandle_t& h, const std::string& topic, StreamKind kind) {
  rtps::GUID_t g;
  rtps::iHandle2GUID(g, h);
  const rtps::GUID_t participant(g.guidPrefix, rtps::c_EntityId_RTPSParticipant);
  return {to_text(g), to_text(participant), topic, type_name_of(kind)};
}

class Writer final : public dds::StreamWriter {
 public:
  Writer(std::shared_ptr<FastDdsParticipant> p, const std::string& topic, StreamKind kind, const std::string& node)
      : p_(std::move(p)), name_(topic), kind_(kind) {
    composite_.s().reserve(dds::kMaxPrimary);  // sender-thread buffers: no allocation per write
    composite_.state().reserve(dds::kMaxState);
    composite_.node(node);  // the instance key: every sample of this writer is one instance
    force_.f().reserve(dds::kMaxPrimary);
    force_.node(node);
    topic_ = p_->acquire_topic(name_, type_name_of(kind), type_maker_of(kind));
    writer_ = p_->publisher()->create_datawriter(topic_, stream_writer_qos(), nullptr, fdds::StatusMask::none());
    if (writer_ == nullptr) {
      p_->release_topic(name_);
      throw std::runtime_error("fastdds: cannot create writer on '" + name_ + "'");
    }
  }
  ~Writer() override {
    p_->publisher()->delete_datawriter(writer_);
    p_->release_topic(name_);
  }
  bool write(const Sample& s) noexcept override {
    try {
      if (kind_ == StreamKind::Composite) {
        to_wire(s, composite_.h());
        composite_.s().assign(s.v, s.v + s.n);
        composite_.state().assign(s.v + s.n, s.v + s.n + s.n_extra);
        return writer_->write(&composite_);
      }
      to_wire(s, force_.h());
      force_.f().assign(s.v, s.v + s.n);
      return writer_->write(&force_);
    } catch (...) {
      return false;
    }
  }
  int matched() const override { return matched_readers(writer_); }
  std::vector<dds::MatchedEndpoint> matched_endpoints() const override {
    std::vector<fdds::InstanceHandle_t> handles;
    std::vector<dds::MatchedEndpoint> out;
    if (writer_->get_matched_subscriptions(handles) != ReturnCode::RETCODE_OK) return out;
    for (const auto& h : handles) out.push_back(endpoint_of(h, name_, kind_));
    return out;
  }

 private:
  std::shared_ptr<FastDdsParticipant> p_;
  std::string name_;
  StreamKind kind_;
  fdds::Topic* topic_ = nullptr;
  fdds::DataWriter* writer_ = nullptr;
  csc::msg::CompositeSample composite_;
  csc::msg::ForceSample force_;
};

class Reader final : public dds::StreamReader, private fdds::DataReaderListener {
 public:
  Reader(std::shared_ptr<FastDdsParticipant> p, const std::string& topic, StreamKind kind, const std::string& node,
         dds::StreamSink& sink)
      : p_(std::move(p)), name_(topic), kind_(kind), node_(node), sink_(sink) {
    composite_.s().reserve(dds::kMaxPrimary);
    composite_.state().reserve(dds::kMaxState);
    force_.f().reserve(dds::kMaxPrimary);
    topic_ = p_->acquire_topic(name_, type_name_of(kind), type_maker_of(kind));
    reader_ = p_->subscriber()->create_datareader(topic_, stream_reader_qos(), this, fdds::StatusMask::data_available());
    if (reader_ == nullptr) {
      p_->release_topic(name_);
      throw std::runtime_error("fastdds: cannot create reader on '" + name_ + "'");
    }
  }
  ~Reader() override {
    // Fast DDS 2.9 calls listeners with the RTPS reader's mutex held and waits for it when
    // removing the reader: once delete_datareader returns, no callback is in flight.
    reader_->set_listener(nullptr);
    p_->subscriber()->delete_datareader(reader_);
    p_->release_topic(name_);
  }
  int matched() const override { return matched_writers(reader_); }
  int instances() const override {
    std::lock_guard<std::mutex> lock(take_mu_);
    return n_seen_;
  }
  std::vector<dds::MatchedEndpoint> matched_endpoints() const override {
    std::vector<fdds::InstanceHandle_t> handles;
    std::vector<dds::MatchedEndpoint> out;
    if (reader_->get_matched_publications(handles) != ReturnCode::RETCODE_OK) return out;
    for (const auto& h : handles) out.push_back(endpoint_of(h, name_, kind_));
    return out;
  }

 private:
  void on_data_available(fdds::DataReader* r) override {
    // Several receive threads (one per socket, plus intraprocess writers) may call the listener:
    // the mutex serialises the sink's calls.
    std::lock_guard<std::mutex> lock(take_mu_);
    const bool composite = kind_ == StreamKind::Composite;
    void* data = composite ? static_cast<void*>(&composite_) : static_cast<void*>(&force_);
    for (int i = 0; i < kMaxTakesPerCallback; ++i) {
      if (r->take_next_sample(data, &info_) != ReturnCode::RETCODE_OK) break;
      const std::int64_t now = monotonic_ns();
      if (!info_.valid_data) continue;
      note_instance(info_.instance_handle);
      // wire_decode.hpp: the same code the received-sample fuzz target runs.
      Sample s;
      switch (composite ? decode(composite_, node_, s) : decode(force_, node_, s)) {
        case Decoded::Ok:
          s.arrival_ns = now;
          sink_.deliver(s);
          break;
        case Decoded::Foreign: sink_.deliver_foreign(); break;
        case Decoded::Rejected: sink_.deliver_rejected(); break;
      }
    }
  }
  void note_instance(const fdds::InstanceHandle_t& h) noexcept {
    for (int i = 0; i < n_seen_; ++i)
      if (seen_[static_cast<std::size_t>(i)] == h) return;
    if (n_seen_ < static_cast<int>(seen_.size())) seen_[static_cast<std::size_t>(n_seen_++)] = h;
  }

  std::shared_ptr<FastDdsParticipant> p_;
  std::string name_;
  StreamKind kind_;
  std::string node_;
  dds::StreamSink& sink_;
  fdds::Topic* topic_ = nullptr;
  fdds::DataReader* reader_ = nullptr;
  mutable std::mutex take_mu_;
  csc::msg::CompositeSample composite_;
  csc::msg::ForceSample force_;
  fdds::SampleInfo info_;
  std::array<fdds::InstanceHandle_t, static_cast<std::size_t>(dds::kStreamInstances)> seen_{};
  int n_seen_ = 0;
};

// ---------------------------------------------------------------------------------------------
// Control.

/// Takes every sample of one control reader and hands it to the sink, converted.
template <typename Wire>
class ControlListener final : public fdds::DataReaderListener {
 public:
  explicit ControlListener(dds::ControlSink& sink) : sink_(sink) {}
  void on_data_available(fdds::DataReader* r) override {
    std::lock_guard<std::mutex> lock(mu_);  // a leaf lock: the sink only queues
    for (int i = 0; i < kMaxTakesPerCallback; ++i) {
      if (r->take_next_sample(&wire_, &info_) != ReturnCode::RETCODE_OK) break;
      const std::int64_t now = monotonic_ns();
      if (info_.valid_data) sink_.deliver(from_wire(wire_), now);
    }
  }

 private:
  dds::ControlSink& sink_;
  std::mutex mu_;
  Wire wire_;
  fdds::SampleInfo info_;
};

class Control final : public dds::ControlEndpoints {
 public:
  Control(std::shared_ptr<FastDdsParticipant> p, dds::ControlSink& sink)
      : p_(std::move(p)), status_listener_(sink), command_listener_(sink) {
    try {
      status_topic_ = p_->acquire_topic(dds::kStatusTopic, "csc::msg::NodeStatus", &make_status_type);
      command_topic_ = p_->acquire_topic(dds::kCommandTopic, "csc::msg::TrialCommand", &make_command_type);
      status_writer_ = p_->publisher()->create_datawriter(
          status_topic_, control_writer_qos(dds::kStatusDepth, dds::kStatusInstances), nullptr, fdds::StatusMask::none());
      command_writer_ = p_->publisher()->create_datawriter(command_topic_, control_writer_qos(dds::kCommandDepth, 1),
                                                           nullptr, fdds::StatusMask::none());
      status_reader_ = p_->subscriber()->create_datareader(
          status_topic_, control_reader_qos(dds::kStatusDepth, dds::kStatusInstances), &status_listener_,
          fdds::StatusMask::data_available());
      command_reader_ = p_->subscriber()->create_datareader(command_topic_, control_reader_qos(dds::kCommandDepth, 1),
                                                            &command_listener_, fdds::StatusMask::data_available());
      if (!status_writer_ || !command_writer_ || !status_reader_ || !command_reader_)
        throw std::runtime_error("fastdds: cannot create the control endpoints");
    } catch (...) {
      teardown();
      throw;
    }
  }
  ~Control() override { teardown(); }

  void write(const NodeStatus& s) override {
    csc::msg::NodeStatus m;  // off the loop: a fresh object keeps concurrent callers apart
    to_wire(s, m);
    if (!status_writer_->write(&m)) throw std::runtime_error(std::string("fastdds: status write refused on ") + dds::kStatusTopic);
  }
  void write(const TrialCommand& c) override {
    csc::msg::TrialCommand m;
    to_wire(c, m);
    if (!command_writer_->write(&m))
      throw std::runtime_error(std::string("fastdds: command write refused on ") + dds::kCommandTopic);
  }
  int status_matched() const override { return matched_readers(status_writer_); }
  int command_matched() const override { return matched_readers(command_writer_); }

 private:
  void teardown() noexcept {
    for (fdds::DataReader** r : {&status_reader_, &command_reader_}) {
      if (*r == nullptr) continue;
      (*r)->set_listener(nullptr);
      p_->subscriber()->delete_datareader(*r);
      *r = nullptr;
    }
    for (fdds::DataWriter** w : {&status_writer_, &command_writer_}) {
      if (*w == nullptr) continue;
      p_->publisher()->delete_datawriter(*w);
      *w = nullptr;
    }
    if (status_topic_ != nullptr) p_->release_topic(dds::kStatusTopic);
    if (command_topic_ != nullptr) p_->release_topic(dds::kCommandTopic);
    status_topic_ = command_topic_ = nullptr;
  }

  std::shared_ptr<FastDdsParticipant> p_;
  ControlListener<csc::msg::NodeStatus> status_listener_;
  ControlListener<csc::msg::TrialCommand> command_listener_;
  fdds::Topic* status_topic_ = nullptr;
  fdds::Topic* command_topic_ = nullptr;
  fdds::DataWriter* status_writer_ = nullptr;
  fdds::DataWriter* command_writer_ = nullptr;
  fdds::DataReader* status_reader_ = nullptr;
  fdds::DataReader* command_reader_ = nullptr;
};

// ---------------------------------------------------------------------------------------------
// Monitoring.

class MonitorWriter final : public dds::MonitorWriter {
 public:
  MonitorWriter(std::shared_ptr<FastDdsParticipant> p, const std::string& node, std::uint64_t fingerprint)
      : p_(std::move(p)) {
    m_.node(node);
    m_.fingerprint(fingerprint);
    m_.values().reserve(kMaxMonitorValues);  // the sender thread's buffer: no allocation per write
    topic_ = p_->acquire_topic(dds::kMonitorTopic, kMonitorType, &make_monitor_type);
    writer_ = p_->publisher()->create_datawriter(topic_, monitor_writer_qos(), nullptr, fdds::StatusMask::none());
    if (writer_ == nullptr) {
      p_->release_topic(dds::kMonitorTopic);
      throw std::runtime_error("fastdds: cannot create the monitoring writer");
    }
  }
  ~MonitorWriter() override {
    p_->publisher()->delete_datawriter(writer_);
    p_->release_topic(dds::kMonitorTopic);
  }
  bool write(const MonitorRow& r) noexcept override {
    try {
      m_.seq(r.seq);
      m_.stamp_ns(r.stamp_ns);
      m_.trial_time_s(r.trial_time_s);
      m_.state(static_cast<std::uint8_t>(r.state));
      m_.fault(r.fault);
      m_.values().assign(r.v, r.v + r.n);
      return writer_->write(&m_);
    } catch (...) {
      return false;
    }
  }

 private:
  std::shared_ptr<FastDdsParticipant> p_;
  fdds::Topic* topic_ = nullptr;
  fdds::DataWriter* writer_ = nullptr;
  csc::msg::MonitorSample m_;
};

class MonitorReader final : public dds::MonitorReader, private fdds::DataReaderListener {
 public:
  MonitorReader(std::shared_ptr<FastDdsParticipant> p, dds::MonitorSink& sink) : p_(std::move(p)), sink_(sink) {
    topic_ = p_->acquire_topic(dds::kMonitorTopic, kMonitorType, &make_monitor_type);
    reader_ = p_->subscriber()->create_datareader(topic_, monitor_reader_qos(), this, fdds::StatusMask::data_available());
    if (reader_ == nullptr) {
      p_->release_topic(dds::kMonitorTopic);
      throw std::runtime_error("fastdds: cannot create the monitoring reader");
    }
  }
  ~MonitorReader() override {
    reader_->set_listener(nullptr);
    p_->subscriber()->delete_datareader(reader_);
    p_->release_topic(dds::kMonitorTopic);
  }

 private:
  void on_data_available(fdds::DataReader* r) override {
    std::lock_guard<std::mutex> lock(mu_);  // a leaf lock: the sink only queues
    for (int i = 0; i < kMaxTakesPerCallback; ++i) {
      if (r->take_next_sample(&m_, &info_) != ReturnCode::RETCODE_OK) break;
      const std::int64_t now = monotonic_ns();
      if (!info_.valid_data) continue;
      try {
        MonitorUpdate u;
        u.node = m_.node().to_string();
        u.fingerprint = m_.fingerprint();
        u.seq = m_.seq();
        u.stamp_ns = m_.stamp_ns();
        u.trial_time_s = m_.trial_time_s();
        u.state = m_.state() <= static_cast<std::uint8_t>(NodeState::Failed) ? static_cast<NodeState>(m_.state())
                                                                             : NodeState::Starting;
        u.fault = m_.fault();
        u.values = m_.values();
        sink_.deliver(std::move(u), now);
      } catch (...) {  // no memory for the update: this one is lost (never unwind into Fast DDS)
      }
    }
  }

  std::shared_ptr<FastDdsParticipant> p_;
  dds::MonitorSink& sink_;
  fdds::Topic* topic_ = nullptr;
  fdds::DataReader* reader_ = nullptr;
  std::mutex mu_;
  csc::msg::MonitorSample m_;
  fdds::SampleInfo info_;
};

}  // namespace

std::unique_ptr<dds::MonitorWriter> FastDdsParticipant::create_monitor_writer(const std::string& node,
                                                                             std::uint64_t fingerprint) {
  return std::make_unique<MonitorWriter>(shared_from_this(), node, fingerprint);
}
std::unique_ptr<dds::MonitorReader> FastDdsParticipant::create_monitor_reader(dds::MonitorSink& sink) {
  return std::make_unique<MonitorReader>(shared_from_this(), sink);
}

std::unique_ptr<dds::StreamWriter> FastDdsParticipant::create_writer(const std::string& topic, StreamKind kind,
                                                                     const std::string& node) {
  return std::make_unique<Writer>(shared_from_this(), topic, kind, node);
}
std::unique_ptr<dds::StreamReader> FastDdsParticipant::create_reader(const std::string& topic, StreamKind kind,
                                                                     const std::string& node, dds::StreamSink& sink) {
  return std::make_unique<Reader>(shared_from_this(), topic, kind, node, sink);
}
std::unique_ptr<dds::ControlEndpoints> FastDdsParticipant::create_control(dds::ControlSink& sink) {
  return std::make_unique<Control>(shared_from_this(), sink);
}

}  // namespace fastdds_detail

// --- FastDdsTransport ------------------------------------------------------------------------

FastDdsTransport::FastDdsTransport(const NetworkSettings& settings, const std::string& participant_name)
    : FastDdsTransport(std::make_shared<fastdds_detail::FastDdsParticipant>(settings, participant_name)) {}

FastDdsTransport::FastDdsTransport(std::shared_ptr<fastdds_detail::FastDdsParticipant> p)
    : dds::DdsTransport(p), fastdds_(std::move(p)) {}

FastDdsTransport::~FastDdsTransport() = default;

FastDdsParticipantInfo FastDdsTransport::participant_info() const { return fastdds_->info(); }
std::vector<FastDdsPeer> FastDdsTransport::discovered() const { return fastdds_->discovered(); }
void FastDdsTransport::validate(const NetworkSettings& settings) { fastdds_detail::validate(settings); }
void FastDdsTransport::set_intraprocess_delivery(bool enabled) {
  fastdds_detail::set_intraprocess(enabled, /*explicit_choice=*/true);
}

}  // namespace csc::transport
