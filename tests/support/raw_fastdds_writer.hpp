// Test support: a plain Fast DDS participant and CompositeSample writer with the transport's
// confined QoS, writing what our transport never would (shapes beyond a Sample, another node's
// key on a writer's topic) to show what a subscriber of either backend does with it.
#pragma once

#include <string>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include "csc_msgs.h"  // Fast DDS types (fastddsgen)
#include "csc_msgsPubSubTypes.h"
#include "support/dds_backends.hpp"
#include "transport/fastdds/fastdds_qos.hpp"

namespace csc::test {

class RawFastDdsCompositeWriter {
 public:
  /// A writer on DDS topic `topic` (the full name, e.g. dds::stream_topic(...)) of `s`'s domain
  /// and partition.
  RawFastDdsCompositeWriter(const transport::NetworkSettings& s, const std::string& topic) : domain_(s.domain) {
    namespace fdds = eprosima::fastdds::dds;
    namespace detail = transport::fastdds_detail;
    id_ = detail::acquire_participant_id(s.domain, s.interfaces);
    p_ = fdds::DomainParticipantFactory::get_instance()->create_participant(static_cast<fdds::DomainId_t>(s.domain),
                                                                             detail::participant_qos(s, "csc-test-raw", id_));
    if (p_ == nullptr) return;
    fdds::TypeSupport ts(new csc::msg::CompositeSamplePubSubType());
    ts.register_type(p_);
    fdds::Topic* t = p_->create_topic(topic, ts.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
    fdds::Publisher* pub = p_->create_publisher(detail::publisher_qos(s.partition));
    auto q = detail::stream_writer_qos();
    q.resource_limits().max_instances = 4;  // our writers write one key; this one several
    q.resource_limits().max_samples = 4 * q.resource_limits().max_samples_per_instance;
    w_ = pub->create_datawriter(t, q);
  }
  ~RawFastDdsCompositeWriter() {
    if (p_ != nullptr) {
      p_->delete_contained_entities();
      eprosima::fastdds::dds::DomainParticipantFactory::get_instance()->delete_participant(p_);
    }
    transport::fastdds_detail::release_participant_id(domain_, id_);
  }
  RawFastDdsCompositeWriter(const RawFastDdsCompositeWriter&) = delete;
  RawFastDdsCompositeWriter& operator=(const RawFastDdsCompositeWriter&) = delete;

  bool ok() const { return w_ != nullptr; }
  int matched() const {
    eprosima::fastdds::dds::PublicationMatchedStatus st;
    w_->get_publication_matched_status(st);
    return st.current_count;
  }
  /// Writes a sample of node `key` with `n_s` composites and `n_state` states.
  bool write(const std::string& key, std::uint64_t seq, std::size_t n_s, std::size_t n_state) {
    csc::msg::CompositeSample m;
    m.node(key);
    m.h().seq(seq);
    m.s().assign(n_s, 1.0);
    m.state().assign(n_state, 2.0);
    return w_->write(&m);
  }

 private:
  int domain_;
  int id_ = -1;
  eprosima::fastdds::dds::DomainParticipant* p_ = nullptr;
  eprosima::fastdds::dds::DataWriter* w_ = nullptr;
};

}  // namespace csc::test
