#include "wire/text.h"
#include "client.h"

#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <array>
#include <cmath>
#include <random>
#include <set>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "dds/dds_support.h"
#include "dds/security.h"
#include "wire/convert.h"

namespace ase {

namespace fdds = eprosima::fastdds::dds;
using Clock = std::chrono::steady_clock;

void trace_point(const char* what) {
  static const bool on = [] {
    const char* v = std::getenv("ASE_TRACE");
    return v != nullptr && *v != '\0' && std::string(v) != "0";
  }();
  if (!on) return;
  static const auto t0 = Clock::now();
  static std::mutex mu;
  static std::set<std::string> once;
  std::lock_guard<std::mutex> lock(mu);
  // Repeated events (statuses, announcements) are traced the first time.
  if (what[0] == '*' && !once.insert(what).second) return;
  std::fprintf(stderr, "ase-client trace %8.1f ms  %s\n",
               std::chrono::duration<double, std::milli>(Clock::now() - t0).count(), what[0] == '*' ? what + 1 : what);
}

namespace {
void trace(const char* what) { trace_point(what); }

std::string default_client_id() {
  const char* user = std::getenv("USER");
  char host[256] = {0};
  gethostname(host, sizeof host - 1);
  return std::string(user ? user : "analyst") + "@" + host;
}

// Identifiers longer than the IDL's bound would be cut by the generated types.
void check_id_length(const char* what, const std::string& id) {
  if (id.size() > MAX_ID_LENGTH) {
    throw std::invalid_argument(std::string(what) + " of " + std::to_string(id.size()) + " characters: at most " +
                                std::to_string(MAX_ID_LENGTH) + " (idl/ase.idl MAX_ID_LENGTH)");
  }
}
}  // namespace

Client::Client(Options options) : options_(std::move(options)) {
  if (!options_.security.empty()) {
    // The identity is the certificate: its name is the client id, and the
    // permissions let it write and read in that client's partition only.
    const dds::Enclave enclave = dds::read_enclave(options_.security);
    if (enclave.role == dds::Role::kServer) {
      throw dds::DdsError("security enclave " + enclave.dir + " is a server's identity; ase-client needs an "
                          "analyst's or an observer's (deploy/security/keystore.sh add KEYSTORE NAME)");
    }
    if (!options_.client_id.empty() && options_.client_id != enclave.name) {
      throw std::invalid_argument("client id '" + options_.client_id + "' is not the identity of the security "
                                  "enclave " + enclave.dir + " ('" + enclave.name +
                                  "'): with --security the client id is the certificate's name");
    }
    options_.client_id = enclave.name;
    observer_ = enclave.role == dds::Role::kObserver;
  }
  if (options_.client_id.empty()) options_.client_id = default_client_id();
  check_id_length("client id", options_.client_id);
  trace("client: creating the DDS participant");
  dds::ParticipantOptions po;
  constexpr uint64_t kMiB = 1u << 20;
  if (options_.send_bytes > 0 && options_.send_bytes < kMiB) {
    po.shm_segment_bytes = 0;
  } else if (options_.send_bytes > 0) {
    const uint64_t want = (2 * options_.send_bytes + kMiB + kMiB - 1) / kMiB * kMiB;
    po.shm_segment_bytes = static_cast<uint32_t>(std::min<uint64_t>(want, 256 * kMiB));
  }
  // Servers are counted when discovered (SPDP), before their announcements
  // arrive, so that submit knows how many to wait for.
  // A client that dies is dropped by the servers within 8 s (announcing
  // every 2 s): its jobs are then orphans (asered --orphan-grace).
  po.security = options_.security;
  po.lease_s = 8;
  po.announce_s = 2;
  po.on_peer = [this](const std::string& guid, const std::string& user_data, dds::PeerEvent event) {
    const bool alive = event == dds::PeerEvent::kDiscovered;
    if (user_data != dds::kServerUserData) return;
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (alive) server_participants_.insert(guid);
      else server_participants_.erase(guid);
    }
    cv_.notify_all();
  };
  participant_ = std::make_unique<dds::Participant>(options_.domain, options_.profile,
                                                    "ase-client " + options_.client_id, po);
  trace("participant created");
  // Requests, cancels and models in this client's own partition: the server
  // takes a sample as client X's only from a writer in X's partition.
  const std::string own = dds::client_partition(options_.client_id);
  if (!observer_) {
    request_writer_ = participant_->writer(dds::kTopicRequest, nullptr, 1, own);
    cancel_writer_ = participant_->writer(dds::kTopicCancel, nullptr, 1, own);
    model_writer_ = participant_->writer(dds::kTopicModel, nullptr, 1, own);
  }
  status_listener_ = std::make_unique<dds::TakeAllListener<ase_wire::JobStatus>>(
      [this](ase_wire::JobStatus&& s, const fdds::SampleInfo&) { on_status(s); });
  result_listener_ = std::make_unique<dds::TakeAllListener<ase_wire::JobResult>>(
      [this](ase_wire::JobResult&& r, const fdds::SampleInfo&) { on_result(std::move(r)); });
  server_listener_ = std::make_unique<dds::TakeAllListener<ase_wire::ServerAnnouncement>>(
      [this](ase_wire::ServerAnnouncement&& a, const fdds::SampleInfo& info) {
        {
          // One writer per server id, the latest: a server restarted under
          // its id (its journal) announces from a new writer, and the old
          // one's liveliness, lost seconds later, must not mark it gone.
          std::lock_guard<std::mutex> lock(mu_);
          const std::string id = wire::text(a.server_id());
          for (auto it = server_writers_.begin(); it != server_writers_.end();) {
            if (it->second == id && it->first != info.publication_handle) it = server_writers_.erase(it);
            else ++it;
          }
          server_writers_[info.publication_handle] = id;
        }
        on_server(a, info.instance_state == fdds::ALIVE_INSTANCE_STATE);
      },
      // A server's announcement writer lost its liveliness (killed: its
      // lease ran out) or its match (it stopped).
      [this](const fdds::InstanceHandle_t& writer, bool alive) {
        if (alive) return;  // its next announcement says so
        std::string id;
        {
          std::lock_guard<std::mutex> lock(mu_);
          const auto it = server_writers_.find(writer);
          if (it == server_writers_.end()) return;
          id = it->second;
          server_writers_.erase(it);
        }
        ase_wire::ServerAnnouncement gone;
        gone.server_id(id);
        on_server(gone, false);
      });
  // Statuses and results come in this client's own partition only
  // (dds::client_partition): a newcomer receives its own retained ones, not
  // every client's. An observer has none (it lists every analyst's jobs).
  if (!observer_) {
    status_reader_ = participant_->reader(dds::kTopicStatus, status_listener_.get(), own);
    participant_->reader(dds::kTopicResult, result_listener_.get(), own, /*history=*/!options_.new_results_only);
    history_reader_ = !options_.new_results_only;
  }
  participant_->reader(dds::kTopicServer, server_listener_.get());
  trace("readers and writers created");
}

