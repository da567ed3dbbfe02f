// DDS loopback integration tests of asered's core (ReductionServer) and
// ase::Client: each test runs on its own domain id (150-179, 191), loopback only.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <atomic>
#include <set>
#include <thread>

#include "client.h"
#include "core/blas_threads.h"
#include "wire/text.h"
#include "dds/dds_support.h"
#include "io/json.h"
#include "jobs/jobs.h"
#include "reduction_server.h"
#include "aeroelastic/sparse_wing.h"
#include "support/service_specs.h"
#include "support/test_models.h"

namespace ase {
namespace {

using namespace std::chrono_literals;
using ::testing::HasSubstr;
using server::ReductionServer;
using server::ServerOptions;

ServerOptions server_options(int domain, const std::string& id) {
  ServerOptions o;
  o.domain = domain;
  o.id = id;
  o.workers = 2;
  o.announce_period_s = 0.2;
  return o;
}

using test::client_options;
using test::reduce_spec;
using test::sweep_spec;

TEST(DdsService, PublishedModelServesSeveralJobsWithResultsEqualToTheJobLayer) {
  ReductionServer srv(server_options(150, "srv150"));
  Client c(client_options(150, "alice"));
  const StateSpace sys = test::random_stable_system(30, 2, 2, 17);
  const std::string model_id = c.publish_model(sys, "rand30");
  for (int order : {4, 8, 12}) {
    JobSpec spec;
    spec.kind = ase_wire::JOB_REDUCE;
    spec.model_id = model_id;
    spec.reduce.options.order = order;
    const std::string job = c.submit(spec, 10s);
    const auto out = c.wait(job, 60s);
    ASSERT_TRUE(out.has_value());
    ASSERT_TRUE(out->succeeded()) << out->message;
    EXPECT_EQ(out->server_id, "srv150");
    nlohmann::json got = nlohmann::json::parse(out->document);
    const nlohmann::json direct = run_reduce_job(sys, spec.reduce, nullptr, nullptr).document;
    // Bit for bit: the same numbers as running the job layer directly.
    EXPECT_EQ(got["hsv"].dump(), direct["hsv"].dump());
    EXPECT_EQ(got["reduced"].dump(), direct["reduced"].dump());
    EXPECT_EQ(got["order"], order);
  }
  EXPECT_EQ(srv.cached_models(), 1u);
}

// A published model belongs to the client id that published it: bob's model
// of the same id is another model, and alice's jobs by that id run hers.
TEST(DdsService, AModelIdIsOwnedByItsPublisherAndAnotherClientCannotReplaceIt) {
  ReductionServer srv(server_options(150, "srv150own"));
  Client alice(client_options(150, "alice"));
  Client bob(client_options(150, "bob"));
  Client carol(client_options(150, "carol"));
  const StateSpace mine = test::random_stable_system(10, 1, 1, 5);
  const StateSpace other = test::random_stable_system(14, 1, 1, 6);
  alice.publish_model(mine, "wing");
  std::this_thread::sleep_for(300ms);
  bob.publish_model(other, "wing");  // after alice's: a replacement, were ids shared
  JobSpec spec;
  spec.kind = ase_wire::JOB_REDUCE;
  spec.model_id = "wing";
  spec.reduce.options.order = 3;
  const auto states_of = [&](Client& c) {
    const auto out = c.wait(c.submit(spec, 10s), 60s);
    EXPECT_TRUE(out.has_value() && out->succeeded()) << (out ? out->message : "no outcome");
    return out && out->succeeded() ? nlohmann::json::parse(out->document)["hsv"].size() : size_t(0);
  };
  // The HSV count is the model's order: alice's job ran her 10 states.
  EXPECT_EQ(states_of(alice), 10u);
  EXPECT_EQ(states_of(bob), 14u);
  // carol never published "wing": she cannot use another client's.
  const auto refused = carol.wait(carol.submit(spec, 10s), 60s);
  ASSERT_TRUE(refused.has_value());
  EXPECT_EQ(refused->state, ase_wire::JOB_FAILED);
  EXPECT_THAT(refused->message, HasSubstr("unknown model_id 'wing' for client 'carol'"));
  EXPECT_EQ(srv.cached_models(), 2u);
  EXPECT_EQ(srv.foreign_samples(), 0u);
}

TEST(DdsService, FourAnalystsAtOnceEachGetExactlyTheirOwnTenResults) {
  ReductionServer srv(server_options(151, "srv151"));
  const StateSpace sys = test::random_stable_system(12, 1, 1, 3);
  std::vector<std::set<std::string>> got(4);
  std::vector<std::set<std::string>> submitted(4);
  std::atomic<int> failures{0};
  std::vector<std::thread> threads;
  for (int k = 0; k < 4; ++k) {
    threads.emplace_back([&, k] {
      // Five participants discovering each other at once: under TSan one
      // client once heard no server within 10 s (CI, 2026-12-25), and the
      // exception ended the process. The wait is for discovery, not a
      // measured time; a submit that throws is a failure of this analyst.
      try {
        Client c(client_options(151, "analyst" + std::to_string(k)));
        std::vector<std::string> jobs;
        for (int i = 0; i < 10; ++i) {
          const JobSpec spec = (i % 2) ? sweep_spec(sys, 3) : reduce_spec(sys, 2 + i % 5);
          jobs.push_back(c.submit(spec, 30s));
          submitted[k].insert(jobs.back());
        }
        for (const std::string& j : jobs) {
          const auto out = c.wait(j, 60s);
          if (!out || !out->succeeded()) ++failures;
          else got[k].insert(out->job_id);
        }
      } catch (const std::exception& e) {
        ++failures;
        ADD_FAILURE() << "analyst " << k << ": " << e.what();
      }
    });
  }
  for (auto& t : threads) t.join();
  EXPECT_EQ(failures.load(), 0);
  for (int k = 0; k < 4; ++k) {
    EXPECT_EQ(got[k], submitted[k]) << "analyst " << k;
    EXPECT_EQ(got[k].size(), 10u);
  }
  EXPECT_EQ(srv.jobs_done(), 40u);
}

TEST(DdsService, CancellationTakesEffectInsideALongJob) {
  ReductionServer srv(server_options(152, "srv152"));
  Client c(client_options(152, "carol"));
  const StateSpace big = test::random_stable_system(250, 2, 2, 5);
  JobSpec spec = sweep_spec(big, 200);
  const std::string job = c.submit(spec, 10s);
  std::atomic<bool> running{false};
  std::thread watcher([&] {
    c.wait(job, 60s, [&](double, const std::string&) { running = true; });
  });
  const auto t0 = std::chrono::steady_clock::now();
  while (!running && std::chrono::steady_clock::now() - t0 < 30s) std::this_thread::sleep_for(10ms);
  ASSERT_TRUE(running.load());
  c.cancel(job);
  const auto out = c.wait(job, 30s);
  watcher.join();
  ASSERT_TRUE(out.has_value());
  EXPECT_EQ(out->state, ase_wire::JOB_CANCELLED) << out->message;
  EXPECT_THAT(out->message, HasSubstr("cancelled by carol"));
  // The server keeps serving.
  const auto next = c.wait(c.submit(reduce_spec(test::random_stable_system(8, 1, 1, 2), 3), 10s), 30s);
  ASSERT_TRUE(next.has_value());
  EXPECT_TRUE(next->succeeded());
}

// Every cancel arrives, each from a client started just for it (as the
// command line does; before the match wait, 3 of 8 such cancels were lost),
// and says what became of the job.
TEST(DdsService, EveryCancelFromANewClientTakesEffectAndSaysWhatBecameOfTheJob) {
  ServerOptions so = server_options(162, "srv162");
  so.workers = 1;
  ReductionServer srv(so);
  Client owner(client_options(162, "gina"));
  const StateSpace big = test::random_stable_system(250, 2, 2, 5);
  std::vector<std::string> jobs;
  for (int i = 0; i < 8; ++i) jobs.push_back(owner.submit(sweep_spec(big, 200), 10s));
  // The first four: a client that cancels at once and is gone (no status
  // looked up first); the owner sees each end CANCELLED.
  for (int i = 0; i < 4; ++i) {
    { Client once(client_options(162, "gina")); once.cancel(jobs[i]); }
    const auto out = owner.wait(jobs[i], 20s);
    ASSERT_TRUE(out.has_value()) << jobs[i];
    EXPECT_EQ(out->state, ase_wire::JOB_CANCELLED) << jobs[i];
  }
  // The others as `ase-client cancel` does it: the outcome says what happened.
  for (int i = 4; i < 8; ++i) {
    Client once(client_options(162, "gina"));
    const Client::CancelOutcome c = once.cancel_and_wait(jobs[i], 20s);
    EXPECT_EQ(c.kind, Client::CancelOutcome::Kind::kCancelled) << jobs[i];
    ASSERT_TRUE(c.status.has_value());
    EXPECT_EQ(c.status->state(), ase_wire::JOB_CANCELLED);
    EXPECT_THAT(wire::text(c.status->message()), HasSubstr("cancelled by gina"));
  }
  // A finished job says so; an unknown one is unknown; another analyst's
  // cancel neither finds nor touches gina's job.
  const std::string done = owner.submit(reduce_spec(test::random_stable_system(8, 1, 1, 2), 3), 10s);
  ASSERT_TRUE(owner.wait(done, 30s)->succeeded());
  EXPECT_EQ(owner.cancel_and_wait(done, 5s).kind, Client::CancelOutcome::Kind::kAlreadyEnded);
  EXPECT_EQ(owner.cancel_and_wait("no-such-job", 1s).kind, Client::CancelOutcome::Kind::kUnknown);
  const std::string long_job = owner.submit(sweep_spec(big, 200), 10s);
  Client mallory(client_options(162, "mallory"));
  EXPECT_EQ(mallory.cancel_and_wait(long_job, 1s).kind, Client::CancelOutcome::Kind::kUnknown);
  EXPECT_EQ(owner.cancel_and_wait(long_job, 20s).kind, Client::CancelOutcome::Kind::kCancelled);
}

TEST(DdsService, RunningJobsReportProgressAtLeastTwiceASecond) {
  ReductionServer srv(server_options(158, "srv158"));
  Client c(client_options(158, "judy"));
  const StateSpace big = test::random_stable_system(900, 2, 2, 8);
  std::vector<std::chrono::steady_clock::time_point> beats;
  const auto t0 = std::chrono::steady_clock::now();
  const auto out = c.wait(c.submit(reduce_spec(big, 10), 10s), 300s,
                          [&](double, const std::string&) { beats.push_back(std::chrono::steady_clock::now()); });
  ASSERT_TRUE(out.has_value());
  ASSERT_TRUE(out->succeeded()) << out->message;
  ASSERT_GE(beats.size(), 2u);
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  // No gap between consecutive RUNNING statuses above 0.5 s (+ scheduling slack).
  double worst = 0;
  for (size_t i = 1; i < beats.size(); ++i)
    worst = std::max(worst, std::chrono::duration<double>(beats[i] - beats[i - 1]).count());
  EXPECT_LT(worst, 0.9) << beats.size() << " statuses in " << elapsed << " s";
}

TEST(DdsService, LateJoiningClientFetchesAFinishedResultByJobId) {
  ReductionServer srv(server_options(153, "srv153"));
  std::string job;
  {
    Client c(client_options(153, "dave"));
    job = c.submit(reduce_spec(test::random_stable_system(10, 1, 1, 9), 3), 10s);
    ASSERT_TRUE(c.wait(job, 30s)->succeeded());
  }
  Client later(client_options(153, "dave"));
  const auto out = later.wait(job, 10s);
  ASSERT_TRUE(out.has_value());
  EXPECT_TRUE(out->succeeded());
  EXPECT_EQ(nlohmann::json::parse(out->document)["order"], 3);
  // A client that reads new results only (the CLI's job commands) is not sent
  // the retained ones, yet still gets a result written before it matched:
  // from the terminal status it falls back to a reader of the history.
  Client::Options fresh = client_options(153, "dave");
  fresh.new_results_only = true;
  Client fresh_client(fresh);
  const auto t0 = std::chrono::steady_clock::now();
  const auto late = fresh_client.wait(job, 10s);
  ASSERT_TRUE(late.has_value());
  EXPECT_TRUE(late->succeeded());
  EXPECT_EQ(nlohmann::json::parse(late->document)["order"], 3);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 5s);
  // Another analyst does not see dave's jobs (content filter on client_id).
  Client other(client_options(153, "erin"));
  EXPECT_FALSE(other.wait(job, 1500ms).has_value());
}

// Results travel in one partition per client (idl/README.md): a newcomer
// receives its own retained results and none of anyone else's, and the
// server keeps a result writer only while a client has something retained.
TEST(DdsService, ANewcomerReceivesOnlyItsOwnRetainedResultsAndIdleResultWritersGo) {
  ServerOptions so = server_options(161, "srv161");
  so.result_retention_count = 4;
  ReductionServer srv(so);
  const StateSpace sys = test::random_stable_system(8, 1, 1, 5);
  {
    Client carol(client_options(161, "carol"));
    ASSERT_TRUE(carol.wait(carol.submit(reduce_spec(sys, 2), 10s), 30s)->succeeded());
    Client alice(client_options(161, "alice"));
    for (int i = 0; i < 3; ++i) ASSERT_TRUE(alice.wait(alice.submit(reduce_spec(sys, 2), 10s), 30s)->succeeded());
  }
  EXPECT_EQ(srv.result_writers(), 2u);  // carol, alice: 4 results retained
  // A raw reader in each partition counts every sample delivered to it.
  std::atomic<int> to_alice{0}, to_bob{0};
  dds::TakeAllListener<ase_wire::JobResult> alice_listener(
      [&](ase_wire::JobResult&& r, const dds::fdds::SampleInfo&) { to_alice += r.client_id() == "alice"; });
  dds::TakeAllListener<ase_wire::JobResult> bob_listener(
      [&](ase_wire::JobResult&&, const dds::fdds::SampleInfo&) { ++to_bob; });
  dds::Participant observer(161, "", "partition-observer");
  observer.reader(dds::kTopicResult, &alice_listener, dds::client_partition("alice"));
  observer.reader(dds::kTopicResult, &bob_listener, dds::client_partition("bob"));
  for (int i = 0; i < 100 && to_alice < 3; ++i) std::this_thread::sleep_for(50ms);
  std::this_thread::sleep_for(500ms);
  EXPECT_EQ(to_alice.load(), 3);
  EXPECT_EQ(to_bob.load(), 0);
  // bob's job is the fifth retained: carol's, the oldest, expires, and with
  // it carol's writer; bob's writer stays (his result is retained).
  Client bob(client_options(161, "bob"));
  ASSERT_TRUE(bob.wait(bob.submit(reduce_spec(sys, 2), 10s), 30s)->succeeded());
  for (int i = 0; i < 100 && srv.result_writers() != 2u; ++i) std::this_thread::sleep_for(50ms);
  EXPECT_EQ(srv.result_writers(), 2u);  // alice, bob
  EXPECT_EQ(to_bob.load(), 1);
  // The partition name is the id in hex: a pattern in an id matches nothing.
  EXPECT_EQ(dds::client_partition("a*"), "ase/client/612a");
}

TEST(DdsService, BadInputEndsThatJobOnlyWithAMessageNamingTheProblem) {
  ServerOptions so = server_options(154, "srv154");
  so.limits.max_states = 40;
  ReductionServer srv(so);
  Client c(client_options(154, "frank", "srv154"));  // named: the server itself must reject
  StateSpace nan = test::random_stable_system(5, 1, 1, 1);
  nan.A(2, 3) = std::nan("");
  StateSpace shape = test::random_stable_system(5, 1, 1, 1);
  shape.B = Eigen::MatrixXd::Ones(4, 1);
  StateSpace unstable = test::random_stable_system(5, 1, 1, 1);
  unstable.A = Eigen::MatrixXd::Identity(5, 5);
  const StateSpace oversized = test::random_stable_system(60, 1, 1, 1);
  struct Case {
    JobSpec spec;
    ase_wire::JobState state;
    std::string message;
  };
  std::vector<Case> cases;
  cases.push_back({reduce_spec(nan, 2), ase_wire::JOB_FAILED, "A(2,3) is NaN"});
  // Shapes and sizes are checked before the request is queued: REJECTED.
  cases.push_back({reduce_spec(shape, 2), ase_wire::JOB_REJECTED, "inline model: B is 4 x 1, expected 5 x 1"});
  cases.push_back({reduce_spec(unstable, 2), ase_wire::JOB_FAILED, "below the number of unstable states (5)"});
  cases.push_back({reduce_spec(oversized, 2), ase_wire::JOB_REJECTED, "above this server's limit of 40"});
  JobSpec unknown_model;
  unknown_model.kind = ase_wire::JOB_REDUCE;
  unknown_model.model_id = "no-such-model";
  unknown_model.reduce.options.order = 2;
  cases.push_back({unknown_model, ase_wire::JOB_FAILED, "unknown model_id 'no-such-model'"});
  JobSpec synth = reduce_spec(test::random_stable_system(5, 1, 1, 1), 2);
  synth.kind = ase_wire::JOB_SYNTHESIZE;
  cases.push_back({synth, ase_wire::JOB_FAILED, "synthesize needs an ASE plant of the nasa form"});
  JobSpec no_rule = reduce_spec(test::random_stable_system(5, 1, 1, 1), 2);
  no_rule.reduce.options.order = 0;
  cases.push_back({no_rule, ase_wire::JOB_FAILED, "ReduceJob::order must be >= 1, got 0"});
  for (const Case& k : cases) {
    const auto out = c.wait(c.submit(k.spec, 10s), 30s);
    ASSERT_TRUE(out.has_value()) << k.message;
    EXPECT_EQ(out->state, k.state) << k.message << " / got: " << out->message;
    EXPECT_THAT(out->message, HasSubstr(k.message));
  }
  const auto ok = c.wait(c.submit(reduce_spec(test::random_stable_system(8, 1, 1, 4), 3), 10s), 30s);
  ASSERT_TRUE(ok.has_value());
  EXPECT_TRUE(ok->succeeded()) << ok->message;
}

TEST(DdsService, FullQueueRejectsAndTimeLimitFails) {
  ServerOptions so = server_options(155, "srv155");
  so.workers = 1;
  so.queue_capacity = 1;
  ReductionServer srv(so);
  Client c(client_options(155, "gina"));
  const StateSpace big = test::random_stable_system(200, 2, 2, 6);
  JobSpec slow = sweep_spec(big, 100);
  slow.time_limit_s = 0.5;
  std::vector<std::string> jobs;
  for (int i = 0; i < 4; ++i) jobs.push_back(c.submit(slow, 10s));
  int rejected = 0, timed_out = 0;
  for (const auto& j : jobs) {
    const auto out = c.wait(j, 60s);
    ASSERT_TRUE(out.has_value());
    if (out->state == ase_wire::JOB_REJECTED) {
      EXPECT_THAT(out->message, HasSubstr("queue full"));
      ++rejected;
    } else {
      EXPECT_EQ(out->state, ase_wire::JOB_FAILED) << out->message;
      EXPECT_THAT(out->message, HasSubstr("time limit"));
      ++timed_out;
    }
  }
  EXPECT_GE(rejected, 1);
  EXPECT_GE(timed_out, 1);
}

TEST(DdsService, TwoServersShareTwentyJobsAndNoneRunsTwice) {
  ReductionServer a(server_options(156, "srvA"));
  ReductionServer b(server_options(156, "srvB"));
  Client c(client_options(156, "hank"));
  // Wait until both servers are announced (asserted on the call that saw
  // them: a second call once saw one, in a CI run whose /dev/shm was 74 %
  // full of dead processes' Fast DDS segments). Polled for 10 s of wall
  // time: servers() returns at once when every participant discovered so
  // far has announced, so 50 calls once took 0.58 s, before srvB was
  // discovered, and the test failed in CI.
  size_t announced = 0;
  const auto until = std::chrono::steady_clock::now() + 10s;
  while (announced < 2 && std::chrono::steady_clock::now() < until) {
    announced = c.servers(100ms).size();
    if (announced < 2) std::this_thread::sleep_for(100ms);
  }
  ASSERT_EQ(announced, 2u);
  const StateSpace sys = test::random_stable_system(10, 1, 1, 12);
  std::vector<std::string> jobs;
  for (int i = 0; i < 20; ++i) jobs.push_back(c.submit(reduce_spec(sys, 3), 10s));
  std::map<std::string, int> by_server;
  for (const auto& j : jobs) {
    const auto out = c.wait(j, 60s);
    ASSERT_TRUE(out.has_value());
    ASSERT_TRUE(out->succeeded()) << out->message;
    ++by_server[out->server_id];
  }
  EXPECT_EQ(a.jobs_done() + b.jobs_done(), 20u);  // none run twice
  EXPECT_GT(by_server["srvA"], 0);
  EXPECT_GT(by_server["srvB"], 0);
}

TEST(DdsService, A2000StateDenseModelTravelsAndIsReduced) {
  ServerOptions so = server_options(157, "srv157");
  so.limits.max_states = 2000;
  ReductionServer srv(so);
  Client c(client_options(157, "ivan"));
  const StateSpace sys = test::random_stable_system(2000, 2, 2, 21);
  const std::string model_id = c.publish_model(sys, "big2000");
  JobSpec spec;
  spec.kind = ase_wire::JOB_REDUCE;
  spec.model_id = model_id;
  spec.reduce.options.order = 20;
  const auto out = c.wait(c.submit(spec, 10s), 600s);
  ASSERT_TRUE(out.has_value());
  ASSERT_TRUE(out->succeeded()) << out->message;
  const nlohmann::json doc = nlohmann::json::parse(out->document);
  EXPECT_EQ(doc["order"], 20);
  EXPECT_EQ(doc["hsv"].size(), 2000u);
  EXPECT_LE(doc["hinf_error_estimate"].get<double>(), doc["error_bound"].get<double>() * (1 + 1e-6));
}

}  // namespace
}  // namespace ase

