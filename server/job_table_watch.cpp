// JobTable, part 2 of 3 (job_table.h): what the watchdog asks of the table
// every 100 ms (deadlines, orphans, heartbeats, retention) and the lost
// participants that start orphan clocks. Part 1 (job_table.cpp) holds the
// transitions a request and its worker make; part 3 the recovery.
#include <algorithm>
#include <iostream>
#include <sstream>

#include "job_table.h"
#include "wire/convert.h"
#include "wire/text.h"

namespace ase::server {

std::vector<Publication> JobTable::watch(Clock::time_point now, double grace_s) {
  std::vector<Key> orphaned_queued;
  std::vector<CancelReason> reasons;
  {
    std::lock_guard<std::mutex> lock(mu_);
    for (auto& [key, r] : records_) {
      if (r.state == ase_wire::JOB_RUNNING && r.deadline && now > *r.deadline && !r.cancel->load()) {
        r.cancel_reason = {CancelReason::Kind::kTimeLimit, r.deadline_why, ""};
        r.cancel->store(true);
      }
      if (grace_s <= 0 || !r.orphan_since || wire::is_terminal(r.state)) continue;
      if (std::chrono::duration<double>(now - *r.orphan_since).count() < grace_s) continue;
      std::ostringstream why;
      why << "its client " << r.client_id << " was lost (killed or cut off) and did not come back within "
          << "--orphan-grace " << grace_s << " s";
      r.orphan_since.reset();
      if (r.state == ase_wire::JOB_RUNNING) {
        r.cancel_reason = {CancelReason::Kind::kClient, why.str(), ""};
        r.cancel->store(true);
      } else if (!r.held) {
        orphaned_queued.push_back(key);
        reasons.push_back({CancelReason::Kind::kClient, why.str(), ""});
      }
    }
  }
  std::vector<Publication> out;
  for (size_t i = 0; i < orphaned_queued.size(); ++i) {
    if (auto p = cancel(orphaned_queued[i], reasons[i])) out.push_back(std::move(*p));
  }
  return out;
}

std::vector<Publication> JobTable::heartbeats(Clock::time_point now, Clock::duration period) {
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<Publication> out;
  for (auto& [key, r] : records_) {
    if (r.state != ase_wire::JOB_RUNNING || now - r.published_at < period) continue;
    r.published_at = now;
    Publication p = status_of(r);
    p.heartbeat = true;
    out.push_back(std::move(p));
  }
  return out;
}

size_t JobTable::writer_lost(const std::string& writer_prefix, bool lost, Clock::time_point now) {
  std::lock_guard<std::mutex> lock(mu_);
  size_t jobs = 0;
  for (auto& [key, r] : records_) {
    if (r.request_writer != writer_prefix || wire::is_terminal(r.state)) continue;
    ++jobs;
    if (lost && !r.orphan_since) r.orphan_since = now;
    if (!lost) r.orphan_since.reset();  // back within the grace
  }
  return jobs;
}

std::vector<JobTable::Expired> JobTable::expire(Clock::time_point now) {
  std::vector<Expired> out;
  {
    // Oldest first. A job expires past the server's age limit; past its own
    // analyst's budget (results and their bytes, or refusals and their
    // shorter time), so one analyst's flood ages out only that analyst's
    // jobs; or, as the last resort, past the server's global count or bytes.
    std::lock_guard<std::mutex> lock(mu_);
    auto drop = [&](std::map<Key, Record>::iterator it) {
      const Record& r = it->second;
      finished_bytes_ -= std::min(finished_bytes_, r.bytes);
      count_retained(r, -1);
      out.push_back({r.job_id, r.client_id, r.has_result});
      erase(it);
    };
    // First each analyst's own excess and every job past its age, so that
    // the global limits below see only what the budgets allow.
    std::deque<Key> kept;
    for (const Key& key : finished_) {
      const auto it = records_.find(key);
      if (it == records_.end()) continue;
      const Record& r = it->second;
      const Budget& b = budget_of(r.client_id);
      const Usage& u = usage_[r.client_id];
      const double age = std::chrono::duration<double>(now - r.ended).count();
      const bool own = r.state == ase_wire::JOB_REJECTED
                           ? u.rejections > b.rejections || age > b.rejection_retention_s
                           : u.results > b.results || u.result_bytes > b.result_bytes;
      if (own || age > limits_.retention_s) drop(it);
      else kept.push_back(key);
    }
    // Then the server's global count and bytes, oldest first: the last
    // resort, reached only when many analysts are all near their budgets.
    while (!kept.empty() &&
           (kept.size() > limits_.retention_count || finished_bytes_ > limits_.retention_bytes)) {
      drop(records_.find(kept.front()));
      kept.pop_front();
    }
    finished_.swap(kept);
  }
  // The journal rows go after the lock: nothing reads them until a restart.
  for (const Expired& e : out) {
    if (journal_ == nullptr) break;
    try {
      journal_->forget(e.job_id, e.client_id);
    } catch (const std::exception& ex) {
      log(std::string("journal (retention): ") + ex.what());
    }
  }
  return out;
}

}  // namespace ase::server
