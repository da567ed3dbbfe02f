#pragma once
// Type support that no sample can crash: the generated PubSubTypes
// (fastddsgen 2.3) wrapped so that
//  - deserialization refuses a sample whose leading identifier strings are
//    longer than MAX_ID_LENGTH (idl/ase.idl), reading the lengths straight
//    from the CDR payload: the generated code would cut them silently into
//    fixed_string<MAX_ID_LENGTH>, so two distinct oversize ids could meet
//    as one. A refused sample leaves the object empty, so Fast DDS keys it
//    (DataReaderHistory computes a key from whatever deserialize left) under
//    the empty id, never under another client's job, and drops it at take;
//  - every exception (std::bad_alloc from a forged sequence length, fastcdr's
//    NotEnoughMemoryException from a truncated payload) becomes "refused",
//    never an exception on a Fast DDS thread (that would terminate the
//    process).
// Each type's identifiers come first in its IDL struct (see ase.idl).
// The wrapped types announce no TypeObject (see the constructor).

#include <fastdds/dds/topic/TopicDataType.hpp>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <cstring>
#include <mutex>

namespace ase::dds {

/// True when the CDR payload's first `count` members are strings of at most
/// `bound` characters each (plus the terminating NUL CDR carries), and the
/// payload holds them. Handles both CDR byte orders.
bool leading_strings_within(const eprosima::fastrtps::rtps::SerializedPayload_t& payload, int count,
                            uint32_t bound);

/// Samples refused by a GuardedType in this process (all topics).
uint64_t refused_samples();
void count_refused_sample();

/// The payload size a reader or writer pool starts a sample with (bytes).
inline constexpr uint32_t kPayloadFloor = 512;

template <class PubSub, class T>
class GuardedType : public PubSub {
 public:
  GuardedType(int leading_ids, uint32_t bound) : leading_ids_(leading_ids), bound_(bound) {
    // No TypeObject in discovery: Fast DDS 2.9 builds a dynamic type from
    // every COMPLETE TypeObject a peer announces, and crashes
    // (TypeObjectFactory::get_sequence_identifier, SIGSEGV) when the peer's
    // IDL differs in a struct used as a sequence element (seen with a client
    // built from an unbounded copy of ase.idl). Matching is by type name;
    // content filters use the locally registered TypeObject.
    this->auto_fill_type_object(false);
    this->auto_fill_type_information(false);
    // m_typeSize is the payload size a preallocated-with-realloc pool gives
    // every sample, however small (PreallocatedReallocTopicPayloadPool::
    // get_payload takes the larger), and the pool keeps what it allocated:
    // after a burst of 10 000 requests a server held 2283 payloads of the
    // JobRequest bound, 398 KB each, for good (issue 29, heaptrack). With a
    // small floor each payload is its sample's size; larger samples are
    // reallocated as before. Fast DDS reads m_typeSize as a fixed size only in
    // PREALLOCATED_MEMORY_MODE and for plain types, neither used here.
    this->m_typeSize = std::min<uint32_t>(this->m_typeSize, kPayloadFloor);
  }

  bool serialize(void* data, eprosima::fastrtps::rtps::SerializedPayload_t* payload) override {
    try {
      return PubSub::serialize(data, payload);
    } catch (const std::exception&) {
      return false;
    }
  }

  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override {
    bool ok = false;
    if (payload != nullptr && leading_strings_within(*payload, leading_ids_, bound_)) {
      try {
        ok = PubSub::deserialize(payload, data);
      } catch (const std::exception&) {
        ok = false;
      }
    }
    if (!ok) {
      *static_cast<T*>(data) = T();
      count_refused_sample();
    }
    return ok;
  }

  // The generated getKey serializes the key into one buffer per type and
  // hashes it (MD5 when the key may exceed 16 bytes), but fastcdr skips the
  // alignment padding between key members without writing it: the padding
  // keeps the bytes of whatever key was hashed before, so one key can hash
  // to two instance handles. Measured here: 9-12 of 990 expired statuses
  // were refused by unregister_instance (PRECONDITION_NOT_MET) and stayed in
  // the writer's history for every late reader. The buffer is zeroed before
  // each use, under a lock (Fast DDS calls getKey from the writing thread
  // and from the reception threads, on one type object per participant).
  bool getKey(void* data, eprosima::fastrtps::rtps::InstanceHandle_t* handle, bool force_md5) override {
    std::lock_guard<std::mutex> lock(key_mu_);
    const size_t key_bytes = std::max<size_t>(T::getKeyMaxCdrSerializedSize(), 16);
    std::memset(this->m_keyBuffer, 0, key_bytes);
    try {
      return PubSub::getKey(data, handle, force_md5);
    } catch (const std::exception&) {
      return false;
    }
  }

 private:
  std::mutex key_mu_;
  int leading_ids_;
  uint32_t bound_;
};

}  // namespace ase::dds
