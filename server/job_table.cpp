#include "job_table.h"

#include <algorithm>
#include <iostream>
#include <sstream>

#include "state_dir.h"
#include "wire/convert.h"
#include "wire/text.h"

namespace ase::server {

namespace {

// What a job's statuses name as its model.
std::string status_model(const ase_wire::JobRequest& r) {
  return !wire::text(r.model_id()).empty() ? wire::text(r.model_id())
         : r.has_inline_ase()              ? wire::text(r.inline_ase().name())
         : r.has_inline_model()            ? wire::text(r.inline_model().name())
                                           : std::string();
}

constexpr uint64_t kStatusBytes = sizeof(ase_wire::JobStatus);

// A result with no numbers: who, what and how it ended.
std::shared_ptr<ase_wire::JobResult> bare_result(const std::string& job_id, const std::string& client_id,
                                                 const std::string& server_id, ase_wire::JobKind kind,
                                                 ase_wire::JobState state, const std::string& message) {
  auto r = std::make_shared<ase_wire::JobResult>();
  r->job_id(job_id);
  r->client_id(client_id);
  r->server_id(server_id);
  r->kind(kind);
  r->state(state);
  r->message(message);
  return r;
}

}  // namespace

JobTable::JobTable(std::string server_id, JobJournal* journal, SpaceReserve* reserve, Limits limits,
                   const Budgets* budgets)
    : server_id_(std::move(server_id)), journal_(journal), reserve_(reserve), limits_(limits), budgets_(budgets) {}

const Budget& JobTable::budget_of(const std::string& client_id) const {
  return (budgets_ != nullptr ? *budgets_ : default_budgets_).of(client_id);
}

void JobTable::set_live(Record& r, Record::Live live) {
  Usage& u = usage_[r.client_id];
  const bool counts_running = r.holds_worker();
  if (r.live == Record::Live::kQueued && u.queued > 0) --u.queued;
  if (r.live == Record::Live::kRunning && counts_running && u.running > 0) --u.running;
  r.live = live;
  if (live == Record::Live::kQueued) ++u.queued;
  if (live == Record::Live::kRunning && counts_running) ++u.running;
}

void JobTable::count_retained(const Record& r, int sign) {
  Usage& u = usage_[r.client_id];
  if (r.state == ase_wire::JOB_REJECTED) {
    u.rejections = sign > 0 ? u.rejections + 1 : (u.rejections > 0 ? u.rejections - 1 : 0);
  } else {
    u.results = sign > 0 ? u.results + 1 : (u.results > 0 ? u.results - 1 : 0);
    u.result_bytes = sign > 0 ? u.result_bytes + r.bytes : u.result_bytes - std::min(u.result_bytes, r.bytes);
  }
}

JobTable::Usage JobTable::usage(const std::string& client_id) {
  std::lock_guard<std::mutex> lock(mu_);
  const auto it = usage_.find(client_id);
  return it == usage_.end() ? Usage{} : it->second;
}

std::string JobTable::over_queue_budget(const std::string& client_id) {
  std::lock_guard<std::mutex> lock(mu_);
  const Budget& b = budget_of(client_id);
  const auto it = usage_.find(client_id);
  const size_t queued = it == usage_.end() ? 0 : it->second.queued;
  if (queued < b.queued) return "";
  return client_id + ": " + std::to_string(queued) + " queued jobs of " + std::to_string(b.queued) +
         " allowed on " + server_id_ + " (the analyst's queue budget: asered --budget-queued, or its budgets file)";
}

bool JobTable::may_run(const std::string& client_id) {
  std::lock_guard<std::mutex> lock(mu_);
  const Budget& b = budget_of(client_id);
  if (b.running == 0) return true;
  const auto it = usage_.find(client_id);
  return it == usage_.end() || it->second.running < b.running;
}

void JobTable::log(const std::string& line) const { std::cerr << "asered " << server_id_ << ": " << line << "\n"; }

JobTable::Record* JobTable::find(const Key& key) {
  const auto it = records_.find(key);
  return it == records_.end() ? nullptr : &it->second;
}

JobTable::Record& JobTable::make(const Key& key) {
  auto [it, made] = records_.try_emplace(key);
  if (made) ++per_client_[key.second];
  return it->second;
}

void JobTable::erase(std::map<Key, Record>::iterator it) {
  const auto c = per_client_.find(it->first.second);
  if (c != per_client_.end() && --c->second == 0) {
    per_client_.erase(c);
    usage_.erase(it->first.second);  // nothing of this client left to count
  }
  records_.erase(it);
}

bool JobTable::has_client(const std::string& client_id) {
  std::lock_guard<std::mutex> lock(mu_);
  return per_client_.count(client_id) > 0;
}

void JobTable::remember_owner(const std::string& job_id, const std::string& client_id) {
  if (!owner_.emplace(job_id, client_id).second) return;
  owner_order_.push_back(job_id);
  while (owner_order_.size() > std::max<size_t>(1, limits_.id_memory)) {
    const std::string& old = owner_order_.front();
    // A job id is forgotten only once its record is gone.
    const auto owner = owner_.find(old);
    if (owner != owner_.end() && records_.count({old, owner->second}) == 0) owner_.erase(owner);
    owner_order_.pop_front();
  }
}

Publication JobTable::status_of(const Record& r) const {
  Publication p;
  ase_wire::JobStatus& s = p.status;
  s.job_id(r.job_id);
  s.client_id(r.client_id);
  s.server_id(server_id_);
  s.state(r.state);
  s.progress(r.state == ase_wire::JOB_SUCCEEDED ? 1.0 : r.state == ase_wire::JOB_RUNNING ? r.progress : 0.0);
  s.stage(r.state == ase_wire::JOB_SUCCEEDED ? "done" : r.stage);
  s.message(r.message);
  s.kind(r.kind);
  s.model(r.model);
  s.received_unix_s(r.received_unix);
  s.study_id(r.study_id);
  p.version = r.version;
  return p;
}

JobTable::Known JobTable::known(const std::string& job_id, const std::string& client_id, const std::string& writer) {
  std::lock_guard<std::mutex> lock(mu_);
  const auto owner = owner_.find(job_id);
  if (owner == owner_.end()) return Known::kNew;
  if (owner->second != client_id) return Known::kOtherClient;
  Record* r = find({job_id, client_id});
  if (r != nullptr && !writer.empty() && !wire::is_terminal(r->state)) r->request_writer = writer;
  return Known::kSame;
}

void JobTable::end(Record& r, ase_wire::JobState state, const std::string& message, uint64_t bytes,
                   bool has_result) {
  r.state = state;
  r.message = message;
  r.stage.clear();
  r.request.reset();
  r.deadline.reset();
  r.orphan_since.reset();
  r.held = false;
  r.ended = Clock::now();
  r.bytes = bytes;
  r.has_result = has_result;
  ++r.version;
  set_live(r, Record::Live::kNone);
  count_retained(r, +1);
  finished_.push_back({r.job_id, r.client_id});
  finished_bytes_ += bytes;
  ++ended_;
}

Publication JobTable::reject_new(const ase_wire::JobRequest& req, const std::string& message, double received_unix) {
  std::lock_guard<std::mutex> lock(mu_);
  const std::string jid = wire::text(req.job_id()), cid = wire::text(req.client_id());
  if (journal_ != nullptr) {
    try {
      journal_->rejected(req, status_model(req), received_unix, message);
    } catch (const std::exception& e) {
      log(std::string("journal (rejected): ") + e.what());
    }
  }
  Record& r = make({jid, cid});
  const bool again = r.version > 0 && wire::is_terminal(r.state);
  if (again) {
    // The same refused request once more: refused again, counted once.
    count_retained(r, -1);
    finished_bytes_ -= std::min(finished_bytes_, r.bytes);
    const auto old = std::find(finished_.begin(), finished_.end(), Key{jid, cid});
    if (old != finished_.end()) finished_.erase(old);
  }
  r.job_id = jid;
  r.client_id = cid;
  r.kind = req.kind();
  r.model = status_model(req);
  r.received_unix = received_unix;
  end(r, ase_wire::JOB_REJECTED, message, kStatusBytes, false);
  if (owner_.count(jid) == 0) remember_owner(jid, cid);
  return status_of(r);
}

std::optional<Publication> JobTable::queue(std::shared_ptr<const ase_wire::JobRequest> req, const std::string& writer,
                                           double received_unix, Clock::time_point received,
                                           std::string* journal_error) {
  std::lock_guard<std::mutex> lock(mu_);
  const std::string jid = wire::text(req->job_id()), cid = wire::text(req->client_id());
  if (journal_ != nullptr) {
    try {
      journal_->queued(*req, status_model(*req), received_unix);
    } catch (const std::exception& e) {
      if (journal_error) *journal_error = e.what();
      return std::nullopt;
    }
  }
  Record& r = make({jid, cid});
  r.job_id = jid;
  r.client_id = cid;
  r.kind = req->kind();
  r.model = status_model(*req);
  r.study_id = wire::text(req->study_id());
  r.request = std::move(req);
  r.state = ase_wire::JOB_QUEUED;
  r.stage = "queued";
  r.cancel = std::make_shared<std::atomic<bool>>(false);
  r.request_writer = writer;
  r.received_unix = received_unix;
  r.received = received;
  ++r.version;
  set_live(r, Record::Live::kQueued);
  remember_owner(jid, cid);
  return status_of(r);
}

std::optional<JobTable::Started> JobTable::start(const Key& key) {
  std::lock_guard<std::mutex> lock(mu_);
  Record* r = find(key);
  if (r == nullptr || r->state != ase_wire::JOB_QUEUED || r->held) return std::nullopt;
  if (journal_ != nullptr) {
    try {
      journal_->running(r->job_id, r->client_id);
    } catch (const std::exception& e) {
      // Still QUEUED in the journal: after a crash it would run again from
      // the start, which is what RUNNING would have meant too.
      log(std::string("journal (running): ") + e.what());
    }
  }
  r->state = ase_wire::JOB_RUNNING;
  set_live(*r, Record::Live::kRunning);
  r->progress = 0;
  r->stage = "starting";
  r->message.clear();
  r->published_at = Clock::now();
  ++r->version;
  return Started{r->request, r->cancel, r->received, r->recovered, status_of(*r)};
}

void JobTable::set_deadline(const Key& key, double limit_s, const std::string& why) {
  std::lock_guard<std::mutex> lock(mu_);
  Record* r = find(key);
  if (r == nullptr || r->state != ase_wire::JOB_RUNNING) return;
  // Clamped to 100 years before the cast (a larger double overflows the
  // clock's 64-bit nanoseconds and would land in the past). Not a new
  // version: nothing is published for it.
  const double seconds = std::min(limit_s, 100.0 * 365 * 24 * 3600);
  r->deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
  r->deadline_why = why;
}

CancelReason JobTable::cancel_reason(const Key& key) {
  std::lock_guard<std::mutex> lock(mu_);
  const Record* r = find(key);
  return r != nullptr ? r->cancel_reason : CancelReason{};
}

std::optional<Publication> JobTable::progress(const Key& key, double fraction, const std::string& stage) {
  std::lock_guard<std::mutex> lock(mu_);
  Record* r = find(key);
  if (r == nullptr || r->state != ase_wire::JOB_RUNNING || r->pending_end) return std::nullopt;
  r->progress = std::min(1.0, std::max(0.0, fraction));
  r->stage = stage;
  r->published_at = Clock::now();
  ++r->version;
  return status_of(*r);
}

bool JobTable::journal_end(Record& r, ase_wire::JobState& state, std::shared_ptr<ase_wire::JobResult>& result,
                           uint64_t& bytes) {
  if (journal_ == nullptr) return true;
  auto write = [&] { journal_->finished(*result, bytes); };
  try {
    write();
    return true;
  } catch (const std::exception& e) {
    log(std::string("journal (finished, job ") + r.job_id + "): " + e.what());
    if (state == ase_wire::JOB_SUCCEEDED) {
      // Not announced SUCCEEDED: a result the journal does not hold would be
      // lost by a restart, which would then run the job again. Failed with
      // the journal's error, in a small row that a full disk still takes.
      auto failed = bare_result(r.job_id, r.client_id, server_id_, result->kind(), ase_wire::JOB_FAILED,
                                std::string("the job finished, but server ") + server_id_ +
                                    " could not record its result and does not announce it: " + e.what());
      failed->elapsed_s(result->elapsed_s());
      result = failed;
      state = ase_wire::JOB_FAILED;
      bytes = sizeof(ase_wire::JobStatus) + sizeof(ase_wire::JobResult);
    }
  }
  for (int attempt = 0; attempt < 2; ++attempt) {
    try {
      write();
      return true;
    } catch (const JournalError& e) {
      if (attempt == 0 && e.full() && reserve_ != nullptr && reserve_->release()) {
        log("the state directory is full: released the reserve " + reserve_->path() + " to record job " + r.job_id +
            "'s end");
        continue;
      }
      log(std::string("journal (end of job ") + r.job_id + "): " + e.what() + "; its end waits until it is recorded");
      return false;
    } catch (const std::exception& e) {
      log(std::string("journal (end of job ") + r.job_id + "): " + e.what() + "; its end waits until it is recorded");
      return false;
    }
  }
  return false;
}

void JobTable::withdraw(Record& r, const std::string& to, std::vector<Publication>& out) {
  if (journal_ != nullptr) {
    try {
      journal_->handed_over(r.job_id, r.client_id, to);
    } catch (const std::exception& e) {
      log(std::string("journal (handed over): ") + e.what());
    }
  }
  const bool published = !r.held;  // a held job never said anything
  end(r, ase_wire::JOB_CANCELLED, "handed over to server " + to, kStatusBytes, false);
  log("job " + r.job_id + " of " + r.client_id + " is handed over to server " + to + "; this server's copy ends");
  if (published) {
    Publication p = status_of(r);
    p.kind = Publication::Kind::kWithdraw;
    out.push_back(std::move(p));
  }
}

std::vector<Publication> JobTable::finish(const Key& key, ase_wire::JobState state, const std::string& message,
                                          std::shared_ptr<ase_wire::JobResult> result, uint64_t bytes) {
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<Publication> out;
  Record* r = find(key);
  if (r == nullptr || wire::is_terminal(r->state) || r->pending_end) {
    ++refused_;
    log("job " + key.first + " of " + key.second + ": a second terminal state (" + wire::to_string(state) +
        ") refused; it " +
        (r == nullptr ? std::string("is not in the table")
                      : r->pending_end ? "already ended, waiting to be recorded"
                                       : "already ended " + wire::to_string(r->state)));
    return out;
  }
  if (r->cancel_reason.kind == CancelReason::Kind::kHandOver && state == ase_wire::JOB_CANCELLED) {
    withdraw(*r, r->cancel_reason.to, out);
    return out;
  }
  result->state(state);
  result->message(message);
  if (!journal_end(*r, state, result, bytes)) {
    r->pending_end.emplace(state, result);
    r->stage = "waiting to record its end in the journal";
    ++r->version;
    return out;
  }
  end(*r, state, wire::text(result->message()), bytes, true);
  Publication p = status_of(*r);
  p.result = std::move(result);
  out.push_back(std::move(p));
  return out;
}

std::vector<Publication> JobTable::retry_pending() {
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<Publication> out;
  for (auto& [key, r] : records_) {
    if (!r.pending_end) continue;
    ase_wire::JobState state = r.pending_end->first;
    std::shared_ptr<ase_wire::JobResult> result = r.pending_end->second;
    uint64_t bytes = sizeof(ase_wire::JobStatus) + sizeof(ase_wire::JobResult);
    try {
      journal_->finished(*result, bytes);
    } catch (const std::exception&) {
      continue;  // still refused: tried again at the next sweep
    }
    r.pending_end.reset();
    end(r, state, wire::text(result->message()), bytes, true);
    Publication p = status_of(r);
    p.result = std::move(result);
    out.push_back(std::move(p));
  }
  return out;
}

std::optional<Publication> JobTable::cancel(const Key& key, const CancelReason& why) {
  std::lock_guard<std::mutex> lock(mu_);
  Record* r = find(key);
  if (r == nullptr || wire::is_terminal(r->state) || r->pending_end) return std::nullopt;
  if (r->state == ase_wire::JOB_RUNNING) {
    r->cancel_reason = why;
    r->cancel->store(true);
    return std::nullopt;
  }
  // Queued (or held): it never starts. Its (empty) result goes out as a
  // worker's would, so that a waiting client hears the end at once.
  const std::string message = why.text + " before it started";
  auto res = bare_result(r->job_id, r->client_id, server_id_, r->kind, ase_wire::JOB_CANCELLED, message);
  const uint64_t bytes = sizeof(ase_wire::JobStatus) + sizeof(ase_wire::JobResult);
  if (journal_ != nullptr) {
    try {
      journal_->finished(*res, bytes);
    } catch (const std::exception& e) {
      log(std::string("journal (cancelled): ") + e.what() + "; job " + r->job_id + " stays queued");
      return std::nullopt;
    }
  }
  r->cancel->store(true);
  end(*r, ase_wire::JOB_CANCELLED, message, bytes, true);
  Publication p = status_of(*r);
  p.result = std::move(res);
  return p;
}

std::optional<Publication> JobTable::hand_over(const std::string& job_id, const std::string& client_id,
                                               const std::string& to) {
  std::lock_guard<std::mutex> lock(mu_);
  Record* r = find({job_id, client_id});
  if (r == nullptr || wire::is_terminal(r->state) || r->pending_end) return std::nullopt;
  if (r->state == ase_wire::JOB_RUNNING) {
    r->cancel_reason = {CancelReason::Kind::kHandOver, "handed over to server " + to, to};
    r->cancel->store(true);
    return std::nullopt;
  }
  std::vector<Publication> out;
  r->cancel->store(true);
  withdraw(*r, to, out);
  if (out.empty()) return std::nullopt;
  return out.front();
}

std::vector<Publication> JobTable::stop(const std::string& message, bool finish_running) {
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<Publication> out;
  for (auto& [key, r] : records_) {
    if (r.state == ase_wire::JOB_RUNNING && !finish_running && !r.pending_end) {
      r.cancel_reason = {CancelReason::Kind::kShutdown, message, ""};
      r.cancel->store(true);
    }
    if (r.state != ase_wire::JOB_QUEUED) continue;
    if (journal_ != nullptr) {
      try {
        journal_->rejected(*r.request, r.model, r.received_unix, message);
      } catch (const std::exception& e) {
        log(std::string("journal (rejected at shutdown): ") + e.what());
        continue;  // stays QUEUED in the journal, and unanswered: it runs after a restart
      }
    }
    const bool was_held = r.held;
    r.cancel->store(true);
    end(r, ase_wire::JOB_REJECTED, message, kStatusBytes, false);
    if (!was_held) out.push_back(status_of(r));
  }
  return out;
}

bool JobTable::current(const Key& key, uint64_t version) {
  std::lock_guard<std::mutex> lock(mu_);
  const Record* r = find(key);
  return r != nullptr && r->version == version;
}

std::optional<std::string> JobTable::owner(const std::string& job_id) {
  std::lock_guard<std::mutex> lock(mu_);
  const auto it = owner_.find(job_id);
  if (it == owner_.end()) return std::nullopt;
  return it->second;
}

size_t JobTable::running() const {
  std::lock_guard<std::mutex> lock(mu_);
  return static_cast<size_t>(std::count_if(records_.begin(), records_.end(),
                                           [](const auto& kv) {
                                             return kv.second.state == ase_wire::JOB_RUNNING &&
                                                    kv.second.holds_worker();
                                           }));
}

std::optional<ase_wire::JobState> JobTable::state(const Key& key) {
  std::lock_guard<std::mutex> lock(mu_);
  const Record* r = find(key);
  if (r == nullptr) return std::nullopt;
  return r->state;
}

}  // namespace ase::server
