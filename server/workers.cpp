#include "workers.h"

#include <cmath>
#include <sstream>

#include "core/allocator.h"
#include "core/errors.h"
#include "job_execution.h"
#include "job_handle.h"
#include "study_points.h"
#include "wire/convert.h"
#include "wire/text.h"

namespace ase::server {

using Clock = std::chrono::steady_clock;

Workers::Workers(Context context, JobTable& table, Publisher& publisher, ModelCache& models,
                 FairQueue<JobTable::Key>& queue)
    : ctx_(std::move(context)), table_(table), publisher_(publisher), models_(models), queue_(queue) {
  if (ctx_.participant != nullptr && ctx_.peers != nullptr) {
    study_hub_ = std::make_unique<StudyHub>(*ctx_.participant);
    study_hub_->set_ours([this](const std::string& owner, const std::string& study_id) {
      const std::optional<ase_wire::JobState> s = table_.state({study_id, owner});
      return s && !wire::is_terminal(*s);
    });
    publisher_.set_observer([hub = study_hub_.get()](const ase_wire::JobStatus& s,
                                                     const std::shared_ptr<const ase_wire::JobResult>& r) {
      hub->local(s, r);
    });
  }
}

Workers::~Workers() {
  stop();
  if (study_hub_) publisher_.set_observer(nullptr);
}

void Workers::start() {
  for (int i = 0; i < ctx_.workers; ++i) workers_.emplace_back([this] { worker_loop(); });
  watchdog_ = std::thread([this] { watchdog_loop(); });
}

void Workers::stop() {
  for (auto& t : workers_) t.join();
  workers_.clear();
  reap_studies(true);  // the table's stop has cancelled them
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  if (watchdog_.joinable()) watchdog_.join();
}

void Workers::worker_loop() {
  for (;;) {
    std::optional<JobTable::Key> key;
    std::optional<JobTable::Started> started;
    {
      // Taking a job and marking it RUNNING are one step, so that two
      // workers never both start a client's job past its running budget
      // (JobTable::may_run). The other workers wait here instead of in pop.
      std::lock_guard<std::mutex> take(take_mu_);
      key = queue_.pop([this](const std::string& client) { return table_.may_run(client); });
      if (!key) return;  // closed
      started = table_.start(*key);
    }
    if (started && started->request->kind() == ase_wire::JOB_STUDY && ctx_.peers != nullptr) {
      run_study(*key, std::move(*started));
      continue;
    }
    ++busy_;
    // Not started: cancelled, rejected or handed over while it waited.
    if (started) run(*key, std::move(*started));
    queue_.wake();  // a running budget may have room now
    // Idle now: the freed n x n blocks that the allocator settings keep for
    // the next job go back to the kernel (after the result is out, so no
    // client waits for it; tests/core/allocator_test.cpp measures it).
    if (--busy_ == 0 && queue_.size() == 0) release_free_heap();
  }
}

void Workers::run_study(const JobTable::Key& key, JobTable::Started started) {
  auto done = std::make_shared<std::atomic<bool>>(false);
  std::lock_guard<std::mutex> lock(studies_mu_);
  studies_.push_back(Study{std::thread([this, key, done, s = std::move(started)]() mutable {
                             run(key, std::move(s));
                             *done = true;
                           }),
                           done});
}

void Workers::reap_studies(bool all) {
  std::vector<Study> finished;
  {
    std::lock_guard<std::mutex> lock(studies_mu_);
    for (auto it = studies_.begin(); it != studies_.end();) {
      if (all || *it->done) {
        finished.push_back(std::move(*it));
        it = studies_.erase(it);
      } else {
        ++it;
      }
    }
  }
  for (Study& s : finished) s.thread.join();
}

void Workers::run(const JobTable::Key& key, JobTable::Started started) {
  // Named references, not a structured binding: lambdas below capture them
  // (capturing a binding is C++20; clang's C++17 refuses it).
  const std::string& jid = key.first;
  const std::string& cid = key.second;
  const ase_wire::JobRequest& r = *started.request;
  // The server's limit is a cap: a request may ask for less, never for
  // more; 0, negative and non-finite values mean the server's limit.
  const double requested = r.time_limit_s();
  const bool lowered = std::isfinite(requested) && requested > 0 && requested < ctx_.time_limit_s;
  const double limit = lowered ? requested : ctx_.time_limit_s;
  std::ostringstream why;
  why << "time limit of " << limit << " s exceeded ("
      << (lowered ? "the request's time_limit_s" : "the server's --time-limit") << ")";
  table_.set_deadline(key, limit, why.str());
  // Its result writer exists before the job can end, and its client has
  // usually matched it by then (on a worker, not a DDS listener thread).
  publisher_.open_results(cid);
  const auto start = Clock::now();
  publisher_.publish(started.running);
  JobHandle handle(jid, [&](ase_wire::JobState state, const std::string& message, ase_wire::JobResult* res) {
    auto out = std::make_shared<ase_wire::JobResult>(res ? std::move(*res) : ase_wire::JobResult());
    out->job_id(jid);
    out->client_id(cid);
    out->server_id(ctx_.server_id);
    out->kind(r.kind());
    out->elapsed_s(std::chrono::duration<double>(Clock::now() - started.received).count());
    const uint64_t bytes = sizeof(ase_wire::JobStatus) + sizeof(ase_wire::JobResult) + out->document().size() +
                           sizeof(double) * (out->reduced().a().values().size() + out->reduced().b().values().size() +
                                             out->reduced().c().values().size() + out->reduced().d().values().size() +
                                             out->hsv().size() + 8 * out->sweep_points().size());
    // The table journals the end before it returns what to publish:
    // whoever has seen the result can read it again after a restart.
    publisher_.publish(table_.finish(key, state, message, std::move(out), bytes));
  });
  JobControl ctl;
  ctl.cancel = started.cancel.get();
  auto last = Clock::now() - std::chrono::seconds(1);
  std::string last_stage;
  ctl.progress = [&](double f, const std::string& stage) {
    const auto now = Clock::now();
    if (stage != last_stage || now - last >= std::chrono::milliseconds(200)) {
      last = now;
      last_stage = stage;
      if (auto p = table_.progress(key, f, stage)) publisher_.publish(*p);
    }
  };
  auto reason = [&] { return table_.cancel_reason(key); };
  try {
    // An inline model is converted here, on the worker; a published one
    // comes from the cache.
    std::optional<ModelRef> inline_ref = inline_model(r, ctx_.limits);
    const ModelRef model = inline_ref ? std::move(*inline_ref) : models_.find(r, started.recovered);
    RunContext context;
    context.server_id = ctx_.server_id;
    context.workers = ctx_.workers;
    context.received = started.received;
    context.start = start;
    context.model_conversion_s = std::chrono::duration<double>(Clock::now() - start).count();
    std::unique_ptr<StudyPoints> points;
    if (r.kind() == ase_wire::JOB_STUDY && study_hub_ != nullptr) {
      points = std::make_unique<StudyPoints>(*study_hub_, *ctx_.peers, ctx_.server_id, r, started.recovered);
      context.study_points = points.get();
    }
    JobResult result = execute(r, model, &ctl, ctx_.limits, context);
    ase_wire::JobResult res = wire::to_wire(result);
    handle.succeed(res);
  } catch (const Cancelled&) {
    const CancelReason why_cancelled = reason();
    if (why_cancelled.kind == CancelReason::Kind::kTimeLimit) handle.fail(why_cancelled.text);
    else handle.cancel(why_cancelled.text.empty() ? "cancelled" : why_cancelled.text);
  } catch (const std::exception& e) {
    if (!handle.done()) handle.fail(e.what());
  }
}

void Workers::watchdog_loop() {
  std::unique_lock<std::mutex> lock(mu_);
  size_t expired_since_trim = 0;
  for (unsigned tick = 1; !stop_; ++tick) {
    cv_.wait_for(lock, std::chrono::milliseconds(100));
    if (stop_) break;
    lock.unlock();
    const auto now = Clock::now();
    publisher_.publish(table_.watch(now, ctx_.orphan_grace_s));
    // Heartbeat: a running job's status is republished at least every 0.5 s,
    // even while its numerics sit in one long LAPACK call.
    publisher_.publish(table_.heartbeats(now, std::chrono::milliseconds(450)));
    publisher_.publish(table_.retry_pending());
    reap_studies(false);
    // Retention: the oldest terminal jobs beyond the count, the bytes or the
    // age leave the table and the journal, and their instances are
    // unregistered; idle writers whose client has gone are deleted.
    const auto expired = table_.expire(now);
    expired_since_trim += expired.size();
    publisher_.forget(expired);
    // Retention over for a burst's jobs while no job runs: their records,
    // statuses and DDS instances go back to the kernel too (checked every
    // second, not at every expiry: malloc_trim walks the whole heap).
    if (tick % 10 == 0 && expired_since_trim > 0 && busy_ == 0 && queue_.size() == 0) {
      release_free_heap();
      expired_since_trim = 0;
    }
    lock.lock();
  }
}

}  // namespace ase::server
