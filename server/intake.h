#pragma once
// Intake: what arrives from analysts, checked and turned into jobs.
//
// Owns: the readers of ase/job/request, ase/job/cancel and ase/model (their
// listeners only check who wrote a sample and hand it over), the remote
// writers' partitions (the identity check), the intake queue and its thread,
// and admission: which server takes a request, the shape and size checks,
// the queue capacity, the journal-first QUEUED transition and the push onto
// the fair queue. Cancels and hand-overs (a request that names another
// server) go to the job table from here too; so do lost client participants.
// Per-analyst budgets (budgets.h) are applied here: the intake backlog (a
// flood waits in its own analyst's share), the request rate, and the queue.
// Calls: WriterPartitions, Budgets, JobTable, Publisher, Peers (should_take), ModelCache (offer),
// check_admissible (job_execution.h), the FairQueue of job keys.

#include <atomic>
#include <condition_variable>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "budgets.h"
#include "dds/dds_support.h"
#include "fair_queue.h"
#include "job_table.h"
#include "model_cache.h"
#include "peers.h"
#include "publisher.h"
#include "wire/request_limits.h"

namespace ase::server {

/// The partitions of every remote writer of requests, cancels and models,
/// from discovery (made before the participant, so that no writer's
/// discovery is missed): the identity check reads them.
class WriterPartitions {
 public:
  /// A remote writer discovered (alive) or gone (from a DDS thread).
  void on_writer(const std::string& guid, const std::string& topic, const std::vector<std::string>& partitions,
                 bool alive);
  /// Whether the writer is in exactly `partition` and no other.
  bool only_in(const std::string& writer_guid, const std::string& partition);

 private:
  std::mutex mu_;
  std::map<std::string, std::vector<std::string>> partitions_;
};

class Intake {
 public:
  struct Context {
    std::string server_id;
    wire::RequestLimits limits;
    double orphan_grace_s = 60;
    const Budgets* budgets = nullptr;  ///< null: the default budget for everyone
  };
  Intake(Context context, dds::Participant& participant, WriterPartitions& writers, JobTable& table,
         Publisher& publisher, Peers& peers, ModelCache& models, FairQueue<JobTable::Key>& queue);
  ~Intake();

  /// Creates the readers and starts the intake thread.
  void start();
  /// Answers every later request "shutting down", drains what is in intake
  /// and joins its thread. Idempotent.
  void stop();

  /// Requests, cancels and models dropped by the identity check.
  uint64_t foreign_samples() const { return foreign_samples_.load(); }
  /// Requests dropped unanswered: their analyst's intake backlog and the
  /// stubs beyond it (kStubsPerBacklog times as many) were full.
  uint64_t dropped_requests() const { return dropped_.load(); }
  /// Past an analyst's intake backlog a request is kept as a stub (its ids
  /// alone, about 1 KB) and refused in its turn: up to this many times the
  /// backlog, so a burst gets its answers without holding its payloads.
  static constexpr size_t kStubsPerBacklog = 8;

 private:
  struct Incoming {
    bool is_cancel = false;
    ase_wire::JobRequest request;
    ase_wire::CancelRequest cancel;
    std::string writer_prefix;
    std::string refused;  ///< a stub: refused with this once its id is checked
  };
  /// One analyst's waiting requests and cancels, in arrival order.
  struct Lane {
    std::deque<Incoming> items;
    size_t full = 0;   ///< requests with their payloads (the intake backlog)
    size_t stubs = 0;  ///< requests past it, kept as ids
  };
  using RequestListener = dds::TakeAllListener<ase_wire::JobRequest>;
  using CancelListener = dds::TakeAllListener<ase_wire::CancelRequest>;
  using ModelListener = dds::TakeAllListener<ase_wire::ModelSample>;

  /// Whether the writer of a sample (its GUID) is in exactly the partition
  /// of the client id the sample names. With DDS Security the permissions
  /// bind a writer's partitions to its certificate; without, it keeps honest
  /// clients apart. A sample that fails it is dropped (logged): answering it
  /// would write into the named client's partition.
  bool from_its_client(const std::string& writer_guid, const std::string& client_id, const char* what,
                       const std::string& job_or_model);
  void enqueue(Incoming&& in);
  void loop();
  /// `refused`: not empty for a stub, which is answered REJECTED with it.
  void on_request(ase_wire::JobRequest&& r, const std::string& writer, const std::string& refused = "");
  void on_cancel(const ase_wire::CancelRequest& c);
  void reject(const ase_wire::JobRequest& r, const std::string& message, double received_unix);
  /// The analyst's request-rate budget (a token bucket): empty, or why not.
  std::string over_rate(const std::string& client_id);
  const Budget& budget_of(const std::string& client_id) const;

  const Context ctx_;
  dds::Participant& participant_;
  WriterPartitions& writers_;
  JobTable& table_;
  Publisher& publisher_;
  Peers& peers_;
  ModelCache& models_;
  FairQueue<JobTable::Key>& queue_;
  std::unique_ptr<RequestListener> request_listener_;
  std::unique_ptr<CancelListener> cancel_listener_;
  std::unique_ptr<ModelListener> model_listener_;
  std::atomic<uint64_t> foreign_samples_{0};
  std::atomic<uint64_t> dropped_{0};
  const Budgets default_budgets_;
  struct Bucket {
    double tokens = 0;
    std::chrono::steady_clock::time_point at{};
    bool primed = false;
  };
  std::map<std::string, Bucket> buckets_;    // by client id; intake thread only
  std::atomic<bool> accepting_{true};
  std::mutex mu_;
  std::condition_variable cv_;
  // Intake takes the analysts in turn, one item each, so one analyst's
  // burst does not stand before another's request.
  std::map<std::string, Lane> lanes_;  // by client id, guarded by mu_
  std::deque<std::string> turns_;      // analysts with a waiting item, guarded by mu_
  bool stop_ = false;              // guarded by mu_
  std::thread thread_;
};

}  // namespace ase::server