Client::~Client() {
  trace("deleting the participant");
  participant_->shutdown();
  trace("participant deleted");
}

namespace {
// Keeps the newest status under `key`; a terminal state is never overwritten
// by an older (non-terminal) sample.
void keep_newest(std::map<std::string, ase_wire::JobStatus>& statuses, const std::string& key,
                 const ase_wire::JobStatus& s) {
  auto it = statuses.find(key);
  if (it != statuses.end() && wire::is_terminal(it->second.state()) && !wire::is_terminal(s.state())) return;
  statuses[key] = s;
}
}  // namespace

void Client::on_status(const ase_wire::JobStatus& s) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    const auto assigned = job_server_.find(wire::text(s.job_id()));
    if (assigned != job_server_.end() && assigned->second != wire::text(s.server_id())) return;  // handed over
    keep_newest(status_, wire::text(s.job_id()), s);
    last_status_at_ = Clock::now();
  }
  trace("*first job status received");
  cv_.notify_all();
}

void Client::on_result(ase_wire::JobResult&& r) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    const auto assigned = job_server_.find(wire::text(r.job_id()));
    if (assigned != job_server_.end() && assigned->second != wire::text(r.server_id())) return;  // handed over
    JobOutcome o;
    o.job_id = wire::text(r.job_id());
    o.server_id = wire::text(r.server_id());
    o.state = r.state();
    o.message = wire::text(r.message());
    o.document = std::move(r.document());
    results_[o.job_id] = std::move(o);
  }
  trace("*first job result received");
  cv_.notify_all();
}

