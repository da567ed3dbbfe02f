// asered: the long-running reduction server.
//   asered [--domain N] [--workers N] [--profile FILE.xml] [--id NAME]
//          [--queue N] [--max-states N] [--max-sparse-states N] [--time-limit S] [--finish-on-stop]
// SIGINT/SIGTERM: stop accepting, cancel (or, with --finish-on-stop, finish)
// running jobs, publish their final status, tear DDS down, exit 0.

#include <csignal>
#include <cstdlib>
#include <iostream>
#include <string>

#include "reduction_server.h"

namespace {

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

const char* kUsage =
    "usage: asered [--domain N] [--workers N] [--profile FILE.xml] [--id NAME]\n"
    "              [--queue N] [--max-states N] [--max-sparse-states N] [--time-limit S] [--finish-on-stop]\n";

}  // namespace

int main(int argc, char** argv) {
  ase::server::ServerOptions o;
  try {
    for (int i = 1; i < argc; ++i) {
      const std::string f = argv[i];
      auto value = [&]() -> std::string {
        if (i + 1 >= argc) throw std::invalid_argument(f + " needs a value");
        return argv[++i];
      };
      if (f == "--domain") o.domain = std::stoi(value());
      else if (f == "--workers") o.workers = std::stoi(value());
      else if (f == "--profile") o.profile = value();
      else if (f == "--id") o.id = value();
      else if (f == "--queue") o.queue_capacity = std::stoul(value());
      else if (f == "--max-states") o.max_states = std::stoi(value());
      else if (f == "--max-sparse-states") o.max_sparse_states = std::stoi(value());
      else if (f == "--time-limit") o.default_time_limit_s = std::stod(value());
      else if (f == "--finish-on-stop") o.finish_running_on_stop = true;
      else if (f == "--help" || f == "-h") {
        std::cout << kUsage;
        return 0;
      } else throw std::invalid_argument("unknown option " + f);
    }
  } catch (const std::exception& e) {
    std::cerr << "asered: " << e.what() << "\n" << kUsage;
    return 2;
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
