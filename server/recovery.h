#pragma once
// Recovery: the journal read back at start, and the hand-over decided once.
//
// Owns: the replay (terminal jobs published again, queued and running jobs
// held in the job table, the journal's models queued for conversion) and,
// while jobs are held, a reader of every client partition's statuses with
// its own thread: a held job that another server has a status for (its
// client resubmitted it there with --failover while this server was gone,
// whether or not that client is still around) is handed over, never run
// here. After the hold (ServerOptions::recovery_hold_s) the remaining held
// jobs are queued again and their QUEUED statuses published.
// Calls: JobJournal, JobTable, Publisher, ModelCache (restore), the fair
// queue, dds::Participant (the temporary reader).

#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "dds/dds_support.h"
#include "fair_queue.h"
#include "job_journal.h"
#include "job_table.h"
#include "model_cache.h"
#include "publisher.h"

namespace ase::server {

class Recovery {
 public:
  Recovery(std::string server_id, dds::Participant& participant, JobTable& table, Publisher& publisher,
           FairQueue<JobTable::Key>& queue);
  ~Recovery();

  /// Reads the journal back (see above); returns the note asered prints.
  std::string replay(JobJournal& journal, ModelCache& models);
  /// Starts the hold: listens to the domain for `hold_s`, then queues the
  /// held jobs. No-op when none is held.
  void start(double hold_s);
  /// Ends the hold early (shutdown): the held jobs stay held (and are
  /// rejected by JobTable::stop). Joins the thread.
  void stop();

 private:
  void loop(double hold_s);
  void release();

  const std::string id_;
  dds::Participant& participant_;
  JobTable& table_;
  Publisher& publisher_;
  FairQueue<JobTable::Key>& queue_;
  size_t held_ = 0;
  std::unique_ptr<dds::TakeAllListener<ase_wire::JobStatus>> listener_;
  dds::fdds::DataReader* reader_ = nullptr;
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::tuple<std::string, std::string, std::string>> heard_;  ///< (job, client, other server)
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace ase::server