void Client::on_server(const ase_wire::ServerAnnouncement& a, bool alive) {
  std::lock_guard<std::mutex> lock(mu_);
  if (!alive || !a.accepting()) {
    servers_.erase(wire::text(a.server_id()));
    if (!alive) gone_[wire::text(a.server_id())] = Clock::now();
    cv_.notify_all();
    return;
  }
  gone_.erase(wire::text(a.server_id()));
  ServerInfo s;
  s.id = wire::text(a.server_id());
  s.version = wire::text(a.version());
  s.workers = static_cast<int>(a.workers());
  s.queue_depth = static_cast<int>(a.queue_depth());
  s.queue_capacity = static_cast<int>(a.queue_capacity());
  s.running = static_cast<int>(a.running());
  s.jobs_done = a.jobs_done();
  s.accepting = a.accepting();
  s.capabilities = a.capabilities();
  servers_[s.id] = {s, Clock::now()};
  trace("*first server announcement received");
  cv_.notify_all();
}

std::vector<ServerInfo> Client::servers(std::chrono::milliseconds wait) {
  std::unique_lock<std::mutex> lock(mu_);
  // Until the first server is heard from (or `wait` passes), then a little
  // longer to hear from the others.
  if (cv_.wait_for(lock, wait, [&] { return !servers_.empty(); })) {
    // Until every server discovered has announced, at most 400 ms more.
    cv_.wait_for(lock, std::chrono::milliseconds(400),
                 [&] { return live_servers_locked().size() >= server_participants_.size(); });
  }
  return live_servers_locked();
}

std::vector<ServerInfo> Client::live_servers_locked() const {
  std::vector<ServerInfo> out;
  const auto now = Clock::now();
  for (const auto& [id, entry] : servers_)
    if (now - entry.second < std::chrono::seconds(5)) out.push_back(entry.first);
  return out;
}

namespace {

// Writes a model sample and waits until every matched server acknowledged it
// (reliable), so a job submitted next finds the model in the server's cache.
std::string publish_sample(eprosima::fastdds::dds::DataWriter* writer, const std::string& model_id,
                           const std::string& hash, const std::string& client_id,
                           ase_wire::StateSpaceData&& data, const AseModel* ase) {
  check_id_length("model id", model_id);
  ase_wire::ModelSample m;
  m.model_id(model_id);
  m.content_hash(hash);
  m.client_id(client_id);
  m.model(std::move(data));
  if (ase != nullptr) {
    m.is_ase(true);
    m.ase(wire::to_wire(*ase));
  }
  if (!dds::write_checked(writer, &m, "publish_model " + wire::text(m.model_id()), dds::WriteImportance::kMustArrive)) {
    throw std::runtime_error("publish_model: the DDS write of model " + wire::text(m.model_id()) + " failed");
  }
  writer->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(30, 0));
  return model_id;
}

}  // namespace

void Client::require_writer(const char* what) const {
  if (observer_) {
    throw std::invalid_argument(std::string(what) + ": '" + options_.client_id +
                                "' is an observer (its permissions let it list jobs, not submit, cancel or publish)");
  }
}

fdds::DataWriter* Client::ready_model_writer() {
  require_writer("publish");
  // Written once every discovered server has matched the model writer, so
  // that publish_sample's acknowledgment wait covers them all.
  wait_matched(model_writer_, std::chrono::seconds(2));
  return model_writer_;
}

