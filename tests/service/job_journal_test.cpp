// The job journal (server/job_journal.h): what is written is read back after
// the database is closed and opened again (as after a crash), a job moves
// through its states in one row, forgetting removes it, and a file that is
// not a journal is refused with its path unless --reset-state sets it aside.

#include "job_journal.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

namespace ase::server {
namespace {

namespace fs = std::filesystem;

class JobJournalTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("ase-journal-" + std::to_string(getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  static ase_wire::JobRequest request(const std::string& job, const std::string& client) {
    ase_wire::JobRequest r;
    r.job_id(job);
    r.client_id(client);
    r.kind(ase_wire::JOB_SWEEP);
    r.target_server("srv");
    r.has_inline_model(true);
    r.inline_model().name("wing");
    r.inline_model().a().rows(2);
    r.inline_model().a().cols(2);
    r.inline_model().a().values({-1.0, 0.5, 0.0, -2.0});
    r.time_limit_s(12.5);
    return r;
  }

  fs::path dir_;
};

TEST_F(JobJournalTest, AJobIsReadBackInTheStateItReachedWithItsRequestOrItsResult) {
  {
    JobJournal j(dir_.string(), false);
    EXPECT_EQ(j.server_id(), "");
    j.set_server_id("asered-a");
    j.queued(request("q1", "alice"), "wing", 100.0);
    j.queued(request("r1", "bob"), "wing", 101.0);
    j.running("r1", "bob");
    j.queued(request("d1", "carol"), "wing", 102.0);
    j.running("d1", "carol");
    ase_wire::JobResult res;
    res.job_id("d1");
    res.client_id("carol");
    res.server_id("asered-a");
    res.state(ase_wire::JOB_SUCCEEDED);
    res.document("{\"job\": \"sweep\"}");
    res.hsv({3.0, 2.0, 1.0});
    j.finished(res, 4321);
    j.rejected(request("x1", "dave"), "wing", 103.0, "queue full");
  }  // closed: what follows reads only the file
  JobJournal j(dir_.string(), false);
  EXPECT_EQ(j.server_id(), "asered-a");
  const auto all = j.load();
  ASSERT_EQ(all.size(), 4u);
  EXPECT_EQ(all[0].job_id, "q1");  // oldest first
  EXPECT_EQ(all[0].state, ase_wire::JOB_QUEUED);
  ASSERT_TRUE(all[0].has_request);
  EXPECT_EQ(all[0].request.inline_model().a().values(), (std::vector<double>{-1.0, 0.5, 0.0, -2.0}));
  EXPECT_EQ(all[0].request.time_limit_s(), 12.5);
  EXPECT_EQ(all[0].received_unix_s, 100.0);
  EXPECT_EQ(all[0].model, "wing");
  EXPECT_EQ(all[0].kind, ase_wire::JOB_SWEEP);
  EXPECT_EQ(all[1].state, ase_wire::JOB_RUNNING);
  EXPECT_TRUE(all[1].has_request);
  EXPECT_EQ(all[2].state, ase_wire::JOB_SUCCEEDED);
  EXPECT_FALSE(all[2].has_request);  // the model is not kept once the job ended
  ASSERT_TRUE(all[2].has_result);
  EXPECT_EQ(all[2].result.document(), "{\"job\": \"sweep\"}");
  EXPECT_EQ(all[2].result.hsv(), (std::vector<double>{3.0, 2.0, 1.0}));
  EXPECT_EQ(all[2].bytes, 4321u);
  EXPECT_EQ(all[3].state, ase_wire::JOB_REJECTED);
  EXPECT_EQ(all[3].message, "queue full");
  EXPECT_FALSE(all[3].has_result);

  j.forget("d1", "carol");
  j.forget("d1", "mallory");  // another client's key: nothing
  EXPECT_EQ(j.size(), 3u);
  EXPECT_GT(j.file_bytes(), 0u);
}

TEST_F(JobJournalTest, AFileThatIsNotAJournalIsRefusedWithItsPathAndResetSetsItAside) {
  fs::create_directories(dir_);
  {
    std::ofstream f(dir_ / "asered.db", std::ios::binary);
    for (int i = 0; i < 4096; ++i) f.put(static_cast<char>((i * 7919) & 0xff));
  }
  try {
    JobJournal j(dir_.string(), false);
    FAIL() << "a corrupt journal was opened";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find((dir_ / "asered.db").string()), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("--reset-state"), std::string::npos) << e.what();
  }
  // Still there, untouched, after the refusal.
  EXPECT_EQ(fs::file_size(dir_ / "asered.db"), 4096u);

  JobJournal j(dir_.string(), true);
  EXPECT_NE(j.reset_note().find("moved to"), std::string::npos) << j.reset_note();
  EXPECT_EQ(j.size(), 0u);
  size_t aside = 0;
  for (const auto& e : fs::directory_iterator(dir_))
    if (e.path().filename().string().rfind("asered.db.reset-", 0) == 0) ++aside;
  EXPECT_EQ(aside, 1u);
}

TEST_F(JobJournalTest, AJournalOfAnotherVersionIsRefused) {
  { JobJournal j(dir_.string(), false); }
  // Rewrite the version as a later asered would have written it.
  const std::string db = (dir_ / "asered.db").string();
  const std::string cmd = "python3 -c \"import sqlite3; c = sqlite3.connect('" + db +
                          "'); c.execute(\\\"UPDATE meta SET value = '99' WHERE key = 'schema'\\\"); c.commit()\"";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  try {
    JobJournal j(dir_.string(), false);
    FAIL() << "a journal of version 99 was opened";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("journal version 99"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace ase::server
