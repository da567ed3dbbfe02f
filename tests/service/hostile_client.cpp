// A hostile client against a real asered process: its own DDS participant and
// raw wire types generated from an UNBOUNDED copy of idl/ase.idl (same types,
// same CDR), so it can send what the bounded generated types cannot hold, as
// a client written by an outside team (or an attacker) could. Every case
// asserts the server's reaction (a clear REJECTED / FAILED naming the
// problem, or a refused sample) and that the server keeps serving; a
// randomized round mutates valid requests; the server's RSS after the suite
// is within 50 MB of its RSS after the first job.
//   hostile_client ASERED DOMAIN
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastrtps/utils/IPLocator.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <fstream>
#include <limits>
#include <map>
#include <mutex>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "ase.h"  // the unbounded copy
#include "asePubSubTypes.h"
#include "support/proc.h"
#include "support/sanitizers.h"

namespace {

namespace fdds = eprosima::fastdds::dds;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

std::string g_asered;
int g_domain = 160;
pid_t g_server = -1;
const char* kServerId = "hostile-srv";

// --- the server process ---------------------------------------------------------

using ase::test::rss_kib;

bool server_alive() { return g_server > 0 && kill(g_server, 0) == 0 && waitpid(g_server, nullptr, WNOHANG) == 0; }

void start_server() {
  g_server = fork();
  if (g_server == 0) {
    // The server's output goes to a file: it must not hold the test's pipes.
    const std::string log = "/tmp/hostile-asered-" + std::to_string(g_domain) + ".log";
    if (freopen(log.c_str(), "w", stdout) == nullptr || freopen(log.c_str(), "a", stderr) == nullptr) _exit(126);
    const std::string domain = std::to_string(g_domain);
    execl(g_asered.c_str(), g_asered.c_str(), "--domain", domain.c_str(), "--id", kServerId, "--workers", "2",
          "--time-limit", "20", "--retain-results", "200", "--max-job-memory", "1024", "--max-states", "2000",
          static_cast<char*>(nullptr));
    perror(("hostile_client: exec " + g_asered).c_str());
    _exit(127);
  }
}

void stop_server() {
  if (g_server > 0) {
    kill(g_server, SIGTERM);
    int status = 0;
    waitpid(g_server, &status, 0);
    g_server = -1;
  }
}

// --- a raw participant ----------------------------------------------------------------

std::string key(const std::string& job, const std::string& client) { return job + "\n" + client; }
// The unbounded copy's keys are fixed_string<100016> (see unbounded_idl.cmake).
template <size_t N>
std::string str(const eprosima::fastrtps::fixed_string<N>& s) {
  return s.to_string();
}

template <class T>
class Collect : public fdds::DataReaderListener {
 public:
  std::mutex mu;
  std::condition_variable cv;
  std::map<std::string, T> latest;  // by (job_id, client_id), alive instances only
  std::vector<T> all;
  std::map<fdds::InstanceHandle_t, std::string> keys;  // instance -> (job_id, client_id)
  size_t unregistered = 0;
  void on_data_available(fdds::DataReader* reader) override {
    T sample;
    fdds::SampleInfo info;
    while (reader->take_next_sample(&sample, &info) == ReturnCode_t::RETCODE_OK) {
      std::lock_guard<std::mutex> lock(mu);
      if (!info.valid_data) {
        // The writer unregistered (retention) or left: the instance is gone.
        const auto k = keys.find(info.instance_handle);
        if (k != keys.end() && info.instance_state != fdds::ALIVE_INSTANCE_STATE) {
          latest.erase(k->second);
          ++unregistered;
        }
        continue;
      }
      const std::string id = key(str(sample.job_id()), str(sample.client_id()));
      keys[info.instance_handle] = id;
      latest[id] = sample;
      all.push_back(sample);
      cv.notify_all();
    }
  }
};

// dds::client_partition, written out: this peer links only the unbounded
// wire types.
std::string client_partition(const std::string& client_id) {
  static const char* hex = "0123456789abcdef";
  std::string out = "ase/client/";
  for (unsigned char c : client_id) {
    out += hex[c >> 4];
    out += hex[c & 15];
  }
  return out;
}

class RawPeer {
 public:
  RawPeer() {
    using namespace eprosima::fastdds::rtps;
    fdds::DomainParticipantQos qos = fdds::PARTICIPANT_QOS_DEFAULT;
    auto udp = std::make_shared<UDPv4TransportDescriptor>();
    udp->interfaceWhiteList.emplace_back("127.0.0.1");
    udp->maxInitialPeersRange = 32;
    qos.transport().user_transports.push_back(udp);
    qos.transport().use_builtin_transports = false;
    eprosima::fastrtps::rtps::Locator_t peer;
    peer.kind = LOCATOR_KIND_UDPv4;
    eprosima::fastrtps::rtps::IPLocator::setIPv4(peer, 127, 0, 0, 1);
    qos.wire_protocol().builtin.initialPeersList.push_back(peer);
    qos.name("hostile-client");
    participant_ = fdds::DomainParticipantFactory::get_instance()->create_participant(g_domain, qos);
    if (participant_ == nullptr) throw std::runtime_error("hostile client: no participant");
    pub_ = participant_->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
    sub_ = participant_->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
    // Statuses and results travel in one partition per client id
    // (idl/README.md); this peer reads those of every id it plays, so it
    // joins them all by pattern.
    fdds::SubscriberQos all_clients = fdds::SUBSCRIBER_QOS_DEFAULT;
    all_clients.partition().push_back("ase/client/*");
    result_sub_ = participant_->create_subscriber(all_clients);
    reader<ase_wire::JobStatusPubSubType>("ase/job/status", &status, false, result_sub_);
    reader<ase_wire::JobResultPubSubType>("ase/job/result", &result, false, result_sub_);
    reader<ase_wire::ServerAnnouncementPubSubType>("ase/server", &servers, /*server_topic=*/true);
  }
  ~RawPeer() {
    participant_->delete_contained_entities();
    fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
  }

