// csc-teleop benchmarks — the floor: stream writers and readers written directly with each
// vendor's API (Fast DDS 2.9 C++, Cyclone DDS 0.10 C), on a participant configured exactly
// like the transport's (transport/<vendor>/*_qos.hpp: confined interfaces, unicast discovery,
// the same stream QoS), with nothing of ours in the data path: no hand-off ring, no sender
// thread, no control dispatch. Writes happen on the calling thread; readers are either polled
// (take_all) or listeners called on the vendor's receive thread.
#pragma once

#include <dds/dds.h>

#include <cstdint>
#include <cstdio>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include "csc_msgs.h"  // fastddsgen (C++)
#include "csc_msgsPubSubTypes.h"
#include "transport/clock.hpp"
#include "transport/cyclonedds/cyclonedds_qos.hpp"
#include "transport/fastdds/fastdds_qos.hpp"
#include "transport/fastdds/keyed_type.hpp"
#include "transport/sample.hpp"
#include "transport/transport.hpp"

extern "C" {
#include "cyclonedds/csc_msgs.h"  // idlc (C)
}

namespace csc::bench {

/// What a raw listener sees of a sample.
struct RawSample {
  const char* key = "";       ///< writer node (the instance key)
  std::uint32_t source = 0;
  std::uint64_t seq = 0;
  std::int64_t stamp_ns = 0;
  std::int64_t arrival_ns = 0;  ///< CLOCK_MONOTONIC right after the take
};
using RawHandler = std::function<void(const RawSample&)>;

class RawParticipant {
 public:
  virtual ~RawParticipant() = default;
  /// A writer of key `node` on DDS topic `topic`; returns its index.
  virtual int add_writer(const std::string& topic, transport::StreamKind kind, const std::string& node) = 0;
  /// A reader of `topic`: a listener calling `on_sample` (vendor thread) when given, else polled.
  virtual int add_reader(const std::string& topic, transport::StreamKind kind, RawHandler on_sample = {}) = 0;
  virtual void write(int writer, const transport::Sample& s) = 0;
  /// Takes every sample a polled reader holds; returns how many.
  virtual int take_all(int reader) = 0;
  virtual int writer_matched(int writer) const = 0;
  virtual int reader_matched(int reader) const = 0;
};

namespace detail {

namespace fdds = eprosima::fastdds::dds;
using ReturnCode = eprosima::fastrtps::types::ReturnCode_t;

class FastDdsRaw final : public RawParticipant {
 public:
  FastDdsRaw(const transport::NetworkSettings& s, const std::string& name) : domain_(s.domain) {
    namespace d = transport::fastdds_detail;
    id_ = d::acquire_participant_id(s.domain, s.interfaces);
    p_ = fdds::DomainParticipantFactory::get_instance()->create_participant(static_cast<fdds::DomainId_t>(s.domain),
                                                                             d::participant_qos(s, name, id_));
    if (p_ == nullptr) throw std::runtime_error("raw fastdds: cannot create the participant");
    pub_ = p_->create_publisher(d::publisher_qos(s.partition));
    sub_ = p_->create_subscriber(d::subscriber_qos(s.partition));
    fdds::TypeSupport(new d::SerializedKeyType<csc::msg::CompositeSamplePubSubType>()).register_type(p_);
    fdds::TypeSupport(new d::SerializedKeyType<csc::msg::ForceSamplePubSubType>()).register_type(p_);
  }
  ~FastDdsRaw() override {
    for (auto& r : readers_) r->reader->set_listener(nullptr);
    p_->delete_contained_entities();
    fdds::DomainParticipantFactory::get_instance()->delete_participant(p_);
    transport::fastdds_detail::release_participant_id(domain_, id_);
  }
  int add_writer(const std::string& topic, transport::StreamKind kind, const std::string& node) override {
    auto w = std::make_unique<Writer>();
    w->kind = kind;
    w->composite.node(node);
    w->force.node(node);
    w->composite.s().reserve(16);
    w->composite.state().reserve(32);
    w->force.f().reserve(16);
    w->writer = pub_->create_datawriter(topic_of(topic, kind), transport::fastdds_detail::stream_writer_qos());
    writers_.push_back(std::move(w));
    return static_cast<int>(writers_.size()) - 1;
  }
  int add_reader(const std::string& topic, transport::StreamKind kind, RawHandler on_sample) override {
    auto r = std::make_unique<Reader>();
    r->kind = kind;
    r->handler = std::move(on_sample);
    r->composite.s().reserve(16);
    r->composite.state().reserve(32);
    r->force.f().reserve(16);
    r->reader = sub_->create_datareader(topic_of(topic, kind), transport::fastdds_detail::stream_reader_qos(),
                                        r->handler ? r.get() : nullptr,
                                        r->handler ? fdds::StatusMask::data_available() : fdds::StatusMask::none());
    readers_.push_back(std::move(r));
    return static_cast<int>(readers_.size()) - 1;
  }
  void write(int w, const transport::Sample& s) override {
    Writer& x = *writers_[static_cast<std::size_t>(w)];
    auto fill = [&](csc::msg::Header& h) {
      h.source(s.h.source);
      h.seq(s.h.seq);
      h.stamp_ns(s.h.stamp_ns);
      h.fingerprint(s.h.fingerprint);
    };
    if (x.kind == transport::StreamKind::Composite) {
      fill(x.composite.h());
      x.composite.s().assign(s.v, s.v + s.n);
      x.composite.state().assign(s.v + s.n, s.v + s.n + s.n_extra);
      x.writer->write(&x.composite);
    } else {
      fill(x.force.h());
      x.force.f().assign(s.v, s.v + s.n);
      x.writer->write(&x.force);
    }
  }
  int take_all(int r) override { return readers_[static_cast<std::size_t>(r)]->take(nullptr); }
  int writer_matched(int w) const override {
    fdds::PublicationMatchedStatus st;
    writers_[static_cast<std::size_t>(w)]->writer->get_publication_matched_status(st);
    return st.current_count;
  }
  int reader_matched(int r) const override {
    fdds::SubscriptionMatchedStatus st;
    readers_[static_cast<std::size_t>(r)]->reader->get_subscription_matched_status(st);
    return st.current_count;
  }

