// The job commands: sweep, reduce, study, analyze and synthesize through a
// server (or --embedded). Their options are cli/job_options's (shared with
// the client library); the conversion to the wire is wire/convert's.
#include <unistd.h>

#include <iostream>
#include <memory>
#include <string>

#include "cli/commands.h"
#include "cli/print.h"
#include "cli/cli_support.h"
#include "wire/convert.h"
#include "wire/text.h"

namespace ase::cli {

namespace {

int run_job(JobArgs& a, GlobalOptions& global) {
  finish(a);
  // A MODEL file is read (and checked) here, before any DDS.
  JobSpec& spec = a.spec;
  attach_model(spec, a.command, read_model_argument(a.command, a.target));
  if (global.embedded) {
    if (global.detach) throw Usage("--detach needs a server: --embedded runs the job in this process");
    std::string client_id = global.client.client_id;
    const JobOutcome outcome = run_embedded(spec, client_id.empty() ? "embedded" : client_id,
                                            global.json ? nullptr : progress_bar);
    return report(outcome, global.json, a.command, a.out_path, a.plot_path);
  }
  global.client.send_bytes = wire_bytes(spec);
  global.client.new_results_only = true;  // this job's result only, not the id's history
  Session session = open_session(global);
  const std::string job = session.client->submit(spec, session.timeout);
  if (global.detach) {
    // Return once a server holds the job (its first status): the request
    // leaves with this process, the queued job stays.
    const auto st = session.client->status(job, session.timeout);
    if (!st) {
      std::cerr << "ase-client: job " << job << ": no server confirmed it within " << global.timeout_s << " s\n";
      return kExitFailed;
    }
    if (global.json) {
      std::cout << nlohmann::json{{"job_id", job}, {"server", wire::text(st->server_id())},
                                  {"state", wire::to_string(st->state())}}
                       .dump(2)
                << "\n";
    } else {
      std::cout << job << "\n";
    }
    if (st->state() == ase_wire::JOB_REJECTED) {
      std::cerr << "ase-client: job " << job << " rejected by " << wire::text(st->server_id()) << ": "
                << wire::text(st->message()) << "\n";
      return kExitFailed;
    }
    return kExitOk;
  }
  if (!global.json && isatty(2)) std::cerr << "job " << job << "\n";
  const auto outcome =
      session.client->wait(job, std::chrono::hours(24), global.json ? nullptr : progress_bar);
  if (!outcome) {
    std::cerr << "ase-client: job " << job << " did not finish\n";
    return kExitFailed;
  }
  return report(*outcome, global.json, a.command, a.out_path, a.plot_path);
}

}  // namespace

void add_job_commands(CLI::App& app, GlobalOptions& global, Action& action) {
  add_job_options(app, [&global, &action](std::shared_ptr<JobArgs> a) {
    action = [a, &global] { return run_job(*a, global); };
  });
}

}  // namespace ase::cli
