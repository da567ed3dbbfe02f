#pragma once
// asered's core: DDS endpoints, the fair job queue, the worker threads, the
// model cache and result retention. Listeners only validate and enqueue;
// workers run the job layer (common/jobs/jobs.h). No numerics here.
//
// Lifecycle of a job (one terminal state each, as rclcpp_action goals):
//   request -> QUEUED (or REJECTED: queue full, unknown kind, missing model)
//           -> RUNNING (progress 0..1 and a stage, at most every 0.2 s)
//           -> SUCCEEDED | FAILED (reason) | CANCELLED
// Cancellation is cooperative: the worker's JobControl is checked inside the
// numerics' long loops; a queued job that is cancelled never starts. A job
// over its time limit is cancelled the same way and ends FAILED.
//
// Load sharing: a request names its target server; a request with no target
// is taken by the live server with the smallest id (from the announcements),
// so every job runs on exactly one server.

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "ase.h"
#include "aeroelastic/ase_model.h"
#include "dds/dds_support.h"
#include "fair_queue.h"
#include "job_execution.h"
#include "job_journal.h"
#include "wire/request_limits.h"
#include "sparse/sparse_model.h"
#include "core/state_space.h"

namespace ase::server {

struct ServerOptions {
  int domain = 0;
  int workers = 0;              ///< <= 0: the number of cores
  std::string profile;          ///< Fast DDS XML profile (empty: see dds_support.h)
  std::string id;               ///< empty: asered-<host>-<pid>
  /// DDS Security enclave (dds/security.h); empty: none.
  std::string security;
  size_t queue_capacity = 256;  ///< queued jobs beyond this are REJECTED
  /// Every request and model sample is checked against these before anything
  /// is allocated (wire/request_limits.h): model sizes (--max-states,
  /// --max-sparse-states), counts, iteration caps and the per-job memory
  /// budget (--max-job-memory).
  wire::RequestLimits limits;
  /// The time limit of every job, s: a request may ask for less
  /// (time_limit_s > 0), never for more; 0, negative or non-finite values
  /// mean this limit.
  double time_limit_s = 3600;
  size_t model_cache_bytes = size_t(2) << 30;  ///< LRU eviction above this
  /// Terminal jobs (every state, REJECTED included) are remembered for late
  /// fetches until either limit is reached, oldest first; then their status
  /// and result instances are unregistered.
  size_t result_retention_count = 1000;
  size_t result_retention_bytes = size_t(512) << 20;
  double result_retention_s = 24 * 3600;
  bool finish_running_on_stop = false;  ///< else running jobs are cancelled on SIGTERM
  /// The job journal's folder (job_journal.h): empty, no durable state (a
  /// restart forgets every job). With one, the server id is kept there too
  /// when `id` is empty, so a restarted server answers under the same name.
  /// A job whose client's participant is lost (its lease ran out: killed,
  /// crashed, cut off) is cancelled after this many more seconds unless the
  /// participant comes back; 0: never. A client that exits cleanly (a
  /// --detach command) leaves its jobs running.
  double orphan_grace_s = 60;
  std::string state_dir;
  bool reset_state = false;  ///< set an unreadable journal aside and start empty
  double announce_period_s = 1.0;
};

class ReductionServer {
  using Clock = std::chrono::steady_clock;

 public:
  /// Creates the DDS entities and starts the workers. @throws dds::DdsError.
  explicit ReductionServer(ServerOptions options);
  ~ReductionServer();
  ReductionServer(const ReductionServer&) = delete;
  ReductionServer& operator=(const ReductionServer&) = delete;

  /// Stops accepting, cancels (or finishes) running jobs, rejects queued ones
  /// with "server shutting down", publishes their final status, joins every
  /// thread and tears DDS down. Idempotent.
  void stop();

  const std::string& id() const { return id_; }
  /// The participant's transports and where they came from (one line).
  const std::string& transports() const { return participant_->transports(); }
  int workers() const { return static_cast<int>(workers_.size()); }
  size_t cached_models() const;
  /// Clients with a result writer (a job in flight or a result retained).
  size_t result_writers() const;
  /// Requests, cancels and models dropped because their writer was not in
  /// the partition of the client id they named (from_its_client).
  uint64_t foreign_samples() const { return foreign_samples_.load(); }
  uint64_t jobs_done() const { return jobs_done_.load(); }
  /// What the start did with the journal (one line each; empty without one).
  const std::vector<std::string>& journal_notes() const { return journal_notes_; }