 private:
  struct Writer {
    transport::StreamKind kind{};
    fdds::DataWriter* writer = nullptr;
    csc::msg::CompositeSample composite;
    csc::msg::ForceSample force;
  };
  struct Reader final : fdds::DataReaderListener {
    transport::StreamKind kind{};
    fdds::DataReader* reader = nullptr;
    RawHandler handler;
    csc::msg::CompositeSample composite;
    csc::msg::ForceSample force;
    fdds::SampleInfo info;
    int take(fdds::DataReader* r) {
      if (r == nullptr) r = reader;
      const bool c = kind == transport::StreamKind::Composite;
      int n = 0;
      while (r->take_next_sample(c ? static_cast<void*>(&composite) : static_cast<void*>(&force), &info) ==
             ReturnCode::RETCODE_OK) {
        const std::int64_t now = transport::monotonic_ns();
        if (!info.valid_data) continue;
        ++n;
        if (!handler) continue;
        const csc::msg::Header& h = c ? composite.h() : force.h();
        handler({c ? composite.node().c_str() : force.node().c_str(), h.source(), h.seq(), h.stamp_ns(), now});
      }
      return n;
    }
    void on_data_available(fdds::DataReader* r) override { take(r); }
  };
  fdds::Topic* topic_of(const std::string& name, transport::StreamKind kind) {
    if (auto it = topics_.find(name); it != topics_.end()) return it->second;
    const char* type = kind == transport::StreamKind::Composite ? "csc::msg::CompositeSample" : "csc::msg::ForceSample";
    return topics_[name] = p_->create_topic(name, type, fdds::TOPIC_QOS_DEFAULT);
  }
  int domain_ = 0, id_ = -1;
  fdds::DomainParticipant* p_ = nullptr;
  fdds::Publisher* pub_ = nullptr;
  fdds::Subscriber* sub_ = nullptr;
  std::map<std::string, fdds::Topic*> topics_;
  std::vector<std::unique_ptr<Writer>> writers_;
  std::vector<std::unique_ptr<Reader>> readers_;
};

class CycloneRaw final : public RawParticipant {
 public:
  CycloneRaw(const transport::NetworkSettings& s, const std::string& name) : domain_id_(s.domain) {
    namespace d = transport::cyclonedds_detail;
    index_ = d::acquire_participant_index(s.domain, 0);
    const dds_domainid_t local = d::next_local_domain_id();
    domain_ = dds_create_domain(local, d::config_xml(s, index_).c_str());
    dds_qos_t* q = dds_create_qos();
    dds_qset_entity_name(q, name.c_str());
    p_ = dds_create_participant(local, q, nullptr);
    dds_delete_qos(q);
    if (domain_ < 0 || p_ < 0) throw std::runtime_error("raw cyclonedds: cannot create the participant");
    pub_ = dds_create_publisher(p_, d::partition_qos(s.partition).get(), nullptr);
    sub_ = dds_create_subscriber(p_, d::partition_qos(s.partition).get(), nullptr);
  }
  ~CycloneRaw() override {
    dds_delete(domain_);
    transport::cyclonedds_detail::release_participant_index(domain_id_, index_);
  }
  int add_writer(const std::string& topic, transport::StreamKind kind, const std::string& node) override {
    auto w = std::make_unique<Writer>();
    w->kind = kind;
    std::snprintf(w->composite.node, sizeof w->composite.node, "%s", node.c_str());
    std::snprintf(w->force.node, sizeof w->force.node, "%s", node.c_str());
    bind(w->composite.s, w->tx);
    bind(w->composite.state, w->tx_state);
    bind(w->force.f, w->tx);
    w->writer = dds_create_writer(pub_, topic_of(topic, kind), transport::cyclonedds_detail::stream_qos().get(), nullptr);
    writers_.push_back(std::move(w));
    return static_cast<int>(writers_.size()) - 1;
  }
  int add_reader(const std::string& topic, transport::StreamKind kind, RawHandler on_sample) override {
    auto r = std::make_unique<Reader>();
    r->kind = kind;
    r->handler = std::move(on_sample);
    bind(r->composite.s, r->rx);
    bind(r->composite.state, r->rx_state);
    bind(r->force.f, r->rx);
    dds_listener_t* l = nullptr;
    if (r->handler) {
      l = dds_create_listener(r.get());
      dds_lset_data_available(l, [](dds_entity_t rd, void* arg) { static_cast<Reader*>(arg)->take(rd); });
    }
    r->reader = dds_create_reader(sub_, topic_of(topic, kind), transport::cyclonedds_detail::stream_qos().get(), l);
    if (l) dds_delete_listener(l);
    readers_.push_back(std::move(r));
    return static_cast<int>(readers_.size()) - 1;
  }
  void write(int w, const transport::Sample& s) override {
    Writer& x = *writers_[static_cast<std::size_t>(w)];
    auto fill = [&](csc_msg_Header& h) {
      h.source = s.h.source;
      h.seq = s.h.seq;
      h.stamp_ns = s.h.stamp_ns;
      h.fingerprint = s.h.fingerprint;
    };
    std::copy_n(s.v, s.n, x.tx);
    if (x.kind == transport::StreamKind::Composite) {
      fill(x.composite.h);
      std::copy_n(s.v + s.n, s.n_extra, x.tx_state);
      x.composite.s._length = s.n;
      x.composite.state._length = s.n_extra;
      dds_write(x.writer, &x.composite);
    } else {
      fill(x.force.h);
      x.force.f._length = s.n;
      dds_write(x.writer, &x.force);
    }
  }
  int take_all(int r) override {
    Reader& x = *readers_[static_cast<std::size_t>(r)];
    return x.take(x.reader);
  }
  int writer_matched(int w) const override {
    dds_publication_matched_status_t st{};
    dds_get_publication_matched_status(writers_[static_cast<std::size_t>(w)]->writer, &st);
    return static_cast<int>(st.current_count);
  }
  int reader_matched(int r) const override {
    dds_subscription_matched_status_t st{};
    dds_get_subscription_matched_status(readers_[static_cast<std::size_t>(r)]->reader, &st);
    return static_cast<int>(st.current_count);
  }

