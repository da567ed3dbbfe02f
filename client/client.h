#pragma once
// ase::Client: the thin client of the reduction service (submit, wait with a
// progress callback, cancel, fetch a result, list servers, publish models).
// It reads only its own jobs: the status reader filters on client_id, and
// results come in the client id's own partition (dds::client_partition).

#include <chrono>
#include <condition_variable>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <random>
#include <set>
#include <string>
#include <vector>

#include <fastdds/rtps/common/InstanceHandle.h>

#include "reduction/alpha_sweep.h"
#include "ase.h"
#include "jobs/jobs.h"
#include "jobs/study_job.h"
#include "core/state_space.h"
#include "jobs/synthesis_job.h"

namespace eprosima::fastdds::dds {
class DataWriter;
class DataReader;
class DataReaderListener;
}

namespace ase {

namespace dds {
class Participant;
}

struct ServerInfo {
  std::string id, version;
  int workers = 0, queue_depth = 0, queue_capacity = 0, running = 0;
  uint64_t jobs_done = 0;
  bool accepting = false;
  std::vector<std::string> capabilities;
  ase_wire::AnalystBudget budget;  ///< what each analyst may hold there by default
  double load() const { return workers > 0 ? double(running + queue_depth) / workers : 1e9; }
};

struct JobOutcome {
  std::string job_id, server_id;
  ase_wire::JobState state = ase_wire::JOB_QUEUED;
  std::string message;   ///< reason for failed / cancelled / rejected
  std::string document;  ///< the JSON result document (succeeded jobs)
  /// No terminal state: the job's server was gone for longer than
  /// Options::wait_for_restart (and no failover); `message` says so. The
  /// job may still end when that server starts again (its journal).
  bool server_lost = false;
  bool succeeded() const { return state == ase_wire::JOB_SUCCEEDED; }
};

struct JobSpec {
  ase_wire::JobKind kind = ase_wire::JOB_REDUCE;
  std::string model_id;               ///< a published model, or
  std::optional<StateSpace> model;    ///< a model sent inline
  std::optional<AseModel> ase;        ///< an ASE model sent inline (analyze needs one)
  /// A large sparse / descriptor model sent inline as triplets; sweep and
  /// reduce take their sparse-path options (path, ADI) from their own job.
  std::optional<SparseDescriptorModel> sparse;
  ReduceJob reduce;
  SweepJob sweep;
  FlutterOptions analyze;
  SynthesizeJob synthesize;
  StudyJob study;  ///< an envelope study (needs an ASE model)
  double time_limit_s = 0;
};

/// With ASE_TRACE set (not "0"), prints "ase-client trace <ms> <what>" on
/// stderr: where a command's time goes (participant, discovery, first status
/// and result). `what` starting with '*' is printed the first time only.
void trace_point(const char* what);

/// A fresh job id: a random (version 4) UUID, 36 characters.
std::string new_job_id();

/// The wire request of a job (what Client::submit writes).
/// @throws std::invalid_argument for an id over MAX_ID_LENGTH or a job with
///   both a dense and a sparse model.
ase_wire::JobRequest job_request(const JobSpec& spec, const std::string& job_id, const std::string& client_id,
                                 const std::string& target);

/// What a model or a job's request takes on the wire, bytes (an upper
/// estimate), to size a client's shared-memory segment (Options::send_bytes).
uint64_t wire_bytes(const StateSpace& sys);
uint64_t wire_bytes(const SparseDescriptorModel& model);
uint64_t wire_bytes(const AseModel& model);
uint64_t wire_bytes(const JobSpec& spec);

class Client {
 public:
  struct Options {
    int domain = 0;
    std::string profile;    ///< Fast DDS XML profile (empty: loopback or the env default)
    std::string client_id;  ///< empty: $USER@host (with security: the enclave's name)
    /// DDS Security: the enclave KEYSTORE/NAME (dds/security.h); empty: none.
    /// The client id is then NAME, the certificate's; an observer's client
    /// writes nothing and lists every analyst's jobs (jobs(all)).
    std::string security;
    std::string server;     ///< empty: pick the least loaded live server
    /// The largest sample this client will write, bytes (wire_bytes of its
    /// job or model); with the built-in loopback configuration it chooses the
    /// client's transports. Under 1 MiB: UDPv4 on 127.0.0.1 only (measured
    /// for a one-job command: median 124 ms against 206 ms with a 2 MiB
    /// shared-memory segment, whose discovery took 80 ms longer in half the
    /// runs). Else shared memory too, its segment twice this plus 1 MiB (at
    /// most 256 MiB): Fast DDS touches the whole segment at start, 64 MiB
    /// taking 0.28 s here. 0: unknown, the 64 MiB default.
    uint64_t send_bytes = 0;
    /// For a client that only waits for the jobs it submits (the CLI's job
    /// commands): its result reader is volatile, so it is not sent the
    /// results this client id has retained on the servers (100 of them cost
    /// a one-job command about 20 ms). A result written before that reader
    /// matched is fetched after all: when a job's terminal status has come
    /// without its result for 0.3 s, wait() opens a reader of the history.
    bool new_results_only = false;
    /// A job's server that loses liveliness (its announcement's lease,
    /// dds::kServerLeaseSeconds) is waited for this long to come back (a
    /// server with a journal finishes the job after a restart) before wait()
    /// gives up with server_lost.
    std::chrono::milliseconds wait_for_restart{60000};
    /// Instead of waiting, submit the job again, same id, to another live
    /// server; the first, if it restarts, hands its copy over (CANCELLED
    /// "handed over to ...") and this client reads only the new server's.
    bool failover = false;
    /// Told what happens to a waited-for job's server (gone, back, failover).
    std::function<void(const std::string&)> notice;
  };
  /// @throws dds::DdsError when DDS cannot start.
  explicit Client(Options options);
  ~Client();

