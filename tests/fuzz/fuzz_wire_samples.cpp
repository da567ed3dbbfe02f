// libFuzzer target: a serialized sample (RTPS payload: encapsulation header
// and CDR) as a server's or a client's reader takes it, on every topic.
//
// Each input is deserialized through the type support of every topic
// (dds::topic_type: the generated types inside GuardedType, as each reader
// registers them); where one succeeds, the sample goes down the path the
// server takes:
//  - a JobRequest through check_admissible (kind, model reference, every
//    dimension and limit, the memory estimate), then the inline model's
//    conversion (server::inline_model) and parameters_from_wire;
//  - a ModelSample through the model cache's conversion
//    (server::convert_model_sample: check_model, then from_wire or
//    sparse_from_wire, the ASE assembly and the content hash);
//  - the other types (announcement, status, result, cancel) are read for
//    their identifiers, as their listeners do first.
// Bad input must come out as ase::InvalidInput; any other exception escapes
// and libFuzzer reports it.

#include <cstring>
#include <string>
#include <vector>

#include <fastdds/dds/topic/TypeSupport.hpp>

#include "ase.h"
#include "core/errors.h"
#include "dds/dds_support.h"
#include "fuzz_support.h"
#include "job_execution.h"
#include "model_cache.h"
#include "wire/convert.h"
#include "wire/text.h"

namespace {

namespace fdds = eprosima::fastdds::dds;
using ase::InvalidInput;

struct Topic {
  const char* name;
  fdds::TypeSupport type;
};

std::vector<Topic>& topics() {
  static std::vector<Topic> all = [] {
    std::vector<Topic> t;
    for (const char* name : {ase::dds::kTopicServer, ase::dds::kTopicModel, ase::dds::kTopicRequest,
                             ase::dds::kTopicStatus, ase::dds::kTopicResult, ase::dds::kTopicCancel}) {
      t.push_back({name, ase::dds::topic_type(name)});
    }
    return t;
  }();
  return all;
}

void on_request(const ase_wire::JobRequest& r, const ase::wire::RequestLimits& limits) {
  try {
    ase::server::check_admissible(r, limits);
  } catch (const InvalidInput&) {
    return;  // REJECTED, as the intake answers
  }
  try {
    (void)ase::server::inline_model(r, limits);
    (void)ase::wire::parameters_from_wire(r);
  } catch (const InvalidInput&) {
  }
}

void on_model(const ase_wire::ModelSample& m, size_t bytes, const ase::wire::RequestLimits& limits) {
  ase::fuzz::run_entry_point([&] { (void)ase::server::convert_model_sample(m, limits, bytes); });
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const ase::wire::RequestLimits limits = ase::fuzz::small_limits();
  if (size == 0 || size > (1u << 20)) return 0;
  for (Topic& t : topics()) {
    eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<uint32_t>(size));
    std::memcpy(payload.data, data, size);
    payload.length = static_cast<uint32_t>(size);
    void* sample = t.type->createData();
    if (t.type->deserialize(&payload, sample)) {
      const std::string name = t.name;
      if (name == ase::dds::kTopicRequest) {
        on_request(*static_cast<ase_wire::JobRequest*>(sample), limits);
      } else if (name == ase::dds::kTopicModel) {
        on_model(*static_cast<ase_wire::ModelSample*>(sample), size, limits);
      } else if (name == ase::dds::kTopicStatus) {
        (void)ase::wire::text(static_cast<ase_wire::JobStatus*>(sample)->job_id());
      } else if (name == ase::dds::kTopicResult) {
        (void)ase::wire::text(static_cast<ase_wire::JobResult*>(sample)->job_id());
      }
    }
    t.type->deleteData(sample);
  }
  return 0;
}
