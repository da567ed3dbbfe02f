#pragma once
// Progress reporting and cooperative cancellation for long computations.
// The numerics call report() between stages and check() inside long loops
// (per alpha point, per Schur block of Hammarling's method); the server maps
// these to job status samples and cancel requests. No DDS here.

#include <atomic>
#include <functional>
#include <string>

#include "core/errors.h"

namespace ase {

struct JobControl {
  /// Called with progress in [0, 1] and a short stage name. May be empty.
  std::function<void(double, const std::string&)> progress;
  /// When non-null and set, check() throws ase::Cancelled.
  const std::atomic<bool>* cancel = nullptr;

  void report(double fraction, const std::string& stage) const {
    if (progress) progress(fraction, stage);
  }
  void check(const char* where) const {
    if (cancel != nullptr && cancel->load(std::memory_order_relaxed)) {
      throw Cancelled(std::string("cancelled during ") + where);
    }
  }
};

}  // namespace ase