namespace ase {
namespace {

TEST(DdsService, PublishedAseModelServesAnalyzeSweepAndReduceByIdPlainModelsAreRefused) {
  // The ASE model travels as its ingredients (AseModelData); the server
  // assembles it for sweep / reduce and runs the flutter sweep for analyze,
  // with the same document as the job layer.
  ReductionServer srv(server_options(159, "srv159"));
  Client c(client_options(159, "flutter-analyst"));
  WingParameters p = wing_preset("goland");
  const AseModel model = generate_wing(p).model;
  const std::string id = c.publish_model(model, "goland");
  JobSpec a;
  a.kind = ase_wire::JOB_ANALYZE;
  a.model_id = id;
  a.analyze.variable = SweepVariable::kVelocity;
  a.analyze.from = 60;
  a.analyze.to = 200;
  a.analyze.points = 8;
  const auto out = c.wait(c.submit(a, 10s), 60s);
  ASSERT_TRUE(out && out->succeeded()) << (out ? out->message : "no result");
  const nlohmann::json got = nlohmann::json::parse(out->document);
  const nlohmann::json direct = run_analyze_job(model, a.analyze, nullptr, nullptr);
  EXPECT_EQ(got["flutter"].dump(), direct["flutter"].dump());
  EXPECT_EQ(got["points"].dump(), direct["points"].dump());
  EXPECT_NEAR(got["flutter"]["speed"].get<double>(), 137.2, 0.03 * 137.2);

  JobSpec r;
  r.kind = ase_wire::JOB_REDUCE;
  r.model_id = id;
  r.reduce.options.order = 6;
  r.reduce.options.alpha = 1000;
  const auto red = c.wait(c.submit(r, 10s), 60s);
  ASSERT_TRUE(red && red->succeeded()) << (red ? red->message : "no result");
  EXPECT_EQ(nlohmann::json::parse(red->document)["reduced"].dump(),
            run_reduce_job(assemble(model), r.reduce, nullptr, nullptr).document["reduced"].dump());

  // analyze on a plain state space: that job fails with a message; the server goes on.
  const std::string plain = c.publish_model(test::hammerand3(), "h3");
  JobSpec bad = a;
  bad.model_id = plain;
  const auto fail = c.wait(c.submit(bad, 10s), 60s);
  ASSERT_TRUE(fail);
  EXPECT_EQ(fail->state, ase_wire::JOB_FAILED);
  EXPECT_THAT(fail->message, HasSubstr("plain state space"));
  // An inline ASE model with a bad sweep range: that job fails, naming it.
  JobSpec inl = a;
  inl.model_id.clear();
  inl.ase = model;
  inl.analyze.from = 300;
  const auto f2 = c.wait(c.submit(inl, 10s), 60s);
  ASSERT_TRUE(f2);
  EXPECT_EQ(f2->state, ase_wire::JOB_FAILED);
  EXPECT_THAT(f2->message, HasSubstr("from < to"));
  const auto again = c.wait(c.submit(a, 10s), 60s);
  ASSERT_TRUE(again && again->succeeded());
}

TEST(DdsService, SparseModelTravelsAsTripletsAndTakesTheLowRankPath) {
  // A 609-state FE wing (sparse_wing.h) published as triplets: the server
  // keeps it sparse and, above ReduceJob::lowrank_threshold, reduces it by
  // low-rank ADI, with the job layer's document. A singular E fails that job
  // with a message naming E; the server goes on.
  ReductionServer srv(server_options(160, "srv160"));
  Client c(client_options(160, "fe-analyst"));
  SparseWingParameters p;
  p.wing.elements = 60;
  const SparseDescriptorModel model = generate_sparse_wing(p).model;
  const std::string id = c.publish_model(model, "fe60");
  JobSpec r;
  r.kind = ase_wire::JOB_REDUCE;
  r.model_id = id;
  r.reduce.options.order = 8;
  std::atomic<int> updates{0};
  const auto out = c.wait(c.submit(r, 10s), 120s, [&](double, const std::string&) { ++updates; });
  ASSERT_TRUE(out && out->succeeded()) << (out ? out->message : "no result");
  const nlohmann::json got = nlohmann::json::parse(out->document);
  EXPECT_EQ(got["path"], "lowrank");
  const nlohmann::json direct = run_reduce_job(model, r.reduce, nullptr).document;
  EXPECT_EQ(got["hsv"].dump(), direct["hsv"].dump());
  EXPECT_EQ(got["reduced"].dump(), direct["reduced"].dump());
  EXPECT_EQ(got["model"]["n"], 609);
  EXPECT_LE(got["hinf_error_estimate"].get<double>(), got["error_bound"].get<double>() * (1 + 1e-6));
  EXPECT_LT(got["diagnostics"]["adi"]["observability"]["residual"].get<double>(), 1e-10);

  // The same model forced onto the dense path: same leading HSVs (ADI
  // accuracy on this stiff pencil, see sparse_wing_test) and a "dense" path.
  JobSpec d = r;
  d.reduce.path = ReducePath::kDense;
  d.reduce.options.marginal_tol = 1e-18;
  const auto dn = c.wait(c.submit(d, 10s), 120s);
  ASSERT_TRUE(dn && dn->succeeded()) << (dn ? dn->message : "no result");
  const nlohmann::json dd = nlohmann::json::parse(dn->document);
  EXPECT_EQ(dd["path"], "dense");
  EXPECT_NEAR(dd["hsv"][0].get<double>(), got["hsv"][0].get<double>(), 1e-4 * dd["hsv"][0].get<double>());

  // Singular E, sent inline: that job fails naming E.
  SparseDescriptorModel bad = model;
  bad.E = bad.E.pruned();
  for (int j = 0; j < bad.E.outerSize(); ++j)
    for (Eigen::SparseMatrix<double>::InnerIterator it(bad.E, j); it; ++it)
      if (it.row() == 5 || it.col() == 5) it.valueRef() = 0;
  JobSpec b;
  b.kind = ase_wire::JOB_REDUCE;
  b.sparse = bad;
  b.reduce.options.order = 4;
  const auto fail = c.wait(c.submit(b, 10s), 60s);
  ASSERT_TRUE(fail);
  EXPECT_EQ(fail->state, ase_wire::JOB_FAILED);
  EXPECT_THAT(fail->message, HasSubstr("E is singular"));
  // A sparse model for analyze: refused with a message.
  JobSpec an;
  an.kind = ase_wire::JOB_ANALYZE;
  an.model_id = id;
  an.analyze.from = 60;
  an.analyze.to = 100;
  const auto f2 = c.wait(c.submit(an, 10s), 60s);
  ASSERT_TRUE(f2);
  EXPECT_EQ(f2->state, ase_wire::JOB_FAILED);
  EXPECT_THAT(f2->message, HasSubstr("sparse"));
  // The server still serves: a sparse sweep over two alphas.
  JobSpec sw;
  sw.kind = ase_wire::JOB_SWEEP;
  sw.model_id = id;
  sw.sweep.options.alphas = {1.0, 100.0};
  sw.sweep.adi.tol = 1e-13;  // travels in the sweep parameters; 1e-10 leaves the HSVs ~1e-4 low here
  const auto so = c.wait(c.submit(sw, 10s), 120s);
  ASSERT_TRUE(so && so->succeeded()) << (so ? so->message : "no result");
  const nlohmann::json sd = nlohmann::json::parse(so->document);
  EXPECT_EQ(sd["path"], "lowrank");
  ASSERT_EQ(sd["points"].size(), 2u);
  for (const auto& pt : sd["points"]) {
    EXPECT_LT(pt["residual_c"].get<double>(), 1e-13);
    EXPECT_LT(pt["residual_o"].get<double>(), 1e-13);
  }
  // The HSVs do not depend on alpha ([H] eq 62), up to the ADI accuracy.
  EXPECT_NEAR(sd["points"][0]["hsv"][0].get<double>(), sd["points"][1]["hsv"][0].get<double>(),
              1e-5 * sd["points"][0]["hsv"][0].get<double>());
  EXPECT_GT(updates.load(), 0);
}

// Issue 31: the same request gives the same reduced model on a shared server
// as on the embedded path (ase-client --embedded: the job layer in one
// process, BLAS on every core), whatever the BLAS thread count. 8 analysts x
// 25 jobs on a 2-worker server (one BLAS thread per job), on models of 3 to
// 200 states; every reduced model within 1e-10 of the references, which are
// computed with 1 and with 2 BLAS threads and agree with each other to that.
// Before the canonical signs (square_root.h), 11-14 of 38-40 kept states came
// out with the opposite sign at 160-200 states.
TEST(DdsService, EightAnalystsGetTheEmbeddedPathsReducedModelsWhateverTheBlasThreads) {
  struct Case {
    StateSpace sys;
    int order;
    StateSpace reference;
  };
  std::vector<Case> cases;
  // Orders whose smallest kept HSV is above 1e-6 sigma_1 (asserted below):
  // beyond that, a balanced state is determined to eps sigma_1 / sigma_r only.
  for (const auto& [n, order] : std::vector<std::pair<int, int>>{{3, 2}, {20, 8}, {60, 20}, {120, 30}, {160, 40}, {200, 40}}) {
    cases.push_back({test::random_stable_system(n, 2, 3, 300 + n), order, StateSpace()});
  }
  const auto reduced_of = [](const nlohmann::json& document) {
    return state_space_from_json(document.at("reduced"), "reduced");
  };
  const auto close = [](const StateSpace& a, const StateSpace& b) {
    for (const auto& [x, y] : {std::pair{&a.A, &b.A}, {&a.B, &b.B}, {&a.C, &b.C}, {&a.D, &b.D}}) {
      if (x->rows() != y->rows() || x->cols() != y->cols()) return false;
      if ((*x - *y).norm() > 1e-10 * std::max(1.0, y->norm())) return false;
    }
    return true;
  };
  const int saved = lapack::blas_threads();
  for (Case& c : cases) {
    const JobSpec spec = reduce_spec(c.sys, c.order);
    lapack::set_blas_threads(2);
    const ReduceJobResult two = run_reduce_job(c.sys, spec.reduce, nullptr, nullptr);
    lapack::set_blas_threads(1);
    const ReduceJobResult one = run_reduce_job(c.sys, spec.reduce, nullptr, nullptr);
    c.reference = reduced_of(two.document);
    ASSERT_GT(two.hsv(c.order - 1), 1e-6 * two.hsv(0)) << c.sys.n();
    EXPECT_TRUE(close(reduced_of(one.document), c.reference)) << c.sys.n() << " states: 1 and 2 BLAS threads differ";
  }
  lapack::set_blas_threads(saved);

  ReductionServer srv(server_options(191, "srv191"));
  std::atomic<int> failures{0}, mismatches{0}, checked{0};
  std::vector<std::thread> threads;
  for (int k = 0; k < 8; ++k) {
    threads.emplace_back([&, k] {
      Client client(client_options(191, "analyst" + std::to_string(k)));
      std::vector<std::pair<std::string, int>> jobs;
      for (int i = 0; i < 25; ++i) {
        const int which = (k + i) % static_cast<int>(cases.size());
        jobs.emplace_back(client.submit(reduce_spec(cases[which].sys, cases[which].order), 30s), which);
      }
      for (const auto& [job, which] : jobs) {
        const auto out = client.wait(job, 600s);
        if (!out || !out->succeeded()) {
          ++failures;
          continue;
        }
        ++checked;
        if (!close(reduced_of(nlohmann::json::parse(out->document)), cases[which].reference)) ++mismatches;
      }
    });
  }
  for (auto& t : threads) t.join();
  EXPECT_EQ(failures.load(), 0);
  EXPECT_EQ(checked.load(), 200);
  EXPECT_EQ(mismatches.load(), 0);
}

}  // namespace
}  // namespace ase
