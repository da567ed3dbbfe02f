#pragma once
// The publisher: what asered says on ase/job/status and ase/job/result.
//
// Owns: one status and one result writer per client id, in that client's
// partition (dds::client_partition): a client receives only its own statuses
// and retained results, and with DDS Security no other analyst's reader may
// join that partition. The status writer is made at the client's first
// status, the result writer when a worker takes its job (so the client has
// usually matched it before the result).
// Retention's end is tied to the client's readers, not to the table alone:
// unregistering an instance replaces its last sample in the writer's
// history (keep last 1), so a reader that has not matched yet would never
// see the job's end. An expired job's instances are unregistered once the
// client's reader has been matched for kSettle (and the job expired that
// long ago), or has gone (the client left, or its lease ran out), or never
// came within kMatchGrace of the writer's making. A client's writers are
// deleted once the job table holds no record of it (JobTable::has_client:
// nothing queued, running or retained) and none of its unregistrations
// waits. Every DDS write of a job goes through here, under one lock, in the
// order the job table's transitions were made.
// Calls: dds::Participant, and JobTable::current() to drop a non-terminal
// status its record has outrun (lock order: this lock, then the table's).

#include <chrono>
#include <functional>
#include <map>
#include <mutex>
#include <deque>
#include <string>
#include <vector>

#include "dds/dds_support.h"
#include "job_table.h"

namespace ase::server {

class Publisher {
 public:
  Publisher(dds::Participant& participant, JobTable& table, std::string server_id);

  /// The client's result writer, made if needed (before its job can end).
  /// Not on a DDS thread.
  void open_results(const std::string& client_id);
  /// Sends one transition's publication: the result first, then the status
  /// (or, for a withdrawal, unregisters this server's status instance).
  /// A non-terminal status the record has outrun is dropped.
  void publish(const Publication& p);
  void publish(const std::vector<Publication>& ps) {
    for (const Publication& p : ps) publish(p);
  }
  /// Retention over for these jobs: their status and result instances are
  /// unregistered when their client's readers allow (above), and the writers
  /// of clients left with nothing deleted. Called every watchdog tick, with
  /// or without expired jobs.
  void forget(const std::vector<JobTable::Expired>& expired);
  /// How long a writer that never matched a reader waits for one.
  static constexpr std::chrono::seconds kMatchGrace{10};

  /// Called with every status this server publishes (after its result, if
  /// any, and the status have been written), under the publisher's lock:
  /// the study coordinators hear this server's own jobs in process
  /// (StudyHub::local). Set before the server serves; null: none.
  using Observer = std::function<void(const ase_wire::JobStatus&, const std::shared_ptr<const ase_wire::JobResult>&)>;
  void set_observer(Observer observer);

  /// Lets the final statuses and results reach their readers (shutdown).
  void flush();

  /// Clients with a result writer (a job in flight or a result retained, or
  /// idle with its client still matched).
  size_t result_writers() const;

 private:
  Observer observer_;  // guarded by write_mu_
  struct ClientWriters {
    dds::fdds::DataWriter* status = nullptr;
    dds::fdds::DataWriter* result = nullptr;
    std::chrono::steady_clock::time_point made = std::chrono::steady_clock::now();
  };
  using Clock = std::chrono::steady_clock;
  /// The client's readers, now: matched, gone, or still to come.
  enum class Readers { kMatched, kComing, kGone };
  static Readers readers(const ClientWriters& cw, Clock::time_point now);
  /// Whether every matched reader has acknowledged the job's last status
  /// (and result).
  static bool delivered(const ClientWriters& cw, const JobTable::Expired& job);
  void unregister(ClientWriters& cw, const JobTable::Expired& job);
  /// The client's writer in `slot`, made in its partition if needed (with no
  /// lock of ours held: creating a DataWriter takes Fast DDS's locks, and
  /// DDS threads that hold those call listeners that may wait for ours).
  dds::fdds::DataWriter* client_writer(const std::string& client_id, dds::fdds::DataWriter* ClientWriters::*slot,
                                       const char* topic);
  void unregister_status(ClientWriters& cw, const std::string& job_id, const std::string& client_id);

  dds::Participant& participant_;
  JobTable& table_;
  const std::string id_;
  mutable std::mutex write_mu_;
  std::map<std::string, ClientWriters> clients_;  // guarded by write_mu_
  std::deque<JobTable::Expired> expiring_;        // instances still registered; guarded by write_mu_
  uint64_t sequence_ = 0;                         // guarded by write_mu_
};

}  // namespace ase::server
