// Writes the fuzz targets' seed corpora: small real inputs of each entry
// point, made by the project's own writers (the corpora in
// tests/fuzz/corpus/ were written by this program; rerun it after a change
// of the wire types or the file formats):
//   make_seeds OUT_DIR  ->  OUT_DIR/<target>/... (wire_samples, model_files, mat_files, journal)
// wire_samples: a request of every job kind (inline dense, sparse and ASE models, a
// published model id), a dense, a sparse and an ASE model sample, a status,
// a result, a cancel and an announcement, serialized as a writer sends them;
// model_files: an ase-model/1, an ase-sparse/1, an ase-aeroelastic/1 and an
// ase-gaf/1 file; mat_files: MAT v5 files with A, B, C, D, with E, and with M, K;
// journal: a journal with a job in every state and two models.

#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include <fastdds/dds/topic/TypeSupport.hpp>

#include "aeroelastic/sparse_wing.h"
#include "aeroelastic/wing_generator.h"
#include "dds/dds_support.h"
#include "io/ase_json.h"
#include "io/mat.h"
#include "io/model_file.h"
#include "job_journal.h"
#include "wire/convert.h"

namespace {

namespace fs = std::filesystem;
using namespace ase;

void write_bytes(const fs::path& path, const std::vector<unsigned char>& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

template <class T>
std::vector<unsigned char> serialize(const char* topic, T sample) {
  eprosima::fastdds::dds::TypeSupport type = ase::dds::topic_type(topic);
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type->getSerializedSizeProvider(&sample)());
  if (!type->serialize(&sample, &payload)) throw std::runtime_error(std::string("cannot serialize on ") + topic);
  return std::vector<unsigned char>(payload.data, payload.data + payload.length);
}

SparseDescriptorModel small_sparse() {
  SparseWingParameters p;
  p.wing.elements = 2;
  return generate_sparse_wing(p).model;
}

AseModel small_ase() {
  WingParameters p = wing_preset("goland");
  p.modes = 2;
  p.lags = 1;
  return generate_wing(p).model;
}

ase_wire::JobRequest request(const std::string& job, ase_wire::JobKind kind) {
  ase_wire::JobRequest r;
  r.job_id(job);
  r.client_id("alice");
  r.target_server("srv");
  r.kind(kind);
  ReduceJob reduce;
  reduce.options.order = 2;
  r.reduce(wire::to_wire(reduce));
  SweepJob sweep;
  r.sweep(wire::to_wire(sweep));
  r.analyze(wire::to_wire(FlutterOptions{}));
  r.synthesize(wire::to_wire(SynthesizeJob{}));
  StudyJob study;
  study.reduce = reduce.options;
  study.values = {60.0, 80.0, 100.0};
  r.study(wire::to_wire(study));
  return r;
}

void wire_seeds(const fs::path& dir) {
  const StateSpace h3 = hammerand_three_state();
  const SparseDescriptorModel sparse = small_sparse();
  const AseModel ase = small_ase();
  int k = 0;
  const auto put = [&](const std::vector<unsigned char>& bytes) {
    write_bytes(dir / ("seed-" + std::to_string(k++) + ".cdr"), bytes);
  };
  for (ase_wire::JobKind kind : {ase_wire::JOB_SWEEP, ase_wire::JOB_REDUCE, ase_wire::JOB_SYNTHESIZE,
                                 ase_wire::JOB_ANALYZE, ase_wire::JOB_STUDY}) {
    ase_wire::JobRequest r = request("j" + std::to_string(k), kind);
    if (kind == ase_wire::JOB_ANALYZE || kind == ase_wire::JOB_STUDY || kind == ase_wire::JOB_SYNTHESIZE) {
      r.has_inline_ase(true);
      r.inline_ase(wire::to_wire(ase));
    } else {
      r.has_inline_model(true);
      r.inline_model(wire::to_wire(h3));
    }
    put(serialize(ase::dds::kTopicRequest, r));
  }
  ase_wire::JobRequest sparse_request = request("js", ase_wire::JOB_REDUCE);
  sparse_request.has_inline_model(true);
  sparse_request.inline_model(wire::to_wire(sparse));
  put(serialize(ase::dds::kTopicRequest, sparse_request));
  ase_wire::JobRequest by_id = request("jm", ase_wire::JOB_REDUCE);
  by_id.model_id("wing");
  put(serialize(ase::dds::kTopicRequest, by_id));

  ase_wire::ModelSample dense;
  dense.model_id("h3");
  dense.client_id("alice");
  dense.model(wire::to_wire(h3));
  put(serialize(ase::dds::kTopicModel, dense));
  ase_wire::ModelSample sparse_sample = dense;
  sparse_sample.model_id("sparse");
  sparse_sample.model(wire::to_wire(sparse));
  put(serialize(ase::dds::kTopicModel, sparse_sample));
  ase_wire::ModelSample ase_sample = dense;
  ase_sample.model_id("goland");
  ase_sample.is_ase(true);
  ase_sample.ase(wire::to_wire(ase));
  put(serialize(ase::dds::kTopicModel, ase_sample));

  ase_wire::JobStatus status;
  status.job_id("j1");
  status.client_id("alice");
  status.server_id("srv");
  status.state(ase_wire::JOB_RUNNING);
  status.stage("gramians");
  put(serialize(ase::dds::kTopicStatus, status));
  ase_wire::JobResult result;
  result.job_id("j1");
  result.client_id("alice");
  result.server_id("srv");
  result.state(ase_wire::JOB_SUCCEEDED);
  result.document("{\"job\": \"reduce\"}");
  result.has_reduced(true);
  result.reduced(wire::to_wire(h3));
  result.hsv({3.0, 2.0, 1.0});
  put(serialize(ase::dds::kTopicResult, result));
  ase_wire::CancelRequest cancel;
  cancel.job_id("j1");
  cancel.client_id("alice");
  put(serialize(ase::dds::kTopicCancel, cancel));
  ase_wire::ServerAnnouncement announcement;
  announcement.server_id("srv");
  announcement.version("0.1.0");
  announcement.workers(2);
  put(serialize(ase::dds::kTopicServer, announcement));
}

void json_seeds(const fs::path& dir) {
  write_model_file((dir / "h3.json").string(), hammerand_three_state());
  write_sparse_model_file((dir / "sparse.json").string(), small_sparse());
  write_ase_model_file((dir / "goland.json").string(), small_ase());
  WingParameters p = wing_preset("goland");
  p.modes = 2;
  p.lags = 1;
  write_gaf_file((dir / "gaf.json").string(), generate_wing(p).table);
}

void mat_seeds(const fs::path& dir) {
  const StateSpace h3 = hammerand_three_state();
  write_model_file((dir / "h3.mat").string(), h3);
  write_mat_variables((dir / "descriptor.mat").string(),
                      {{"A", h3.A}, {"B", h3.B}, {"C", h3.C}, {"E", Eigen::MatrixXd::Identity(3, 3)}});
  const Eigen::MatrixXd M = Eigen::MatrixXd::Identity(2, 2);
  Eigen::MatrixXd K(2, 2);
  K << 2, -1, -1, 2;
  write_mat_variables((dir / "second_order.mat").string(),
                      {{"M", M}, {"K", K}, {"B", Eigen::MatrixXd::Ones(2, 1)}, {"C", Eigen::MatrixXd::Ones(1, 2)}});
}

void journal_seeds(const fs::path& dir) {
  const fs::path state = dir / "state";
  fs::remove_all(state);
  fs::create_directories(state);
  {
    server::JobJournal j(state.string(), false);
    j.set_server_id("srv");
    ase_wire::JobRequest r = request("q1", ase_wire::JOB_REDUCE);
    r.has_inline_model(true);
    r.inline_model(wire::to_wire(hammerand_three_state()));
    j.queued(r, "h3", 100.0);
    r.job_id("r1");
    j.queued(r, "h3", 101.0);
    j.running("r1", "alice");
    r.job_id("d1");
    j.queued(r, "h3", 102.0);
    j.running("d1", "alice");
    ase_wire::JobResult res;
    res.job_id("d1");
    res.client_id("alice");
    res.server_id("srv");
    res.state(ase_wire::JOB_SUCCEEDED);
    res.document("{\"job\": \"reduce\"}");
    res.hsv({3.0, 2.0, 1.0});
    j.finished(res, 100);
    r.job_id("x1");
    j.rejected(r, "h3", 103.0, "queue full");
    r.job_id("h1");
    j.queued(r, "h3", 104.0);
    j.handed_over("h1", "alice", "srv2");
    ase_wire::ModelSample m;
    m.model_id("h3");
    m.client_id("alice");
    m.model(wire::to_wire(hammerand_three_state()));
    j.put_model(m);
    m.model_id("sparse");
    m.model(wire::to_wire(small_sparse()));
    j.put_model(m);
  }  // closed: the WAL is checkpointed into asered.db
  fs::copy_file(state / "asered.db", dir / "journal.db", fs::copy_options::overwrite_existing);
  fs::remove_all(state);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: make_seeds OUT_DIR\n";
    return 2;
  }
  const fs::path out = argv[1];
  try {
    for (const char* d : {"wire_samples", "model_files", "mat_files", "journal"}) fs::create_directories(out / d);
    wire_seeds(out / "wire_samples");
    json_seeds(out / "model_files");
    mat_seeds(out / "mat_files");
    journal_seeds(out / "journal");
  } catch (const std::exception& e) {
    std::cerr << "make_seeds: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
