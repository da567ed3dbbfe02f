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

/// How a sub-computation's stage names reach the parent's progress.
enum class SubStage {
  kPass,     ///< as they are
  kPrefix,   ///< label + stage
  kReplace,  ///< label only
};

/// A control for a part of a computation that covers [lo, hi] of `parent`'s
/// progress (f -> lo + (hi - lo) f) and shares its cancel flag. With a null
/// parent the result reports nothing and never cancels.
inline JobControl sub_range(const JobControl* parent, double lo, double hi, std::string label = {},
                            SubStage mode = SubStage::kPass) {
  JobControl sub;
  if (parent == nullptr) return sub;
  sub.cancel = parent->cancel;
  sub.progress = [parent, lo, hi, label = std::move(label), mode](double f, const std::string& stage) {
    parent->report(lo + (hi - lo) * f, mode == SubStage::kPass      ? stage
                                       : mode == SubStage::kPrefix ? label + stage
                                                                   : label);
  };
  return sub;
}

}  // namespace ase
