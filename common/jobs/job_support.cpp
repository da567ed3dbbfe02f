#include "jobs/job_support.h"

#include <Eigen/Eigenvalues>

#include <fstream>

#include "core/errors.h"
#include "reduction/frequency_response.h"
#include "io/json.h"
#include "io/mat.h"
#include "sparse/lowrank_balanced_truncation.h"

#include <chrono>
#include <cmath>

namespace ase::jobs_detail {

nlohmann::json vec(const Eigen::VectorXd& v) {
  nlohmann::json a = nlohmann::json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(v(i));
  return a;
}

Eigen::VectorXd vec_from(const nlohmann::json& a) {
  Eigen::VectorXd v(a.size());
  for (size_t i = 0; i < a.size(); ++i) v(i) = a[i].get<double>();
  return v;
}


bool take_lowrank(const SparseDescriptorModel& model, ReducePath path, int threshold, int max_dense_states) {
  if (path == ReducePath::kLowRank) return true;
  if (path == ReducePath::kDense) {
    if (max_dense_states > 0 && model.n() > max_dense_states) {
      throw InvalidInput("the dense path was requested for a " + std::to_string(model.n()) +
                         "-state sparse model, above this server's dense limit of " +
                         std::to_string(max_dense_states) + " states (ReduceJob::path lowrank or auto)");
    }
    return false;
  }
  return model.n() > threshold || (max_dense_states > 0 && model.n() > max_dense_states);
}

// The dense equivalent (E^-1 A, E^-1 B) with the model's kinds and name.
StateSpace densified(const SparseDescriptorModel& model) {
  StateSpace s = to_dense_state_space(model);
  s.name = model.name;
  s.state_kinds = model.state_kinds;
  s.output_kind = model.output_kind;
  return s;
}

nlohmann::json adi_json(const LowRankAdiResult& r) {
  return {{"iterations", r.iterations},
          {"residual", r.residual},
          {"rank", static_cast<int>(r.Z.cols())},
          {"columns_before_compression", r.columns_before_compression},
          {"factorizations", r.factorizations},
          {"residual_history", r.residual_history},
          {"notes", r.notes}};
}

nlohmann::json state_space_json_summary(const StateSpace& sys) {
  return {{"name", sys.name}, {"n", sys.n()}, {"m", sys.m()}, {"p", sys.p()},
          {"output_kind", to_string(sys.output_kind)}, {"state_kinds", sys.has_state_kinds()}};
}

nlohmann::json sparse_model_json(const SparseDescriptorModel& m) {
  return {{"name", m.name}, {"n", m.n()}, {"m", m.m()}, {"p", m.p()},
          {"output_kind", to_string(m.output_kind)}, {"state_kinds", !m.state_kinds.empty()},
          {"sparse", true}, {"nnz_A", m.A.nonZeros()}, {"nnz_E", m.identity_E() ? 0 : m.E.nonZeros()}};
}


}  // namespace ase::jobs_detail