  // The wire contract (idl/README.md): requests transient-local, keep last 1,
  // written in the partition of the client id they name (else the server
  // drops them). `as`: write from another client's partition instead.
  void send(ase_wire::JobRequest& r, const std::string& as = "") {
    ASSERT_TRUE(writers(as.empty() ? str(r.client_id()) : as).request->write(&r));
  }
  void send(ase_wire::CancelRequest& c, const std::string& as = "") {
    ASSERT_TRUE(writers(as.empty() ? str(c.client_id()) : as).cancel->write(&c));
  }
  void send(ase_wire::ModelSample& m) { ASSERT_TRUE(writers(str(m.client_id())).model->write(&m)); }
  void unregister(ase_wire::JobRequest& r) {
    writers(str(r.client_id())).request->unregister_instance(&r, fdds::HANDLE_NIL);
  }

  /// The latest status of (job, client) in a terminal state, within `timeout`.
  std::optional<ase_wire::JobStatus> terminal(const std::string& job, const std::string& client,
                                              std::chrono::milliseconds timeout = 30s) {
    std::unique_lock<std::mutex> lock(status.mu);
    const bool ok = status.cv.wait_for(lock, timeout, [&] {
      const auto it = status.latest.find(key(job, client));
      return it != status.latest.end() && it->second.state() >= ase_wire::JOB_SUCCEEDED;
    });
    if (!ok) return std::nullopt;
    return status.latest[key(job, client)];
  }
  std::optional<ase_wire::JobResult> result_of(const std::string& job, const std::string& client,
                                               std::chrono::milliseconds timeout = 10s) {
    std::unique_lock<std::mutex> lock(result.mu);
    if (!result.cv.wait_for(lock, timeout, [&] { return result.latest.count(key(job, client)) > 0; })) return {};
    return result.latest[key(job, client)];
  }
  bool server_announced(std::chrono::milliseconds timeout) {
    std::unique_lock<std::mutex> lock(servers.mu);
    return servers.cv.wait_for(lock, timeout, [&] { return !servers.all.empty(); });
  }

  Collect<ase_wire::JobStatus> status;
  Collect<ase_wire::JobResult> result;
  struct Announcements : fdds::DataReaderListener {
    std::mutex mu;
    std::condition_variable cv;
    std::vector<ase_wire::ServerAnnouncement> all;
    void on_data_available(fdds::DataReader* reader) override {
      ase_wire::ServerAnnouncement a;
      fdds::SampleInfo info;
      while (reader->take_next_sample(&a, &info) == ReturnCode_t::RETCODE_OK) {
        if (!info.valid_data) continue;
        std::lock_guard<std::mutex> lock(mu);
        all.push_back(a);
        cv.notify_all();
      }
    }
  } servers;

