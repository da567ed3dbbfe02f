#pragma once
// A study's points over every live server: the coordinator of one study.
//
// A study job (JOB_STUDY) is run by the server that took it, on a thread of
// its own, not on a worker (Workers::run_study): it waits for its points,
// which are ordinary reduce jobs (study_id and study_point set; wire::
// study_point_request), written by this server in the study owner's
// partition with the owner's client id, so that they count in the owner's
// fair-queue lane and budgets on whichever server runs them, and show in
// the owner's `ase-client jobs`. Point k's job id is "<study id>.p<k>"; the family's
// checks (StudyCheckTask: the errors at the grid points and midpoints) are a
// second wave of such jobs, "<study id>.c<k>", placed the same way.
//
// Placement: each point names its target server. A point goes to the live
// server (its announcement says "study-point" and accepting) with the most
// free slots, a slot being one of its workers plus one submission of
// lookahead (so a worker never idles between points), counted by what this
// coordinator has in flight there; ties go to the shorter announced queue.
// So a study spreads over k idle servers as they free up, and never queues
// more than workers + 1 of its points on one server (the owner's queue
// budget and the other analysts' turn stay intact).
//
// Failover per point: a point whose server leaves (its announcement's
// liveliness is lost or goes stale: 4 s) is submitted again elsewhere under
// the same job id (the request instance's target changes); should the dead
// server come back, its recovery hears the other server's status for the
// job and hands it over (recovery.h). A point REJECTED (a full queue, a
// budget, a shutdown) or CANCELLED on a server (not by this coordinator) is
// tried again on another server, at most kMaxAttempts times; a point that
// FAILED fails the study with its reason. The first result of each point is
// the one kept: every point is in the study's result exactly once.
//
// Where the study's own state lives: in the coordinating server's journal,
// as the study job's row (its request). After a crash and a restart of that
// server the study is recovered like any job and run again; its points keep
// their ids, so the coordinator first listens (recovered_hold_s) for the
// statuses and retained results the other servers still hold for them, and
// submits only the points nobody has. A study whose coordinator never comes
// back is moved like any job: by its client's --failover.

#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "ase.h"
#include "dds/dds_support.h"
#include "jobs/study_job.h"
#include "peers.h"

namespace ase::server {

/// What a coordinator hears of one of its jobs: a status, or (with `result`)
/// a terminal result, from the point's server.
struct StudyEvent {
  std::string job_id;
  std::string server;
  ase_wire::JobState state = ase_wire::JOB_QUEUED;
  std::string message;
  std::shared_ptr<const ase_wire::JobResult> result;
};

/// The DDS entities every study coordinator of this server shares: per
/// study owner (partition, dds::client_partition) one status reader, one
/// result reader, one request writer and one cancel writer, made at that
/// owner's first wave and kept until the participant shuts down. A wave
/// subscribes its job ids and hears their statuses and results.
///
/// Why not entities per wave (as before): Fast DDS 2.9.1 races when a
/// DataReader is deleted while discovery or liveliness work on it (WLP::
/// remove_local_reader erases from the readers list without the PDP lock
/// that WLP::sub_liveliness_changed iterates it under, fixed in 2.9.2 by
/// eProsima/Fast-DDS#3370; EDP's onReaderMatched reads the reader's listener
/// while deletion clears it, eProsima/Fast-DDS#3303). A coordinating asered
/// died of SIGSEGV in one CI run of study_processes (3 readers made and
/// deleted per wave, 2 more per re-read); with these readers no server
/// deletes a DataReader while it serves.
///
/// This server's own statuses and results also come in process (local(),
/// called by the Publisher for every publication), so a point that ran here
/// never depends on DDS delivery within one participant (where a point was
/// seen lost before, study_points.cpp).
///
/// Events for ids no wave has subscribed are kept, the last status and
/// result per id and at most kRemembered ids, when the id is a point of a
/// study of this server's (set_ours): a study recovered after a restart, or
/// a wave subscribing after its points' first words, still hears what came
/// before.
class StudyHub {
 public:
  static constexpr size_t kRemembered = 4096;
  using Sink = std::function<void(StudyEvent&&)>;
  explicit StudyHub(dds::Participant& participant);
  ~StudyHub();
  StudyHub(const StudyHub&) = delete;
  StudyHub& operator=(const StudyHub&) = delete;

  /// A wave's hold on its ids: events for them reach `sink` (on DDS or
  /// publishing threads, with a lock of the hub held: sink must not call
  /// the hub) until this object is destroyed.
  class Subscription {
   public:
    ~Subscription();
    Subscription(const Subscription&) = delete;
    Subscription& operator=(const Subscription&) = delete;

