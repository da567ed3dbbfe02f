#pragma once
// Progress reporting and cooperative cancellation for long computations.
// The numerics call report() between stages and check() inside long loops
// (per alpha point, per Schur block of Hammarling's method); the server maps
// these to job status samples and cancel requests. No DDS here.

#include <atomic>
#include <chrono>
#include <functional>
#include <mutex>
#include <string>
#include <vector>

#include "core/errors.h"

namespace ase {

/// Wall time per named stage of a job ("Schur form", "controllability
/// Gramian", ...), summed over repeats: a stage run k times counts k. Stages
/// may nest (an alpha sweep point contains its Gramians) and may run on
/// several threads at once (the sweep's points), so stage sums can exceed
/// the job's wall time. Thread-safe.
class StageTimings {
 public:
  struct Entry {
    std::string stage;
    double seconds = 0.0;
    int count = 0;
  };
  void add(const std::string& stage, double seconds) {
    std::lock_guard<std::mutex> lock(mu_);
    for (Entry& e : entries_) {
      if (e.stage == stage) {
        e.seconds += seconds;
        ++e.count;
        return;
      }
    }
    entries_.push_back({stage, seconds, 1});
  }
  /// In the order the stages first ended.
  std::vector<Entry> entries() const {
    std::lock_guard<std::mutex> lock(mu_);
    return entries_;
  }

 private:
  mutable std::mutex mu_;
  std::vector<Entry> entries_;
};

struct JobControl {
  /// Called with progress in [0, 1] and a short stage name. May be empty.
  std::function<void(double, const std::string&)> progress;
  /// When non-null and set, check() throws ase::Cancelled.
  const std::atomic<bool>* cancel = nullptr;
  /// When non-null, TimedStage adds each stage's wall time here.
  StageTimings* timings = nullptr;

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
  sub.timings = parent->timings;
  sub.progress = [parent, lo, hi, label = std::move(label), mode](double f, const std::string& stage) {
    parent->report(lo + (hi - lo) * f, mode == SubStage::kPass      ? stage
                                       : mode == SubStage::kPrefix ? label + stage
                                                                   : label);
  };
  return sub;
}

/// Times a scope as one stage of ctl's job (nothing when ctl or its timings
/// are null): `TimedStage t(ctl, "Schur form");`.
class TimedStage {
 public:
  TimedStage(const JobControl* ctl, std::string stage)
      : timings_(ctl ? ctl->timings : nullptr), stage_(std::move(stage)), start_(std::chrono::steady_clock::now()) {}
  ~TimedStage() {
    if (timings_) {
      timings_->add(stage_, std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count());
    }
  }
  TimedStage(const TimedStage&) = delete;
  TimedStage& operator=(const TimedStage&) = delete;

 private:
  StageTimings* timings_;
  std::string stage_;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace ase
