#pragma once
// Helpers the job functions share (not part of the job layer's interface).

#include <nlohmann/json.hpp>

#include <Eigen/Dense>

#include "jobs/jobs.h"
#include "sparse/lowrank_adi.h"
#include "sparse/sparse_model.h"

namespace ase::jobs_detail {

nlohmann::json vec(const Eigen::VectorXd& v);
Eigen::VectorXd vec_from(const nlohmann::json& a);
/// The low-rank path for this model and request (ReducePath::kAuto: above
/// `threshold` states, or above the dense limit).
bool take_lowrank(const SparseDescriptorModel& model, ReducePath path, int threshold, int max_dense_states);
/// E^-1 A etc. formed densely, for the dense path on a sparse model.
StateSpace densified(const SparseDescriptorModel& model);
nlohmann::json adi_json(const LowRankAdiResult& r);
nlohmann::json sparse_model_json(const SparseDescriptorModel& m);
/// The documents' "model" summary of a dense model: name, n, m, p, output
/// kind, whether it has state kinds.
nlohmann::json state_space_json_summary(const StateSpace& sys);

}  // namespace ase::jobs_detail
