// Per-analyst budgets (server/budgets.h) on loopback (domains 163-166): one
// analyst's flood of jobs, models or refusals is stopped at that analyst's
// share, with a refusal that names the budget, its value and the use, and
// the other analysts are served as if it were not there.

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <thread>

#include "budgets.h"
#include "client.h"
#include "reduction_server.h"
#include "support/service_specs.h"
#include "support/test_models.h"
#include "wire/convert.h"
#include "wire/text.h"

namespace ase {
namespace {

using namespace std::chrono_literals;
using ::testing::HasSubstr;
using server::ReductionServer;
using server::ServerOptions;
namespace fs = std::filesystem;

using test::client_options;
using test::reduce_spec;
using test::sweep_spec;

// A budgets file for one test, removed with it.
struct BudgetsFile {
  explicit BudgetsFile(const std::string& text)
      : path(fs::temp_directory_path() / ("ase-budgets-" + std::to_string(getpid()) + ".json")) {
    std::ofstream(path) << text;
  }
  ~BudgetsFile() { fs::remove(path); }
  fs::path path;
};

TEST(Budgets, AFileOverridesTheDefaultKeyByKeyAndABadKeyIsNamed) {
  BudgetsFile f(R"({"default": {"queued": 4}, "analysts": {"alice": {"model_mib": 1024, "running": 1}}})");
  const auto b = server::Budgets::load(f.path.string(), server::Budget{});
  EXPECT_EQ(b.of("bob").queued, 4u);
  EXPECT_EQ(b.of("alice").queued, 4u) << "alice's entry inherits the file's default";
  EXPECT_EQ(b.of("alice").model_bytes, uint64_t(1024) << 20);
  EXPECT_EQ(b.of("alice").running, 1u);
  BudgetsFile bad(R"({"analysts": {"alice": {"queue": 4}}})");
  EXPECT_THAT([&] { server::Budgets::load(bad.path.string(), server::Budget{}); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("analysts.alice: unknown key 'queue'")));
  BudgetsFile negative(R"({"default": {"results": -1}})");
  EXPECT_THAT([&] { server::Budgets::load(negative.path.string(), server::Budget{}); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("default.results must be a number >= 0")));
}

// 20 slow jobs from mallory on a one-worker server with a queue budget of
// 6: 6 wait, the rest are refused naming her budget, and alice's job is the
// next to run (the fair queue), not the 8th.
TEST(Budgets, OneAnalystsFloodIsRefusedAtHerQueueBudgetAndAnotherAnalystIsServedNext) {
  ServerOptions so;
  so.domain = 163;
  so.id = "srv163";
  so.workers = 1;
  so.announce_period_s = 0.2;
  so.budget.queued = 6;
  ReductionServer srv(so);
  const StateSpace slow = test::random_stable_system(90, 1, 1, 3);
  Client mallory(client_options(163, "mallory"));
  std::vector<std::string> jobs;
  for (int i = 0; i < 20; ++i) jobs.push_back(mallory.submit(sweep_spec(slow, 30), 10s));
  int rejected = 0;
  for (const std::string& j : jobs) {
    const auto st = mallory.status(j, 5s);
    ASSERT_TRUE(st.has_value());
    if (st->state() == ase_wire::JOB_REJECTED) {
      ++rejected;
      EXPECT_THAT(wire::text(st->message()), HasSubstr("mallory: 6 queued jobs of 6 allowed on srv163"));
    }
  }
  // Six queued, and the worker takes one or two of them out of the queue
  // while the requests arrive: 12 to 14 refused. 14 when the worker had not
  // yet taken the first when the seventh arrived (seen once in CI under
  // load); fewer than 12 would mean more than six queued at once.
  EXPECT_GE(rejected, 12);
  EXPECT_LE(rejected, 14);
  Client alice(client_options(163, "alice"));
  const auto out = alice.wait(alice.submit(reduce_spec(test::random_stable_system(8, 1, 1, 5), 2), 10s), 120s);
  ASSERT_TRUE(out.has_value());
  ASSERT_TRUE(out->succeeded()) << out->message;
  // Served next: at most the job running when she arrived and one more of
  // mallory's had ended.
  int ended = 0;
  for (const std::string& j : jobs) {
    const auto st = mallory.status(j, 5s);
    if (st && st->state() != ase_wire::JOB_REJECTED && wire::is_terminal(st->state())) ++ended;
  }
  EXPECT_LE(ended, 2);
}

// mallory's models count against her own budget: her sixth evicts her
// oldest, one over her whole budget is refused by name, and alice's model is
// never touched.
TEST(Budgets, AnAnalystsModelsEvictOnlyHerOwnAndOneOverHerBudgetIsRefusedByName) {
  BudgetsFile f(R"({"analysts": {"mallory": {"model_mib": 1.5}}})");
  ServerOptions so;
  so.domain = 164;
  so.id = "srv164";
  so.workers = 1;
  so.announce_period_s = 0.2;
  so.budgets_file = f.path.string();
  so.model_cache_bytes = size_t(3) << 20;
  ReductionServer srv(so);
  Client alice(client_options(164, "alice"));
  const std::string alices = alice.publish_model(test::random_stable_system(150, 1, 1, 2), "alices");
  Client mallory(client_options(164, "mallory"));
  // 150 states: 180 KB each; 1.5 MiB holds 8 of them.
  std::vector<std::string> ids;
  for (int i = 0; i < 12; ++i) {
    ids.push_back(mallory.publish_model(test::random_stable_system(150, 1, 1, 10 + i), "m" + std::to_string(i)));
  }
  const std::string big = mallory.publish_model(test::random_stable_system(500, 1, 1, 9), "big");  // 2 MB
  auto run_on = [](Client& c, const std::string& model) {
    return c.wait(c.submit(test::published_reduce_spec(model, 2), 10s), 60s);
  };
  const auto newest = run_on(mallory, ids.back());
  ASSERT_TRUE(newest && newest->succeeded()) << (newest ? newest->message : "no outcome");
  const auto oldest = run_on(mallory, ids.front());
  ASSERT_TRUE(oldest.has_value());
  EXPECT_FALSE(oldest->succeeded()) << "her oldest model was evicted for her newest";
  const auto refused = run_on(mallory, big);
  ASSERT_TRUE(refused.has_value());
  EXPECT_THAT(refused->message, HasSubstr("mallory: model 'big' holds"));
  EXPECT_THAT(refused->message, HasSubstr("more than mallory's model budget of 1.5 MiB on srv164"));
  const auto hers = run_on(alice, alices);
  ASSERT_TRUE(hers && hers->succeeded()) << (hers ? hers->message : "no outcome");
  EXPECT_LE(srv.cached_models(), 10u);
}

// 40 refused requests from mallory (her queue budget is 0) leave alice's
// retained result readable, although the server's global count (30) is
// below them: refusals count against their sender's 10 only.
TEST(Budgets, RefusedRequestsCostTheirSendersBudgetOnlyAndAnothersResultStays) {
  BudgetsFile f(R"({"analysts": {"mallory": {"queued": 0, "rejections": 10}}})");
  ServerOptions so;
  so.domain = 165;
  so.id = "srv165";
  so.workers = 1;
  so.announce_period_s = 0.2;
  so.budgets_file = f.path.string();
  so.result_retention_count = 30;
  ReductionServer srv(so);
  const StateSpace sys = test::random_stable_system(8, 1, 1, 5);
  std::string alices;
  {
    Client alice(client_options(165, "alice"));
    alices = alice.submit(reduce_spec(sys, 2), 10s);
    ASSERT_TRUE(alice.wait(alices, 30s)->succeeded());
  }
  Client mallory(client_options(165, "mallory"));
  std::vector<std::string> jobs;
  for (int i = 0; i < 40; ++i) jobs.push_back(mallory.submit(reduce_spec(sys, 2), 10s));
  const auto last = mallory.wait(jobs.back(), 30s);
  ASSERT_TRUE(last.has_value());
  EXPECT_EQ(last->state, ase_wire::JOB_REJECTED);
  EXPECT_THAT(last->message, HasSubstr("mallory: 0 queued jobs of 0 allowed"));
  std::this_thread::sleep_for(500ms);  // a watchdog sweep or more
  Client later(client_options(165, "alice"));
  const auto again = later.wait(alices, 10s);
  ASSERT_TRUE(again.has_value()) << "alice's retained result was evicted by mallory's refusals";
  EXPECT_TRUE(again->succeeded());
}

}  // namespace
}  // namespace ase
