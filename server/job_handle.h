#pragma once
// One job's terminal state, after rclcpp_action's ServerGoalHandle: succeed,
// fail or cancel end the job exactly once (a second call is a logic error),
// and a handle destroyed without a terminal state fails its job with a
// message, so no code path can leave a job silent.

#include <functional>
#include <iostream>
#include <stdexcept>
#include <string>

#include "ase.h"

namespace ase::server {

class JobHandle {
 public:
  /// Publishes the terminal state; result is null for failures and cancels.
  using Finish = std::function<void(ase_wire::JobState, const std::string& message, ase_wire::JobResult* result)>;

  JobHandle(std::string job_id, Finish finish) : job_id_(std::move(job_id)), finish_(std::move(finish)) {}
  JobHandle(const JobHandle&) = delete;
  JobHandle& operator=(const JobHandle&) = delete;
  ~JobHandle() {
    if (done_) return;
    try {
      end(ase_wire::JOB_FAILED, "internal error: the job ended without a terminal state", nullptr);
    } catch (const std::exception& e) {
      std::cerr << "job " << job_id_ << ": could not publish its terminal state: " << e.what() << "\n";
    }
  }

  void succeed(ase_wire::JobResult& result) { end(ase_wire::JOB_SUCCEEDED, "", &result); }
  void fail(const std::string& message) { end(ase_wire::JOB_FAILED, message, nullptr); }
  void cancel(const std::string& message) { end(ase_wire::JOB_CANCELLED, message, nullptr); }
  bool done() const { return done_; }

 private:
  void end(ase_wire::JobState state, const std::string& message, ase_wire::JobResult* result) {
    if (done_) throw std::logic_error("job " + job_id_ + ": a second terminal state");
    done_ = true;
    finish_(state, message, result);
  }

  std::string job_id_;
  Finish finish_;
  bool done_ = false;
};

}  // namespace ase::server
