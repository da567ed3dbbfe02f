#pragma once
// The model cache: the models analysts publish on ase/model, converted and
// hashed off the DDS threads, owned by the client id that published them,
// and kept in the journal so that a restarted server still has them.
//
// Owns: the incoming model queue and its conversion thread, the cache, the
// reasons models were refused, and the journal's model rows (written when a
// model is cached, dropped when it is evicted).
// By owner (budgets.h): each analyst's models count against that analyst's
// bytes and count, and a new one evicts only that analyst's least recently
// used models; nothing one analyst publishes evicts another's. The server's
// --model-cache total is the last resort: past it a model is refused, never
// room made from someone else's. A model's bytes count what it holds: its
// converted matrices, for an ASE model its ingredients (the sample's size),
// and 1 KiB of book-keeping; a sample is sized and refused on arrival,
// before it is queued or converted.
// Calls: wire:: conversions and checks, the ASE assembly, JobJournal, Budgets.

#include <chrono>
#include <condition_variable>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "ase.h"
#include "budgets.h"
#include "job_execution.h"
#include "job_journal.h"
#include "wire/request_limits.h"

namespace ase::server {

/// A published model as the server holds it: converted and hashed.
struct ConvertedModel {
  std::string hash;
  std::shared_ptr<const StateSpace> sys;  ///< dense models and assembled ASE models
  std::shared_ptr<const AseModel> ase;
  std::shared_ptr<const SparseDescriptorModel> sparse;
  size_t bytes = 0;  ///< what it holds: matrices, and an ASE model's ingredients (`wire_bytes`)
};

/// What the cache does with every sample it takes (from ase/model or the
/// journal): shapes and sizes against `limits` first (wire::check_model,
/// nothing allocated), then the conversion and its checks.
/// @throws InvalidInput naming the model and the problem.
ConvertedModel convert_model_sample(const ase_wire::ModelSample& m, const wire::RequestLimits& limits,
                                    size_t wire_bytes);

class ModelCache {
 public:
  /// `journal` and `budgets` may be null. Starts the conversion thread.
  ModelCache(std::string server_id, const wire::RequestLimits& limits, size_t budget_bytes, JobJournal* journal,
             const Budgets* budgets = nullptr);
  ~ModelCache();
  /// Models at least this large on the wire are followed by malloc_trim.
  static constexpr size_t kTrimAfterBytes = size_t(16) << 20;
  ModelCache(const ModelCache&) = delete;
  ModelCache& operator=(const ModelCache&) = delete;

  /// Queues an arriving model (from a DDS listener: no conversion here).
  void offer(ase_wire::ModelSample&& model);
  /// Queues the journal's models for conversion (at start, before any job
  /// runs); returns how many.
  size_t restore();
  /// The model a request names. Waits while the sample may still be in
  /// flight (5 s, and as long as models are being converted, 120 s at
  /// most); a job recovered from the journal waits only for conversions.
  /// @throws InvalidInput naming the model, why it was refused, or that the
  /// server restarted without it.
  ModelRef find(const ase_wire::JobRequest& r, bool recovered);
  /// Stops and joins the conversion thread. Idempotent.
  void stop();
  size_t size() const;
  /// Bytes of cached models, all owners / one owner.
  size_t bytes() const;
  size_t bytes_of(const std::string& client_id) const;

 private:
  struct Cached {
    std::string hash;
    std::shared_ptr<const StateSpace> sys;
    std::shared_ptr<const AseModel> ase;
    std::shared_ptr<const SparseDescriptorModel> sparse;
    size_t bytes = 0;
    uint64_t last_used = 0;
  };
  /// Models are keyed by (client_id, model_id): a job finds only its client's.
  static std::string key(const std::string& client_id, const std::string& model_id) {
    return client_id + '\x1f' + model_id;
  }
  void loop();
  /// Converts, checks and caches one model; `from_journal`: not written back.
  void convert(ase_wire::ModelSample&& m, bool from_journal, size_t wire_bytes);
  /// Records why a model was refused (a job naming it fails with this).
  void refuse(const std::string& key, const std::string& why);
  const Budget& budget_of(const std::string& client_id) const;
  struct Owner {
    size_t bytes = 0, models = 0, pending = 0;  ///< cached bytes and count, bytes waiting for conversion
  };

  const std::string id_;
  const wire::RequestLimits limits_;
  const size_t budget_bytes_;
  JobJournal* const journal_;
  mutable std::mutex mu_;
  std::condition_variable cv_;          // new work, or a model converted
  struct Incoming {
    ase_wire::ModelSample sample;
    bool from_journal = false;
    size_t wire_bytes = 0;
  };
  std::deque<Incoming> incoming_;
  std::map<std::string, Owner> owners_;  ///< by client id
  const Budgets* const budgets_;
  const Budgets default_budgets_;
  size_t converting_ = 0;
  bool stop_ = false;
  std::map<std::string, Cached> models_;
  std::map<std::string, std::string> errors_;  ///< why a model was refused
  size_t bytes_ = 0;
  uint64_t clock_ = 0;
  std::thread thread_;
};

}  // namespace ase::server
