#include "model_cache.h"

#include <iostream>

#include "core/errors.h"
#include "wire/convert.h"
#include "wire/text.h"

namespace ase::server {

using Clock = std::chrono::steady_clock;

ModelCache::ModelCache(std::string server_id, const wire::RequestLimits& limits, size_t budget_bytes,
                       JobJournal* journal)
    : id_(std::move(server_id)), limits_(limits), budget_bytes_(budget_bytes), journal_(journal) {
  thread_ = std::thread([this] { loop(); });
}

ModelCache::~ModelCache() { stop(); }

void ModelCache::stop() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

size_t ModelCache::size() const {
  std::lock_guard<std::mutex> lock(mu_);
  return models_.size();
}

void ModelCache::offer(ase_wire::ModelSample&& model) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    incoming_.emplace_back(std::move(model), false);
  }
  cv_.notify_all();
}

size_t ModelCache::restore() {
  if (journal_ == nullptr) return 0;
  std::vector<JobJournal::StoredModel> stored = journal_->load_models();
  {
    std::lock_guard<std::mutex> lock(mu_);
    for (auto& m : stored) incoming_.emplace_back(std::move(m.sample), true);
  }
  cv_.notify_all();
  return stored.size();
}

void ModelCache::loop() {
  std::unique_lock<std::mutex> lock(mu_);
  for (;;) {
    cv_.wait(lock, [this] { return stop_ || !incoming_.empty(); });
    if (stop_) return;
    auto [m, from_journal] = std::move(incoming_.front());
    incoming_.pop_front();
    ++converting_;
    lock.unlock();
    convert(std::move(m), from_journal);
    lock.lock();
    --converting_;
    cv_.notify_all();  // wakes jobs waiting for this model
  }
}

void ModelCache::convert(ase_wire::ModelSample&& m, bool from_journal) {
  const std::string model_id = wire::text(m.model_id()), client_id = wire::text(m.client_id());
  const std::string k = key(client_id, model_id);
  const std::string what = "model '" + model_id + "'";
  try {
    // Shapes and sizes first, before anything is allocated.
    if (m.is_ase()) wire::check_model(m.ase(), limits_, what);
    else wire::check_model(m.model(), limits_, what);
    Cached c;
    if (!m.is_ase() && wire::is_sparse(m.model())) {
      c.sparse = std::make_shared<const SparseDescriptorModel>(
          wire::sparse_from_wire(m.model(), what, limits_.max_sparse_states));
      c.hash = wire::content_hash(*c.sparse);
      c.bytes = 16 * static_cast<size_t>(c.sparse->A.nonZeros() + c.sparse->E.nonZeros()) +
                sizeof(double) * (c.sparse->B.size() + c.sparse->C.size() + c.sparse->D.size());
    } else if (m.is_ase()) {
      c.ase = std::make_shared<const AseModel>(wire::from_wire(m.ase(), what, limits_.max_states));
      c.sys = std::make_shared<const StateSpace>(assemble(*c.ase));
      c.hash = wire::content_hash(*c.ase);
    } else {
      c.sys = std::make_shared<const StateSpace>(wire::from_wire(m.model(), what, limits_.max_states));
      c.hash = wire::content_hash(*c.sys);
    }
    if (c.sys) c.bytes = sizeof(double) * (c.sys->A.size() + c.sys->B.size() + c.sys->C.size() + c.sys->D.size());
    // In the journal before a job can use it: a job recovered after a
    // restart finds the model its request named.
    if (journal_ != nullptr && !from_journal) {
      try {
        journal_->put_model(m);
      } catch (const std::exception& e) {
        std::cerr << "asered " << id_ << ": model '" << model_id << "' of " << client_id
                  << " is cached but not journalled (a restart loses it): " << e.what() << "\n";
      }
    }
    std::vector<std::pair<std::string, std::string>> evicted;  // (client, model) leaving the journal
    {
      std::lock_guard<std::mutex> lock(mu_);
      const auto old = models_.find(k);
      if (old != models_.end()) {
        bytes_ -= old->second.bytes;
        models_.erase(old);
      }
      c.last_used = ++clock_;
      bytes_ += c.bytes;
      models_[k] = std::move(c);
      errors_.erase(k);
      while (bytes_ > budget_bytes_ && models_.size() > 1) {
        auto lru = models_.begin();
        for (auto it = models_.begin(); it != models_.end(); ++it)
          if (it->second.last_used < lru->second.last_used) lru = it;
        bytes_ -= lru->second.bytes;
        const auto sep = lru->first.find('\x1f');
        evicted.emplace_back(lru->first.substr(0, sep), lru->first.substr(sep + 1));
        models_.erase(lru);
      }
    }
    for (const auto& [client, model] : evicted) {
      if (journal_ == nullptr) break;
      try {
        journal_->drop_model(client, model);
      } catch (const std::exception& e) {
        std::cerr << "asered " << id_ << ": journal (evicted model): " << e.what() << "\n";
      }
    }
  } catch (const std::exception& e) {
    std::cerr << "asered " << id_ << ": ignored model '" << model_id << "': " << e.what() << "\n";
    // A job that names this model fails with the reason, not "unknown model_id".
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (errors_.size() >= 1000) errors_.erase(errors_.begin());
      errors_[k] = e.what();
    }
    if (journal_ != nullptr && !from_journal) {
      try {
        journal_->drop_model(client_id, model_id);  // replaced by a bad one: the old one is gone too
      } catch (const std::exception&) {
      }
    }
  }
}

ModelRef ModelCache::find(const ase_wire::JobRequest& r, bool recovered) {
  const std::string k = key(wire::text(r.client_id()), wire::text(r.model_id()));
  std::unique_lock<std::mutex> lock(mu_);
  // The model sample may still be in flight on its own topic: wait briefly,
  // and as long as models are being converted (a large one takes a while).
  // A recovered job's model was in the journal, converted before it runs:
  // it waits only while conversions go on.
  auto until = Clock::now() + (recovered ? std::chrono::seconds(0) : std::chrono::seconds(5));
  const auto hard_limit = Clock::now() + std::chrono::seconds(120);
  for (;;) {
    auto it = models_.find(k);
    if (it != models_.end()) {
      it->second.last_used = ++clock_;
      return ModelRef{it->second.sys, it->second.ase, it->second.sparse, it->second.hash};
    }
    const bool busy = converting_ > 0 || !incoming_.empty();
    if (recovered && !busy) break;
    if (busy && until < hard_limit) until = std::min(hard_limit, Clock::now() + std::chrono::seconds(5));
    if (cv_.wait_until(lock, until) == std::cv_status::timeout) break;
  }
  const auto refused = errors_.find(k);
  if (refused != errors_.end()) throw InvalidInput("the published " + refused->second);
  if (recovered) {
    throw InvalidInput("server " + id_ + " restarted during this job and no longer holds model '" +
                       wire::text(r.model_id()) + "' of client '" + wire::text(r.client_id()) +
                       "' (evicted from its model cache, or published before its journal kept models); publish it "
                       "again and resubmit: ase-client publish MODEL");
  }
  throw InvalidInput("unknown model_id '" + wire::text(r.model_id()) + "' for client '" + wire::text(r.client_id()) +
                     "' (a published model belongs to the client id that published it; publish it on ase/model "
                     "first: ase-client publish MODEL)");
}

}  // namespace ase::server