 private:
  struct Job {
    ase_wire::JobRequest request;
    std::shared_ptr<std::atomic<bool>> cancel;
    std::chrono::steady_clock::time_point received;
  };
  struct CachedModel {
    std::string hash;
    std::shared_ptr<const StateSpace> sys;
    std::shared_ptr<const AseModel> ase;
    std::shared_ptr<const SparseDescriptorModel> sparse;
    size_t bytes = 0;
    uint64_t last_used = 0;
  };
  using RequestListener = dds::TakeAllListener<ase_wire::JobRequest>;
  using CancelListener = dds::TakeAllListener<ase_wire::CancelRequest>;
  using ModelListener = dds::TakeAllListener<ase_wire::ModelSample>;
  using ServerListener = dds::TakeAllListener<ase_wire::ServerAnnouncement>;

  /// Runs on the intake thread (never a DDS thread: it may create writers).
  /// `writer`: the GUID prefix of the participant that wrote the request.
  void on_request(ase_wire::JobRequest&& request, const std::string& writer = "");
  /// Requests and cancels, in their order of arrival, for intake_loop.
  struct Incoming {
    bool is_cancel = false;
    ase_wire::JobRequest request;
    ase_wire::CancelRequest cancel;
    std::string writer_prefix;
  };
  void intake_loop();
  /// Hands a request or cancel to intake_loop (from a DDS listener).
  void enqueue(Incoming&& in);
  /// A remote writer of ase/job/request, cancel or model, and its partitions.
  void on_writer(const std::string& guid, const std::string& topic, const std::vector<std::string>& partitions,
                 bool alive);
  /// Whether the writer of a sample (its GUID) is in the partition of the
  /// client id the sample names: the identity check. With DDS Security the
  /// permissions bind a writer's partitions to its certificate; without, it
  /// keeps honest clients apart. A sample that fails it is dropped (logged):
  /// answering it would write into the named client's partition.
  bool from_its_client(const std::string& writer_guid, const std::string& client_id, const char* what,
                       const std::string& job_or_model);
  /// A participant discovered, gone or lost: orphans its jobs when lost.
  void on_peer(const std::string& guid_prefix, dds::PeerEvent event);
  /// Reads the journal back: terminal jobs published again, queued and
  /// running ones queued again (before any reader exists).
  void replay_journal();
  /// Journal writes that fail are reported, never thrown into DDS threads
  /// or workers: the job goes on in memory.
  template <class F>
  bool journal(const char* what, F&& write);
  void on_cancel(const ase_wire::CancelRequest& cancel);
  /// Queues an arriving model for model_loop (no conversion on the DDS thread).
  void on_model(ase_wire::ModelSample&& model);
  /// Converts and hashes queued models and puts them in the cache.
  void model_loop();
  void cache_model(ase_wire::ModelSample&& model);
  void on_announcement(const ase_wire::ServerAnnouncement& a, bool alive);
  bool should_take(const ase_wire::JobRequest& r);
  void worker_loop();
  void run_job(Job& job);
  void watchdog_loop();
  void announce();
  void publish_status(const ase_wire::JobRequest& r, ase_wire::JobState state, double progress,
                      const std::string& stage, const std::string& message,
                      bool heartbeat = false);
  /// REJECTED to the request's sender alone (its status instance is keyed by
  /// job_id and client_id), retained like any terminal state.
  void reject(const ase_wire::JobRequest& r, const std::string& message);
  void publish_result(ase_wire::JobResult& result);
  ModelRef model_for(const ase_wire::JobRequest& r);

  ServerOptions options_;
  std::string id_;
  std::unique_ptr<dds::Participant> participant_;
  /// One status and one result writer per client id, in that client's
  /// partition (dds::client_partition): a client receives only its own
  /// statuses and retained results, and with DDS Security no other
  /// analyst's reader may join that partition. The status writer is made at
  /// the client's first status, the result writer when a worker takes its
  /// job; both are deleted when none of its jobs has a status instance, none
  /// is in flight and none of its results is retained. Guarded by write_mu_.
  struct ClientWriters {
    dds::fdds::DataWriter* status = nullptr;
    dds::fdds::DataWriter* result = nullptr;
    std::set<std::string> jobs;  ///< jobs with a status instance
    size_t in_flight = 0, retained = 0;
  };
  std::map<std::string, ClientWriters> client_writers_;
  /// The client's result writer, made if needed; one more job in flight.
  void open_results(const std::string& client_id);
  /// The client's writer in `slot` (status or result) on `topic`, made in
  /// its partition if needed (not on a DDS thread).
  dds::fdds::DataWriter* client_writer(const std::string& client_id, dds::fdds::DataWriter* ClientWriters::*slot,
                                       const char* topic);
  std::mutex writers_mu_;
  std::map<std::string, std::vector<std::string>> writer_partitions_;  // guarded by writers_mu_
  std::thread intake_thread_;
  std::mutex intake_mu_;
  std::condition_variable intake_cv_;
  std::deque<Incoming> intake_;  // guarded by intake_mu_
  bool intake_stop_ = false;     // guarded by intake_mu_
  dds::fdds::DataWriter* server_writer_ = nullptr;
  std::unique_ptr<RequestListener> request_listener_;
  std::unique_ptr<CancelListener> cancel_listener_;
  std::unique_ptr<ModelListener> model_listener_;
  std::unique_ptr<ServerListener> server_listener_;