std::string Client::publish_model(const StateSpace& sys, std::string model_id) {
  sys.validate("publish_model");
  const std::string hash = wire::content_hash(sys);
  if (model_id.empty()) model_id = (sys.name.empty() ? "model" : sys.name) + "-" + hash;
  return publish_sample(ready_model_writer(), model_id, hash, options_.client_id, wire::to_wire(sys), nullptr);
}

std::string Client::publish_model(const SparseDescriptorModel& model, std::string model_id) {
  model.validate("publish_model");
  const std::string hash = wire::content_hash(model);
  if (model_id.empty()) model_id = (model.name.empty() ? "sparse" : model.name) + "-" + hash;
  return publish_sample(ready_model_writer(), model_id, hash, options_.client_id, wire::to_wire(model), nullptr);
}

std::string Client::publish_model(const AseModel& model, std::string model_id) {
  model.validate("publish_model");
  const std::string hash = wire::content_hash(model);
  if (model_id.empty()) model_id = (model.name.empty() ? "ase" : model.name) + "-" + hash;
  return publish_sample(ready_model_writer(), model_id, hash, options_.client_id, wire::to_wire(assemble(model)), &model);
}

uint64_t wire_bytes(const StateSpace& sys) {
  return 1024 + 8 * uint64_t(sys.A.size() + sys.B.size() + sys.C.size() + sys.D.size()) + 4 * uint64_t(sys.n());
}

uint64_t wire_bytes(const SparseDescriptorModel& model) {
  // Triplets: two 4-byte indices and a double per nonzero.
  return 1024 + 16 * uint64_t(model.A.nonZeros() + model.E.nonZeros()) +
         8 * uint64_t(model.B.size() + model.C.size() + model.D.size()) + 4 * uint64_t(model.n());
}

uint64_t wire_bytes(const AseModel& model) {
  return ase_wire::AseModelData::getCdrSerializedSize(wire::to_wire(model));
}

uint64_t wire_bytes(const JobSpec& spec) {
  uint64_t bytes = 64 * 1024;  // ids, parameters, alphas
  if (spec.model) bytes += wire_bytes(*spec.model);
  if (spec.sparse) bytes += wire_bytes(*spec.sparse);
  if (spec.ase) bytes += wire_bytes(*spec.ase);
  return bytes;
}

ase_wire::JobRequest job_request(const JobSpec& spec, const std::string& job_id, const std::string& client_id,
                                 const std::string& target) {
  ase_wire::JobRequest r;
  r.job_id(job_id);
  r.client_id(client_id);
  r.target_server(target);
  r.kind(spec.kind);
  check_id_length("model id", spec.model_id);
  check_id_length("target server", target);
  r.model_id(spec.model_id);
  if (spec.model && spec.sparse) throw std::invalid_argument("submit: give a dense or a sparse model, not both");
  r.has_inline_model(spec.model.has_value() || spec.sparse.has_value());
  if (spec.model) r.inline_model(wire::to_wire(*spec.model));
  if (spec.sparse) r.inline_model(wire::to_wire(*spec.sparse));
  r.has_inline_ase(spec.ase.has_value());
  if (spec.ase) r.inline_ase(wire::to_wire(*spec.ase));
  r.analyze(wire::to_wire(spec.analyze));
  r.synthesize(wire::to_wire(spec.synthesize));
  r.reduce(wire::to_wire(spec.reduce));
  r.sweep(wire::to_wire(spec.sweep));
  r.time_limit_s(spec.time_limit_s);
  return r;
}

