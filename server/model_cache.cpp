#include "model_cache.h"

#include <iostream>

#include "asePubSubTypes.h"
#include "core/allocator.h"
#include "core/errors.h"
#include "wire/convert.h"
#include "wire/text.h"

namespace ase::server {

using Clock = std::chrono::steady_clock;

namespace {
constexpr size_t kModelOverhead = 1024;  // key strings, map node, shared_ptr control blocks

// A sample's CDR size (what it carries), with one type support per thread.
size_t wire_size(ase_wire::ModelSample& m) {
  static thread_local ase_wire::ModelSamplePubSubType type;
  return static_cast<size_t>(type.getSerializedSizeProvider(&m)());
}
}  // namespace

ModelCache::ModelCache(std::string server_id, const wire::RequestLimits& limits, size_t budget_bytes,
                       JobJournal* journal, const Budgets* budgets)
    : id_(std::move(server_id)), limits_(limits), budget_bytes_(budget_bytes), journal_(journal), budgets_(budgets) {
  thread_ = std::thread([this] { loop(); });
}

const Budget& ModelCache::budget_of(const std::string& client_id) const {
  return (budgets_ != nullptr ? *budgets_ : default_budgets_).of(client_id);
}

size_t ModelCache::bytes() const {
  std::lock_guard<std::mutex> lock(mu_);
  return bytes_;
}

size_t ModelCache::bytes_of(const std::string& client_id) const {
  std::lock_guard<std::mutex> lock(mu_);
  const auto it = owners_.find(client_id);
  return it == owners_.end() ? 0 : it->second.bytes;
}

void ModelCache::refuse(const std::string& k, const std::string& why) {
  std::cerr << "asered " << id_ << ": ignored model: " << why << "\n";
  std::lock_guard<std::mutex> lock(mu_);
  if (errors_.size() >= 1000) errors_.erase(errors_.begin());
  errors_[k] = "was refused: " + why;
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
  const std::string client = wire::text(model.client_id()), model_id = wire::text(model.model_id());
  const size_t size = wire_size(model) + kModelOverhead;
  const Budget& b = budget_of(client);
  std::string why;
  {
    std::lock_guard<std::mutex> lock(mu_);
    Owner& o = owners_[client];
    // Sized on arrival: a sample the analyst's budget cannot hold is never
    // queued, converted or kept (its memory goes with this call).
    if (size > b.model_bytes) {
      why = client + ": model '" + model_id + "' holds " + format_bytes(size) + ", more than " + client +
            "'s model budget of " + format_bytes(b.model_bytes) + " on " + id_;
    } else if (o.pending + size > b.model_bytes) {
      why = client + ": model '" + model_id + "' (" + format_bytes(size) + ") arrived while " +
            format_bytes(o.pending) + " of " + client + "'s models wait for conversion; the model budget is " +
            format_bytes(b.model_bytes) + " on " + id_ + "; publish it again in a moment";
    } else {
      o.pending += size;
      incoming_.push_back({std::move(model), false, size});
    }
  }
  if (!why.empty()) return refuse(key(client, model_id), why + " (the analyst's model budget: asered --budget-model-mib, "
                                                            "or its budgets file)");
  cv_.notify_all();
}

size_t ModelCache::restore() {
  if (journal_ == nullptr) return 0;
  std::vector<JobJournal::StoredModel> stored = journal_->load_models();
  {
    std::lock_guard<std::mutex> lock(mu_);
    for (auto& m : stored) {
      const size_t size = wire_size(m.sample) + kModelOverhead;
      owners_[m.client_id].pending += size;
      incoming_.push_back({std::move(m.sample), true, size});
    }
  }
  cv_.notify_all();
  return stored.size();
}

void ModelCache::loop() {
  std::unique_lock<std::mutex> lock(mu_);
  for (;;) {
    cv_.wait(lock, [this] { return stop_ || !incoming_.empty(); });
    if (stop_) return;
    Incoming in = std::move(incoming_.front());
    incoming_.pop_front();
    ++converting_;
    lock.unlock();
    const std::string client = wire::text(in.sample.client_id());
    convert(std::move(in.sample), in.from_journal, in.wire_bytes);
    // A large model's conversion (the sample, its wire copy, the journal's
    // blob) leaves several times its size free in the heap: back to the
    // kernel, so the server's RSS follows the cache, not the last publish.
    if (in.wire_bytes >= kTrimAfterBytes) release_free_heap();
    lock.lock();
    Owner& o = owners_[client];
    o.pending -= std::min(o.pending, in.wire_bytes);
    --converting_;
    cv_.notify_all();  // wakes jobs waiting for this model
  }
}

ConvertedModel convert_model_sample(const ase_wire::ModelSample& m, const wire::RequestLimits& limits,
                                    size_t wire_bytes) {
  if (!wire::valid_utf8(wire::text(m.model_id())) || !wire::valid_utf8(wire::text(m.client_id()))) {
    throw InvalidInput("a model sample whose model_id or client_id is not valid UTF-8");
  }
  const std::string what = "model '" + wire::text(m.model_id()) + "'";
  // Shapes and sizes first, before anything is allocated.
  if (m.is_ase()) wire::check_model(m.ase(), limits, what);
  else wire::check_model(m.model(), limits, what);
  ConvertedModel c;
  if (!m.is_ase() && wire::is_sparse(m.model())) {
    c.sparse = std::make_shared<const SparseDescriptorModel>(
        wire::sparse_from_wire(m.model(), what, limits.max_sparse_states));
    c.hash = wire::content_hash(*c.sparse);
    c.bytes = 16 * static_cast<size_t>(c.sparse->A.nonZeros() + c.sparse->E.nonZeros()) +
              sizeof(double) * (c.sparse->B.size() + c.sparse->C.size() + c.sparse->D.size());
  } else if (m.is_ase()) {
    c.ase = std::make_shared<const AseModel>(wire::from_wire(m.ase(), what, limits.max_states));
    c.sys = std::make_shared<const StateSpace>(assemble(*c.ase));
    c.hash = wire::content_hash(*c.ase);
  } else {
    c.sys = std::make_shared<const StateSpace>(wire::from_wire(m.model(), what, limits.max_states));
    c.hash = wire::content_hash(*c.sys);
  }
  if (c.sys) c.bytes = sizeof(double) * (c.sys->A.size() + c.sys->B.size() + c.sys->C.size() + c.sys->D.size());
  // Every allocation it holds: the ASE ingredients are about the sample's
  // size (modal matrices, RFA tables).
  if (c.ase) c.bytes += wire_bytes;
  return c;
}

void ModelCache::convert(ase_wire::ModelSample&& m, bool from_journal, size_t wire_bytes) {
  const std::string model_id = wire::text(m.model_id()), client_id = wire::text(m.client_id());
  const std::string k = key(client_id, model_id);
  try {
    ConvertedModel converted = convert_model_sample(m, limits_, wire_bytes);
    Cached c;
    c.hash = std::move(converted.hash);
    c.sys = std::move(converted.sys);
    c.ase = std::move(converted.ase);
    c.sparse = std::move(converted.sparse);
    c.bytes = converted.bytes + kModelOverhead;
    const Budget& b = budget_of(client_id);
    {
      // Room is made from the owner's own least recently used models only:
      // past the server's total even then, refused (another analyst's
      // models are never evicted for it).
      std::lock_guard<std::mutex> lock(mu_);
      const size_t own = owners_[client_id].bytes;
      if (bytes_ - own + c.bytes > budget_bytes_) {
        throw InvalidInput(client_id + ": model '" + model_id + "' (" + format_bytes(c.bytes) + ") does not fit: " +
                           "server " + id_ + "'s model cache holds " + format_bytes(bytes_) + " of " +
                           format_bytes(budget_bytes_) + " for every analyst, and only " + client_id +
                           "'s own models may be evicted for it");
      }
    }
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
      Owner& o = owners_[client_id];
      const auto old = models_.find(k);
      if (old != models_.end()) {  // the same id again: replaced
        bytes_ -= old->second.bytes;
        o.bytes -= std::min(o.bytes, old->second.bytes);
        if (o.models > 0) --o.models;
        models_.erase(old);
      }
      c.last_used = ++clock_;
      const size_t new_bytes = c.bytes;
      models_[k] = std::move(c);
      errors_.erase(k);
      o.bytes += new_bytes;
      ++o.models;
      bytes_ += new_bytes;
      // The owner's least recently used models go until the owner is within
      // its budget (bytes and count) and the server within its total.
      const std::string prefix = client_id + '\x1f';
      while ((o.bytes > b.model_bytes || o.models > b.models || bytes_ > budget_bytes_) && o.models > 1) {
        auto lru = models_.end();
        for (auto it = models_.begin(); it != models_.end(); ++it) {
          if (it->first == k || it->first.compare(0, prefix.size(), prefix) != 0) continue;
          if (lru == models_.end() || it->second.last_used < lru->second.last_used) lru = it;
        }
        if (lru == models_.end()) break;
        bytes_ -= lru->second.bytes;
        o.bytes -= lru->second.bytes;
        --o.models;
        evicted.emplace_back(client_id, lru->first.substr(prefix.size()));
        // A job that names it is told why it is gone.
        if (errors_.size() >= 1000) errors_.erase(errors_.begin());
        errors_[lru->first] = "was evicted by " + client_id + "'s newer models: " + client_id +
                              "'s model budget on server " + id_ + " is " + format_bytes(b.model_bytes) + " and " +
                              std::to_string(b.models) + " models (publish it again to use it)";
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
    // A job that names this model fails with the reason, not "unknown model_id".
    refuse(k, e.what());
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
  if (refused != errors_.end()) {
    throw InvalidInput("the published model '" + wire::text(r.model_id()) + "' " + refused->second);
  }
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