 private:
  static void bind(dds_sequence_double& seq, double* storage) {
    seq._buffer = storage;
    seq._maximum = 32;
    seq._length = 0;
    seq._release = false;
  }
  struct Writer {
    transport::StreamKind kind{};
    dds_entity_t writer = 0;
    csc_msg_CompositeSample composite{};
    csc_msg_ForceSample force{};
    double tx[32] = {}, tx_state[32] = {};
  };
  struct Reader {
    transport::StreamKind kind{};
    dds_entity_t reader = 0;
    RawHandler handler;
    csc_msg_CompositeSample composite{};
    csc_msg_ForceSample force{};
    double rx[32] = {}, rx_state[32] = {};
    std::mutex mu;  // several receive threads may call the listener
    int take(dds_entity_t rd) {
      std::lock_guard<std::mutex> lock(mu);
      const bool c = kind == transport::StreamKind::Composite;
      void* data[1] = {c ? static_cast<void*>(&composite) : static_cast<void*>(&force)};
      dds_sample_info_t info;
      int n = 0;
      while (dds_take(rd, data, &info, 1, 1) == 1) {
        const std::int64_t now = transport::monotonic_ns();
        if (!info.valid_data) continue;
        ++n;
        if (!handler) continue;
        const csc_msg_Header& h = c ? composite.h : force.h;
        handler({c ? composite.node : force.node, h.source, h.seq, h.stamp_ns, now});
      }
      return n;
    }
  };
  dds_entity_t topic_of(const std::string& name, transport::StreamKind kind) {
    if (auto it = topics_.find(name); it != topics_.end()) return it->second;
    const dds_topic_descriptor_t* d =
        kind == transport::StreamKind::Composite ? &csc_msg_CompositeSample_desc : &csc_msg_ForceSample_desc;
    return topics_[name] = dds_create_topic(p_, d, name.c_str(), nullptr, nullptr);
  }
  int domain_id_ = 0, index_ = -1;
  dds_entity_t domain_ = 0, p_ = 0, pub_ = 0, sub_ = 0;
  std::map<std::string, dds_entity_t> topics_;
  std::vector<std::unique_ptr<Writer>> writers_;
  std::vector<std::unique_ptr<Reader>> readers_;
};

}  // namespace detail

/// A raw participant of `vendor` ("fastdds" or "cyclonedds") with the transport's confinement.
inline std::unique_ptr<RawParticipant> make_raw_participant(const std::string& vendor, const transport::NetworkSettings& s,
                                                            const std::string& name) {
  if (vendor == "fastdds") return std::make_unique<detail::FastDdsRaw>(s, name);
  if (vendor == "cyclonedds") return std::make_unique<detail::CycloneRaw>(s, name);
  throw std::invalid_argument("raw participant: unknown vendor '" + vendor + "'");
}

}  // namespace csc::bench
