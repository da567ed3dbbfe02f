// Publishing models (dense, ASE, sparse) to the servers' model caches: the
// model writer once matched, the sample, and the wait for every server's
// acknowledgment. Calls dds/ (write_checked) and wire/ (to_wire, content_hash).
#include "wire/text.h"
#include "client.h"
#include "client_internal.h"

#include <stdexcept>

#include "dds/dds_support.h"
#include "wire/convert.h"

namespace ase {

namespace fdds = eprosima::fastdds::dds;
using client_detail::check_id_length;

namespace {

// Writes a model sample and waits until every matched server acknowledged it
// (reliable), so a job submitted next finds the model in the server's cache.
std::string publish_sample(eprosima::fastdds::dds::DataWriter* writer, const std::string& model_id,
                           const std::string& hash, const std::string& client_id,
                           ase_wire::StateSpaceData&& data, const AseModel* ase) {
  check_id_length("model id", model_id);
  ase_wire::ModelSample m;
  m.model_id(model_id);
  m.content_hash(hash);
  m.client_id(client_id);
  m.model(std::move(data));
  if (ase != nullptr) {
    m.is_ase(true);
    m.ase(wire::to_wire(*ase));
  }
  if (!dds::write_checked(writer, &m, "publish_model " + wire::text(m.model_id()), dds::WriteImportance::kMustArrive)) {
    throw std::runtime_error("publish_model: the DDS write of model " + wire::text(m.model_id()) + " failed");
  }
  writer->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(30, 0));
  return model_id;
}

}  // namespace

fdds::DataWriter* Client::ready_model_writer() {
  require_writer("publish");
  // Written once every discovered server has matched the model writer, so
  // that publish_sample's acknowledgment wait covers them all.
  wait_matched(model_writer_, std::chrono::seconds(2));
  return model_writer_;
}

std::string Client::publish_model(const StateSpace& sys, std::string model_id) {
  sys.validate("publish_model");
  const std::string hash = wire::content_hash(sys);
  if (model_id.empty()) model_id = (sys.name.empty() ? "model" : sys.name) + "-" + hash;
  return publish_sample(ready_model_writer(), model_id, hash, options_.client_id, wire::to_wire(sys), nullptr);
}

std::string Client::publish_model(const SparseDescriptorModel& model, std::string model_id) {
  model.validate("publish_model");
  const std::string hash = wire::content_hash(model);
  if (model_id.empty()) model_id = (model.name.empty() ? "sparse" : model.name) + "-" + hash;
  return publish_sample(ready_model_writer(), model_id, hash, options_.client_id, wire::to_wire(model), nullptr);
}

std::string Client::publish_model(const AseModel& model, std::string model_id) {
  model.validate("publish_model");
  const std::string hash = wire::content_hash(model);
  if (model_id.empty()) model_id = (model.name.empty() ? "ase" : model.name) + "-" + hash;
  return publish_sample(ready_model_writer(), model_id, hash, options_.client_id, wire::to_wire(assemble(model)), &model);
}

}  // namespace ase
