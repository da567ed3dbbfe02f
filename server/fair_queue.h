#pragma once
// A bounded job queue that is fair across clients: one FIFO per client and
// round-robin between clients, so one analyst's 100 queued jobs do not starve
// another analyst's single job (each pop serves the next client in turn).
// A client that joins the line is placed by when it was last served (least
// recently served first): an analyst arriving with one job goes ahead of a
// study that was just served and keeps one point queued per worker, so the
// job starts when the running one ends (tests/service/study_test.sh).

#include <algorithm>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <list>
#include <map>
#include <mutex>
#include <optional>
#include <string>

namespace ase::server {

template <class Job>
class FairQueue {
 public:
  explicit FairQueue(size_t capacity) : capacity_(capacity) {}

  /// False when the queue is full (the caller rejects the job) or closed.
  /// `force`: past the capacity (jobs accepted before a restart).
  bool push(const std::string& client, Job job, bool force = false) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (closed_ || (size_ >= capacity_ && !force)) return false;
      auto& q = per_client_[client];
      if (q.empty()) {
        // The line stays in order of last service (pop sends the client
        // served to the back), so it joins before the first served later.
        const uint64_t mine = last_served(client);
        auto at = std::find_if(rotation_.begin(), rotation_.end(),
                               [&](const std::string& c) { return last_served(c) > mine; });
        rotation_.insert(at, client);
      }
      q.push_back(std::move(job));
      ++size_;
    }
    cv_.notify_one();
    return true;
  }

  /// Blocks until a job is available or the queue is closed (then nullopt).
  std::optional<Job> pop() {
    return pop([](const std::string&) { return true; });
  }
  /// The next job of the first client in turn that `may_take` allows (a
  /// client at its running budget waits its turn); blocks until there is
  /// one, re-asking after every wake(), or until the queue is closed.
  template <class MayTake>
  std::optional<Job> pop(MayTake&& may_take) {
    std::unique_lock<std::mutex> lock(mu_);
    auto next = rotation_.end();
    cv_.wait(lock, [&] {
      for (next = rotation_.begin(); next != rotation_.end(); ++next)
        if (may_take(*next)) return true;
      return closed_;
    });
    if (next == rotation_.end()) return std::nullopt;  // closed
    const std::string client = *next;
    rotation_.erase(next);
    // Bounded memory of who was served when: past kServedMemory clients the
    // ones with nothing queued are forgotten (then they join as new ones).
    if (served_at_.size() >= kServedMemory) {
      for (auto s = served_at_.begin(); s != served_at_.end();) {
        s = per_client_.count(s->first) ? std::next(s) : served_at_.erase(s);
      }
    }
    served_at_[client] = ++served_;
    auto it = per_client_.find(client);
    Job job = std::move(it->second.front());
    it->second.pop_front();
    if (it->second.empty()) per_client_.erase(it);
    else rotation_.push_back(client);  // back of the line
    --size_;
    return job;
  }

  /// Removes every queued job (for shutdown), returning them.
  std::deque<Job> drain() {
    std::lock_guard<std::mutex> lock(mu_);
    std::deque<Job> all;
    for (auto& [c, q] : per_client_)
      for (auto& j : q) all.push_back(std::move(j));
    per_client_.clear();
    rotation_.clear();
    size_ = 0;
    return all;
  }

  /// Something `may_take` depends on changed (a job ended): ask again.
  void wake() {
    { std::lock_guard<std::mutex> lock(mu_); }
    cv_.notify_all();
  }

  void close() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      closed_ = true;
    }
    cv_.notify_all();
  }

  size_t size() const {
    std::lock_guard<std::mutex> lock(mu_);
    return size_;
  }
  size_t capacity() const { return capacity_; }

 private:
  static constexpr size_t kServedMemory = 4096;
  uint64_t last_served(const std::string& client) const {
    const auto it = served_at_.find(client);
    return it == served_at_.end() ? 0 : it->second;
  }

  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::map<std::string, uint64_t> served_at_;  ///< the pop count when each client was last served
  uint64_t served_ = 0;
  std::map<std::string, std::deque<Job>> per_client_;
  std::list<std::string> rotation_;
  size_t size_ = 0;
  size_t capacity_;
  bool closed_ = false;
};

}  // namespace ase::server
