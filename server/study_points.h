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

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "ase.h"
#include "dds/dds_support.h"
#include "jobs/study_job.h"
#include "peers.h"

namespace ase::server {

class StudyPoints : public StudyPointRunner {
 public:
  static constexpr int kMaxAttempts = 4;
  /// `study`: the study's request (its id, owner, model and parameters).
  /// `recovered`: the study was read back from the journal (listen first).
  StudyPoints(dds::Participant& participant, Peers& peers, std::string server_id, const ase_wire::JobRequest& study,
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
  dds::Participant& participant_;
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
