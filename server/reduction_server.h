#pragma once
// asered: the server's rooms wired together. ReductionServer owns each
// room's lifetime and the order they start and stop in; the behaviour lives
// in the rooms:
//   state_dir.h    the state directory's lock and reserve
//   job_journal.h  the durable record (SQLite): jobs and models
//   job_table.h    one record per job; every state change, journalled
//   intake.h       identity check, admission, cancels, hand-overs, orphans
//   model_cache.h  published models (converted off DDS threads, journalled)
//   workers.h      worker threads and the watchdog
//   publisher.h    per-client status and result writers, retention
//   peers.h        the announcement and the other live servers
//   recovery.h     the journal read back, held jobs, the hand-over check
// A request's path: intake (check, admit) -> job table (QUEUED, journalled)
// -> publisher (QUEUED) -> fair queue -> worker (table: RUNNING ... end,
// journalled) -> publisher (result, then status) -> retention (table and
// journal forget, publisher unregisters). No numerics here.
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
#include <memory>
#include <string>
#include <vector>

#include "budgets.h"
#include "dds/dds_support.h"
#include "fair_queue.h"
#include "job_table.h"
#include "wire/request_limits.h"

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
  size_t result_retention_count = 2000;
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
  /// Jobs recovered from the journal wait this long (listening for another
  /// server that has them, recovery.h) before they are queued again.
  double recovery_hold_s = 2.5;
  /// Space kept in reserve in the state directory for the journal's
  /// terminal rows when the disk fills (state_dir.h).
  uint64_t journal_reserve_bytes = uint64_t(2) << 20;
  double announce_period_s = 1.0;
  /// What each analyst may hold (budgets.h): this default, with the
  /// overrides of `budgets_file` (empty: STATE_DIR/budgets.json if present).
  Budget budget;
  std::string budgets_file;
};

class StateDirLock;
class SpaceReserve;
class JobJournal;
class Publisher;
class Peers;
class ModelCache;
class Intake;
class Workers;
class Recovery;
class WriterPartitions;

class ReductionServer {
 public:
  /// Takes the state directory's lock, opens the journal, creates the DDS
  /// entities, reads the journal back and starts the rooms.
  /// @throws StateDirInUse (another server holds --state-dir),
  ///   StateDirUnusable, std::runtime_error (an unreadable journal),
  ///   dds::DdsError.
  explicit ReductionServer(ServerOptions options);
  ~ReductionServer();
  ReductionServer(const ReductionServer&) = delete;
  ReductionServer& operator=(const ReductionServer&) = delete;

  /// Stops accepting, rejects queued jobs with "server shutting down"
  /// (journalled), cancels (or finishes) running jobs, publishes their final
  /// status, joins every thread and tears DDS down. Idempotent.
  void stop();

  const std::string& id() const { return id_; }
  /// The participant's transports and where they came from (one line).
  const std::string& transports() const { return participant_->transports(); }
  int workers() const { return workers_count_; }
  size_t cached_models() const;
  /// Clients with a result writer (a job in flight or a result retained).
  size_t result_writers() const;
  /// Requests, cancels and models dropped because their writer was not in
  /// the partition of the client id they named.
  uint64_t foreign_samples() const;
  uint64_t jobs_done() const { return table_ ? table_->ended() : 0; }
  const Budgets& budgets() const { return budgets_; }
  /// What the start did with the journal (one line each; empty without one).
  const std::vector<std::string>& journal_notes() const { return journal_notes_; }

 private:
  ServerOptions options_;
  std::string id_;
  int workers_count_ = 1;
  std::atomic<bool> stopped_{false};
  std::vector<std::string> journal_notes_;
  Budgets budgets_;
  // Declared in the order they are made; destroyed in reverse.
  std::unique_ptr<StateDirLock> lock_;
  std::unique_ptr<JobJournal> journal_;
  std::unique_ptr<SpaceReserve> reserve_;
  std::unique_ptr<JobTable> table_;  // before the participant: its discovery callbacks use it
  std::unique_ptr<FairQueue<JobTable::Key>> queue_;
  std::shared_ptr<WriterPartitions> writers_registry_;
  std::unique_ptr<dds::Participant> participant_;
  std::unique_ptr<Publisher> publisher_;
  std::unique_ptr<Peers> peers_;
  std::unique_ptr<dds::TakeAllListener<ase_wire::ServerAnnouncement>> server_listener_;
  std::unique_ptr<ModelCache> models_;
  std::unique_ptr<Intake> intake_;
  std::unique_ptr<Recovery> recovery_;
  std::unique_ptr<Workers> workers_;
};

}  // namespace ase::server
