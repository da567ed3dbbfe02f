#pragma once
// The job table: one record per job this server knows, and the only place a
// job's state changes (as Slurm's job_record in slurmctld, and rclcpp_action's
// ServerGoalHandle for the state machine).
//
// Owns: every job's record (owner, request, state, cancel flag and reason,
// deadline, request writer, orphan clock, last progress, receipt time,
// retention bytes), the ids it has known (never run twice), the retention
// order, and the journal rows (each transition writes its row before it
// returns, under the table's lock, so a state the journal does not hold is
// never published and a state it holds is published after it).
// Calls: the journal (JobJournal, may be null) and the space reserve. Never
// DDS: a transition returns the Publication(s) its caller hands to the
// publisher, which drops a non-terminal one the record has outrun (current()).
// Lock order: Publisher's write lock, then this table's, then the journal's.
//
// States (one terminal state each; a second one is refused and logged):
//   (new) -> QUEUED -> RUNNING -> SUCCEEDED | FAILED | CANCELLED
//   (new) -> REJECTED;  QUEUED -> REJECTED (shutdown) | CANCELLED (cancel, orphan)
//   QUEUED | RUNNING -> handed over (CANCELLED in the journal with
//     handed_over_to; withdrawn, never published: the job is another server's)
// A job recovered from the journal is held (QUEUED, not runnable, silent)
// until release_held(): the server first asks the domain whether another
// server has it (hand_over()).

#include <atomic>
#include <chrono>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "ase.h"
#include "budgets.h"
#include "job_journal.h"

namespace ase::server {

class SpaceReserve;

/// Why a job's cancel flag was set: a client's cancel (or its loss) ends it
/// CANCELLED, the time limit FAILED, a shutdown CANCELLED, a hand-over
/// withdraws it.
struct CancelReason {
  enum class Kind { kNone, kClient, kTimeLimit, kShutdown, kHandOver } kind = Kind::kNone;
  std::string text;
  std::string to;  ///< kHandOver: the server that has the job now
};

/// What a transition asks to be sent: a status (preceded by the result at a
/// terminal state that has one), or the withdrawal of this server's status
/// instance of a handed-over job.
struct Publication {
  enum class Kind { kStatus, kWithdraw } kind = Kind::kStatus;
  ase_wire::JobStatus status;  ///< sequence_number is the publisher's
  std::shared_ptr<const ase_wire::JobResult> result;
  uint64_t version = 0;  ///< the record's version it reflects
  bool heartbeat = false;
};

class JobTable {
 public:
  using Clock = std::chrono::steady_clock;
  using Key = std::pair<std::string, std::string>;  ///< (job_id, client_id)

  struct Limits {
    size_t retention_count = 1000;
    uint64_t retention_bytes = uint64_t(512) << 20;
    double retention_s = 24 * 3600;
    size_t id_memory = 10000;  ///< job ids remembered (owner) after their records expire
  };

  /// `journal` and `reserve` may be null (no durable state); `budgets` null:
  /// the default budget for every analyst.
  JobTable(std::string server_id, JobJournal* journal, SpaceReserve* reserve, Limits limits,
           const Budgets* budgets = nullptr);

  enum class Known { kNew, kSame, kOtherClient };
  /// Whether the id is new, this client's job already (a replayed request:
  /// `writer` becomes its request writer while it is live), or another
  /// client's.
  Known known(const std::string& job_id, const std::string& client_id, const std::string& writer);

  /// A refused request: REJECTED, journalled (a journal failure is logged:
  /// the job was never accepted), retained.
  Publication reject_new(const ase_wire::JobRequest& r, const std::string& message, double received_unix);
  /// An accepted request: QUEUED, journalled first. nullopt with `journal_error`
  /// set when the journal refused it (the caller rejects the request).
  std::optional<Publication> queue(std::shared_ptr<const ase_wire::JobRequest> r, const std::string& writer,
                                   double received_unix, Clock::time_point received, std::string* journal_error);

