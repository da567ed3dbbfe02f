// Floods against a real asered process (issue 29's "done when", at full
// scale), on loopback, one domain and one server per test:
//   flood_test ASERED FIRST_DOMAIN      (domains FIRST_DOMAIN .. +3)
// - 2000 client ids, one request each: every client sees its terminal state;
// - 10 000 requests from one id beside 40 honest jobs: every accepted request
//   ends once, seen by its client, no honest job is refused, and the server's
//   RSS comes back within 50 MB of idle once the retained data has expired;
// - 300 slow jobs from mallory: she is told her budget, alice's job runs next;
// - 18 models of 4000 states from one analyst: evicted and refused at her
//   budget by name, alice's model stays, the server's RSS within idle plus
//   the model budget plus 20% once each model is filed.
// The raw clients are one DDS participant with a request writer and a status
// reader in each client's partition (dds::client_partition), as many
// independent clients would have; the honest analysts are ase::Client.

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include "client.h"
#include "dds/dds_support.h"
#include "support/proc.h"
#include "support/sanitizers.h"
#include "support/service_specs.h"
#include "support/test_models.h"
#include "wire/convert.h"
#include "wire/text.h"

// The RSS bounds measure glibc's allocator in the server (asered of the same
// tree): under ASan (support/sanitizers.h) every other assertion of these
// tests holds and the memory ones are printed, not asserted (measured in that
// tree: 734 MB after the 10 000-request burst's expiry, idle 157 MB).
constexpr bool kMemoryBoundsHold = !ase::test::kAddressSanitizer;

