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
// A job handed over to another server (a client's --failover while this one
// was gone) ends here as CANCELLED with `handed_over_to` set: it is never run
// again and never published again (the job's outcome is the other server's).
//
// Published models (ase/model) are kept here too, one row per (client_id,
// model_id) with the sample's CDR, so that a job recovered after a restart
// finds its model; a model leaves when the model cache evicts it.
//
// Errors name the file and the cause: a file that is not a journal (empty,
// garbage, damaged, another version) is refused with the advice to move it
// aside or --reset-state; a permission, read-only or full-disk problem says
// so and never suggests --reset-state (the journal is fine). Writes that fail
// throw JournalError (`full()` for SQLITE_FULL).
//
// Durability: PRAGMA synchronous = NORMAL in WAL mode survives the process's
// death (kill -9, a crash: the WAL is in the kernel's page cache) but may
// lose the last transactions on a power cut or a kernel crash; FULL would
// fsync every commit. Thread-safe: one connection behind a mutex.

#include <cstdint>
#include <memory>
#include <stdexcept>
#include <mutex>
#include <string>
#include <vector>

#include "ase.h"

struct sqlite3;

namespace ase::server {

/// A journal write that failed; the message names the file.
class JournalError : public std::runtime_error {
 public:
  JournalError(const std::string& what, bool full) : std::runtime_error(what), full_(full) {}
  /// The disk (or the file system's quota) is full: SQLITE_FULL.
  bool full() const { return full_; }

 private:
  bool full_;
};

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
    std::string handed_over_to;  ///< non-empty: ended by a hand-over (CANCELLED, never published)
  };
  /// A published model as the journal holds it.
  struct StoredModel {
    std::string client_id, model_id;
    ase_wire::ModelSample sample;
  };

  /// Opens (or creates) DIR/asered.db. A file that is not a readable journal
  /// of this version (0 bytes included) is an error naming the path, never a
  /// silent fresh start; with `reset` it is moved aside (asered.db.reset-<unix
  /// time>) and an empty journal begins (`reset_note()` says what happened).
  /// A version-1 journal is migrated to version 2 in place.
  /// @throws std::runtime_error (StateDirUnusable for permission, read-only
  ///   and full-disk problems).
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
  /// Handed over to server `to`: terminal, never published again.
  void handed_over(const std::string& job_id, const std::string& client_id, const std::string& to);
  /// Retention over: the job leaves the journal.
  void forget(const std::string& job_id, const std::string& client_id);

  /// Every job, oldest first (by the time its request arrived).
  std::vector<Entry> load();
  /// Jobs in the journal.
  size_t size();

  /// A published model, replacing the client's model of that id.
  void put_model(const ase_wire::ModelSample& sample);
  /// The model cache evicted it (or its client replaced it by a bad one).
  void drop_model(const std::string& client_id, const std::string& model_id);
  /// Every model, oldest first (by when it was published).
  std::vector<StoredModel> load_models();
  size_t model_count();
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