  struct Started {
    std::shared_ptr<const ase_wire::JobRequest> request;
    std::shared_ptr<std::atomic<bool>> cancel;
    Clock::time_point received;
    bool recovered = false;
    Publication running;
  };
  /// QUEUED -> RUNNING; nullopt when the job is no longer queued (cancelled,
  /// rejected or handed over while it waited) or held.
  std::optional<Started> start(const Key& key);
  /// A running job's time limit from now (the watchdog flags it past that).
  void set_deadline(const Key& key, double limit_s, const std::string& why);
  /// Why a job's cancel flag was set (kNone: it was not).
  CancelReason cancel_reason(const Key& key);
  /// A RUNNING job's progress; nullopt once it is not running.
  std::optional<Publication> progress(const Key& key, double fraction, const std::string& stage);
  /// RUNNING (or QUEUED) -> `state` with its result (never null). A job whose
  /// cancel reason is a hand-over is withdrawn instead. When the journal
  /// refuses the result, SUCCEEDED becomes FAILED naming the journal's error
  /// (written in the reserve's room if the disk is full); when even that
  /// fails the end waits (the job stays RUNNING, "waiting to record its
  /// end") and retry_pending() writes and returns it later. A second terminal
  /// state is refused and logged: empty.
  std::vector<Publication> finish(const Key& key, ase_wire::JobState state, const std::string& message,
                                  std::shared_ptr<ase_wire::JobResult> result, uint64_t bytes);
  /// Ends that the journal refused, written now if it takes them.
  std::vector<Publication> retry_pending();

  /// The owner's cancel: a queued job ends CANCELLED now; a running one is
  /// flagged (its worker ends it). Not the owner, or terminal: nothing.
  std::optional<Publication> cancel(const Key& key, const CancelReason& why);
  /// The job moved to server `to` (its client's failover): a queued or held
  /// job is withdrawn now, a running one is flagged. Terminal: nothing.
  std::optional<Publication> hand_over(const std::string& job_id, const std::string& client_id, const std::string& to);

  /// Shutdown: every queued job REJECTED (journalled), every running one
  /// flagged unless `finish_running`.
  std::vector<Publication> stop(const std::string& message, bool finish_running);

  /// Deadlines and orphans (request writer lost for `grace_s`; 0: never):
  /// flags running jobs, ends queued ones.
  std::vector<Publication> watch(Clock::time_point now, double grace_s);
  /// RUNNING statuses last published >= `period` ago.
  std::vector<Publication> heartbeats(Clock::time_point now, Clock::duration period);
  /// The participant `writer_prefix` was lost (or is back): its jobs' orphan clocks.
  size_t writer_lost(const std::string& writer_prefix, bool lost, Clock::time_point now);

  struct Expired {
    std::string job_id, client_id;
    bool has_result = false;
  };
  /// Terminal jobs beyond the retention limits, oldest first: removed here
  /// and from the journal.
  std::vector<Expired> expire(Clock::time_point now);

  /// Reads the journal back: terminal jobs to publish again, queued and
  /// running ones held. Returns the publications of the terminal ones.
  std::vector<Publication> recover(std::vector<JobJournal::Entry> entries, Clock::time_point now,
                                   double now_unix, size_t* held, size_t* interrupted, size_t* handed_over);
  /// Held jobs become runnable: their keys (oldest first) and QUEUED statuses.
  std::vector<std::pair<Key, Publication>> release_held();
  /// Whether a held job of this key exists (the recovery asks the domain for these).
  bool is_held(const std::string& job_id, const std::string& client_id);

  /// Whether the record still is at `version` (the publisher's staleness test).
  bool current(const Key& key, uint64_t version);
  /// The client that owns a job id, if known.
  std::optional<std::string> owner(const std::string& job_id);
  /// What one analyst holds of this server now.
  struct Usage {
    size_t queued = 0, running = 0, results = 0, rejections = 0;
    uint64_t result_bytes = 0;
  };
  Usage usage(const std::string& client_id);
  /// Why this client may not queue one more job ("alice: 32 queued jobs of
  /// 32 allowed on srvA"), or empty.
  std::string over_queue_budget(const std::string& client_id);
  /// Whether one more of this client's jobs may run now (its running budget).
  bool may_run(const std::string& client_id);
  /// Whether any record of this client remains (queued, running, or ended
  /// and retained): the publisher keeps the client's writers while one does.
  bool has_client(const std::string& client_id);