 private:
  template <class PubSub>
  fdds::Topic* topic(const std::string& name) {
    if (topics_.count(name)) return topics_[name];
    fdds::TypeSupport type(new PubSub());
    type->auto_fill_type_object(false);  // see tests/CMakeLists.txt
    type->auto_fill_type_information(false);
    type.register_type(participant_);
    return topics_[name] = participant_->create_topic(name, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  }
  struct Writers {
    fdds::DataWriter* request = nullptr;
    fdds::DataWriter* cancel = nullptr;
    fdds::DataWriter* model = nullptr;
  };
  // One publisher per client id played, in its partition.
  Writers& writers(const std::string& client) {
    std::lock_guard<std::mutex> lock(writers_mu_);
    auto it = writers_.find(client);
    if (it != writers_.end()) return it->second;
    fdds::PublisherQos pq = fdds::PUBLISHER_QOS_DEFAULT;
    pq.partition().push_back(client_partition(client).c_str());
    pub_ = participant_->create_publisher(pq);
    Writers w;
    w.request = writer<ase_wire::JobRequestPubSubType>("ase/job/request", true, true);
    w.cancel = writer<ase_wire::CancelRequestPubSubType>("ase/job/cancel", false, false);
    w.model = writer<ase_wire::ModelSamplePubSubType>("ase/model", true, false);
    // Let the server match the new writers before their first sample.
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    return writers_.emplace(client, w).first->second;
  }
  std::mutex writers_mu_;
  std::map<std::string, Writers> writers_;
  std::map<std::string, fdds::Topic*> topics_;

  template <class PubSub>
  fdds::DataWriter* writer(const std::string& name, bool transient_local, bool keep_last) {
    fdds::DataWriterQos q = fdds::DATAWRITER_QOS_DEFAULT;
    q.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
    q.durability().kind = transient_local ? fdds::TRANSIENT_LOCAL_DURABILITY_QOS : fdds::VOLATILE_DURABILITY_QOS;
    if (keep_last) {
      q.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
      q.history().depth = 1;
    } else {
      q.history().kind = fdds::KEEP_ALL_HISTORY_QOS;
    }
    q.resource_limits().max_samples = 0;
    q.resource_limits().max_instances = 0;
    q.resource_limits().max_samples_per_instance = 0;
    return pub_->create_datawriter(topic<PubSub>(name), q);
  }
  template <class PubSub>
  void reader(const std::string& name, fdds::DataReaderListener* listener, bool server_topic = false,
              fdds::Subscriber* sub = nullptr) {
    fdds::DataReaderQos q = fdds::DATAREADER_QOS_DEFAULT;
    q.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
    q.durability().kind = fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
    q.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
    q.history().depth = 1;
    // idl/README.md: a reader must not cap instances (Fast DDS's default is 10).
    q.resource_limits().max_samples = 0;
    q.resource_limits().max_instances = 0;
    q.resource_limits().max_samples_per_instance = 0;
    if (server_topic) {
      q.liveliness().kind = fdds::MANUAL_BY_TOPIC_LIVELINESS_QOS;  // idl/README.md: as asered offers it
      q.liveliness().lease_duration = eprosima::fastrtps::Duration_t(4, 0);
    }
    ASSERT_NE((sub ? sub : sub_)->create_datareader(topic<PubSub>(name), q, listener), nullptr) << name;
  }

  fdds::DomainParticipant* participant_ = nullptr;
  fdds::Subscriber* result_sub_ = nullptr;
  fdds::Publisher* pub_ = nullptr;
  fdds::Subscriber* sub_ = nullptr;
};

RawPeer* g_peer = nullptr;
long g_rss_start_kib = 0;
int g_next = 0;

// --- valid samples ----------------------------------------------------------------

ase_wire::DenseMatrix dense(uint32_t rows, uint32_t cols, double diag_value, double other) {
  ase_wire::DenseMatrix m;
  m.rows(rows);
  m.cols(cols);
  std::vector<double> v(static_cast<size_t>(rows) * cols, other);
  for (uint32_t i = 0; i < std::min(rows, cols); ++i) v[i + static_cast<size_t>(i) * rows] = diag_value;
  m.values(v);
  return m;
}

// A stable 4-state model, dense: A = -diag(1..4) + small coupling.
ase_wire::StateSpaceData small_model() {
  ase_wire::StateSpaceData s;
  s.name("hostile-4");
  s.time_unit("s");
  ase_wire::DenseMatrix a = dense(4, 4, 0, 0.1);
  for (int i = 0; i < 4; ++i) a.values()[i + 4 * i] = -(i + 1.0);
  s.a(a);
  s.b(dense(4, 1, 1, 0.5));
  s.c(dense(1, 4, 1, 0.25));
  s.d(dense(1, 1, 0, 0));
  s.output_kind(ase_wire::OK_UNSPECIFIED);
  return s;
}

ase_wire::JobRequest reduce_request(const std::string& client, int order = 2) {
  ase_wire::JobRequest r;
  r.job_id("hostile-" + std::to_string(++g_next) + "-" + std::to_string(getpid()));
  r.client_id(client);
  r.kind(ase_wire::JOB_REDUCE);
  r.has_inline_model(true);
  r.inline_model(small_model());
  r.reduce().order_rule(ase_wire::ORDER_FIXED);
  r.reduce().order(order);
  return r;
}

// A normal job after each attack: the server still serves.
void expect_server_serves(const std::string& after) {
  ASSERT_TRUE(server_alive()) << "asered died after: " << after;
  ase_wire::JobRequest r = reduce_request("honest");
  g_peer->send(r);
  const auto st = g_peer->terminal(str(r.job_id()), "honest", 60s);
  ASSERT_TRUE(st.has_value()) << "no answer to a normal job after: " << after;
  EXPECT_EQ(st->state(), ase_wire::JOB_SUCCEEDED) << after << ": " << st->message();
  g_peer->unregister(r);
}

std::optional<ase_wire::JobStatus> submit(ase_wire::JobRequest& r, std::chrono::milliseconds timeout = 30s) {
  g_peer->send(r);
  auto st = g_peer->terminal(str(r.job_id()), str(r.client_id()), timeout);
  g_peer->unregister(r);
  return st;
}

void expect_refused(ase_wire::JobRequest& r, ase_wire::JobState state, const std::string& text,
                    const std::string& what) {
  const auto st = submit(r);
  ASSERT_TRUE(st.has_value()) << what << ": no terminal status";
  EXPECT_EQ(st->state(), state) << what << ": " << st->message();
  EXPECT_NE(st->message().find(text), std::string::npos) << what << ": '" << st->message() << "' lacks '" << text << "'";
  expect_server_serves(what);
}

// --- the cases ------------------------------------------------------------------

TEST(Hostile, ServerComesUpAndServes) {
  ASSERT_TRUE(g_peer->server_announced(20s));
  expect_server_serves("start");
  g_rss_start_kib = rss_kib(g_server);
  ASSERT_GT(g_rss_start_kib, 0);
}

TEST(Hostile, OversizeIdsAreRefusedSamplesAndNeverEchoed) {
  for (size_t n : {129u, 256u, 300u, 100000u}) {
    ase_wire::JobRequest r = reduce_request("mallory");
    r.job_id(std::string(n, 'j'));
    g_peer->send(r);
    ase_wire::JobRequest c = reduce_request(std::string(n, 'c'));
    g_peer->send(c);
    std::this_thread::sleep_for(300ms);
    EXPECT_FALSE(g_peer->terminal(str(r.job_id()), "mallory", 500ms).has_value()) << n;
    g_peer->unregister(r);
    g_peer->unregister(c);
    expect_server_serves("an id of " + std::to_string(n) + " characters");
  }
  // The bound itself is accepted.
  ase_wire::JobRequest r = reduce_request(std::string(128, 'c'));
  r.job_id(std::string(128, 'j'));
  const auto st = submit(r);
  ASSERT_TRUE(st.has_value());
  EXPECT_EQ(st->state(), ase_wire::JOB_SUCCEEDED) << st->message();
  {
    std::lock_guard<std::mutex> lock(g_peer->status.mu);
    for (const auto& s : g_peer->status.all) EXPECT_LE(s.client_id().size(), 128u);
  }
}

TEST(Hostile, DeclaredShapesCostNothing) {
  {
    ase_wire::JobRequest r = reduce_request("mallory");
    ase_wire::StateSpaceData m = small_model();
    m.sparse(true);
    m.a(ase_wire::DenseMatrix());
    m.a_sparse().rows(3);
    m.a_sparse().cols(4000000000u);
    m.b(dense(3, 1, 1, 0));
    m.c(dense(1, 3, 1, 0));
    r.inline_model(m);
    expect_refused(r, ase_wire::JOB_REJECTED, "sparse A is 3 x 4000000000", "sparse A of 3 x 4e9");
  }
  for (uint32_t n : {4000000000u, 250000000u}) {
    ase_wire::JobRequest r = reduce_request("mallory");
    ase_wire::StateSpaceData m = small_model();
    m.has_e(true);
    m.e_sparse().rows(n);
    m.e_sparse().cols(n);
    r.inline_model(m);
    expect_refused(r, ase_wire::JOB_REJECTED, "sparse E is " + std::to_string(n) + " x " + std::to_string(n),
                   "descriptor E of " + std::to_string(n));
  }
  {
    ase_wire::JobRequest r = reduce_request("mallory");
    ase_wire::StateSpaceData m = small_model();
    m.d(ase_wire::DenseMatrix());
    r.inline_model(m);
    expect_refused(r, ase_wire::JOB_REJECTED, "D is 0 x 0, expected 1 x 1", "empty D");
  }
  {
    ase_wire::JobRequest r = reduce_request("mallory");
    ase_wire::StateSpaceData m = small_model();
    m.b().rows(100000);
    r.inline_model(m);
    expect_refused(r, ase_wire::JOB_REJECTED, "B is 100000 x 1, expected 4 x 1", "B rows");
  }
  {
    // A dense model within --max-states whose estimate exceeds --max-job-memory 1024 MiB.
    ase_wire::JobRequest r = reduce_request("mallory");
    ase_wire::StateSpaceData m = small_model();
    m.a().rows(1900);
    m.a().cols(1900);
    r.inline_model(m);
    const auto st = submit(r);
    ASSERT_TRUE(st.has_value());
    EXPECT_EQ(st->state(), ase_wire::JOB_REJECTED) << st->message();
  }
}

TEST(Hostile, CountsAndCapsAreBounded) {
  ase_wire::JobRequest r = reduce_request("mallory");
  r.kind(ase_wire::JOB_SWEEP);
  r.sweep().points(std::numeric_limits<int32_t>::max());
  expect_refused(r, ase_wire::JOB_REJECTED, "points = 2147483647 is not in [0, 10000]", "sweep points 2^31-1");
  ase_wire::JobRequest a = reduce_request("mallory");
  a.kind(ase_wire::JOB_SWEEP);
  a.sweep().adi_max_iterations(-5);
  expect_refused(a, ase_wire::JOB_REJECTED, "adi_max_iterations = -5", "negative ADI cap");
  ase_wire::JobRequest k = reduce_request("mallory");
  k.kind(static_cast<ase_wire::JobKind>(99));
  expect_refused(k, ase_wire::JOB_REJECTED, "supported: sweep, reduce, analyze, synthesize", "unknown kind");
  ase_wire::JobRequest o = reduce_request("mallory", 0);
  expect_refused(o, ase_wire::JOB_FAILED, "ReduceJob::order must be >= 1, got 0", "order 0");
  ase_wire::JobRequest nan = reduce_request("mallory");
  nan.inline_model().a().values()[5] = std::nan("");
  expect_refused(nan, ase_wire::JOB_FAILED, "NaN", "NaN in A");
}

TEST(Hostile, TimeLimitsAreClampedAndTheServerCapHolds) {
  for (double t : {1e10, std::numeric_limits<double>::infinity(), 1e300, -1.0,
                   std::numeric_limits<double>::quiet_NaN()}) {
    ase_wire::JobRequest r = reduce_request("mallory");
    r.time_limit_s(t);
    const auto st = submit(r);
    ASSERT_TRUE(st.has_value()) << t;
    if (std::isnan(t)) {
      EXPECT_EQ(st->state(), ase_wire::JOB_REJECTED) << st->message();
    } else {
      EXPECT_EQ(st->state(), ase_wire::JOB_SUCCEEDED) << t << ": " << st->message();
    }
  }
  // A sweep of 10000 alphas on a 300-state model runs for minutes: the
  // server's 20 s cap ends it even though the request asks for 1000 s.
  ase_wire::JobRequest r = reduce_request("mallory");
  r.kind(ase_wire::JOB_SWEEP);
  ase_wire::StateSpaceData m = small_model();
  const uint32_t n = 300;
  ase_wire::DenseMatrix a = dense(n, n, 0, 0);
  for (uint32_t i = 0; i < n; ++i) {
    a.values()[i + n * i] = -(1.0 + i);
    if (i + 1 < n) a.values()[i + n * (i + 1)] = 0.5;
  }
  m.a(a);
  m.b(dense(n, 1, 1, 0.1));
  m.c(dense(1, n, 1, 0.1));
  r.inline_model(m);
  r.sweep().points(10000);
  r.sweep().alpha_min(1);
  r.sweep().alpha_max(1e4);
  r.time_limit_s(1000);
  const auto st = submit(r, 90s);
  ASSERT_TRUE(st.has_value());
  EXPECT_EQ(st->state(), ase_wire::JOB_FAILED) << st->message();
  EXPECT_NE(st->message().find("time limit of 20 s exceeded (the server's --time-limit)"), std::string::npos)
      << st->message();
  expect_server_serves("time limits");
}

TEST(Hostile, JobIdsAreOwned) {
  ase_wire::JobRequest alice = reduce_request("alice", 2);
  alice.job_id("shared-id");
  g_peer->send(alice);
  const auto a = g_peer->terminal("shared-id", "alice");
  ASSERT_TRUE(a.has_value());
  ASSERT_EQ(a->state(), ase_wire::JOB_SUCCEEDED) << a->message();
  ase_wire::JobRequest bob = reduce_request("bob", 1);
  bob.job_id("shared-id");
  const auto b = submit(bob);
  ASSERT_TRUE(b.has_value());
  EXPECT_EQ(b->state(), ase_wire::JOB_REJECTED);
  EXPECT_NE(b->message().find("in use by another client"), std::string::npos) << b->message();
  // Alice's result is hers, unchanged; bob never gets a result for the id.
  const auto ar = g_peer->result_of("shared-id", "alice");
  ASSERT_TRUE(ar.has_value());
  EXPECT_EQ(ar->reduced().a().rows(), 2u);
  EXPECT_FALSE(g_peer->result_of("shared-id", "bob", 1s).has_value());
  // An empty job id is answered to its sender alone.
  ase_wire::JobRequest empty = reduce_request("bob");
  empty.job_id("");
  const auto e = submit(empty);
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->state(), ase_wire::JOB_REJECTED);
  EXPECT_NE(e->message().find("without job_id"), std::string::npos) << e->message();
  // Another client's cancel has no effect on alice's next job.
  ase_wire::JobRequest slow = reduce_request("alice", 2);
  g_peer->send(slow);
  ase_wire::CancelRequest c;
  c.job_id(slow.job_id());
  c.client_id("mallory");
  g_peer->send(c);
  // Nor one that names alice, written from mallory's partition: dropped.
  ase_wire::CancelRequest forged;
  forged.job_id(slow.job_id());
  forged.client_id("alice");
  g_peer->send(forged, /*as=*/"mallory");
  const auto s = g_peer->terminal(str(slow.job_id()), "alice");
  ASSERT_TRUE(s.has_value());
  EXPECT_EQ(s->state(), ase_wire::JOB_SUCCEEDED) << s->message();
  // A request that names alice from mallory's partition is never answered:
  // the server drops it (its log says so) rather than write into alice's.
  ase_wire::JobRequest posing = reduce_request("alice", 2);
  g_peer->send(posing, /*as=*/"mallory");
  EXPECT_FALSE(g_peer->terminal(str(posing.job_id()), "alice", 3s).has_value());
  g_peer->unregister(alice);
  g_peer->unregister(slow);
}

TEST(Hostile, RejectionsAreRetainedByCountAndMemoryStaysBounded) {
  // 1000 rejections (an unknown published model), retention 200.
  for (int i = 0; i < 1000; ++i) {
    ase_wire::JobRequest r = reduce_request("flood");
    r.has_inline_model(false);
    r.kind(static_cast<ase_wire::JobKind>(77));
    g_peer->send(r);
    g_peer->unregister(r);
  }
  std::this_thread::sleep_for(10s);
  expect_server_serves("1000 rejections");
  // A new reader receives at most the retained statuses.
  RawPeer late;
  std::this_thread::sleep_for(4s);
  std::lock_guard<std::mutex> lock(late.status.mu);
  std::map<std::string, int> by;
  for (const auto& [k, st] : late.status.latest) ++by[str(st.client_id()) + "/" + std::to_string(st.state())];
  for (const auto& [k, n] : by) std::cerr << "late reader: " << k << " x " << n << "\n";
  std::cerr << "late reader: " << late.status.unregistered << " instances arrived and were unregistered\n";
  // Expired statuses (REJECTED included) are unregistered: a new reader sees
  // the retained 200 and no more. Before the key buffer was zeroed
  // (guarded_type.h, getKey) it saw 208-365: keys with alignment padding
  // hashed differently at write and at unregister.
  EXPECT_LE(late.status.latest.size(), 200u);
  EXPECT_GE(late.status.latest.size(), 1u);
}

TEST(Hostile, RandomizedMutationsNeverHurtTheServer) {
  std::mt19937 rng(20261216);
  auto pick = [&](std::initializer_list<uint32_t> v) { return *(v.begin() + rng() % v.size()); };
  std::vector<ase_wire::JobRequest> sent;
  for (int i = 0; i < 150; ++i) {
    ase_wire::JobRequest r = reduce_request("fuzz");
    ase_wire::StateSpaceData& m = r.inline_model();
    switch (rng() % 8) {
      case 0: m.a().rows(pick({0, 1, 3, 5, 70000, 4000000000u})); break;
      case 1: m.b().cols(pick({0, 2, 1000000})); break;
      case 2: m.c().values().resize(rng() % 9); break;
      case 3: m.a().values()[rng() % 16] = pick({0, 1}) ? std::nan("") : std::numeric_limits<double>::infinity(); break;
      case 4: r.kind(static_cast<ase_wire::JobKind>(rng() % 6)); break;
      case 5: r.reduce().method(static_cast<ase_wire::WireBalanceMethod>(rng() % 6)); break;
      case 6: r.reduce().order_rule(static_cast<ase_wire::OrderRule>(rng() % 4)); r.reduce().order(int(rng() % 7) - 2); break;
      case 7: m.state_kinds(std::vector<ase_wire::WireStateKind>(rng() % 6, static_cast<ase_wire::WireStateKind>(rng() % 9))); break;
    }
    g_peer->send(r);
    sent.push_back(r);
  }
  int answered = 0;
  for (auto& r : sent) {
    if (g_peer->terminal(str(r.job_id()), "fuzz", 30s)) ++answered;
    g_peer->unregister(r);
  }
  EXPECT_EQ(answered, 150);
  expect_server_serves("randomized mutations");
}

TEST(Hostile, ResidentMemoryStaysWithin50MB) {
  std::this_thread::sleep_for(2s);
  const long now = rss_kib(g_server);
  std::cerr << "asered RSS: " << g_rss_start_kib << " KiB after the first job, " << now << " KiB after the suite\n";
  // Under AddressSanitizer the server's frees sit in ASan's quarantine and
  // the bound would measure ASan (369 MB more there): printed, not asserted
  // (as flood_test.cpp's memory bounds).
  if (ase::test::kAddressSanitizer) GTEST_SKIP() << "the RSS bound measures glibc's allocator, not ASan's";
  EXPECT_LT(now - g_rss_start_kib, 50 * 1024);
}

}  // namespace

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  if (argc < 3) {
    std::cerr << "usage: hostile_client ASERED DOMAIN\n";
    return 2;
  }
  g_asered = argv[1];
  g_domain = std::stoi(argv[2]);
  start_server();
  int rc = 1;
  {
    RawPeer peer;
    g_peer = &peer;
    rc = RUN_ALL_TESTS();
    g_peer = nullptr;
  }
  const bool alive = server_alive();
  stop_server();
  if (!alive) {
    std::cerr << "asered was not alive at the end of the suite\n";
    return 1;
  }
  return rc;
}