std::string Client::submit(const JobSpec& spec, std::chrono::milliseconds server_timeout) {
  require_writer("submit");
  std::string target = options_.server;
  if (!target.empty()) {
    // A named server must be live: a request addressed to a dead one would
    // wait unanswered (no other server takes it).
    std::unique_lock<std::mutex> lock(mu_);
    auto live = [&] {
      const auto it = servers_.find(target);
      return it != servers_.end() && Clock::now() - it->second.second < std::chrono::seconds(5);
    };
    if (!cv_.wait_for(lock, server_timeout, live)) {
      std::string names;
      for (const auto& [id, entry] : servers_)
        if (Clock::now() - entry.second < std::chrono::seconds(5)) names += (names.empty() ? "" : ", ") + id;
      throw std::runtime_error("target server '" + target + "' is not live on domain " +
                               std::to_string(options_.domain) + " (live servers: " +
                               (names.empty() ? "none" : names) + ")");
    }
  } else {
    // The least loaded live server that runs this kind of job.
    std::unique_lock<std::mutex> lock(mu_);
    const std::string kind = wire::to_string(spec.kind);
    auto pick = [&] { return least_loaded_locked(kind, ""); };
    cv_.wait_for(lock, server_timeout, [&] { return !pick().empty(); });
    if (!pick().empty()) {
      // Several servers answer a newcomer within a few ms of each other
      // (tens of ms when one of them saturates this 2-core machine): choose
      // once every server discovered has announced its load, waiting at most
      // 100 ms for the others after the first. One server: no wait.
      cv_.wait_for(lock, std::chrono::milliseconds(100),
                   [&] { return live_servers_locked().size() >= server_participants_.size(); });
    }
    target = pick();
    ++counter_;
    if (!target.empty()) {
      const std::string what = "chose server " + target + " (load " +
                               std::to_string(servers_[target].first.load()) + "; " +
                               std::to_string(live_servers_locked().size()) + " of " +
                               std::to_string(server_participants_.size()) + " discovered servers announced)";
      trace(what.c_str());
    }
    if (target.empty()) {
      throw std::runtime_error("no asered server for '" + kind + "' jobs answered within " +
                               std::to_string(server_timeout.count() / 1000.0) +
                               " s on domain " + std::to_string(options_.domain) +
                               " (is one running? see `asered --help`)");
    }
  }
  const std::string job_id = new_job_id();
  ase_wire::JobRequest r = job_request(spec, job_id, options_.client_id, target);
  {
    std::lock_guard<std::mutex> lock(mu_);
    job_server_[job_id] = target;
    if (options_.failover) submitted_[job_id] = r;
  }
  if (!dds::write_checked(request_writer_, &r, "submit " + job_id, dds::WriteImportance::kMustArrive)) {
    throw std::runtime_error("submit: the DDS write of job " + job_id + " failed");
  }
  trace("job request written");
  return job_id;
}

std::string Client::least_loaded_locked(const std::string& kind, const std::string& exclude) const {
  // Least announced load; ties (announcements are periodic, so loads are
  // often equal between them) are broken round-robin by this client's
  // submission counter, which starts at random, so a burst of jobs spreads
  // over the servers.
  std::vector<const ServerInfo*> best;
  for (const auto& [id, entry] : servers_) {
    const ServerInfo& s = entry.first;
    bool capable = false;
    for (const auto& c : s.capabilities) capable |= (c == kind);
    if (!capable || id == exclude || Clock::now() - entry.second > std::chrono::seconds(5)) continue;
    if (best.empty() || s.load() < best.front()->load() - 1e-12) best = {&s};
    else if (std::abs(s.load() - best.front()->load()) <= 1e-12) best.push_back(&s);
  }
  return best.empty() ? std::string() : best[counter_ % best.size()]->id;
}

