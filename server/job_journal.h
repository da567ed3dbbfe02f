#pragma once
// asered's durable state: one SQLite database (WAL mode) under --state-dir.
//
// A job is written here before its QUEUED status goes out, with its request
// (CDR, inline model included) and owner; each later state change updates
// its row; its terminal state is written with its result (CDR) and the
// request is dropped. A job leaves the journal when its retention ends (the
// server's --retain-results / --retain-mib / age limits), as its DDS
// instances do. On start the server reads the journal back (JobJournal::
// load): terminal jobs are published again for late readers, queued and
// running jobs are queued again, and every id in it is known (never run
// twice).
//
// Why a journal of our own and not Fast DDS's TRANSIENT durability with its
// SQLite persistence plugin: the plugin keeps a writer's history (results),
// not the queue, the running jobs, the owners or the retention clock, which
// a restart needs too; and it would key the history to one writer GUID,
// while results go through one writer per client partition that come and go
// (reduction_server.h).
//
// Durability: PRAGMA synchronous = NORMAL in WAL mode survives the process's
// death (kill -9, a crash: the WAL is in the kernel's page cache) but may
// lose the last transactions on a power cut or a kernel crash; FULL would
// fsync every commit. Thread-safe: one connection behind a mutex.

#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "ase.h"

struct sqlite3;

namespace ase::server {

class JobJournal {
 public:
  /// One job as the journal holds it.
  struct Entry {
    std::string job_id, client_id;
    ase_wire::JobKind kind = ase_wire::JOB_REDUCE;
    std::string model;  ///< what its statuses name (model id or inline model's name)
    ase_wire::JobState state = ase_wire::JOB_QUEUED;
    double received_unix_s = 0;  ///< when its request arrived
    double updated_unix_s = 0;   ///< its last state change
    std::string message;
    bool has_request = false;
    ase_wire::JobRequest request;  ///< queued and running jobs
    bool has_result = false;
    ase_wire::JobResult result;  ///< terminal jobs that ran
    uint64_t bytes = 0;          ///< what its retention counts
  };

  /// Opens (or creates) DIR/asered.db. A file that is not a readable journal
  /// of this version is an error naming the path, never a silent fresh
  /// start; with `reset` it is moved aside (asered.db.reset-<unix time>) and
  /// an empty journal begins (`reset_note()` says what happened).
  /// @throws std::runtime_error.
  JobJournal(const std::string& dir, bool reset);
  ~JobJournal();
  JobJournal(const JobJournal&) = delete;
  JobJournal& operator=(const JobJournal&) = delete;

  const std::string& path() const { return path_; }
  const std::string& reset_note() const { return reset_note_; }

  /// The server id kept from the first start (empty: none yet).
  std::string server_id();
  void set_server_id(const std::string& id);

  /// A job accepted as QUEUED, before its status is published.
  void queued(const ase_wire::JobRequest& request, const std::string& model, double received_unix_s);
  /// A job refused: terminal, no request kept.
  void rejected(const ase_wire::JobRequest& request, const std::string& model, double received_unix_s,
                const std::string& message);
  void running(const std::string& job_id, const std::string& client_id);
  /// Terminal: the result (its document and numbers) replaces the request.
  void finished(const ase_wire::JobResult& result, uint64_t bytes);
  /// Retention over: the job leaves the journal.
  void forget(const std::string& job_id, const std::string& client_id);

  /// Every job, oldest first (by the time its request arrived).
  std::vector<Entry> load();
  /// Jobs in the journal.
  size_t size();
  /// The database's size on disk, bytes (the main file and its WAL).
  uint64_t file_bytes() const;

 private:
  void exec(const char* sql);
  void open_checked();

  std::string dir_, path_, reset_note_;
  sqlite3* db_ = nullptr;
  std::mutex mu_;
};

}  // namespace ase::server