namespace ase {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
using ::testing::HasSubstr;
namespace fs = std::filesystem;

std::string g_asered;
int g_first_domain = 187;

// One asered process with a fresh state directory, stopped by SIGTERM.
class Server {
 public:
  Server(int domain, const std::string& id, std::vector<std::string> args) : id_(id) {
    dir_ = fs::temp_directory_path() / ("ase-flood-" + std::to_string(getpid()) + "-" + id);
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    args.insert(args.begin(), {g_asered, "--domain", std::to_string(domain), "--id", id, "--state-dir",
                               (dir_ / "state").string()});
    pid_ = fork();
    if (pid_ == 0) {
      const std::string log = (dir_ / "asered.log").string();
      if (freopen(log.c_str(), "w", stdout) == nullptr || freopen(log.c_str(), "a", stderr) == nullptr) _exit(126);
      std::vector<char*> argv;
      for (std::string& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      execv(argv[0], argv.data());
      _exit(127);
    }
  }
  ~Server() {
    if (pid_ > 0) {
      kill(pid_, SIGTERM);
      waitpid(pid_, nullptr, 0);
    }
    if (::testing::Test::HasFailure()) {
      // What the server said, for the failure's reader (CI keeps no files).
      std::ifstream log(dir_ / "asered.log");
      std::vector<std::string> lines;
      for (std::string line; std::getline(log, line);) lines.push_back(line);
      std::fprintf(stderr, "--- the last lines of %s's log (of %zu) ---\n", id_.c_str(), lines.size());
      for (size_t i = lines.size() > 40 ? lines.size() - 40 : 0; i < lines.size(); ++i)
        std::fprintf(stderr, "%s\n", lines[i].c_str());
    }
    fs::remove_all(dir_);
  }
  bool alive() const { return kill(pid_, 0) == 0 && waitpid(pid_, nullptr, WNOHANG) == 0; }
  double rss_mb() const { return test::rss_kib(pid_) / 1024.0; }
  /// Samples the RSS every 0.5 s until `done` or `timeout`; the minimum seen.
  double settle_rss_mb(Clock::duration timeout, const std::function<bool(double)>& done) const {
    double least = rss_mb();
    for (const auto until = Clock::now() + timeout; Clock::now() < until && !done(least);) {
      std::this_thread::sleep_for(500ms);
      least = std::min(least, rss_mb());
    }
    return least;
  }
  const std::string& id() const { return id_; }
  /// VmRSS's parts (anonymous, file, shared memory) and its peak, for the record.
  std::string rss_parts() const {
    std::ifstream in("/proc/" + std::to_string(pid_) + "/status");
    std::string out;
    for (std::string line; std::getline(in, line);)
      if (line.rfind("RssAnon:", 0) == 0 || line.rfind("RssFile:", 0) == 0 || line.rfind("RssShmem:", 0) == 0 ||
          line.rfind("VmHWM:", 0) == 0)
        out += line.substr(0, line.find(':')) + " " + std::to_string(std::stol(line.substr(line.find(':') + 1)) / 1024) + " MB ";
    return out;
  }

 private:
  std::string id_;
  fs::path dir_;
  pid_t pid_ = -1;
};

// What one job's client heard.
struct Heard {
  int statuses = 0;
  int terminal = 0;  // terminal samples (one expected)
  std::set<int> terminal_states;
  bool accepted = false;  // a QUEUED or RUNNING status
  std::string message;
  std::string trail;
};

// Many raw clients in one participant: a request writer and a status reader
// in each client's partition.
class RawClients {
 public:
  explicit RawClients(int domain) : participant_(domain, "", "flood-clients") {
    listener_ = std::make_unique<dds::TakeAllListener<ase_wire::JobStatus>>(
        [this](ase_wire::JobStatus&& s, const dds::fdds::SampleInfo&) {
          std::lock_guard<std::mutex> lock(mu_);
          Heard& h = heard_[wire::text(s.job_id())];
          ++h.statuses;
          h.trail += std::to_string(s.state()) + "@" + std::to_string(s.sequence_number()) + " ";
          if (wire::is_terminal(s.state())) {
            ++h.terminal;
            h.terminal_states.insert(s.state());
            h.message = wire::text(s.message());
          } else {
            h.accepted = true;
          }
        });
  }
  ~RawClients() { participant_.shutdown(); }
  void add(const std::string& client_id) {
    const std::string part = dds::client_partition(client_id);
    participant_.reader(dds::kTopicStatus, listener_.get(), part);
    writers_[client_id] = participant_.writer(dds::kTopicRequest, nullptr, 1, part);
  }
  /// Sends one request from `client_id` to `server`; its job id.
  std::string send(const std::string& client_id, const JobSpec& spec, const std::string& server) {
    const std::string job = new_job_id();
    ase_wire::JobRequest r = job_request(spec, job, client_id, server);
    EXPECT_TRUE(dds::write_checked(writers_.at(client_id), &r, "flood request", dds::WriteImportance::kMustArrive));
    return job;
  }
  std::map<std::string, Heard> heard() {
    std::lock_guard<std::mutex> lock(mu_);
    return heard_;
  }
  /// Waits until every job has a terminal status, or `timeout`; how many have.
  size_t wait_terminal(const std::vector<std::string>& jobs, Clock::duration timeout) {
    size_t n = 0;
    for (const auto until = Clock::now() + timeout; Clock::now() < until; std::this_thread::sleep_for(250ms)) {
      std::lock_guard<std::mutex> lock(mu_);
      n = 0;
      for (const std::string& j : jobs) {
        const auto it = heard_.find(j);
        n += it != heard_.end() && it->second.terminal > 0;
      }
      if (n == jobs.size()) break;
    }
    return n;
  }