std::optional<JobOutcome> Client::watch_server(const std::string& job_id, std::unique_lock<std::mutex>& lock,
                                               std::optional<std::string>& gone_notice) {
  const auto assigned = job_server_.find(job_id);
  if (assigned == job_server_.end()) return std::nullopt;
  const std::string server = assigned->second;
  const auto st = status_.find(job_id);
  if (st != status_.end() && wire::is_terminal(st->second.state())) return std::nullopt;
  auto say = [&](const std::string& what) {
    if (!options_.notice) return;
    lock.unlock();
    options_.notice(what);
    lock.lock();
  };
  const auto gone = gone_.find(server);
  if (gone == gone_.end()) {
    if (gone_notice) {
      gone_notice.reset();
      say("asered " + server + " is back; waiting for job " + job_id);
    }
    return std::nullopt;
  }
  const auto since = gone->second;
  if (!gone_notice) {
    std::string where = "not yet started";
    if (st != status_.end()) {
      std::ostringstream w;
      w << wire::to_string(st->second.state());
      if (st->second.state() == ase_wire::JOB_RUNNING) w << " at " << int(100 * st->second.progress() + 0.5) << "%";
      where = w.str();
    }
    gone_notice = "asered " + server + " is gone; job " + job_id + " was " + where;
    const auto wait_s = std::chrono::duration<double>(options_.wait_for_restart).count();
    std::ostringstream what;
    what << *gone_notice
         << (options_.failover ? "; moving it to another server"
                               : "; waiting up to " + std::to_string(int(wait_s + 0.5)) +
                                     " s for it to restart (--wait-for-restart; --failover moves the job)");
    say(what.str());
  }
  if (options_.failover) {
    const auto req = submitted_.find(job_id);
    const std::string kind = req != submitted_.end() ? wire::to_string(req->second.kind()) : "";
    const std::string next = kind.empty() ? "" : least_loaded_locked(kind, server);
    if (!next.empty()) {
      // Same id: a server that already knows it answers with its state.
      ase_wire::JobRequest r = req->second;
      r.target_server(next);
      req->second = r;
      job_server_[job_id] = next;
      status_.erase(job_id);
      gone_notice.reset();
      lock.unlock();
      const bool written = dds::write_checked(request_writer_, &r, "failover " + job_id, dds::WriteImportance::kMustArrive);
      if (options_.notice) {
        options_.notice(written ? "job " + job_id + " submitted again to asered " + next
                                : "job " + job_id + ": the DDS write to asered " + next + " failed");
      }
      lock.lock();
      return std::nullopt;
    }
  }
  if (Clock::now() - since >= options_.wait_for_restart) {
    JobOutcome o;
    o.job_id = job_id;
    o.server_id = server;
    o.state = st != status_.end() ? st->second.state() : ase_wire::JOB_QUEUED;
    o.server_lost = true;
    const auto wait_s = std::chrono::duration<double>(options_.wait_for_restart).count();
    std::ostringstream m;
    m << *gone_notice << ", and it did not come back within " << wait_s << " s"
      << (options_.failover ? " (and no other live server takes the job)" : "")
      << "; if it restarts with its journal the job still ends there: ase-client result " << job_id;
    o.message = m.str();
    return o;
  }
  return std::nullopt;
}

std::optional<JobOutcome> Client::wait(const std::string& job_id, std::chrono::milliseconds timeout,
                                       const std::function<void(double, const std::string&)>& progress) {
  const auto until = Clock::now() + timeout;
  std::unique_lock<std::mutex> lock(mu_);
  uint64_t seen_seq = 0;
  std::optional<Clock::time_point> terminal_since;  // a terminal status, no result yet
  std::optional<std::string> gone_notice;           // the job's server is gone (what was said)
  for (;;) {
    // forget_request writes (an unregister): never under mu_, since a
    // same-process server's listener may run on this thread and a status
    // for this client would then wait for mu_ (a deadlock, seen with four
    // clients and a server in one process).
    auto r = results_.find(job_id);
    if (r != results_.end()) {
      JobOutcome out = r->second;
      lock.unlock();
      forget_request(job_id);
      return out;
    }
    auto s = status_.find(job_id);
    if (s != status_.end()) {
      const ase_wire::JobStatus st = s->second;
      if (st.state() == ase_wire::JOB_REJECTED) {
        JobOutcome o;
        o.job_id = job_id;
        o.server_id = wire::text(st.server_id());
        o.state = st.state();
        o.message = wire::text(st.message());
        lock.unlock();
        forget_request(job_id);
        return o;
      }
      if (wire::is_terminal(st.state()) && !history_reader_) {
        if (!terminal_since) terminal_since = Clock::now();
        if (Clock::now() - *terminal_since >= std::chrono::milliseconds(300)) {
          // The result was written before the volatile reader matched: read
          // the retained history once (made with mu_ released, as above).
          history_reader_ = true;
          lock.unlock();
          participant_->reader(dds::kTopicResult, result_listener_.get(), dds::client_partition(options_.client_id));
          trace("result fetched from the retained history");
          lock.lock();
          continue;
        }
      }
      if (progress && st.sequence_number() != seen_seq && st.state() == ase_wire::JOB_RUNNING) {
        seen_seq = st.sequence_number();
        lock.unlock();
        progress(st.progress(), wire::text(st.stage()));
        lock.lock();
        continue;
      }
    }
    if (auto lost = watch_server(job_id, lock, gone_notice)) {
      lock.unlock();
      forget_request(job_id);
      return lost;
    }
    auto wake = terminal_since && !history_reader_
                    ? std::min(until, *terminal_since + std::chrono::milliseconds(300))
                    : until;
    if (job_server_.count(job_id)) wake = std::min(wake, Clock::now() + std::chrono::milliseconds(250));
    if (cv_.wait_until(lock, wake) == std::cv_status::timeout && Clock::now() >= until) {
      auto r2 = results_.find(job_id);
      if (r2 != results_.end()) return r2->second;
      return std::nullopt;
    }
  }
}

