#pragma once
// asered/client.h: the C++ client library of the asered reduction service
// (libasered-client; CMake: find_package(asered CONFIG), target
// asered::client; pkg-config: asered-client).
//
// A job is named by its ase-client command and takes that command's options
// as the same words: what `ase-client reduce wing.mat --order 10 --alpha auto`
// does is
//
//   asered::Client client({/*domain=*/7});
//   asered::Result r = client.run("reduce", asered::Model::file("wing.mat"),
//                                 {"--order", "10", "--alpha", "auto"});
//   Eigen::MatrixXd Ar = r.reduced()->A;
//
// so every option is checked by one definition and documented once
// (`ase-client reduce --help`, docs/user-guide.md), and the result is the
// same JSON document the command prints with --json (idl/result-schema.json).
//
// What this header pulls in: the standard library and Eigen (where matrices
// cross); no Fast DDS, no other header of the project. The DDS participant,
// the wire types and the job layer stay inside the library (a pimpl).
// Threads: one Client may be used from several threads; callbacks run on the
// thread that called wait() or run().

#include <Eigen/Core>

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace asered {

/// Every failure the library reports: a bad model or option (the message
/// names it), no server within the timeout, or DDS that cannot start.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class JobState { kQueued, kRunning, kSucceeded, kFailed, kCancelled, kRejected };
/// "queued", "running", "succeeded", "failed", "cancelled", "rejected".
std::string to_string(JobState state);

/// x' = A x + B u, y = C x + D u (D may be empty: zero).
struct StateSpaceModel {
  Eigen::MatrixXd A, B, C, D;
};

/// A rows x cols sparse matrix as 0-based triplets (coordinate form).
struct SparseMatrix {
  long long rows = 0, cols = 0;
  std::vector<long long> row, col;
  std::vector<double> value;
};

/// What a job runs on: a model file (read and checked when made), matrices,
/// or the id of a model published earlier.
class Model {
 public:
  /// A model file as ase-client reads it (.json: ase-model/1,
  /// ase-aeroelastic/1, ase-sparse/1; .mat: A, B, C, D and optionally E).
  /// @throws Error naming the file and what is wrong with it.
  static Model file(const std::string& path);
  /// A dense state space. @throws Error for wrong shapes or NaN / Inf.
  static Model state_space(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& C,
                           const Eigen::MatrixXd& D = Eigen::MatrixXd(), const std::string& name = "");
  /// A sparse descriptor model E x' = A x + B u, y = C x + D u, with A and
  /// E as 0-based triplets (duplicates summed, as MATLAB's sparse(i, j, s);
  /// an empty E is the identity): what an ase-sparse/1 file holds, and jobs
  /// treat it as `ase-client reduce model.json` treats that file (--path
  /// auto: the low-rank path, ADI Gramian factors, above 500 states).
  /// @throws Error naming the matrix and the entry: wrong shapes, an index
  ///   outside the shape, NaN / Inf.
  static Model sparse(const SparseMatrix& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& C,
                      const Eigen::MatrixXd& D = Eigen::MatrixXd(), const SparseMatrix& E = SparseMatrix(),
                      const std::string& name = "");
  /// A model published before (Client::publish, ase-client publish).
  static Model published(const std::string& model_id);

  Model(const Model&);
  Model& operator=(const Model&);
  ~Model();
  /// States of the model (0 for a published one, which the server holds).
  int states() const;

  struct Impl;
  const Impl& impl() const { return *impl_; }

 private:
  explicit Model(std::shared_ptr<const Impl> impl);
  std::shared_ptr<const Impl> impl_;
};

struct ServerInfo {
  std::string id, version;
  int workers = 0, queue_depth = 0, queue_capacity = 0, running = 0;
  uint64_t jobs_done = 0;
  bool accepting = false;
  std::vector<std::string> capabilities;  ///< the job kinds it runs
};

struct JobStatus {
  std::string job_id, server_id;
  JobState state = JobState::kQueued;
  double progress = 0;  ///< 0..1 while running
  std::string stage;    ///< what it is doing
  std::string message;  ///< why it failed, was cancelled or rejected
};

/// A job's end.
struct Result {
  std::string job_id, server_id;
  JobState state = JobState::kQueued;
  std::string message;   ///< why it failed, was cancelled or rejected
  std::string document;  ///< the result document, JSON (succeeded jobs)
  /// No terminal state: its server was gone longer than it waits for a
  /// restart; the job may still end when that server comes back.
  bool server_lost = false;

  bool succeeded() const { return state == JobState::kSucceeded; }
  /// The reduced model of a reduce job (the document's "reduced").
  std::optional<StateSpaceModel> reduced() const;
  /// The Hankel singular values of a reduce job (the document's "hsv").
  std::vector<double> hsv() const;
};

struct ClientOptions {
  int domain = 0;
  /// A Fast DDS XML profile; empty: the built-in loopback transports (or
  /// FASTRTPS_DEFAULT_PROFILES_FILE).
  std::string profile;
  /// Empty: $USER@host (with security: the certificate's name).
  std::string client_id;
  /// DDS Security: the enclave KEYSTORE/NAME (deploy/security); empty: none.
  std::string security;
  /// A server id; empty: the least loaded live server, per job.
  std::string server;
  /// How long submit() and publish() wait for a server to answer.
  std::chrono::milliseconds server_timeout{10000};
  /// Runs a server inside this process, on a private loopback domain
  /// (200-229, from the process id), as `ase-client --embedded` does for
  /// its service commands: the same checks, limits and result documents,
  /// no other process; `domain`, `server` and `security` are then unused.
  bool embedded = false;
};

/// The client of one DDS domain's servers, with its own participant.
class Client {
 public:
  /// @throws Error when DDS cannot start (the profile, the keystore).
  explicit Client(ClientOptions options = {});
  ~Client();
  Client(const Client&) = delete;
  Client& operator=(const Client&) = delete;

  const std::string& client_id() const;
  /// Live servers: waits up to `wait` for the first to announce itself.
  std::vector<ServerInfo> servers(std::chrono::milliseconds wait = std::chrono::seconds(5));
  /// Publishes a model so that jobs can name it (Model::published), and
  /// returns its id (`model_id`, or one derived from its content).
  std::string publish(const Model& model, const std::string& model_id = "");
  /// Submits a job: `command` is one of ase-client's job commands (sweep,
  /// reduce, study, analyze, synthesize) and `options` its options, as on
  /// the command line. Returns the job id.
  /// @throws Error for an unknown command or option, an option's bad value,
  ///   a model of the wrong kind, or no server within server_timeout.
  std::string submit(const std::string& command, const Model& model, const std::vector<std::string>& options);
  /// Waits for the job's end; progress(fraction, stage) is called on this
  /// thread while it runs. nullopt when `timeout` passes first (the job goes on).
  std::optional<Result> wait(const std::string& job_id, std::chrono::milliseconds timeout,
                             const std::function<void(double, const std::string&)>& progress = nullptr);
  /// submit() then wait() without a time limit.
  Result run(const std::string& command, const Model& model, const std::vector<std::string>& options,
             const std::function<void(double, const std::string&)>& progress = nullptr);
  /// The job's last status, waiting up to `wait` for one.
  std::optional<JobStatus> status(const std::string& job_id, std::chrono::milliseconds wait = std::chrono::seconds(2));
  /// This client id's jobs on the live servers (their last statuses, as
  /// `ase-client jobs` lists them), in the order the servers received them;
  /// waits up to `wait` for the retained statuses to arrive.
  std::vector<JobStatus> jobs(std::chrono::milliseconds wait = std::chrono::seconds(3));
  /// Cancels a job unless it has ended, and waits up to `wait` for its end;
  /// its last status (nullopt: no server knows it).
  std::optional<JobStatus> cancel(const std::string& job_id, std::chrono::milliseconds wait = std::chrono::seconds(10));

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace asered
