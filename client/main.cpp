// ase-client: the command line of DESIGN.md over ase::Client (DDS).
//
//   ase-client [--domain N] [--server ID] [--embedded] [--json] [--timeout S]
//              [--profile FILE.xml] [--client-id ID] [--security KEYSTORE/NAME] COMMAND ...
//     servers | publish MODEL [--id ID] | status JOB | cancel JOB | result JOB [-o OUT]
//     sweep  MODEL [--alpha-min A --alpha-max B --points K | --alpha LIST]
//                  [--output displacement|velocity|acceleration[,...]]
//                  [--lyapunov hammarling|bartels-stewart] [--no-sensitivity]
//     reduce MODEL (--order R | --hsv-tol T | --error-bound E) [--alpha A|auto]
//                  [--method eig|sqrt|bfsqrt|spa] [--stability-boundary X]
//                  [--lyapunov hammarling|bartels-stewart] [-o OUT]
//     analyze MODEL --sweep V|q --from A --to B [--points K]
//     synthesize PLANT --order M [--design-q Q | --design-q-factor F] [--q1 X --q2 X
//                  --rw X --rv X] [--ru LIST] [--key-states auto|LIST]
//                  [--methods LIST] [--optimizer bfgs|cg] [--max-iterations N]
//   local (no server):
//     generate KIND [--params FILE.json] [--modes N] [--lags L] [--lag-values LIST]
//                   [--velocity V | --q Q] [--output-kind K] [--form hammerand|nasa]
//                   [--gust] [--gaf TABLE] -o MODEL
//     rfa TABLE [--lags L | --lag-values LIST] [--fixed-lags] [--free-steady] [-o RFA.json]
//       (Q(0) is matched exactly unless --free-steady)
//
// --embedded runs a job command's job in this process, with asered's checks,
// limits and result document but no server and no DDS (the other commands
// start an in-process asered on a private loopback domain and talk to it). Exit status: 0 when the job
// succeeded, 1 when it failed (reason on stderr) or no server answered within
// --timeout, 2 for a usage error.

#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <string>
#include <vector>

#include "cli/commands.h"
#include "cli/cli_support.h"
#include "core/allocator.h"
#include "dds/security.h"

int main(int argc, char** argv) {
  ase::trace_point("main");
  ase::tune_allocator_for_dense_jobs();  // --embedded runs jobs in this process
  using namespace ase::cli;
  CLI::App app{"ase-client: aeroservoelastic model reduction and control-law synthesis over DDS",
               "ase-client"};
  GlobalOptions global;
  // Commands other than a job or publish write only small samples (cancel).
  global.client.send_bytes = 64 * 1024;
  // Every option's help shows its default (subcommands inherit this).
  app.option_defaults()->always_capture_default();
  app.add_option("--domain", global.client.domain, "DDS domain id")->check(CLI::Range(0, 232));
  app.add_option("--server", global.client.server, "run on this server (default: the least loaded)");
  app.add_flag("--embedded", global.embedded,
               "run the job in this process (no server, no DDS; the other commands: an in-process server)");
  app.add_flag("--json", global.json, "print the job's result document");
  app.add_flag("--detach", global.detach,
               "sweep/reduce/analyze/synthesize: submit, print the job id once a server holds it, return "
               "('result JOB' fetches the result)");
  app.add_option("--timeout", global.timeout_s, "seconds to wait for a server / status / result")
      ->check(CLI::PositiveNumber);
  app.add_option("--profile", global.client.profile, "Fast DDS XML profile file")->check(CLI::ExistingFile);
  app.add_option("--client-id", global.client.client_id,
                 "who submits (default $USER@host; with --security the enclave's name)");
  app.add_option("--security", global.client.security,
                 "DDS Security: this analyst's enclave KEYSTORE/NAME (deploy/security/keystore.sh add); default "
                 "$ASE_SECURITY; without either the domain is open");
  double wait_for_restart_s = 60;
  app.add_option("--wait-for-restart", wait_for_restart_s,
                 "seconds to wait for a job's server that is gone to come back (a server with a journal "
                 "finishes the job after a restart) before giving up")
      ->check(CLI::NonNegativeNumber);
  app.add_flag("--failover", global.client.failover,
               "when a job's server is gone, submit the job (same id) to another live server instead of waiting");
  global.client.notice = [](const std::string& what) { std::cerr << "ase-client: " << what << "\n"; };
  app.require_subcommand(1);
  app.fallthrough();  // global options are also accepted after the command
  Action action;
  add_job_commands(app, global, action);
  add_service_commands(app, global, action);
  add_local_commands(app, global, action);
  app.footer(
      "MODEL files: ase-model/1, ase-aeroelastic/1 or ase-sparse/1 (.json) or .mat; an ASE model is\n"
      "assembled at its nominal flight condition for sweep and reduce; a descriptor or second-order\n"
      ".mat (E, or M and K) and ase-sparse/1 stay sparse. 'ase-client COMMAND --help' for a command.\n"
      "Exit status: 0 success, 1 the job failed or no server answered, 2 a usage error.");
  // "study status|result|cancel STUDY" are the job commands on the study's
  // job id (a study is one job; its points are jobs of their own).
  std::vector<char*> args(argv, argv + argc);
  for (size_t i = 1; i + 1 < args.size(); ++i) {
    const std::string word = args[i], next = args[i + 1];
    if (word == "study" && (next == "status" || next == "result" || next == "cancel")) {
      args.erase(args.begin() + static_cast<std::ptrdiff_t>(i));
      break;
    }
  }
  try {
    app.parse(static_cast<int>(args.size()), args.data());
  } catch (const CLI::ParseError& e) {
    return report_parse_error(app, e);
  }
  global.client.security = ase::dds::security_dir(global.client.security);
  global.client.wait_for_restart =
      std::chrono::milliseconds(static_cast<long long>(std::min(wait_for_restart_s, 1e9) * 1000));
  int rc = kExitFailed;
  try {
    rc = action();
    ase::trace_point("command done");
  } catch (const Usage& e) {
    std::cerr << "ase-client: " << e.what() << "\n";
    rc = kExitUsage;
  } catch (const std::exception& e) {
    std::cerr << "ase-client: error: " << with_flags(e.what()) << "\n";
    rc = kExitFailed;
  }
  // The command's participant is gone (its end announced, its shared memory
  // released) and its files are closed. What is left are static destructors,
  // among them Fast DDS 2.9's DomainParticipantFactory destructor, which
  // sleeps 100 ms (src/cpp/fastdds/domain/DomainParticipantFactory.cpp) -
  // most of a one-job command's exit. Flush and leave without them.
  std::cout.flush();
  std::cerr.flush();
  std::fflush(nullptr);
  std::_Exit(rc);
}
