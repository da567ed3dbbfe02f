#pragma once
// The cost check a server runs on every request and model sample BEFORE it
// converts or allocates anything: every dimension of every matrix, every
// count and iteration cap against documented maxima, and an estimate of the
// job's memory against a per-job budget. Samples are read as they arrived
// (ase_wire types), so a 200-byte request that declares a 4e9 x 4e9 matrix
// costs nothing. The limits and the memory model are documented in
// idl/README.md; a request over a limit is REJECTED with a message naming
// the field, the value and the limit.

#include <cstdint>
#include <string>

#include "ase.h"  // generated

namespace ase::wire {

struct RequestLimits {
  int max_states = 5000;             ///< dense models (asered --max-states)
  int max_sparse_states = 2000000;   ///< sparse / descriptor models (--max-sparse-states)
  int max_inputs_outputs = 1000;     ///< m, p, sensors, controls, gusts
  int64_t max_nonzeros = 100000000;  ///< triplets of A plus E
  int max_lags = 16;                 ///< Roger lag terms of an ASE model
  int max_sweep_points = 10000;      ///< alpha sweep grid or list
  int max_analyze_points = 10000;    ///< flutter sweep points
  int max_iterations = 100000;       ///< ADI and optimizer iteration caps
  int max_synthesis_weights = 100;   ///< R_u values of a synthesis
  double max_job_memory_bytes = 8.0 * (uint64_t(1) << 30);  ///< asered --max-job-memory
};

/// The dimensions a job's memory estimate needs.
struct ModelSize {
  int64_t n = 0, m = 0, p = 0;
  int64_t nonzeros = 0;  ///< of A and E; 0 for a dense model
  bool sparse = false;
};

/// Checks a model's shapes against each other and the limits (no allocation).
/// @throws InvalidInput naming the field, e.g. "inline model: E is
///   4000000000 x 4000000000, the model has 3 states".
ModelSize check_model(const ase_wire::StateSpaceData& model, const RequestLimits& limits,
                      const std::string& context);
ModelSize check_model(const ase_wire::AseModelData& model, const RequestLimits& limits,
                      const std::string& context);

/// Checks a request's parameters (and its inline model, when it has one)
/// against the limits. Returns the inline model's size (n = 0 without one).
ModelSize check_request(const ase_wire::JobRequest& request, const RequestLimits& limits);

/// Estimated peak memory of a job of `kind` on a model of `size` (bytes),
/// from the dominant arrays of each path (idl/README.md, "Memory model"):
///   dense:  20 n^2 doubles (A, its Schur form and vectors, two Gramian
///           factors and Gramians, the SVD and the projections);
///   sparse: 60 complex entries per nonzero (up to four cached LU factors of
///           A + p E with fill) plus both ADI factors, n x min(n, k (m + p))
///           doubles with k = the ADI iteration cap (default 500).
double estimate_job_bytes(ase_wire::JobKind kind, const ModelSize& size, int adi_max_iterations);

/// Throws InvalidInput when the estimate exceeds limits.max_job_memory_bytes,
/// with the estimate and the budget in the message.
void check_job_memory(ase_wire::JobKind kind, const ModelSize& size, int adi_max_iterations,
                      const RequestLimits& limits);

/// The ADI iteration cap a request asks for (its kind's parameters; 0 = 500).
int adi_iterations_of(const ase_wire::JobRequest& request);

}  // namespace ase::wire