std::string new_job_id() {
  // A random (version 4) UUID: 122 random bits from the kernel's generator
  // (std::random_device reads /dev/urandom here), independent of the PID, so
  // ids never collide in practice (birthday bound ~ 2^61 ids).
  std::random_device rd;
  std::array<unsigned char, 16> b;
  for (size_t i = 0; i < b.size(); i += 4) {
    const uint32_t v = rd();
    for (size_t k = 0; k < 4; ++k) b[i + k] = static_cast<unsigned char>(v >> (8 * k));
  }
  b[6] = static_cast<unsigned char>((b[6] & 0x0f) | 0x40);  // version 4
  b[8] = static_cast<unsigned char>((b[8] & 0x3f) | 0x80);  // RFC 4122 variant
  static const char* hex = "0123456789abcdef";
  std::string out;
  for (size_t i = 0; i < b.size(); ++i) {
    if (i == 4 || i == 6 || i == 8 || i == 10) out += '-';
    out += hex[b[i] >> 4];
    out += hex[b[i] & 15];
  }
  return out;
}

void Client::forget_request(const std::string& job_id) {
  if (request_writer_ == nullptr) return;
  ase_wire::JobRequest key;
  key.job_id(job_id);
  key.client_id(options_.client_id);
  // Unregistered by key: DataWriter::lookup_instance is a stub in Fast DDS
  // 2.9 (always HANDLE_NIL). PRECONDITION_NOT_MET: already unregistered.
  request_writer_->unregister_instance(&key, eprosima::fastrtps::rtps::c_InstanceHandle_Unknown);
}

