// asered: the long-running reduction server.
//   asered [--domain N] [--workers N] [--profile FILE.xml] [--id NAME]
//          [--queue N] [--max-states N] [--max-sparse-states N] [--time-limit S] [--finish-on-stop]
// SIGINT/SIGTERM: stop accepting, cancel (or, with --finish-on-stop, finish)
// running jobs, publish their final status, tear DDS down, exit 0.

#include <csignal>
#include <cstdlib>
#include <iostream>
#include <string>

#include "cli_support.h"
#include "reduction_server.h"

namespace {

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

}  // namespace

int main(int argc, char** argv) {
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
  app.add_option("--max-states", o.max_states, "largest dense model accepted")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--max-sparse-states", o.max_sparse_states, "largest sparse model accepted")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--time-limit", o.default_time_limit_s, "default time limit per job, s")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_flag("--finish-on-stop", o.finish_running_on_stop,
               "on SIGTERM finish running jobs (default: cancel them)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return ase::cli::report_parse_error(app, e);
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  try {
    ase::server::ReductionServer server(o);
    std::cerr << "asered: " << server.id() << " serving on domain " << o.domain << " with "
              << server.workers() << " workers\n"
              << "asered: transports: " << server.transports() << "\n";
    while (!g_stop) {
      struct timespec ts = {0, 100 * 1000 * 1000};
      nanosleep(&ts, nullptr);
    }
    std::cerr << "asered: stopping (" << server.jobs_done() << " jobs done)\n";
    server.stop();
  } catch (const std::exception& e) {
    std::cerr << "asered: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
