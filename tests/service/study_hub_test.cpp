// The study coordinators' shared DDS entities (server/study_points.h,
// StudyHub), on domain 195, loopback only: a wave hears its ids' statuses and
// results from another participant and from this server's own publisher
// (local), events that came before it subscribed are handed over at
// subscription, other ids and other clients' samples are not, and waves come
// and go without a DataReader made or deleted.

#include <gtest/gtest.h>

#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>
#include <vector>

#include "dds/dds_support.h"
#include "study_points.h"

namespace ase::server {
namespace {

using namespace std::chrono_literals;
constexpr uint32_t kDomain = 195;

// Events a sink was given, waited for.
struct Heard {
  std::mutex mu;
  std::condition_variable cv;
  std::vector<StudyEvent> events;
  StudyHub::Sink sink() {
    return [this](StudyEvent&& e) {
      std::lock_guard<std::mutex> lock(mu);
      events.push_back(std::move(e));
      cv.notify_all();
    };
  }
  bool wait_for(size_t n, std::chrono::milliseconds within = 10s) {
    std::unique_lock<std::mutex> lock(mu);
    return cv.wait_for(lock, within, [&] { return events.size() >= n; });
  }
  size_t size() {
    std::lock_guard<std::mutex> lock(mu);
    return events.size();
  }
};

ase_wire::JobStatus status(const std::string& job, const std::string& client, ase_wire::JobState state) {
  ase_wire::JobStatus s;
  s.job_id(job);
  s.client_id(client);
  s.server_id("remote");
  s.state(state);
  s.message("state " + std::to_string(static_cast<int>(state)));
  return s;
}

ase_wire::JobResult result(const std::string& job, const std::string& client) {
  ase_wire::JobResult r;
  r.job_id(job);
  r.client_id(client);
  r.server_id("remote");
  r.state(ase_wire::JOB_SUCCEEDED);
  r.hsv({3.0, 2.0, 1.0});
  return r;
}

template <class F>
bool eventually(F f, std::chrono::milliseconds within = 10s) {
  const auto until = std::chrono::steady_clock::now() + within;
  while (std::chrono::steady_clock::now() < until) {
    if (f()) return true;
    std::this_thread::sleep_for(20ms);
  }
  return f();
}

TEST(StudyHub, AWaveHearsItsIdsAndWhatCameBeforeItAndNothingElse) {
  dds::Participant server(kDomain, "", "hub-server");
  StudyHub hub(server);
  // The server's studies: s1, s2 (s9 is another server's).
  hub.set_ours([](const std::string&, const std::string& study) { return study != "s9"; });
  dds::Participant remote(kDomain, "", "hub-remote");
  const std::string partition = dds::client_partition("ann");
  dds::fdds::DataWriter* statuses = remote.writer(dds::kTopicStatus, nullptr, 1, partition);
  dds::fdds::DataWriter* results = remote.writer(dds::kTopicResult, nullptr, 4, partition);
  // The channel of ann exists (a first wave came and went).
  { Heard first; auto sub = hub.subscribe("ann", {"s1.p9"}, first.sink()); }
  const size_t readers = server.reader_count();
  EXPECT_EQ(readers, 2u);  // ann's status and result readers
  // Before any wave holds s1.p0: its status and result, another client's
  // status in ann's partition, and a job that is no study's.
  auto w = status("s1.p0", "ann", ase_wire::JOB_RUNNING);
  ASSERT_TRUE(dds::write_checked(statuses, &w, "test", dds::WriteImportance::kMustArrive));
  auto r = result("s1.p0", "ann");
  ASSERT_TRUE(dds::write_checked(results, &r, "test", dds::WriteImportance::kMustArrive));
  auto foreign = status("s1.p1", "bob", ase_wire::JOB_RUNNING);
  ASSERT_TRUE(dds::write_checked(statuses, &foreign, "test", dds::WriteImportance::kMustArrive));
  auto plain = status("plain-job", "ann", ase_wire::JOB_RUNNING);
  ASSERT_TRUE(dds::write_checked(statuses, &plain, "test", dds::WriteImportance::kMustArrive));
  auto untagged = status("s1.q1", "ann", ase_wire::JOB_RUNNING);
  ASSERT_TRUE(dds::write_checked(statuses, &untagged, "test", dds::WriteImportance::kMustArrive));
  auto theirs = result("s9.p0", "ann");
  ASSERT_TRUE(dds::write_checked(results, &theirs, "test", dds::WriteImportance::kMustArrive));
  ASSERT_TRUE(eventually([&] { return hub.remembered() >= 1; }));
  std::this_thread::sleep_for(300ms);  // the other four samples, had they been kept
  EXPECT_EQ(hub.remembered(), 1u);  // s1.p0 only
  {
    Heard wave;
    auto sub = hub.subscribe("ann", {"s1.p0", "s1.p1"}, wave.sink());
    // Handed over before subscribe returned: the status and the result.
    ASSERT_EQ(wave.size(), 2u);
    EXPECT_EQ(hub.remembered(), 0u);
    bool got_result = false, got_running = false;
    for (const StudyEvent& e : wave.events) {
      EXPECT_EQ(e.job_id, "s1.p0");
      EXPECT_EQ(e.server, "remote");
      if (e.result) got_result = e.state == ase_wire::JOB_SUCCEEDED && e.result->hsv().size() == 3;
      else got_running = e.state == ase_wire::JOB_RUNNING;
    }
    EXPECT_TRUE(got_result);
    EXPECT_TRUE(got_running);
    // Heard as it comes, from the remote participant and from this
    // server's own publisher.
    auto queued = status("s1.p1", "ann", ase_wire::JOB_QUEUED);
    ASSERT_TRUE(dds::write_checked(statuses, &queued, "test", dds::WriteImportance::kMustArrive));
    ASSERT_TRUE(wave.wait_for(3));
    EXPECT_EQ(wave.events[2].job_id, "s1.p1");
    EXPECT_EQ(wave.events[2].state, ase_wire::JOB_QUEUED);
    auto mine = status("s1.p1", "ann", ase_wire::JOB_SUCCEEDED);
    mine.server_id("hub-server");
    hub.local(mine, std::make_shared<const ase_wire::JobResult>(result("s1.p1", "ann")));
    ASSERT_EQ(wave.size(), 5u);  // the result, then the status, at once
    EXPECT_TRUE(wave.events[3].result != nullptr);
    EXPECT_EQ(wave.events[4].server, "hub-server");
    EXPECT_EQ(hub.poll("ann"), 0u);  // the listener took everything
  }
  // The wave gone, its ids are remembered again (bounded: kRemembered).
  auto late = status("s1.p1", "ann", ase_wire::JOB_CANCELLED);
  ASSERT_TRUE(dds::write_checked(statuses, &late, "test", dds::WriteImportance::kMustArrive));
  ASSERT_TRUE(eventually([&] { return hub.remembered() == 1u; }));
  // Twenty more waves of ann's: not one DataReader made or deleted.
  for (int k = 0; k < 20; ++k) {
    Heard wave;
    auto sub = hub.subscribe("ann", {"s2.p" + std::to_string(k)}, wave.sink());
    ASSERT_NE(hub.requests("ann"), nullptr);
    ASSERT_NE(hub.cancels("ann"), nullptr);
  }
  EXPECT_EQ(server.reader_count(), readers);
  // Another owner has channels of its own (its partition): two readers more.
  { Heard wave; auto sub = hub.subscribe("bob", {"s3.p0"}, wave.sink()); }
  EXPECT_EQ(server.reader_count(), readers + 2);
}

}  // namespace
}  // namespace ase::server
