// ase::Client's construction and teardown: its identity (client id, security
// enclave), the DDS participant with its writers and readers, and the status
// and result listeners, which only file what arrives under mu_ and notify
// (the waiting is in wait.cpp). Also trace_point and the helpers the client's
// files share (client_internal.h). Calls dds/ (participant, security) and wire/.
#include "wire/text.h"
#include "client.h"
#include "client_internal.h"

#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <set>
#include <stdexcept>

#include "dds/dds_support.h"
#include "dds/security.h"
#include "wire/convert.h"

namespace ase {

namespace fdds = eprosima::fastdds::dds;
using Clock = std::chrono::steady_clock;
using client_detail::check_id_length;
using client_detail::keep_newest;
using client_detail::trace;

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

namespace client_detail {

void check_id_length(const char* what, const std::string& id) {
  if (id.size() > MAX_ID_LENGTH) {
    throw std::invalid_argument(std::string(what) + " of " + std::to_string(id.size()) + " characters: at most " +
                                std::to_string(MAX_ID_LENGTH) + " (idl/ase.idl MAX_ID_LENGTH)");
  }
}

void keep_newest(std::map<std::string, ase_wire::JobStatus>& statuses, const std::string& key,
                 const ase_wire::JobStatus& s) {
  auto it = statuses.find(key);
  if (it != statuses.end() && wire::is_terminal(it->second.state()) && !wire::is_terminal(s.state())) return;
  statuses[key] = s;
}

}  // namespace client_detail

namespace {

std::string default_client_id() {
  const char* user = std::getenv("USER");
  char host[256] = {0};
  gethostname(host, sizeof host - 1);
  return std::string(user ? user : "analyst") + "@" + host;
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
        // A sample with data was just written by a live writer: the server
        // is alive whatever the instance's state says at take time (after a
        // restart under the same id the instance can still show the dead
        // writer's NOT_ALIVE_NO_WRITERS). A stop says so by accepting = false.
        (void)info;
        on_server(a, true);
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

void Client::require_writer(const char* what) const {
  if (observer_) {
    throw std::invalid_argument(std::string(what) + ": '" + options_.client_id +
                                "' is an observer (its permissions let it list jobs, not submit, cancel or publish)");
  }
}

}  // namespace ase
