// JobHandle (server/job_handle.h): exactly one terminal state per job, and a
// handle left without one fails its job.
#include <gtest/gtest.h>

#include <vector>

#include "job_handle.h"

namespace {

using ase::server::JobHandle;

struct Recorder {
  std::vector<std::pair<ase_wire::JobState, std::string>> calls;
  JobHandle::Finish finish() {
    return [this](ase_wire::JobState s, const std::string& m, ase_wire::JobResult*) { calls.emplace_back(s, m); };
  }
};

TEST(JobHandle, EachTerminalMethodEndsTheJobOnce) {
  Recorder rec;
  {
    JobHandle h("j1", rec.finish());
    ase_wire::JobResult r;
    h.succeed(r);
    EXPECT_TRUE(h.done());
    EXPECT_THROW(h.fail("late"), std::logic_error);
  }
  {
    JobHandle h("j2", rec.finish());
    h.cancel("cancelled by alice");
  }
  {
    JobHandle h("j3", rec.finish());
    h.fail("reduce: order must be >= 1");
  }
  ASSERT_EQ(rec.calls.size(), 3u);
  EXPECT_EQ(rec.calls[0].first, ase_wire::JOB_SUCCEEDED);
  EXPECT_EQ(rec.calls[1], std::make_pair(ase_wire::JOB_CANCELLED, std::string("cancelled by alice")));
  EXPECT_EQ(rec.calls[2].first, ase_wire::JOB_FAILED);
}

TEST(JobHandle, AHandleLeftWithoutATerminalStateFailsItsJob) {
  Recorder rec;
  { JobHandle h("forgotten", rec.finish()); }
  ASSERT_EQ(rec.calls.size(), 1u);
  EXPECT_EQ(rec.calls[0].first, ase_wire::JOB_FAILED);
  EXPECT_NE(rec.calls[0].second.find("without a terminal state"), std::string::npos);
}

TEST(JobHandle, AFinishThatThrowsInTheDestructorIsContained) {
  bool called = false;
  {
    JobHandle h("j", [&](ase_wire::JobState, const std::string&, ase_wire::JobResult*) {
      called = true;
      throw std::runtime_error("DDS gone");
    });
  }  // must not terminate
  EXPECT_TRUE(called);
}

}  // namespace