  const std::string& client_id() const { return options_.client_id; }
  /// With security, whether this client's identity is an observer's.
  bool observer() const { return observer_; }

  /// Live servers: waits up to `wait` for the first announcement, then until
  /// every asered participant discovered has announced (at most 0.4 s more).
  std::vector<ServerInfo> servers(std::chrono::milliseconds wait);
  /// Publishes a model (transient-local) and returns its model_id (given or
  /// derived from the content hash).
  std::string publish_model(const StateSpace& sys, std::string model_id = "");
  /// Publishes an ASE model (its ingredients and, for sweep and reduce jobs
  /// by id, the state space at its nominal flight condition).
  std::string publish_model(const AseModel& model, std::string model_id = "");
  /// Publishes a sparse descriptor model (triplets; the server keeps it sparse).
  std::string publish_model(const SparseDescriptorModel& model, std::string model_id = "");
  /// Submits a job to the named server or the least loaded live one.
  /// @throws std::runtime_error naming the timeout when no server answers.
  std::string submit(const JobSpec& spec, std::chrono::milliseconds server_timeout);
  /// Waits for the terminal state. progress(fraction, stage) is called on the
  /// caller's thread for every RUNNING status. Returns nullopt on timeout.
  std::optional<JobOutcome> wait(const std::string& job_id, std::chrono::milliseconds timeout,
                                 const std::function<void(double, const std::string&)>& progress = nullptr);
  /// Writes a cancel once a server's cancel reader has matched (every asered
  /// discovered, at most 2 s: the topic is volatile, and a cancel written
  /// before the match was lost, 3 of 8 from new processes), then waits for
  /// the servers to acknowledge it (at most 2 s), so that it is delivered even
  /// when the process exits next.
  void cancel(const std::string& job_id);
  /// What a cancel did.
  struct CancelOutcome {
    enum class Kind {
      kCancelled,     ///< the job ended CANCELLED
      kAlreadyEnded,  ///< it had ended (or ended meanwhile) in another state
      kStillRunning,  ///< delivered and acknowledged; not ended within `wait`
      kUnknown,       ///< no status of it (for this client) on a live server
    } kind = Kind::kUnknown;
    std::optional<ase_wire::JobStatus> status;  ///< its last status, if any
  };
  /// Looks the job up (its status, within `wait`), cancels it unless it has
  /// ended, and waits up to `wait` for its terminal state.
  CancelOutcome cancel_and_wait(const std::string& job_id, std::chrono::milliseconds wait);
  /// Follows a job this process did not submit (found by status()) on its
  /// server: wait() then watches that server as it does a submitted job's
  /// (says when it is gone or back, gives up after wait_for_restart).
  void follow(const std::string& job_id, const std::string& server_id);
  /// The last known status of a job (state, progress, stage, message).
  std::optional<ase_wire::JobStatus> status(const std::string& job_id, std::chrono::milliseconds wait);
  /// The last status of every job this client knows of on a live server:
  /// its own (the statuses the servers retain), or with all = true every
  /// client's (the first call with all = true starts an unfiltered reader).
  /// The first call of each kind waits for the retained statuses to arrive
  /// (every live server matched, then 150 ms without a new one; at most
  /// `wait`). Sorted by arrival at the server.
  std::vector<ase_wire::JobStatus> jobs(bool all, std::chrono::milliseconds wait);

