#pragma once
// What the in-process DDS tests (tests/service/*_test.cpp) build their
// clients and jobs from: client options on a test's own domain, and the
// reduce and sweep jobs of an inline model, a reduce job of a published one.

#include <string>

#include "client.h"

namespace ase::test {

inline Client::Options client_options(int domain, const std::string& id, const std::string& server = "") {
  Client::Options o;
  o.domain = domain;
  o.client_id = id;
  o.server = server;
  return o;
}

inline JobSpec reduce_spec(const StateSpace& sys, int order) {
  JobSpec s;
  s.kind = ase_wire::JOB_REDUCE;
  s.model = sys;
  s.reduce.options.order = order;
  return s;
}

/// A reduce job on a model the client published (by its model id).
inline JobSpec published_reduce_spec(const std::string& model_id, int order) {
  JobSpec s;
  s.kind = ase_wire::JOB_REDUCE;
  s.model_id = model_id;
  s.reduce.options.order = order;
  return s;
}

inline JobSpec sweep_spec(const StateSpace& sys, int points) {
  JobSpec s;
  s.kind = ase_wire::JOB_SWEEP;
  s.model = sys;
  s.sweep.options.points = points;
  return s;
}

}  // namespace ase::test