  FairQueue<Job> queue_;
  std::vector<std::thread> workers_;
  std::thread watchdog_;
  std::thread model_thread_;
  std::deque<ase_wire::ModelSample> incoming_models_;  // guarded by state_mu_
  size_t models_in_conversion_ = 0;                    // guarded by state_mu_
  bool model_stop_ = false;                            // guarded by state_mu_
  std::condition_variable model_cv_;
  std::atomic<bool> accepting_{true};
  std::atomic<bool> stopped_{false};
  std::atomic<bool> watchdog_stop_{false};
  std::atomic<int> running_{0};
  std::atomic<uint64_t> jobs_done_{0};
  std::atomic<uint64_t> foreign_samples_{0};
  std::atomic<uint64_t> sequence_{0};

  mutable std::mutex write_mu_;  // serializes DDS writes from workers and listeners
  mutable std::mutex state_mu_;
  std::condition_variable watchdog_cv_;
  std::map<std::string, std::shared_ptr<std::atomic<bool>>> cancel_flags_;  // queued + running
  struct Deadline {
    std::chrono::steady_clock::time_point at;
    std::string why;  ///< "time limit of 5 s exceeded (the server's --time-limit)"
  };
  std::map<std::string, Deadline> deadlines_;  // running
  /// Why a job's cancel flag was set: a client's cancel ends it CANCELLED,
  /// the time limit FAILED, a shutdown CANCELLED.
  struct CancelReason {
    enum class Kind { kClient, kTimeLimit, kShutdown } kind = Kind::kClient;
    std::string text;
  };
  std::map<std::string, CancelReason> cancel_reason_;
  /// Queued and running jobs by the participant that wrote their request
  /// (GUID prefix), and since when that participant is lost.
  std::map<std::string, std::string> request_writer_;
  std::map<std::string, Clock::time_point> orphan_since_;
  struct LastStatus {
    ase_wire::JobRequest request;
    double progress = 0;
    std::string stage;
    Clock::time_point at;
  };
  std::map<std::string, LastStatus> last_running_;  // guarded by write_mu_ (0.5 s heartbeat)
  /// Models are owned by the client id that published them: keyed by
  /// model_key(client_id, model_id), and a job finds only its client's.
  static std::string model_key(const std::string& client_id, const std::string& model_id) {
    return client_id + '\x1f' + model_id;
  }
  std::map<std::string, CachedModel> models_;
  std::map<std::string, std::string> model_errors_;  // model_key -> why it was refused
  size_t model_bytes_ = 0;
  uint64_t lru_clock_ = 0;
  std::map<std::string, std::chrono::steady_clock::time_point> peers_;  // live servers
  /// Job ids this server has taken, with their owner (client_id). Forgotten
  /// oldest first beyond 10 x result_retention_count.
  std::map<std::string, std::string> job_owner_;
  std::deque<std::string> owner_order_;
  /// Terminal jobs still announced on the status (and result) topic, oldest
  /// first, with the bytes their samples hold.
  struct Retained {
    std::string job_id, client_id;
    Clock::time_point at;
    size_t bytes = 0;
    bool has_result = false;  ///< a result was written (REJECTED jobs have none)
  };
  std::deque<Retained> finished_;
  size_t finished_bytes_ = 0;
  /// When each request (job_id, client_id) arrived, system clock (s since
  /// 1970), for the statuses' received_unix_s; dropped at retention expiry.
  std::mutex received_mu_;
  std::map<std::string, double> received_unix_;
  static std::string status_key(const std::string& job_id, const std::string& client_id) {
    return job_id + '\x1f' + client_id;
  }
  void retain(const std::string& job_id, const std::string& client_id, size_t bytes, bool has_result,
              Clock::duration age = Clock::duration::zero());
  std::unique_ptr<JobJournal> journal_;
  std::vector<std::string> journal_notes_;

};

}  // namespace ase::server