void Client::wait_matched(fdds::DataWriter* writer, std::chrono::milliseconds wait) {
  const auto until = Clock::now() + wait;
  for (;;) {
    size_t servers = 0;
    {
      std::lock_guard<std::mutex> lock(mu_);
      servers = std::max<size_t>(1, server_participants_.size());
    }
    fdds::PublicationMatchedStatus matched;
    writer->get_publication_matched_status(matched);
    if (static_cast<size_t>(matched.current_count) >= servers || Clock::now() >= until) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

void Client::cancel(const std::string& job_id) {
  require_writer("cancel");
  wait_matched(cancel_writer_, std::chrono::seconds(2));
  ase_wire::CancelRequest c;
  c.job_id(job_id);
  c.client_id(options_.client_id);
  if (!dds::write_checked(cancel_writer_, &c, "cancel " + job_id, dds::WriteImportance::kMustArrive)) {
    throw std::runtime_error("cancel: the DDS write for job " + job_id + " failed");
  }
  cancel_writer_->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(2, 0));
}

Client::CancelOutcome Client::cancel_and_wait(const std::string& job_id, std::chrono::milliseconds wait) {
  CancelOutcome out;
  out.status = status(job_id, wait);
  if (!out.status) return out;  // kUnknown
  const auto ended = [](const ase_wire::JobStatus& st) {
    return st.state() == ase_wire::JOB_CANCELLED ? CancelOutcome::Kind::kCancelled
                                                 : CancelOutcome::Kind::kAlreadyEnded;
  };
  if (wire::is_terminal(out.status->state())) {
    out.kind = ended(*out.status);
    return out;
  }
  cancel(job_id);
  std::unique_lock<std::mutex> lock(mu_);
  cv_.wait_for(lock, wait, [&] { return wire::is_terminal(status_[job_id].state()); });
  out.status = status_[job_id];
  out.kind = wire::is_terminal(out.status->state()) ? ended(*out.status) : CancelOutcome::Kind::kStillRunning;
  return out;
}

void Client::settle_history(fdds::DataReader* reader, std::chrono::milliseconds wait) {
  // The retained statuses arrive after the reader has matched each server's
  // status writer; done when it has matched every live server and no status
  // came for 150 ms (bounded by `wait`).
  const auto start = Clock::now();
  const auto quiet = std::chrono::milliseconds(150);
  for (;;) {
    fdds::SubscriptionMatchedStatus matched;
    reader->get_subscription_matched_status(matched);
    const auto now = Clock::now();
    size_t live = 0;
    Clock::time_point last;
    {
      std::lock_guard<std::mutex> lock(mu_);
      live = live_servers_locked().size();
      last = last_status_at_;
    }
    const bool all_matched = static_cast<size_t>(matched.current_count) >= live;
    if ((all_matched && now - start >= quiet && now - last >= quiet) || now - start >= wait) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

std::vector<ase_wire::JobStatus> Client::jobs(bool all, std::chrono::milliseconds wait) {
  if (all && !all_status_listener_) {
    all_status_listener_ = std::make_unique<dds::TakeAllListener<ase_wire::JobStatus>>(
        [this](ase_wire::JobStatus&& s, const fdds::SampleInfo&) {
          std::lock_guard<std::mutex> lock(mu_);
          keep_newest(all_status_, wire::text(s.job_id()) + '\x1f' + wire::text(s.client_id()), s);
          last_status_at_ = Clock::now();
        });
    fdds::DataReader* all_reader =
        participant_->reader(dds::kTopicStatus, all_status_listener_.get(), dds::kAllClientsPartition);
    settle_history(all_reader, wait);
  } else if (!all && !own_history_settled_ && status_reader_ != nullptr) {
    own_history_settled_ = true;
    settle_history(status_reader_, wait);
  }
  std::lock_guard<std::mutex> lock(mu_);
  const std::vector<ServerInfo> live = live_servers_locked();
  std::vector<ase_wire::JobStatus> out;
  const auto on_live = [&](const ase_wire::JobStatus& s) {
    return std::any_of(live.begin(), live.end(),
                       [&](const ServerInfo& i) { return i.id == wire::text(s.server_id()); });
  };
  if (all) {
    for (const auto& [key, s] : all_status_)
      if (on_live(s)) out.push_back(s);
  } else {
    for (const auto& [job, s] : status_)
      if (on_live(s)) out.push_back(s);
  }
  std::sort(out.begin(), out.end(), [](const ase_wire::JobStatus& a, const ase_wire::JobStatus& b) {
    return a.received_unix_s() < b.received_unix_s();
  });
  return out;
}

std::optional<ase_wire::JobStatus> Client::status(const std::string& job_id,
                                                  std::chrono::milliseconds wait) {
  std::unique_lock<std::mutex> lock(mu_);
  cv_.wait_for(lock, wait, [&] { return status_.count(job_id) > 0; });
  auto it = status_.find(job_id);
  if (it == status_.end()) return std::nullopt;
  return it->second;
}

}  // namespace ase
