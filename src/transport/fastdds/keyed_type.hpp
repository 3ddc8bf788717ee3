// Fast DDS type support whose key hashing is safe to call from several threads at once.
#pragma once

#include <mutex>

#include <fastdds/dds/topic/TopicDataType.hpp>

namespace csc::transport::fastdds_detail {

/// `Generated` (a fastddsgen 2.3 `...PubSubType`) with a serialised `getKey` and a
/// `deserialize` that never throws.
///
/// Why: the generated `getKey` hashes the key in a buffer and an MD5 object that are members of
/// the type support, and Fast DDS 2.9 shares one type support per participant among all its
/// writers and readers of that type. A writer's `write()` (our sender thread) and a reader's
/// receive thread computing the instance of an incoming sample then race on that buffer: the
/// writer gets a wrong instance handle, which its one-instance resource limit refuses
/// (RETCODE_OUT_OF_RESOURCES), and from then on the stream is silent — seen as a peer loss in
/// a few percent of 6-process trials on 2 cores. The lock is taken off the real-time loop (the
/// loop only queues samples), once per write or received sample.
///
/// Why `deserialize`: the generated one catches only Fast CDR's NotEnoughMemoryException;
/// a payload whose encapsulation header is not CDR_BE/CDR_LE makes Cdr::read_encapsulation
/// throw BadParamException ("Unexpected CDR type received"), and a huge sequence length can
/// throw std::bad_alloc. Fast DDS calls deserialize from take_next_sample (our listener, on
/// its receive thread) and to compute the key of a keyed sample that arrives without a key
/// hash; an exception there would unwind through Fast DDS and end the node process on one
/// malformed packet (found by fuzz/fuzz_sample_fastdds.cpp). false makes Fast DDS drop the
/// sample instead.
template <class Generated>
class SerializedKeyType final : public Generated {
 public:
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override {
    try {
      return Generated::deserialize(payload, data);
    } catch (...) {
      return false;
    }
  }

  bool getKey(void* data, eprosima::fastrtps::rtps::InstanceHandle_t* handle, bool force_md5 = false) override {
    std::lock_guard<std::mutex> lock(mu_);
    return Generated::getKey(data, handle, force_md5);
  }

 private:
  std::mutex mu_;
};

}  // namespace csc::transport::fastdds_detail
