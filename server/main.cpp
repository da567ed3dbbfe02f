// asered: the long-running reduction server.
//   asered [--domain N] [--workers N] [--profile FILE.xml] [--id NAME]
//          [--queue N] [--max-states N] [--max-sparse-states N] [--max-job-memory MIB]
//          [--time-limit S] [--retain-results N] [--retain-mib MIB] [--retain-s S] [--finish-on-stop]
//          [--orphan-grace S] [--state-dir DIR] [--reset-state] [--security KEYSTORE/NAME]
// SIGINT/SIGTERM: stop accepting, reject queued jobs (journalled), cancel (or,
// with --finish-on-stop, finish) running jobs, publish their final status,
// tear DDS down, exit 0. Exit 2: the --state-dir is held by another server.

#include <csignal>
#include <cstdlib>
#include <iostream>
#include <string>

#include "cli/cli_support.h"
#include "core/allocator.h"
#include "dds/security.h"
#include "reduction_server.h"
#include "state_dir.h"

namespace {

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

}  // namespace

int main(int argc, char** argv) {
  ase::tune_allocator_for_dense_jobs();
  ase::server::ServerOptions o;
  CLI::App app{"asered: the aeroservoelastic model-reduction server (DDS)", "asered"};
  app.add_option("--domain", o.domain, "DDS domain id")->check(CLI::Range(0, 232))->capture_default_str();
  app.add_option("--workers", o.workers, "worker threads (0: the number of cores)")
      ->check(CLI::Range(0, 1024))
      ->capture_default_str();
  app.add_option("--profile", o.profile,
                 "Fast DDS XML profile file (default: FASTRTPS_DEFAULT_PROFILES_FILE, else a "
                 "loopback-only transport built in code)")
      ->check(CLI::ExistingFile);
  app.add_option("--id", o.id, "server id (default asered-<host>-<pid>)");
  app.add_option("--queue", o.queue_capacity, "queued jobs beyond this are REJECTED")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--max-states", o.limits.max_states, "largest dense model accepted")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--max-sparse-states", o.limits.max_sparse_states, "largest sparse model accepted")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  double job_mib = o.limits.max_job_memory_bytes / (1 << 20);
  app.add_option("--max-job-memory", job_mib,
                 "per-job memory budget, MiB: a job whose estimate (idl/README.md) exceeds it is REJECTED")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--time-limit", o.time_limit_s,
                 "time limit per job, s: a request may ask for less, never for more")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--retain-results", o.result_retention_count,
                 "terminal jobs (any state) whose status and result stay available, at most")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  size_t retain_mib = o.result_retention_bytes >> 20;
  app.add_option("--retain-mib", retain_mib, "bytes of retained statuses and results, at most (MiB)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--retain-s", o.result_retention_s,
                 "seconds a terminal job's status and result stay available, at most (refusals: the shorter of "
                 "this and their own 600 s)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_flag("--finish-on-stop", o.finish_running_on_stop,
               "on SIGTERM finish running jobs (default: cancel them)");
  app.add_option("--orphan-grace", o.orphan_grace_s,
                 "seconds a job outlives its client's lost participant (killed or cut off; a client that "
                 "exits cleanly, as --detach does, leaves its jobs running) before it is cancelled; 0: never")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--state-dir", o.state_dir,
                 "folder of the job journal (asered.db, SQLite): queued, running and finished jobs survive a "
                 "restart, and the server id is kept there (default: none, nothing survives)");
  app.add_flag("--reset-state", o.reset_state,
               "move an existing journal aside (asered.db.reset-<time>) and start with an empty one");
  // Per-analyst budgets (server/budgets.h): the default for every client id;
  // a budgets file gives named analysts their own.
  double budget_model_mib = o.budget.model_bytes / double(1 << 20);
  double budget_result_mib = o.budget.result_bytes / double(1 << 20);
  app.add_option("--budget-queued", o.budget.queued, "queued jobs per analyst")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--budget-running", o.budget.running, "running jobs per analyst (0: as many as there are workers)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--budget-model-mib", budget_model_mib, "MiB of cached models per analyst")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--budget-models", o.budget.models, "cached models per analyst")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--budget-results", o.budget.results, "retained results per analyst")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--budget-result-mib", budget_result_mib, "MiB of retained results per analyst")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--budget-rejections", o.budget.rejections, "retained refusals per analyst (kept for 600 s at most)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--budget-rate", o.budget.requests_per_s, "requests per second per analyst (bursts of 8x that)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--budgets", o.budgets_file,
                 "JSON file of per-analyst budgets over these defaults (server/budgets.h; default: "
                 "STATE_DIR/budgets.json when it exists)")
      ->check(CLI::ExistingFile);
  app.add_option("--security", o.security,
                 "DDS Security: the server's enclave KEYSTORE/NAME (deploy/security/keystore.sh add KEYSTORE "
                 "NAME --role server); default $ASE_SECURITY; without either the domain is open");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return ase::cli::report_parse_error(app, e);
  }
  o.limits.max_job_memory_bytes = job_mib * (1 << 20);
  o.budget.model_bytes = static_cast<uint64_t>(budget_model_mib * (1 << 20));
  o.budget.result_bytes = static_cast<uint64_t>(budget_result_mib * (1 << 20));
  o.budget.request_burst = 8 * o.budget.requests_per_s;
  o.result_retention_bytes = retain_mib << 20;
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  try {
    o.security = ase::dds::security_dir(o.security);
    if (!o.security.empty()) {
      const ase::dds::Enclave enclave = ase::dds::read_enclave(o.security);
      if (enclave.role != ase::dds::Role::kServer) {
        throw ase::dds::DdsError("security enclave " + enclave.dir + " is an " + to_string(enclave.role) +
                                 "'s identity; asered needs a server's (deploy/security/keystore.sh add KEYSTORE "
                                 "NAME --role server)");
      }
    }
    ase::server::ReductionServer server(o);
    std::cerr << "asered: " << server.id() << " serving on domain " << o.domain << " with "
              << server.workers() << " workers\n"
              << "asered: transports: " << server.transports() << "\n";
    for (const std::string& note : server.journal_notes()) std::cerr << "asered: " << note << "\n";
    while (!g_stop) {
      struct timespec ts = {0, 100 * 1000 * 1000};
      nanosleep(&ts, nullptr);
    }
    std::cerr << "asered: stopping (" << server.jobs_done() << " jobs done)\n";
    server.stop();
  } catch (const ase::server::StateDirInUse& e) {
    // Another live server holds the state directory: nothing was touched.
    std::cerr << "asered: error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "asered: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