 private:
  dds::Participant participant_;
  std::unique_ptr<dds::TakeAllListener<ase_wire::JobStatus>> listener_;
  std::map<std::string, dds::fdds::DataWriter*> writers_;
  std::mutex mu_;
  std::map<std::string, Heard> heard_;
};

using test::client_options;

// Waits until `c` hears of the server.
void wait_for_server(Client& c) { ASSERT_FALSE(c.servers(20s).empty()) << "no server answered"; }

// 2000 analysts, one request each, all at once: each hears its job end (the
// server keeps a client's status writer while that client's reader may
// still be matching, not only while its record is retained).
TEST(Flood, TwoThousandClientIdsOneRequestEachAllSeeTheirTerminalState) {
  const int domain = g_first_domain;
  // Retention of 200 jobs for the server: most records expire before their
  // clients have matched the writers that carry them.
  // A queue for all of them: this test is about the statuses reaching 2000
  // clients, not the server's capacity (under CI load, 7 once arrived
  // faster than 2 workers ran them and met the default queue of 256).
  Server srv(domain, "flood-a", {"--workers", "2", "--retain-results", "200", "--queue", "2000"});
  RawClients raw(domain);
  constexpr int kClients = 2000;
  for (int i = 0; i < kClients; ++i) raw.add("analyst" + std::to_string(i));
  Client probe(client_options(domain, "probe", ""));
  wait_for_server(probe);
  const JobSpec spec = test::reduce_spec(test::random_stable_system(6, 1, 1, 3), 2);
  std::vector<std::string> jobs;
  const auto t0 = Clock::now();
  for (int i = 0; i < kClients; ++i) jobs.push_back(raw.send("analyst" + std::to_string(i), spec, srv.id()));
  const size_t ended = raw.wait_terminal(jobs, 300s);
  const double s = std::chrono::duration<double>(Clock::now() - t0).count();
  const auto heard = raw.heard();
  int succeeded = 0, twice = 0;
  std::string others;  // the first few jobs that ended otherwise, with why
  for (const std::string& j : jobs) {
    const auto it = heard.find(j);
    if (it == heard.end()) continue;
    const bool ok = it->second.terminal_states == std::set<int>{ase_wire::JOB_SUCCEEDED};
    succeeded += ok;
    twice += it->second.terminal_states.size() > 1;
    if (!ok && it->second.terminal > 0 && others.size() < 2000) others += "  " + j + ": " + it->second.message + "\n";
  }
  std::printf("2000 client ids: %zu saw their terminal state, %d succeeded, in %.1f s; server RSS %.0f MB\n", ended,
              succeeded, s, srv.rss_mb());
  EXPECT_EQ(ended, size_t(kClients));
  EXPECT_EQ(succeeded, kClients) << "one job from each of 2000 analysts fits every budget; the others:\n" << others;
  EXPECT_EQ(twice, 0) << "a job with two different terminal states";
  EXPECT_TRUE(srv.alive());
}

// One id sends 10 000 requests as fast as it can while alice submits 40
// jobs: mallory's rate budget refuses most of hers (by name), every one she
// had accepted ends once and she sees it, none of alice's is refused, and
// once the (short) retention has passed the RSS is back near idle.
TEST(Flood, TenThousandRequestsFromOneIdEndOnceAndTheMemoryComesBack) {
  const int domain = g_first_domain + 1;
  Server srv(domain, "flood-b", {"--workers", "2", "--retain-s", "20"});
  const JobSpec small = test::reduce_spec(test::random_stable_system(6, 1, 1, 3), 2);
  Client alice(client_options(domain, "alice", "flood-b"));
  wait_for_server(alice);
  ASSERT_TRUE(alice.wait(alice.submit(small, 10s), 30s)->succeeded());
  const double idle = srv.settle_rss_mb(3s, [](double) { return false; });
  const std::string idle_parts = srv.rss_parts();
  auto raw = std::make_unique<RawClients>(domain);
  raw->add("mallory");
  std::this_thread::sleep_for(1s);  // matched
  std::vector<std::string> floods, honest;
  std::thread flood([&] {
    for (int i = 0; i < 10000; ++i) floods.push_back(raw->send("mallory", small, "flood-b"));
  });
  for (int i = 0; i < 40; ++i) {
    honest.push_back(alice.submit(small, 10s));
    std::this_thread::sleep_for(50ms);
  }
  flood.join();
  int alice_ok = 0;
  std::string refused;
  for (const std::string& j : honest) {
    const auto out = alice.wait(j, 120s);
    ASSERT_TRUE(out.has_value()) << "alice's job " << j << " never ended";
    alice_ok += out->succeeded();
    if (!out->succeeded()) refused = out->message;
  }
  const size_t ended = raw->wait_terminal(floods, 120s);
  const double peak = srv.rss_mb();
  const auto heard = raw->heard();
  raw.reset();  // mallory leaves
  int accepted = 0, accepted_ended = 0, rejected = 0, twice = 0, silent = 0;
  std::string rate_refusal;
  for (const std::string& j : floods) {
    const auto it = heard.find(j);
    if (it == heard.end()) {
      ++silent;
      continue;
    }
    const Heard& h = it->second;
    twice += h.terminal > 1;
    if (h.terminal > 1 && twice < 5) std::printf("twice: %s %s | %s\n", j.c_str(), h.trail.c_str(), h.message.c_str());
    // Accepted: queued or run (a QUEUED status that its job's end outran is
    // not sent, so the end alone may say so).
    if (h.accepted || !h.terminal_states.count(ase_wire::JOB_REJECTED)) {
      ++accepted;
      const bool once = h.terminal == 1 && !h.terminal_states.count(ase_wire::JOB_REJECTED);
      accepted_ended += once;
      if (!once && accepted - accepted_ended < 5) std::printf("accepted, then: %s | %s\n", h.trail.c_str(), h.message.c_str());
    } else if (h.terminal_states.count(ase_wire::JOB_REJECTED)) {
      ++rejected;
      if (rate_refusal.empty() && h.message.find("requests/s") != std::string::npos) rate_refusal = h.message;
    }
  }
  // Retention 20 s: then the server holds nothing of the burst, and
  // mallory has left.
  std::this_thread::sleep_for(21s);
  const double after = srv.settle_rss_mb(30s, [&](double rss) { return rss <= idle + 50; });
  std::printf("10000 requests: %d accepted (%d ended once), %d refused, %d without any status, %zu with a terminal "
              "one; alice %d of 40; RSS idle %.0f, after the burst %.0f, after expiry %.0f MB\n",
              accepted, accepted_ended, rejected, silent, ended, alice_ok, idle, peak, after);
  std::printf("  server RSS idle: %s; after expiry: %s\n", idle_parts.c_str(), srv.rss_parts().c_str());
  std::fflush(stdout);
  EXPECT_EQ(alice_ok, 40) << refused;
  EXPECT_GT(accepted, 0);
  EXPECT_EQ(accepted_ended, accepted) << "an accepted request whose end its client did not see";
  EXPECT_EQ(twice, 0);
  EXPECT_EQ(accepted + rejected, 10000) << "requests that never had a status";
  EXPECT_THAT(rate_refusal, HasSubstr("mallory:"));
  // Issue 29: back within 50 MB of idle. Before, idle + 51 to 120 MB
  // stayed: Fast DDS's request pool kept 2283 payloads at the type's bound
  // (398 KB each) and the reader's key object the last model (fixed in
  // guarded_type.h and dds_support.cpp).
  if (kMemoryBoundsHold) {
    EXPECT_LE(after, idle + 50) << "the burst's memory stayed";
  }
  EXPECT_TRUE(srv.alive());
}

// 300 slow jobs from mallory on a 2-worker server with the default budgets:
// past her 32 queued she is told her budget, and alice's job is the next to
// start (at most the two jobs running when she submitted end before hers).
TEST(Flood, ThreeHundredSlowJobsFromOneAnalystThenAnothersRunsNext) {
  const int domain = g_first_domain + 2;
  Server srv(domain, "flood-c", {"--workers", "2"});
  Client mallory(client_options(domain, "mallory", "flood-c"));
  wait_for_server(mallory);
  JobSpec slow = test::sweep_spec(test::random_stable_system(120, 1, 1, 3), 40);
  std::vector<std::string> jobs;
  for (int i = 0; i < 300; ++i) jobs.push_back(mallory.submit(slow, 10s));
  int refused = 0;
  std::string message;
  for (const std::string& j : jobs) {
    const auto st = mallory.status(j, 5s);
    ASSERT_TRUE(st.has_value());
    if (st->state() == ase_wire::JOB_REJECTED) {
      ++refused;
      message = wire::text(st->message());
    }
  }
  EXPECT_GE(refused, 300 - 32 - 4);
  EXPECT_THAT(message, HasSubstr("mallory: 32 queued jobs of 32 allowed on flood-c"));
  auto mallory_ended = [&] {
    int n = 0;
    for (const std::string& j : jobs) {
      const auto st = mallory.status(j, 1s);
      n += st && st->state() != ase_wire::JOB_REJECTED && wire::is_terminal(st->state());
    }
    return n;
  };
  Client alice(client_options(domain, "alice", "flood-c"));
  wait_for_server(alice);
  const int before = mallory_ended();
  const auto out = alice.wait(alice.submit(test::reduce_spec(test::random_stable_system(8, 1, 1, 5), 2), 10s), 300s);
  const int during = mallory_ended() - before;
  std::printf("300 slow jobs: %d refused; %d of mallory's ended while alice's waited\n", refused, during);
  ASSERT_TRUE(out.has_value());
  EXPECT_TRUE(out->succeeded()) << out->message;
  EXPECT_LE(during, 2 + 1) << "the two running when she came, and one that ended as the counts were read";
}

// 18 models of 4000 states (128 MB each) from mallory against her default
// 256 MiB: each evicts only her own older ones, alice's model stays, and the
// server's RSS stays within idle + 1.2 x 256 MiB.
TEST(Flood, EighteenLargeModelsStopAtTheirOwnersBudget) {
  const int domain = g_first_domain + 3;
  Server srv(domain, "flood-d", {"--workers", "1"});
  Client alice(client_options(domain, "alice", "flood-d"));
  wait_for_server(alice);
  const std::string alices = alice.publish_model(test::random_stable_system(60, 1, 1, 2), "alices");
  auto run_on = [](Client& c, const std::string& model) {
    return c.wait(c.submit(test::published_reduce_spec(model, 2), 10s), 120s);
  };
  ASSERT_TRUE(run_on(alice, alices)->succeeded());
  const double idle = srv.settle_rss_mb(2s, [](double) { return false; });
  Client::Options mo = client_options(domain, "mallory", "flood-d");
  mo.send_bytes = uint64_t(130) << 20;
  auto mallory = std::make_unique<Client>(mo);
  wait_for_server(*mallory);
  StateSpace big;
  big.A = -Eigen::MatrixXd::Identity(4000, 4000);
  big.A.diagonal(1).setConstant(0.5);
  big.B = Eigen::MatrixXd::Ones(4000, 1);
  big.C = Eigen::MatrixXd::Ones(1, 4000);
  big.D = Eigen::MatrixXd::Zero(1, 1);
  // Issue 29: RSS within the model budget + 20% above idle (idle + 322 MB).
  // Measured once each model is filed: a conversion in flight holds the
  // sample, its conversion and the journal's copy (3 x 128 MB) for a moment,
  // so the RSS is read until it is within the bound, for up to 15 s.
  const double bound = idle + 1.2 * 268.4;
  std::vector<double> settled;
  for (int i = 0; i < 18; ++i) {
    big.D(0, 0) = i;
    mallory->publish_model(big, "big" + std::to_string(i));
    settled.push_back(srv.settle_rss_mb(15s, [&](double rss) { return rss <= bound; }));
  }
  const auto oldest = run_on(*mallory, "big0");
  ASSERT_TRUE(oldest.has_value());
  EXPECT_FALSE(oldest->succeeded()) << "her oldest model was evicted for her newer ones";
  EXPECT_THAT(oldest->message, HasSubstr("'big0' was evicted by mallory's newer models"));
  EXPECT_THAT(oldest->message, HasSubstr("mallory's model budget on server flood-d is 256 MiB"));
  const auto hers = run_on(alice, alices);
  ASSERT_TRUE(hers.has_value());
  EXPECT_TRUE(hers->succeeded()) << hers->message;
  const double most = *std::max_element(settled.begin(), settled.end());
  const std::string parts = srv.rss_parts();
  mallory.reset();  // her shared-memory segment goes with her
  const double left = srv.settle_rss_mb(10s, [&](double rss) { return rss <= idle + 268.4 + 30; });
  std::printf("18 models of 4000 states: server RSS idle %.0f MB, at most %.0f MB once each was filed (bound %.0f "
              "MB); %s; after mallory left %.0f MB, %s\n",
              idle, most, bound, parts.c_str(), left, srv.rss_parts().c_str());
  // Two models fill her 256 MiB; from the third on each evicts her oldest.
  // Before (Fast DDS's preallocated model pool and its key object holding
  // payloads): idle + 520-650 MB. 18 models kept would be 2.3 GB.
  if (kMemoryBoundsHold) {
    EXPECT_LE(most, bound) << "the server held more than mallory's model budget + 20%";
    EXPECT_LE(left, idle + 268.4 + 30) << "her models and nothing else of hers";
  }
  EXPECT_TRUE(srv.alive());
}

}  // namespace
}  // namespace ase

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  if (argc < 3) {
    std::fprintf(stderr, "usage: flood_test ASERED FIRST_DOMAIN\n");
    return 2;
  }
  ase::g_asered = argv[1];
  ase::g_first_domain = std::stoi(argv[2]);
  return RUN_ALL_TESTS();
}
