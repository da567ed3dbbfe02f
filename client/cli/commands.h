#pragma once
// The ase-client command groups. Each add_* registers its subcommands on the
// app; the one the user chose stores what to run in `action`, which main runs
// after parsing (so parse errors never leave a half-run command).
//
//   job_commands.cpp      sweep, reduce, analyze, synthesize (through a server)
//   service_commands.cpp  servers, publish, status, cancel, result
//   local_commands.cpp    generate, rfa (no server)

#include <CLI/CLI.hpp>

#include <chrono>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "cli/job_options.h"
#include "client.h"
#include "io/model_file.h"
#include "reduction_server.h"
#include "sparse/sparse_model.h"

namespace ase::cli {

/// The options before (or, by fallthrough, after) the command.
struct GlobalOptions {
  Client::Options client;
  bool embedded = false;
  bool json = false;
  bool detach = false;  // submit, print the job id, return
  double timeout_s = 10;
};

using Action = std::function<int()>;

void add_job_commands(CLI::App& app, GlobalOptions& global, Action& action);
void add_service_commands(CLI::App& app, GlobalOptions& global, Action& action);
void add_local_commands(CLI::App& app, const GlobalOptions& global, Action& action);

/// A client connected to the chosen server, or to one started in this
/// process on a private loopback domain (200-229) with --embedded.
struct Session {
  std::unique_ptr<server::ReductionServer> local;
  std::unique_ptr<Client> client;
  std::chrono::milliseconds timeout{0};
  Session() = default;
  Session(Session&&) = default;
  ~Session();
};
Session open_session(GlobalOptions& global);

/// Runs a job in this process (--embedded) with asered's checks, limits and
/// document, without DDS; progress(fraction, stage) on this thread.
JobOutcome run_embedded(const JobSpec& spec, const std::string& client_id,
                        const std::function<void(double, const std::string&)>& progress);

}  // namespace ase::cli
