// The guarded type support (common/dds/guarded_type.h): instance keys that
// do not depend on what was hashed before, and samples refused, never
// thrown, when their identifiers exceed the bound or the payload is cut.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <cstring>
#include <new>
#include <string>
#include <vector>

#include "asePubSubTypes.h"
#include "dds/guarded_type.h"
#include "wire/text.h"

namespace {

// The largest single allocation of this process (operator new replaced).
std::atomic<size_t> g_largest_allocation{0};

}  // namespace

void* operator new(size_t n) {
  size_t seen = g_largest_allocation.load();
  while (n > seen && !g_largest_allocation.compare_exchange_weak(seen, n)) {
  }
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, size_t) noexcept { std::free(p); }

namespace {

using ase::dds::GuardedType;
using eprosima::fastrtps::rtps::InstanceHandle_t;
using eprosima::fastrtps::rtps::SerializedPayload_t;
using Status = GuardedType<ase_wire::JobStatusPubSubType, ase_wire::JobStatus>;

ase_wire::JobStatus status(const std::string& job, const std::string& client) {
  ase_wire::JobStatus s;
  s.job_id(job);
  s.client_id(client);
  return s;
}

InstanceHandle_t key_of(Status& type, ase_wire::JobStatus s) {
  InstanceHandle_t h;
  EXPECT_TRUE(type.getKey(&s, &h, false));
  return h;
}

TEST(GuardedType, OneKeyHashesToOneHandleWhateverWasHashedBefore) {
  // "job-1" serializes to 4 + 6 bytes: two bytes of alignment padding follow
  // before client_id's length. The generated getKey leaves them as the
  // previous (longer) key wrote them; the guarded one zeroes them.
  Status type(3, MAX_ID_LENGTH);
  const InstanceHandle_t first = key_of(type, status("job-1", "alice"));
  EXPECT_NE(key_of(type, status(std::string(127, 'x'), std::string(127, 'y'))), first);
  EXPECT_EQ(key_of(type, status("job-1", "alice")), first);
  EXPECT_NE(key_of(type, status("job-1", "alicf")), first);
  // The other members are not part of the key.
  ase_wire::JobStatus other = status("job-1", "alice");
  other.server_id("asered-b");
  other.message("another message");
  other.state(ase_wire::JOB_FAILED);
  EXPECT_EQ(key_of(type, other), first);
}

TEST(GuardedType, SamplesWithinTheBoundRoundTrip) {
  Status type(3, MAX_ID_LENGTH);
  ase_wire::JobStatus in = status(std::string(MAX_ID_LENGTH, 'j'), "bob");
  in.message("done");
  in.progress(0.5);
  SerializedPayload_t payload(type.getSerializedSizeProvider(&in)());
  ASSERT_TRUE(type.serialize(&in, &payload));
  EXPECT_TRUE(ase::dds::leading_strings_within(payload, 3, MAX_ID_LENGTH));
  ase_wire::JobStatus out;
  ASSERT_TRUE(type.deserialize(&payload, &out));
  EXPECT_EQ(ase::wire::text(out.job_id()), std::string(MAX_ID_LENGTH, 'j'));
  EXPECT_EQ(ase::wire::text(out.client_id()), "bob");
  EXPECT_EQ(ase::wire::text(out.message()), "done");
}

TEST(GuardedType, OversizeOrTruncatedSamplesAreRefusedAndLeaveAnEmptyObject) {
  // A type whose leading ids may be up to 4 characters: a 5-character id is
  // refused from the raw CDR, before the generated code would cut it.
  Status narrow(3, 4);
  Status wide(3, MAX_ID_LENGTH);
  ase_wire::JobStatus in = status("abcde", "ok");
  SerializedPayload_t payload(wide.getSerializedSizeProvider(&in)());
  ASSERT_TRUE(wide.serialize(&in, &payload));
  EXPECT_FALSE(ase::dds::leading_strings_within(payload, 1, 4));
  EXPECT_TRUE(ase::dds::leading_strings_within(payload, 1, 5));
  const uint64_t refused = ase::dds::refused_samples();
  ase_wire::JobStatus out = status("stale", "stale");
  EXPECT_FALSE(narrow.deserialize(&payload, &out));
  EXPECT_EQ(ase::wire::text(out.job_id()), "");
  EXPECT_EQ(ase::dds::refused_samples(), refused + 1);
  // Cut inside the job id's characters: refused, no exception.
  payload.length = 10;
  EXPECT_FALSE(wide.deserialize(&payload, &out));
  // Cut after the ids, inside the message: the generated code throws
  // NotEnoughMemoryException; the guarded type refuses.
  ase_wire::JobStatus long_message = status("j", "c");
  long_message.message(std::string(1000, 'm'));
  SerializedPayload_t cut(wide.getSerializedSizeProvider(&long_message)());
  ASSERT_TRUE(wide.serialize(&long_message, &cut));
  cut.length = 200;
  EXPECT_FALSE(wide.deserialize(&cut, &out));
  EXPECT_EQ(ase::wire::text(out.client_id()), "");
  EXPECT_EQ(ase::dds::refused_samples(), refused + 3);
}

// Found by tests/fuzz/fuzz_wire_samples (regressions/wire_samples/
// oom-state-kinds-length): the generated code resized a sequence of enums to
// the length the sample claims before reading it, so a 1 KB request claiming
// 1.8e9 state kinds allocated 7 GB. idl/bounded_sequences.cmake checks the
// payload first: the sample is refused and nothing near that size is
// allocated.
TEST(GuardedType, ASequenceLengthBeyondThePayloadIsRefusedBeforeAnyAllocation) {
  using Request = GuardedType<ase_wire::JobRequestPubSubType, ase_wire::JobRequest>;
  Request type(4, MAX_ID_LENGTH);
  ase_wire::JobRequest r;
  r.job_id("j");
  r.client_id("alice");
  r.has_inline_model(true);
  r.inline_model().state_kinds({static_cast<ase_wire::WireStateKind>(2), static_cast<ase_wire::WireStateKind>(1),
                                static_cast<ase_wire::WireStateKind>(2)});
  SerializedPayload_t payload(type.getSerializedSizeProvider(&r)());
  ASSERT_TRUE(type.serialize(&r, &payload));
  // The sequence as CDR (little endian): length 3, then 2, 1, 2.
  const unsigned char pattern[16] = {3, 0, 0, 0, 2, 0, 0, 0, 1, 0, 0, 0, 2, 0, 0, 0};
  unsigned char* at = std::search(payload.data, payload.data + payload.length, pattern, pattern + 16);
  ASSERT_NE(at, payload.data + payload.length) << "state kinds not found in the payload";
  const uint32_t forged = 0x70000000u;  // 1.9e9 values, 7.5 GB as a vector
  std::memcpy(at, &forged, 4);
  ase_wire::JobRequest out;
  g_largest_allocation = 0;
  EXPECT_FALSE(type.deserialize(&payload, &out));
  EXPECT_LT(g_largest_allocation.load(), size_t(1) << 20);
  EXPECT_TRUE(out.inline_model().state_kinds().empty());
}

}  // namespace

