#pragma once
// Per-analyst budgets: what one client id may hold of a shared server, so
// that no analyst can take it over (as Slurm's per-user MaxJobs/MaxSubmit,
// HTCondor's group quotas, MATLAB Parallel Server's per-user limits).
//
// Owns: the default budget and the per-analyst overrides (a JSON file:
// --budgets FILE, else STATE_DIR/budgets.json when it exists). Calls nothing.
// The job table (queued, running, retained results and refusals), the model
// cache (model bytes and count) and intake (request rate, intake backlog)
// enforce them; every refusal names the budget, its value and the analyst's
// use ("alice: 32 queued jobs of 32 allowed on srvA").
//
// The defaults split the server's global caps eight ways (a server usable
// by 8 analysts at once): 256 queued jobs -> 32 each, a 2 GiB model cache ->
// 256 MiB each, 2000 retained results and 512 MiB -> 250 and 64 MiB each.
// The global caps stay as the last resort.
//
// Budgets file:
//   {"default": {"queued": 32, ...},
//    "analysts": {"alice": {"queued": 100, "model_mib": 1024}}}
// Keys: queued, running (0: every worker), model_mib, models, results,
// result_mib, rejections, rejection_retention_s, requests_per_s,
// request_burst, intake_backlog. An analyst's entry overrides the default
// key by key.

#include <cstdint>
#include <map>
#include <string>

namespace ase::server {

struct Budget {
  size_t queued = 32;                      ///< jobs waiting
  size_t running = 0;                      ///< jobs running at once; 0: as many as there are workers
  uint64_t model_bytes = uint64_t(256) << 20;  ///< bytes of cached models (every allocation counted)
  size_t models = 200;                     ///< cached models
  size_t results = 250;                    ///< retained jobs that ran (any terminal state)
  uint64_t result_bytes = uint64_t(64) << 20;  ///< bytes of those retained results
  size_t rejections = 100;                 ///< retained refusals (REJECTED), kept far shorter
  double rejection_retention_s = 600;      ///< a refusal is forgotten after this
  double requests_per_s = 50;              ///< intake rate (token bucket)
  double request_burst = 400;              ///< and its bucket
  size_t intake_backlog = 2000;            ///< requests waiting for intake with their payloads
};

class Budgets {
 public:
  Budgets() = default;
  explicit Budgets(Budget defaults) : default_(defaults) {}
  /// Reads a budgets file (above) over `defaults`.
  /// @throws std::runtime_error naming the file and the key.
  static Budgets load(const std::string& path, Budget defaults);

  const Budget& of(const std::string& client_id) const;
  const Budget& defaults() const { return default_; }
  size_t overrides() const { return analysts_.size(); }

 private:
  Budget default_;
  std::map<std::string, Budget> analysts_;
};

/// "1.5 MiB", "256 MiB", "2.0 GiB".
std::string format_bytes(uint64_t bytes);

}  // namespace ase::server
