// The job table (server/job_table.h): every transition, the illegal ones
// included, and the journal row each one writes before it returns: a second
// terminal state is refused (counted, nothing to publish), a state the
// journal refused is never returned for publication, and a restart reads
// back exactly what was published.

#include "job_table.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <sys/mount.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "state_dir.h"

namespace ase::server {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

std::shared_ptr<const ase_wire::JobRequest> request(const std::string& job, const std::string& client) {
  auto r = std::make_shared<ase_wire::JobRequest>();
  r->job_id(job);
  r->client_id(client);
  r->kind(ase_wire::JOB_REDUCE);
  r->model_id("m1");
  return r;
}

std::shared_ptr<ase_wire::JobResult> result(const std::string& job, const std::string& client, size_t doc = 10) {
  auto r = std::make_shared<ase_wire::JobResult>();
  r->job_id(job);
  r->client_id(client);
  r->document(std::string(doc, 'x'));
  return r;
}

class JobTableTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("ase-table-" + std::to_string(getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    journal_ = std::make_unique<JobJournal>(dir_.string(), false);
  }
  void TearDown() override {
    journal_.reset();
    fs::remove_all(dir_);
  }
  std::optional<ase_wire::JobState> journalled(const std::string& job, const std::string& client) {
    for (const auto& e : journal_->load())
      if (e.job_id == job && e.client_id == client) return e.state;
    return std::nullopt;
  }
  Publication queued(JobTable& t, const std::string& job, const std::string& client) {
    std::string err;
    auto p = t.queue(request(job, client), "writer-1", 100.0, Clock::now(), &err);
    EXPECT_TRUE(p.has_value()) << err;
    return p.value_or(Publication{});
  }

  fs::path dir_;
  std::unique_ptr<JobJournal> journal_;
};

TEST_F(JobTableTest, AJobGoesQueuedRunningSucceededOnceAndEachStateIsJournalledFirst) {
  JobTable t("srv", journal_.get(), nullptr, {});
  EXPECT_EQ(t.known("j1", "alice", ""), JobTable::Known::kNew);
  const Publication q = queued(t, "j1", "alice");
  EXPECT_EQ(q.status.state(), ase_wire::JOB_QUEUED);
  EXPECT_EQ(journalled("j1", "alice"), ase_wire::JOB_QUEUED);
  EXPECT_EQ(t.known("j1", "alice", ""), JobTable::Known::kSame);
  EXPECT_EQ(t.known("j1", "bob", ""), JobTable::Known::kOtherClient);

  auto started = t.start({"j1", "alice"});
  ASSERT_TRUE(started.has_value());
  EXPECT_EQ(started->running.status.state(), ase_wire::JOB_RUNNING);
  EXPECT_EQ(journalled("j1", "alice"), ase_wire::JOB_RUNNING);
  EXPECT_FALSE(t.current({"j1", "alice"}, q.version)) << "QUEUED is outrun by RUNNING";
  EXPECT_FALSE(t.start({"j1", "alice"}).has_value()) << "a running job cannot start twice";

  const auto progress = t.progress({"j1", "alice"}, 0.5, "gramians");
  ASSERT_TRUE(progress.has_value());
  EXPECT_TRUE(t.current({"j1", "alice"}, progress->version));

  auto end = t.finish({"j1", "alice"}, ase_wire::JOB_SUCCEEDED, "", result("j1", "alice"), 500);
  ASSERT_EQ(end.size(), 1u);
  EXPECT_EQ(end[0].status.state(), ase_wire::JOB_SUCCEEDED);
  ASSERT_TRUE(end[0].result);
  EXPECT_EQ(journalled("j1", "alice"), ase_wire::JOB_SUCCEEDED);
  EXPECT_FALSE(t.progress({"j1", "alice"}, 0.9, "late").has_value()) << "no progress after the end";
  EXPECT_TRUE(t.heartbeats(Clock::now() + std::chrono::seconds(5), std::chrono::milliseconds(1)).empty());

  // A second terminal state of every kind is refused, counted and not published.
  for (const auto state : {ase_wire::JOB_SUCCEEDED, ase_wire::JOB_FAILED, ase_wire::JOB_CANCELLED}) {
    EXPECT_TRUE(t.finish({"j1", "alice"}, state, "again", result("j1", "alice"), 1).empty());
  }
  EXPECT_EQ(t.refused_transitions(), 3u);
  EXPECT_FALSE(t.cancel({"j1", "alice"}, {CancelReason::Kind::kClient, "late", ""}).has_value());
  EXPECT_FALSE(t.hand_over("j1", "alice", "other").has_value());
  EXPECT_TRUE(t.stop("shutting down", false).empty());
  EXPECT_EQ(journalled("j1", "alice"), ase_wire::JOB_SUCCEEDED);
  EXPECT_EQ(t.ended(), 1u);
}

TEST_F(JobTableTest, AQueuedJobEndsAtOnceOnCancelOrShutdownAndNeverStarts) {
  JobTable t("srv", journal_.get(), nullptr, {});
  queued(t, "c1", "alice");
  queued(t, "s1", "alice");
  // Another client's cancel finds nothing: the key is (job_id, client_id).
  EXPECT_FALSE(t.cancel({"c1", "mallory"}, {CancelReason::Kind::kClient, "cancelled by mallory", ""}).has_value());
  const auto c = t.cancel({"c1", "alice"}, {CancelReason::Kind::kClient, "cancelled by alice", ""});
  ASSERT_TRUE(c.has_value());
  EXPECT_EQ(c->status.state(), ase_wire::JOB_CANCELLED);
  EXPECT_EQ(c->status.message(), "cancelled by alice before it started");
  EXPECT_TRUE(c->result) << "a waiting client hears the end with its (empty) result";
  EXPECT_FALSE(t.start({"c1", "alice"}).has_value());
  EXPECT_EQ(journalled("c1", "alice"), ase_wire::JOB_CANCELLED);

  const auto stopped = t.stop("server srv shutting down", false);
  ASSERT_EQ(stopped.size(), 1u);
  EXPECT_EQ(stopped[0].status.state(), ase_wire::JOB_REJECTED);
  // The shutdown's REJECTED is in the journal: a restart does not run it.
  EXPECT_EQ(journalled("s1", "alice"), ase_wire::JOB_REJECTED);
  EXPECT_FALSE(t.start({"s1", "alice"}).has_value());
}

TEST_F(JobTableTest, ARunningJobIsFlaggedByCancelTimeLimitOrphanAndShutdownAndEndsOnceByItsWorker) {
  JobTable t("srv", journal_.get(), nullptr, {});
  queued(t, "r1", "alice");
  auto s = t.start({"r1", "alice"});
  ASSERT_TRUE(s);
  t.set_deadline({"r1", "alice"}, 0.0, "time limit of 0 s exceeded");
  EXPECT_TRUE(t.watch(Clock::now() + std::chrono::milliseconds(1), 0).empty()) << "a running job is only flagged";
  EXPECT_TRUE(s->cancel->load());
  EXPECT_EQ(t.cancel_reason({"r1", "alice"}).kind, CancelReason::Kind::kTimeLimit);
  const auto end = t.finish({"r1", "alice"}, ase_wire::JOB_FAILED, "time limit", result("r1", "alice"), 10);
  ASSERT_EQ(end.size(), 1u);
  EXPECT_EQ(end[0].status.state(), ase_wire::JOB_FAILED);

  // Orphans: a lost writer's queued job is cancelled after the grace.
  std::string err;
  ASSERT_TRUE(t.queue(request("o1", "bob"), "lost-writer", 1.0, Clock::now(), &err));
  EXPECT_EQ(t.writer_lost("lost-writer", true, Clock::now() - std::chrono::seconds(10)), 1u);
  const auto orphans = t.watch(Clock::now(), 5.0);
  ASSERT_EQ(orphans.size(), 1u);
  EXPECT_EQ(orphans[0].status.state(), ase_wire::JOB_CANCELLED);
  EXPECT_NE(std::string(orphans[0].status.message()).find("--orphan-grace"), std::string::npos);
}

TEST_F(JobTableTest, AHandOverWithdrawsTheJobOnceAndARestartNeitherRunsNorPublishesIt) {
  {
    JobTable t("srv", journal_.get(), nullptr, {});
    queued(t, "h1", "alice");
    queued(t, "h2", "alice");
    auto s = t.start({"h2", "alice"});
    ASSERT_TRUE(s);
    const auto w = t.hand_over("h1", "alice", "other");
    ASSERT_TRUE(w.has_value());
    EXPECT_EQ(w->kind, Publication::Kind::kWithdraw);
    EXPECT_FALSE(t.start({"h1", "alice"}).has_value());
    // A running job is flagged; its worker's CANCELLED becomes the withdrawal.
    EXPECT_FALSE(t.hand_over("h2", "alice", "other").has_value());
    EXPECT_TRUE(s->cancel->load());
    const auto end = t.finish({"h2", "alice"}, ase_wire::JOB_CANCELLED, "handed over", result("h2", "alice"), 1);
    ASSERT_EQ(end.size(), 1u);
    EXPECT_EQ(end[0].kind, Publication::Kind::kWithdraw);
    EXPECT_FALSE(end[0].result);
  }
  JobTable again("srv", journal_.get(), nullptr, {});
  size_t held = 0, interrupted = 0, handed = 0;
  const auto published = again.recover(journal_->load(), Clock::now(), 1e9, &held, &interrupted, &handed);
  EXPECT_TRUE(published.empty()) << "a handed-over copy is never the answer";
  EXPECT_EQ(handed, 2u);
  EXPECT_EQ(held, 0u);
  EXPECT_EQ(again.known("h1", "alice", ""), JobTable::Known::kSame) << "its id stays known: never run again";
}

TEST_F(JobTableTest, RecoveredJobsAreHeldSilentUntilReleasedAndAHeldJobCanBeHandedOver) {
  {
    JobTable t("srv", journal_.get(), nullptr, {});
    queued(t, "q1", "alice");
    queued(t, "q2", "alice");
    queued(t, "r1", "bob");
    ASSERT_TRUE(t.start({"r1", "bob"}));
    queued(t, "d1", "carol");
    ASSERT_TRUE(t.start({"d1", "carol"}));
    ASSERT_EQ(t.finish({"d1", "carol"}, ase_wire::JOB_SUCCEEDED, "", result("d1", "carol"), 10).size(), 1u);
  }  // the server died here
  JobTable t("srv", journal_.get(), nullptr, {});
  size_t held = 0, interrupted = 0, handed = 0;
  const auto published = t.recover(journal_->load(), Clock::now(), 1e9, &held, &interrupted, &handed);
  ASSERT_EQ(published.size(), 1u);
  EXPECT_EQ(published[0].status.state(), ase_wire::JOB_SUCCEEDED);
  EXPECT_TRUE(published[0].result);
  EXPECT_EQ(held, 3u);
  EXPECT_EQ(interrupted, 1u);
  EXPECT_TRUE(t.is_held("q1", "alice"));
  EXPECT_FALSE(t.start({"q1", "alice"}).has_value()) << "a held job does not run";
  // Another server has q2: handed over silently (a held job never spoke).
  EXPECT_FALSE(t.hand_over("q2", "alice", "other").has_value());
  EXPECT_FALSE(t.is_held("q2", "alice"));
  const auto released = t.release_held();
  ASSERT_EQ(released.size(), 2u);
  EXPECT_EQ(released[1].first, (JobTable::Key{"r1", "bob"}));
  EXPECT_NE(std::string(released[1].second.status.message()).find("runs again from the start"), std::string::npos);
  EXPECT_TRUE(t.start({"q1", "alice"}).has_value());
  EXPECT_FALSE(t.start({"q2", "alice"}).has_value());
}

// Found by fuzz_journal (regressions/journal/crash-journal-time-far-from-now):
// a time in the journal 3.5e246 s from now overflowed the conversion to the
// steady clock. Recovered as ended long ago, past any retention.
TEST_F(JobTableTest, AJournalTimeFarFromNowIsRecoveredAsLongAgoAndExpires) {
  {
    JobTable t("srv", journal_.get(), nullptr, {});
    queued(t, "d1", "carol");
    ASSERT_TRUE(t.start({"d1", "carol"}));
    ASSERT_EQ(t.finish({"d1", "carol"}, ase_wire::JOB_SUCCEEDED, "", result("d1", "carol"), 10).size(), 1u);
  }
  for (const double now_unix : {std::numeric_limits<double>::quiet_NaN(), 3.5e246}) {
    JobTable t("srv", journal_.get(), nullptr, {});
    size_t held = 0, interrupted = 0, handed = 0;
    const auto published = t.recover(journal_->load(), Clock::now(), now_unix, &held, &interrupted, &handed);
    ASSERT_EQ(published.size(), 1u);
    EXPECT_EQ(published[0].status.state(), ase_wire::JOB_SUCCEEDED);
    // NaN counts as now: kept. 3.5e246 s ago is ten years ago: expired at once
    // (and gone from the journal).
    EXPECT_EQ(t.expire(Clock::now()).size(), std::isnan(now_unix) ? 0u : 1u) << now_unix;
  }
}

TEST_F(JobTableTest, RetentionForgetsTheOldestEndedJobsInTheTableAndTheJournal) {
  JobTable::Limits limits;
  limits.retention_count = 2;
  JobTable t("srv", journal_.get(), nullptr, limits);
  for (const char* j : {"a", "b", "c"}) t.reject_new(*request(j, "alice"), "queue full", 1.0);
  const auto expired = t.expire(Clock::now());
  ASSERT_EQ(expired.size(), 1u);
  EXPECT_EQ(expired[0].job_id, "a");
  EXPECT_FALSE(journalled("a", "alice").has_value());
  EXPECT_EQ(journalled("b", "alice"), ase_wire::JOB_REJECTED);
  EXPECT_EQ(t.known("a", "alice", ""), JobTable::Known::kSame) << "an expired id is still never run again";
}

// A full disk while a job runs: the result is not announced SUCCEEDED; its
// end is written in the reserve's room and says why. Needs a tmpfs (root and
// a private mount namespace, as ctest runs this test).
TEST_F(JobTableTest, AFullDiskTurnsAnUnjournalledSuccessIntoAFailureWrittenInTheReserve) {
  if (geteuid() != 0 || unshare(CLONE_NEWNS) != 0 || mount(nullptr, "/", nullptr, MS_REC | MS_PRIVATE, nullptr) != 0) {
    GTEST_SKIP() << "needs root for a private tmpfs";
  }
  const fs::path small = dir_ / "small";
  fs::create_directories(small);
  ASSERT_EQ(mount("tmpfs", small.c_str(), "tmpfs", 0, "size=4m"), 0);
  {
    JobJournal journal(small.string(), false);
    SpaceReserve reserve(small.string(), 1 << 20);
    ASSERT_TRUE(reserve.held());
    JobTable t("srv", &journal, &reserve, {});
    std::string err;
    ASSERT_TRUE(t.queue(request("big", "alice"), "w", 1.0, Clock::now(), &err)) << err;
    ASSERT_TRUE(t.start({"big", "alice"}));
    {  // fill the rest of the disk
      std::ofstream fill(small / "fill", std::ios::binary);
      const std::string block(1 << 16, 'f');
      while (fill.write(block.data(), block.size())) {
      }
    }
    // A result larger than what is left.
    auto end = t.finish({"big", "alice"}, ase_wire::JOB_SUCCEEDED, "", result("big", "alice", 3 << 20), 3 << 20);
    ASSERT_EQ(end.size(), 1u);
    EXPECT_EQ(end[0].status.state(), ase_wire::JOB_FAILED);
    EXPECT_NE(std::string(end[0].status.message()).find("could not record its result"), std::string::npos)
        << end[0].status.message();
    EXPECT_FALSE(reserve.held()) << "the reserve gave its room";
    const auto rows = journal.load();
    ASSERT_EQ(rows.size(), 1u);
    EXPECT_EQ(rows[0].state, ase_wire::JOB_FAILED) << "the journal holds what was published";
  }
  umount(small.c_str());
}

}  // namespace
}  // namespace ase::server
