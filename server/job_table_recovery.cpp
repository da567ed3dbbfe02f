// JobTable, part 3 of 3 (job_table.h): the journal read back into records,
// held jobs and their release. Uses the table's private helpers (make,
// erase, status_of, remember_owner) and the journal.
#include <algorithm>
#include <iostream>
#include <sstream>

#include "job_table.h"
#include "wire/convert.h"
#include "wire/text.h"

namespace ase::server {

std::vector<Publication> JobTable::recover(std::vector<JobJournal::Entry> entries, Clock::time_point now,
                                           double now_unix, size_t* held, size_t* interrupted,
                                           size_t* handed_over) {
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<Publication> out;
  // Ages within [0, 10 years]: a journal's time far from now (a clock set
  // wrong, or a damaged row: fuzz_journal found 3.5e246 s) overflowed the
  // steady clock's 64-bit nanoseconds in the conversion (UBSan). Such a job
  // ended long ago and expires at once; NaN counts as now.
  auto age_of = [&](double unix_s) {
    constexpr double kLongAgo = 10 * 365.25 * 86400;
    const double age = now_unix - unix_s;
    return std::chrono::duration_cast<Clock::duration>(
        std::chrono::duration<double>(age > 0 ? std::min(age, kLongAgo) : 0.0));
  };
  for (JobJournal::Entry& e : entries) {
    remember_owner(e.job_id, e.client_id);
    if (!e.handed_over_to.empty()) {
      ++*handed_over;  // known, never run, never published
      continue;
    }
    Record& r = make({e.job_id, e.client_id});
    r.job_id = e.job_id;
    r.client_id = e.client_id;
    r.kind = e.kind;
    r.model = e.model;
    if (e.has_request) r.study_id = wire::text(e.request.study_id());
    r.received_unix = e.received_unix_s;
    r.received = now - age_of(e.received_unix_s);
    r.recovered = true;
    r.cancel = std::make_shared<std::atomic<bool>>(false);
    if (wire::is_terminal(e.state)) {
      // Published again as it was; the retention clock runs on from its end.
      r.state = e.state;
      r.message = e.message;
      r.ended = now - age_of(e.updated_unix_s);
      r.bytes = e.bytes;
      r.has_result = e.has_result;
      r.version = 1;
      finished_.push_back({e.job_id, e.client_id});
      finished_bytes_ += e.bytes;
      count_retained(r, +1);
      Publication p = status_of(r);
      if (e.has_result) p.result = std::make_shared<const ase_wire::JobResult>(std::move(e.result));
      out.push_back(std::move(p));
      continue;
    }
    if (!e.has_request) {  // not written by this version
      erase(records_.find({e.job_id, e.client_id}));
      continue;
    }
    // Queued or running when the server stopped: held, then queued again. A
    // running job runs again from the start: every job kind is a pure
    // function of its request, so a second run gives the first one's result.
    r.request = std::make_shared<const ase_wire::JobRequest>(std::move(e.request));
    r.state = ase_wire::JOB_QUEUED;
    r.stage = "queued";
    r.held = true;
    set_live(r, Record::Live::kQueued);
    r.interrupted = e.state == ase_wire::JOB_RUNNING;
    r.version = 1;
    ++*held;
    if (r.interrupted) ++*interrupted;
  }
  return out;
}

std::vector<std::pair<JobTable::Key, Publication>> JobTable::release_held() {
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<std::pair<Key, Publication>> out;
  for (auto& [key, r] : records_) {
    if (!r.held || r.state != ase_wire::JOB_QUEUED) continue;
    r.held = false;
    if (r.interrupted) {
      r.message = "server " + server_id_ + " restarted during the job; it runs again from the start";
      if (journal_ != nullptr) {
        try {
          journal_->queued(*r.request, r.model, r.received_unix);
        } catch (const std::exception& e) {
          log(std::string("journal (requeue): ") + e.what());
        }
      }
    }
    ++r.version;
    out.emplace_back(key, status_of(r));
  }
  std::sort(out.begin(), out.end(), [this](const auto& a, const auto& b) {
    return records_.at(a.first).received_unix < records_.at(b.first).received_unix;
  });
  return out;
}

bool JobTable::is_held(const std::string& job_id, const std::string& client_id) {
  std::lock_guard<std::mutex> lock(mu_);
  const Record* r = find({job_id, client_id});
  return r != nullptr && r->held;
}

}  // namespace ase::server
