#include "peers.h"

#include <algorithm>

#include "wire/text.h"

namespace ase::server {

namespace {
constexpr const char* kVersion = "0.2.0";
}

Peers::Peers(dds::Participant& participant, std::string server_id, double announce_period_s)
    : participant_(participant), id_(std::move(server_id)), period_s_(announce_period_s) {
  writer_ = participant_.writer(dds::kTopicServer);
  peers_[id_] = Clock::now();
}

Peers::~Peers() { stop(); }

void Peers::start(std::function<Load()> load) {
  load_ = std::move(load);
  announce(load_());
  thread_ = std::thread([this] {
    std::unique_lock<std::mutex> lock(thread_mu_);
    const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(period_s_));
    while (!thread_cv_.wait_for(lock, period, [this] { return stop_; })) {
      lock.unlock();
      announce(load_());
      lock.lock();
    }
  });
}

void Peers::stop() {
  {
    std::lock_guard<std::mutex> lock(thread_mu_);
    if (stop_) return;
    stop_ = true;
  }
  thread_cv_.notify_all();
  if (thread_.joinable()) thread_.join();
  if (load_) {
    Load last = load_();
    last.accepting = false;
    announce(last);
  }
}

void Peers::announce(const Load& load) {
  ase_wire::ServerAnnouncement a;
  a.server_id(id_);
  a.version(kVersion);
  a.workers(load.workers);
  a.queue_depth(load.queue_depth);
  a.queue_capacity(load.queue_capacity);
  a.running(load.running);
  a.jobs_done(load.jobs_done);
  a.capabilities({"sweep", "reduce", "analyze", "synthesize", "sparse", "study", "study-point"});
  a.accepting(load.accepting);
  a.budget(load.budget);
  {
    // This server is live to itself whether or not its own samples come back.
    std::lock_guard<std::mutex> lock(mu_);
    peers_[id_] = Clock::now();
    loads_[id_] = Live{id_, load.workers, load.queue_depth, load.running, load.accepting, true};
  }
  // A write asserts this writer's MANUAL_BY_TOPIC liveliness.
  dds::write_checked(writer_, &a, "asered " + id_ + ": announcement", dds::WriteImportance::kBestEffort);
}

void Peers::heard(const ase_wire::ServerAnnouncement& a, bool alive) {
  std::lock_guard<std::mutex> lock(mu_);
  const std::string id = wire::text(a.server_id());
  if (alive) {
    peers_[id] = Clock::now();
    Live& l = loads_[id];
    l.id = id;
    l.workers = a.workers();
    l.queue_depth = a.queue_depth();
    l.running = a.running();
    l.accepting = a.accepting();
    l.study_points = std::find(a.capabilities().begin(), a.capabilities().end(), "study-point") != a.capabilities().end();
  } else if (id != id_) {
    peers_.erase(id);
    loads_.erase(id);
  }
}

std::vector<Peers::Live> Peers::live() {
  std::lock_guard<std::mutex> lock(mu_);
  const auto now = Clock::now();
  const auto fresh = std::chrono::duration<double>(3 * period_s_ + 1.0);
  std::vector<Live> out;
  for (const auto& [peer, seen] : peers_) {
    if (now - seen >= fresh) continue;
    const auto it = loads_.find(peer);
    if (it != loads_.end()) out.push_back(it->second);
  }
  return out;
}

bool Peers::should_take(const ase_wire::JobRequest& r) {
  const std::string target = wire::text(r.target_server());
  // A named target alone takes a request: servers may see each other's
  // announcements late, and two answers to one job would collide. The
  // client checks that its target is live before it submits.
  if (!target.empty()) return target == id_;
  std::lock_guard<std::mutex> lock(mu_);
  const auto now = Clock::now();
  const auto fresh = std::chrono::duration<double>(3 * period_s_ + 1.0);
  for (const auto& [peer, seen] : peers_) {
    if (peer < id_ && now - seen < fresh) return false;  // the smallest live id takes it
  }
  return true;
}

size_t Peers::others_alive() {
  std::lock_guard<std::mutex> lock(mu_);
  const auto now = Clock::now();
  const auto fresh = std::chrono::duration<double>(3 * period_s_ + 1.0);
  size_t n = 0;
  for (const auto& [peer, seen] : peers_)
    if (peer != id_ && now - seen < fresh) ++n;
  return n;
}

void Peers::flush() { writer_->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(1, 0)); }

}  // namespace ase::server