 private:
  void on_status(const ase_wire::JobStatus& s);
  void on_result(ase_wire::JobResult&& r);
  void on_server(const ase_wire::ServerAnnouncement& a, bool alive);
  void forget_request(const std::string& job_id);
  /// Servers announced within the last 5 s. Caller holds mu_.
  std::vector<ServerInfo> live_servers_locked() const;
  /// The least loaded live server that runs `kind` jobs, other than
  /// `exclude`; ties from this client's counter. Caller holds mu_.
  std::string least_loaded_locked(const std::string& kind, const std::string& exclude) const;
  /// Watches the server of a job being waited for (wait()): says when it is
  /// gone or back, fails over, or gives up. Caller holds `lock` on mu_;
  /// may release it to write. Returns an outcome when wait() should end.
  std::optional<JobOutcome> watch_server(const std::string& job_id, std::unique_lock<std::mutex>& lock,
                                         std::optional<std::string>& gone_notice);

  Options options_;
  std::unique_ptr<dds::Participant> participant_;
  eprosima::fastdds::dds::DataWriter* request_writer_ = nullptr;
  eprosima::fastdds::dds::DataWriter* cancel_writer_ = nullptr;
  eprosima::fastdds::dds::DataWriter* model_writer_ = nullptr;
  std::unique_ptr<eprosima::fastdds::dds::DataReaderListener> status_listener_, result_listener_,
      server_listener_, all_status_listener_;
  std::map<std::string, ase_wire::JobStatus> all_status_;  // key: job_id + '\x1f' + client_id
  std::mutex mu_;
  std::condition_variable cv_;
  std::map<std::string, ase_wire::JobStatus> status_;
  std::map<std::string, JobOutcome> results_;
  std::map<std::string, std::pair<ServerInfo, std::chrono::steady_clock::time_point>> servers_;
  std::set<std::string> server_participants_;
  /// Servers whose announcement lost liveliness (or was unregistered), when.
  std::map<std::string, std::chrono::steady_clock::time_point> gone_;
  /// The server id each announcement writer (publication handle) speaks for.
  std::map<eprosima::fastrtps::rtps::InstanceHandle_t, std::string> server_writers_;
  /// The server each job this client submitted went to, and its request
  /// (for a failover). A status or result of such a job from another server
  /// (one it was handed over from) is ignored.
  std::map<std::string, std::string> job_server_;
  std::map<std::string, ase_wire::JobRequest> submitted_;
  bool observer_ = false;
  /// Waits (at most `wait`) until `writer` has matched every server
  /// participant discovered (at least one).
  void wait_matched(eprosima::fastdds::dds::DataWriter* writer, std::chrono::milliseconds wait);
  /// The model writer once it has matched the servers (publish_model).
  eprosima::fastdds::dds::DataWriter* ready_model_writer();
  /// Throws, naming `what`, for an observer (it has no writers).
  void require_writer(const char* what) const;
  bool history_reader_ = false;  // new_results_only: the fallback reader exists
  /// Waits until `reader` has matched every live server and its retained
  /// statuses have stopped arriving (150 ms quiet), at most `wait`.
  void settle_history(eprosima::fastdds::dds::DataReader* reader, std::chrono::milliseconds wait);
  eprosima::fastdds::dds::DataReader* status_reader_ = nullptr;
  bool own_history_settled_ = false;
  std::chrono::steady_clock::time_point last_status_at_{};  // GUID prefixes of asered participants discovered
  /// Breaks ties between equally loaded servers: random at start (so that
  /// one-job commands spread, rather than all taking the first server by
  /// name), then one more per submission.
  uint64_t counter_ = std::random_device{}();
};

}  // namespace ase
