// The service commands: servers, publish, status, cancel, result.
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>

#include "wire/text.h"
#include "cli/commands.h"
#include "cli/print.h"
#include "cli_support.h"
#include "wire/convert.h"

namespace ase::cli {

namespace {

int run_servers(GlobalOptions& global) {
  Session session = open_session(global);
  const auto list = session.client->servers(session.timeout);
  if (global.json) {
    nlohmann::json a = nlohmann::json::array();
    for (const auto& s : list)
      a.push_back({{"id", s.id}, {"version", s.version}, {"workers", s.workers}, {"queue_depth", s.queue_depth},
                   {"running", s.running}, {"jobs_done", s.jobs_done}, {"capabilities", s.capabilities}});
    std::cout << nlohmann::json{{"servers", a}}.dump(2) << "\n";
  } else {
    std::printf("%-36s %8s %8s %8s %10s\n", "server", "workers", "running", "queued", "jobs done");
    for (const auto& s : list)
      std::printf("%-36s %8d %8d %8d %10llu\n", s.id.c_str(), s.workers, s.running, s.queue_depth,
                  static_cast<unsigned long long>(s.jobs_done));
  }
  if (list.empty()) {
    std::cerr << "ase-client: no server answered on domain " << global.client.domain << "\n";
    return kExitFailed;
  }
  return kExitOk;
}

int run_publish(GlobalOptions& global, const std::string& target, const std::string& id) {
  ModelArgument m = read_model_argument("publish", target);
  Session session = open_session(global);
  Client& client = *session.client;
  const std::string published = m.sparse       ? client.publish_model(*m.sparse, id)
                                : m.model->ase ? client.publish_model(*m.model->ase, id)
                                               : client.publish_model(m.model->sys, id);
  // Transient-local: the sample stays available while this process lives.
  client.servers(std::chrono::milliseconds(1500));
  std::cout << published << "\n";
  return kExitOk;
}

int run_status(GlobalOptions& global, const std::string& command, const std::string& job,
               const std::string& out_path, const std::string& plot_path) {
  Session session = open_session(global);
  Client& client = *session.client;
  if (command == "cancel") client.cancel(job);
  if (command == "result") {
    const auto o = client.wait(job, session.timeout);
    if (!o) {
      std::cerr << "ase-client: no result for job " << job << " within " << global.timeout_s << " s\n";
      return kExitFailed;
    }
    return report(*o, global.json, "result", out_path, plot_path);
  }
  const auto st = client.status(job, session.timeout);
  if (!st) {
    std::cerr << "ase-client: no status for job " << job << " within " << global.timeout_s << " s\n";
    return kExitFailed;
  }
  std::cout << job << " " << wire::to_string(st->state()) << " " << static_cast<int>(100 * st->progress()) << "% "
            << wire::text(st->stage()) << (wire::text(st->message()).empty() ? "" : " (" + wire::text(st->message()) + ")") << "\n";
  return kExitOk;
}

}  // namespace

void add_service_commands(CLI::App& app, GlobalOptions& global, Action& action) {
  CLI::App* servers = app.add_subcommand("servers", "live servers and their load");
  servers->callback([&global, &action] { action = [&global] { return run_servers(global); }; });

  struct PublishArgs {
    std::string target, id;
  };
  auto p = std::make_shared<PublishArgs>();
  CLI::App* publish = app.add_subcommand("publish", "publish a model, print its model_id");
  publish->add_option("MODEL", p->target, "a model file (.json, .mat)")->required();
  publish->add_option("--id", p->id, "the model_id (default: from the content hash)");
  publish->callback([p, &global, &action] {
    action = [p, &global] { return run_publish(global, p->target, p->id); };
  });

  struct JobArgs {
    std::string job, out, plot;
  };
  for (const char* name : {"status", "cancel", "result"}) {
    auto j = std::make_shared<JobArgs>();
    const std::string command = name;
    CLI::App* c = app.add_subcommand(command, command == "status"   ? "a job's state and progress"
                                              : command == "cancel" ? "cancel a job"
                                                                    : "fetch a finished job's result");
    c->add_option("JOB", j->job, "the job id")->required();
    if (command == "result") {
      c->add_option("-o,--out", j->out, "write a reduced model (.json or .mat)");
      c->add_option("--plot", j->plot, "draw the result's figure (.svg, .png or .pdf)")
          ->check(CLI::Validator(check_figure_path, "FIGURE"));
    }
    c->callback([j, command, &global, &action] {
      action = [j, command, &global] { return run_status(global, command, j->job, j->out, j->plot); };
    });
  }
}

}  // namespace ase::cli