  size_t running() const;
  uint64_t ended() const { return ended_.load(); }
  /// Second terminal states refused (each also logged).
  uint64_t refused_transitions() const { return refused_.load(); }
  /// The record's state, if this table has it (tests, diagnostics).
  std::optional<ase_wire::JobState> state(const Key& key);

 private:
  struct Record {
    enum class Live { kNone, kQueued, kRunning };
    Live live = Live::kNone;  ///< what it counts in its client's usage
    std::string job_id, client_id;
    std::shared_ptr<const ase_wire::JobRequest> request;  ///< while queued or running
    ase_wire::JobKind kind = ase_wire::JOB_REDUCE;
    /// Whether it holds a worker while running, and so counts in its
    /// client's running budget. A study does not: it waits for its points,
    /// which count themselves (server/study_points.h); counted, an analyst
    /// with a running budget of one would wait for ever.
    bool holds_worker() const { return kind != ase_wire::JOB_STUDY; }
    std::string model;  ///< what its statuses name
    std::string study_id;  ///< the study a point job belongs to (its statuses name it)
    ase_wire::JobState state = ase_wire::JOB_QUEUED;
    std::string message;
    bool held = false, recovered = false, interrupted = false;
    std::shared_ptr<std::atomic<bool>> cancel;
    CancelReason cancel_reason;
    std::optional<Clock::time_point> deadline;
    std::string deadline_why;
    std::string request_writer;  ///< GUID prefix of its request's participant
    std::optional<Clock::time_point> orphan_since;
    double progress = 0;
    std::string stage;
    Clock::time_point published_at{};
    double received_unix = 0;
    Clock::time_point received{};
    Clock::time_point ended{};
    uint64_t bytes = 0;
    bool has_result = false;
    uint64_t version = 0;
    /// An end the journal refused: published once written.
    std::optional<std::pair<ase_wire::JobState, std::shared_ptr<ase_wire::JobResult>>> pending_end;
  };

  Publication status_of(const Record& r) const;
  Record* find(const Key& key);
  /// The record of `key`, made if new (counted under its client).
  Record& make(const Key& key);
  /// Removes a record (and its client's count).
  void erase(std::map<Key, Record>::iterator it);
  void remember_owner(const std::string& job_id, const std::string& client_id);
  /// Marks a record terminal after its journal row is written (no journal here).
  void end(Record& r, ase_wire::JobState state, const std::string& message, uint64_t bytes, bool has_result);
  /// Writes a worker's end to the journal (the reserve's room if needed).
  bool journal_end(Record& r, ase_wire::JobState& state, std::shared_ptr<ase_wire::JobResult>& result,
                   uint64_t& bytes);
  void withdraw(Record& r, const std::string& to, std::vector<Publication>& out);
  void log(const std::string& line) const;
  void set_live(Record& r, Record::Live live);
  /// Its retained bytes / count in its client's usage (+1 when it ends, -1 when it expires).
  void count_retained(const Record& r, int sign);
  const Budget& budget_of(const std::string& client_id) const;

  const std::string server_id_;
  JobJournal* const journal_;
  SpaceReserve* const reserve_;
  const Limits limits_;
  mutable std::mutex mu_;
  std::map<Key, Record> records_;
  std::map<std::string, size_t> per_client_;  ///< records of each client
  std::map<std::string, Usage> usage_;        ///< each client's queued, running and retained jobs
  const Budgets* const budgets_;
  const Budgets default_budgets_;
  std::map<std::string, std::string> owner_;  ///< job_id -> client_id, bounded by id_memory
  std::deque<std::string> owner_order_;
  std::deque<Key> finished_;  ///< retention order
  uint64_t finished_bytes_ = 0;
  std::atomic<uint64_t> ended_{0}, refused_{0};
};

}  // namespace ase::server
