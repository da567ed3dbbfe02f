// What the client knows of the servers: their announcements (and loss of
// liveliness), the live ones, the least loaded for a job kind, and waiting
// until a writer has matched every server discovered. State under mu_; calls
// dds/ (matched counts) and wire/.
#include "wire/text.h"
#include "client.h"
#include "client_internal.h"

#include <algorithm>
#include <cmath>
#include <thread>

#include "dds/dds_support.h"
#include "wire/convert.h"

namespace ase {

namespace fdds = eprosima::fastdds::dds;
using Clock = std::chrono::steady_clock;
using client_detail::trace;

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
  s.budget = a.budget();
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

}  // namespace ase
