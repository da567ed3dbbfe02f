#pragma once
// Workers and the watchdog: where jobs run and where time is kept.
//
// Owns: the worker threads (each pops a job key from the fair queue, starts
// it in the job table, runs the job layer through execute() and ends it with
// a JobHandle) and the watchdog thread (every 100 ms: deadlines and orphans,
// 0.5 s heartbeats of running jobs, retention, ends the journal refused).
// Calls: JobTable, Publisher, ModelCache (find), execute() (job_execution.h),
// the FairQueue of job keys. No DDS of its own: everything it says goes
// through the publisher.

#include <atomic>
#include <memory>
#include <condition_variable>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "fair_queue.h"
#include "job_table.h"
#include "model_cache.h"
#include "peers.h"
#include "publisher.h"
#include "study_points.h"
#include "wire/request_limits.h"

namespace ase::server {

class Workers {
 public:
  struct Context {
    std::string server_id;
    int workers = 1;
    wire::RequestLimits limits;
    double time_limit_s = 3600;
    double orphan_grace_s = 60;
    /// Where a study's points go (study_points.h); null: a study runs its
    /// points on the worker that took it, one after the other.
    dds::Participant* participant = nullptr;
    Peers* peers = nullptr;
  };
  Workers(Context context, JobTable& table, Publisher& publisher, ModelCache& models,
          FairQueue<JobTable::Key>& queue);
  ~Workers();

  void start();
  /// Joins the workers (the queue must be closed first), then the watchdog.
  void stop();
  int count() const { return ctx_.workers; }

 private:
  void worker_loop();
  void run(const JobTable::Key& key, JobTable::Started started);
  /// A study on a thread of its own (it holds no worker while its points
  /// run, study_points.h); finished ones are joined by the watchdog.
  void run_study(const JobTable::Key& key, JobTable::Started started);
  void reap_studies(bool all);
  void watchdog_loop();

  const Context ctx_;
  JobTable& table_;
  Publisher& publisher_;
  ModelCache& models_;
  FairQueue<JobTable::Key>& queue_;
  std::vector<std::thread> workers_;
  std::thread watchdog_;
  std::mutex take_mu_;  // pop + start, one worker at a time
  std::mutex mu_;
  std::condition_variable cv_;
  bool stop_ = false;  // guarded by mu_ (the watchdog's)
  std::atomic<int> busy_{0};
  struct Study {
    std::thread thread;
    std::shared_ptr<std::atomic<bool>> done;
  };
  std::mutex studies_mu_;
  std::vector<Study> studies_;
  /// The studies' DDS entities (with a participant and peers), kept for the
  /// server's life.
  std::unique_ptr<StudyHub> study_hub_;
};

}  // namespace ase::server
