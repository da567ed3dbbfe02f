#include "recovery.h"

#include <chrono>
#include <iostream>
#include <sstream>

#include "wire/text.h"

namespace ase::server {

using Clock = std::chrono::steady_clock;

Recovery::Recovery(std::string server_id, dds::Participant& participant, JobTable& table, Publisher& publisher,
                   FairQueue<JobTable::Key>& queue)
    : id_(std::move(server_id)), participant_(participant), table_(table), publisher_(publisher), queue_(queue) {}

Recovery::~Recovery() { stop(); }

std::string Recovery::replay(JobJournal& journal, ModelCache& models) {
  const auto started = Clock::now();
  std::vector<JobJournal::Entry> entries = journal.load();
  const size_t model_count = models.restore();
  const auto loaded = Clock::now();
  const double now_unix =
      std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  size_t held = 0, interrupted = 0, handed_over = 0;
  const std::vector<Publication> terminal =
      table_.recover(std::move(entries), Clock::now(), now_unix, &held, &interrupted, &handed_over);
  publisher_.publish(terminal);
  held_ = held;
  std::ostringstream note;
  const auto ms = [](Clock::duration d) {
    return static_cast<long>(std::chrono::duration<double, std::milli>(d).count());
  };
  note << "journal " << journal.path() << ": " << terminal.size() << " finished jobs published again, "
       << (held - interrupted) << " queued jobs queued again, " << interrupted << " interrupted jobs to run again"
       << " (read in " << ms(loaded - started) << " ms, published in " << ms(Clock::now() - loaded) << " ms); "
       << handed_over << " handed over to other servers earlier, " << model_count << " published models restored";
  return note.str();
}

void Recovery::start(double hold_s) {
  if (held_ == 0) return;
  listener_ = std::make_unique<dds::TakeAllListener<ase_wire::JobStatus>>(
      [this](ase_wire::JobStatus&& s, const eprosima::fastdds::dds::SampleInfo&) {
        const std::string server = wire::text(s.server_id());
        if (server.empty() || server == id_) return;
        {
          std::lock_guard<std::mutex> lock(mu_);
          heard_.emplace_back(wire::text(s.job_id()), wire::text(s.client_id()), server);
        }
        cv_.notify_all();
      });
  // Every client's statuses, retained ones included (transient-local): a
  // server that has one of our held jobs says so at once.
  reader_ = participant_.reader(dds::kTopicStatus, listener_.get(), dds::kAllClientsPartition);
  thread_ = std::thread([this, hold_s] { loop(hold_s); });
}

void Recovery::loop(double hold_s) {
  const auto until = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(hold_s));
  std::unique_lock<std::mutex> lock(mu_);
  for (;;) {
    cv_.wait_until(lock, until, [this] { return stop_ || !heard_.empty(); });
    while (!heard_.empty()) {
      auto [job, client, server] = heard_.front();
      heard_.pop_front();
      lock.unlock();
      // Held jobs never published anything: the hand-over is silent.
      if (table_.is_held(job, client)) {
        if (auto p = table_.hand_over(job, client, server)) publisher_.publish(*p);
      }
      lock.lock();
    }
    if (stop_) return;
    if (Clock::now() >= until) break;
  }
  lock.unlock();
  release();
}

void Recovery::release() {
  // No more statuses of other servers: the reader goes (every status of the
  // domain would otherwise reach this server for its whole life).
  if (reader_ != nullptr) participant_.delete_reader(reader_);
  reader_ = nullptr;
  size_t queued = 0;
  for (auto& [key, status] : table_.release_held()) {
    publisher_.publish(status);
    // Accepted before the restart: never refused for a full queue now.
    queue_.push(key.second, key, /*force=*/true);
    ++queued;
  }
  std::cerr << "asered " << id_ << ": recovery: " << queued << " held jobs queued again, "
            << (held_ - queued) << " handed over to the servers that have them\n";
}

void Recovery::stop() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
  if (reader_ != nullptr) participant_.delete_reader(reader_);
  reader_ = nullptr;
}

}  // namespace ase::server