   private:
    friend class StudyHub;
    Subscription(StudyHub& hub, std::string owner, std::vector<std::string> ids)
        : hub_(hub), owner_(std::move(owner)), ids_(std::move(ids)) {}
    StudyHub& hub_;
    const std::string owner_;
    const std::vector<std::string> ids_;
  };
  /// Subscribes `ids` of `owner`'s jobs; what the hub remembers of them is
  /// handed to `sink` before this returns. Makes the owner's entities if
  /// needed. @throws DdsError when they cannot be made.
  std::unique_ptr<Subscription> subscribe(const std::string& owner, const std::vector<std::string>& ids, Sink sink);
  /// The owner's request and cancel writers (made by subscribe).
  dds::fdds::DataWriter* requests(const std::string& owner);
  dds::fdds::DataWriter* cancels(const std::string& owner);
  /// Takes what the owner's readers hold without a data-available call
  /// having come (a sample left in a reader); returns how many samples it
  /// took.
  size_t poll(const std::string& owner);
  /// A status (and result) this server publishes: Publisher's observer.
  void local(const ase_wire::JobStatus& status, const std::shared_ptr<const ase_wire::JobResult>& result);
  /// Which studies' events are worth keeping while no wave holds their ids:
  /// `ours(owner, study_id)`, called with the hub's lock held (it must not
  /// call the hub). The server's: the studies queued or running in its job
  /// table (the owner's partition also carries the points of studies other
  /// servers coordinate). Unset: every study's. Set before the hub is used.
  using Ours = std::function<bool(const std::string& owner, const std::string& study_id)>;
  void set_ours(Ours ours) { ours_ = std::move(ours); }
  /// Events this hub remembers (tests).
  size_t remembered() const;

 private:
  struct Channel;
  /// The owner's channel, made at its first use.
  Channel& channel(const std::string& owner);
  void dispatch(const std::string& owner, StudyEvent&& e);
  void unsubscribe(const std::string& owner, const std::vector<std::string>& ids);
  dds::Participant& participant_;
  std::mutex make_mu_;  // channel making, one at a time (before mu_)
  mutable std::mutex mu_;  // the maps below
  std::map<std::string, std::unique_ptr<Channel>> channels_;  // by owner
  std::map<std::pair<std::string, std::string>, Sink> sinks_;  // (owner, job id)
  Ours ours_;
  std::map<std::pair<std::string, std::string>, std::vector<StudyEvent>> remembered_;
  std::deque<std::pair<std::string, std::string>> remembered_order_;
};

class StudyPoints : public StudyPointRunner {
 public:
  static constexpr int kMaxAttempts = 4;
  /// `study`: the study's request (its id, owner, model and parameters).
  /// `recovered`: the study was read back from the journal (listen first).
  StudyPoints(StudyHub& hub, Peers& peers, std::string server_id, const ase_wire::JobRequest& study,
              bool recovered, double recovered_hold_s = 2.0);
  ~StudyPoints() override;

  std::vector<StudyPointResult> run_points(const AseModel& model, const StudyJob& job,
                                           const JobControl* ctl) override;
  /// An analyze study's flutter sweeps: ordinary analyze jobs "<study id>.a<k>".
  std::vector<nlohmann::json> run_analyses(const std::vector<const AseModel*>& models, const StudyJob& job,
                                           const FlutterOptions& sweep, const JobControl* ctl) override;
  /// A synthesize study's designs: ordinary synthesize jobs "<study id>.s<k>".
  std::vector<nlohmann::json> run_syntheses(const AseModel& model, const StudyJob& job,
                                            const JobControl* ctl) override;
  /// The family's checks (StudyCheckTask), job ids "<study id>.c<k>".
  std::vector<StudyCheckResult> run_checks(const AseModel& model, const StudyJob& job,
                                           const std::vector<StudyCheckTask>& tasks,
                                           const JobControl* ctl) override;

 private:
  /// One wave of jobs (points or checks) through to one result each.
  void run_wave(const std::string& what, const std::vector<std::string>& ids, const std::vector<std::string>& names,
                const std::function<ase_wire::JobRequest(size_t)>& request,
                const std::function<double(size_t, const ase_wire::JobResult&, int)>& accept,
                const JobControl* ctl, double progress_from, double progress_to);
  struct State;
  StudyHub& hub_;
  Peers& peers_;
  const std::string server_id_;
  const ase_wire::JobRequest& study_;
  const bool recovered_;
  const double recovered_hold_s_;
};

/// Point k's job id: "<study id>.<tag><k>" (p: a point, c: a check, a: an
/// analyze study's sweep, s: a synthesize study's design). @throws
/// InvalidInput when it would exceed the id length.
std::string study_point_id(const std::string& study_id, int index, char tag = 'p');

}  // namespace ase::server
