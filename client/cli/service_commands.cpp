// The service commands: servers, jobs, publish, status, cancel, result.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <thread>
#include <iostream>
#include <memory>
#include <string>

#include "wire/text.h"
#include "cli/commands.h"
#include "cli/print.h"
#include "cli/cli_support.h"
#include "wire/convert.h"

namespace ase::cli {

namespace {

nlohmann::json budget_json(const ase_wire::AnalystBudget& b) {
  // Not "running" / "queue_depth": scripts grep a server's load by those.
  return {{"queued_jobs", b.queued()},    {"running_jobs", b.running()},
          {"model_bytes", b.model_bytes()}, {"models", b.models()},
          {"results", b.results()},       {"result_bytes", b.result_bytes()},
          {"rejections", b.rejections()}, {"requests_per_s", b.requests_per_s()}};
}

int run_servers(GlobalOptions& global, bool verbose) {
  Session session = open_session(global);
  const auto list = session.client->servers(session.timeout);
  if (global.json) {
    nlohmann::json a = nlohmann::json::array();
    for (const auto& s : list)
      a.push_back({{"id", s.id}, {"version", s.version}, {"workers", s.workers}, {"queue_depth", s.queue_depth},
                   {"queue_capacity", s.queue_capacity}, {"running", s.running}, {"jobs_done", s.jobs_done},
                   {"capabilities", s.capabilities}, {"budget_per_analyst", budget_json(s.budget)}});
    std::cout << nlohmann::json{{"servers", a}}.dump(2) << "\n";
  } else {
    std::printf("%-36s %8s %8s %8s %10s\n", "server", "workers", "running", "queued", "jobs done");
    for (const auto& s : list) {
      std::printf("%-36s %8d %8d %8d %10llu\n", s.id.c_str(), s.workers, s.running, s.queue_depth,
                  static_cast<unsigned long long>(s.jobs_done));
      if (!verbose) continue;
      const ase_wire::AnalystBudget& b = s.budget;
      std::printf("  each analyst: %u queued, %s running, %.0f MiB / %u models, %u results / %.0f MiB, "
                  "%u refusals, %g requests/s (queue capacity %d)\n",
                  b.queued(), b.running() == 0 ? "every worker" : std::to_string(b.running()).c_str(),
                  b.model_bytes() / double(1 << 20), b.models(), b.results(), b.result_bytes() / double(1 << 20),
                  b.rejections(), b.requests_per_s(), s.queue_capacity);
    }
  }
  if (list.empty()) {
    std::cerr << "ase-client: no server answered on domain " << global.client.domain << "\n";
    return kExitFailed;
  }
  return kExitOk;
}

struct JobsArgs {
  bool all = false, watch = false;
  double interval_s = 1.0;
  int count = 0;  // refreshes with --watch (0: until interrupted)
};

std::string age_text(double received_unix_s) {
  if (!(received_unix_s > 0)) return "-";
  const double now = std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  const double a = std::max(0.0, now - received_unix_s);
  char b[32];
  if (a < 60) std::snprintf(b, sizeof b, "%.0fs", a);
  else if (a < 3600) std::snprintf(b, sizeof b, "%.0fm%02.0fs", std::floor(a / 60), std::fmod(a, 60));
  else std::snprintf(b, sizeof b, "%.0fh%02.0fm", std::floor(a / 3600), std::floor(std::fmod(a, 3600) / 60));
  return b;
}

std::string cut(const std::string& s, size_t n) { return s.size() <= n ? s : s.substr(0, n - 1) + "~"; }

void print_jobs(const std::vector<ase_wire::JobStatus>& jobs, bool all, bool json) {
  if (json) {
    nlohmann::json a = nlohmann::json::array();
    for (const auto& s : jobs) {
      a.push_back({{"job_id", wire::text(s.job_id())},
                   {"client_id", wire::text(s.client_id())},
                   {"server", wire::text(s.server_id())},
                   {"kind", wire::to_string(s.kind())},
                   {"model", wire::text(s.model())},
                   {"state", wire::to_string(s.state())},
                   {"progress", s.progress()},
                   {"stage", wire::text(s.stage())},
                   {"message", wire::text(s.message())},
                   {"received_unix_s", s.received_unix_s()},
                   {"study_id", wire::text(s.study_id())}});
    }
    std::cout << nlohmann::json{{"jobs", a}}.dump(2) << "\n";
    return;
  }
  const auto row = [&](const std::string& job, const std::string& kind, const std::string& state,
                       const std::string& done, const std::string& age, const std::string& server,
                       const std::string& model, const std::string& client, const std::string& note) {
    std::printf("%-36s %-10s %-9s %4s %6s %-16s %-16s ", job.c_str(), kind.c_str(), state.c_str(), done.c_str(),
                age.c_str(), cut(server, 16).c_str(), cut(model, 16).c_str());
    if (all) std::printf("%-16s ", cut(client, 16).c_str());
    std::printf("%s\n", cut(note, 40).c_str());
  };
  row("job", "kind", "state", "done", "age", "server", "model", "client", "stage / message");
  for (const auto& s : jobs) {
    const std::string note = wire::text(s.message()).empty() ? wire::text(s.stage()) : wire::text(s.message());
    row(wire::text(s.job_id()), wire::to_string(s.kind()), wire::to_string(s.state()),
        std::to_string(static_cast<int>(100 * s.progress() + 0.5)) + "%", age_text(s.received_unix_s()),
        wire::text(s.server_id()), wire::text(s.model()), wire::text(s.client_id()), note);
  }
  if (jobs.empty()) std::printf("(no jobs%s on a live server)\n", all ? "" : " of this client");
}

int run_jobs(GlobalOptions& global, const JobsArgs& a) {
  Session session = open_session(global);
  Client& client = *session.client;
  const auto wait = std::min(session.timeout, std::chrono::milliseconds(1500));
  if (client.servers(session.timeout).empty()) {
    std::cerr << "ase-client: no server answered on domain " << global.client.domain << "\n";
    return kExitFailed;
  }
  const bool tty = isatty(1);
  for (int i = 0;; ++i) {
    const std::vector<ase_wire::JobStatus> jobs = client.jobs(a.all || client.observer(), i == 0 ? wait : std::chrono::milliseconds(0));
    if (a.watch && tty) std::printf("\033[H\033[2J");  // refresh in place
    if (a.watch && !tty && !global.json) {
      const std::time_t t = std::time(nullptr);
      char b[32];
      std::strftime(b, sizeof b, "%H:%M:%S", std::localtime(&t));
      std::printf("# %s\n", b);
    }
    print_jobs(jobs, a.all, global.json);
    std::fflush(stdout);
    if (!a.watch || (a.count > 0 && i + 1 >= a.count)) break;
    std::this_thread::sleep_for(std::chrono::duration<double>(a.interval_s));
  }
  return kExitOk;
}

int run_publish(GlobalOptions& global, const std::string& target, const std::string& id) {
  ModelArgument m = read_model_argument("publish", target);
  global.client.send_bytes = 64 * 1024 + (m.sparse ? wire_bytes(*m.sparse)
                                          : m.model->ase ? wire_bytes(*m.model->ase) + wire_bytes(m.model->sys)
                                                         : wire_bytes(m.model->sys));
  Session session = open_session(global);
  Client& client = *session.client;
  // A model lives in the servers' caches: with none to take it, say so.
  if (client.servers(session.timeout).empty()) {
    std::cerr << "ase-client: publish: no asered server answered within " << global.timeout_s << " s on domain "
              << global.client.domain << "; the model was not published\n";
    return kExitFailed;
  }
  const std::string published = m.sparse       ? client.publish_model(*m.sparse, id)
                                : m.model->ase ? client.publish_model(*m.model->ase, id)
                                               : client.publish_model(m.model->sys, id);
  std::cout << published << "\n";
  return kExitOk;
}

int run_status(GlobalOptions& global, const std::string& command, const std::string& job,
               const std::string& out_path, const std::string& plot_path, bool no_wait) {
  Session session = open_session(global);
  Client& client = *session.client;
  if (command == "cancel") {
    // Says what became of the job: 0 only when it ended CANCELLED.
    const Client::CancelOutcome c = client.cancel_and_wait(job, session.timeout);
    const auto where = [&] { return " on " + wire::text(c.status->server_id()); };
    switch (c.kind) {
      case Client::CancelOutcome::Kind::kCancelled:
        std::cout << job << " cancelled" << where() << " (" << wire::text(c.status->message()) << ")\n";
        return kExitOk;
      case Client::CancelOutcome::Kind::kAlreadyEnded:
        std::cerr << "ase-client: job " << job << " had already ended: " << wire::to_string(c.status->state())
                  << where() << "\n";
        return kExitFailed;
      case Client::CancelOutcome::Kind::kStillRunning:
        std::cerr << "ase-client: job " << job << ": the cancel reached" << where() << ", but the job is still "
                  << wire::to_string(c.status->state()) << " (" << static_cast<int>(100 * c.status->progress())
                  << "%, " << wire::text(c.status->stage()) << ") after " << global.timeout_s << " s\n";
        return kExitFailed;
      case Client::CancelOutcome::Kind::kUnknown:
        std::cerr << "ase-client: job " << job << ": no status of it for client " << client.client_id()
                  << " on a live server within " << global.timeout_s << " s (unknown, ended and forgotten, or "
                  << "another client's)\n";
        return kExitFailed;
    }
  }
  if (client.observer() && command == "result") {
    std::cerr << "ase-client: '" << client.client_id() << "' is an observer: its permissions let it list jobs "
              << "(jobs --all, status JOB), not read their results\n";
    return kExitFailed;
  }
  if (client.observer() && command == "status") {
    for (const ase_wire::JobStatus& st : client.jobs(true, session.timeout)) {
      if (wire::text(st.job_id()) != job) continue;
      std::cout << job << " " << wire::to_string(st.state()) << " " << static_cast<int>(100 * st.progress()) << "% "
                << wire::text(st.stage()) << " (client " << wire::text(st.client_id()) << ")\n";
      return kExitOk;
    }
    std::cerr << "ase-client: no status for job " << job << " within " << global.timeout_s << " s\n";
    return kExitFailed;
  }
  if (command == "result") {
    // A job that is still queued or running is followed to its end, with
    // the progress line a submit shows; --timeout bounds only the silence
    // (no status of the job from any server). --no-wait says where it is.
    const auto st = client.status(job, session.timeout);
    if (!st) {
      std::cerr << "ase-client: no status for job " << job << " within " << global.timeout_s
                << " s (unknown, ended and forgotten, or another client's)\n";
      return kExitFailed;
    }
    std::optional<JobOutcome> o;
    if (!wire::is_terminal(st->state())) {
      if (no_wait) {
        std::cout << job << " " << wire::to_string(st->state()) << " " << static_cast<int>(100 * st->progress() + 0.5)
                  << "% " << wire::text(st->stage()) << " on " << wire::text(st->server_id()) << "\n";
        return kExitPending;
      }
      client.follow(job, wire::text(st->server_id()));
      if (!global.json && isatty(2)) {
        std::cerr << "job " << job << " is " << wire::to_string(st->state()) << " on " << wire::text(st->server_id())
                  << "; waiting for it (Ctrl-C leaves it running: ase-client result " << job << ")\n";
      }
      o = client.wait(job, std::chrono::hours(24 * 365), global.json ? nullptr : progress_bar);
    } else {
      o = client.wait(job, session.timeout);
    }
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

// Waits for several jobs, one line each as it ends (in the order given);
// 0 only when every one succeeded.
int run_wait(GlobalOptions& global, const std::vector<std::string>& jobs) {
  Session session = open_session(global);
  Client& client = *session.client;
  int failed = 0;
  for (const std::string& job : jobs) {
    const auto st = client.status(job, session.timeout);
    if (!st) {
      std::cout << job << " unknown (no status within " << global.timeout_s << " s)\n";
      ++failed;
      continue;
    }
    if (!wire::is_terminal(st->state())) client.follow(job, wire::text(st->server_id()));
    const auto o = wire::is_terminal(st->state()) ? client.wait(job, session.timeout)
                                                  : client.wait(job, std::chrono::hours(24 * 365));
    if (!o && st->state() == ase_wire::JOB_REJECTED) {
      std::cout << job << " rejected on " << wire::text(st->server_id()) << ": " << wire::text(st->message()) << "\n";
      ++failed;
      continue;
    }
    if (!o) {
      std::cout << job << " " << wire::to_string(st->state()) << ": no result within " << global.timeout_s << " s\n";
      ++failed;
      continue;
    }
    std::cout << job << " " << wire::to_string(o->state) << " on " << o->server_id
              << (o->message.empty() ? "" : ": " + o->message) << "\n";
    if (!o->succeeded()) ++failed;
  }
  return failed == 0 ? kExitOk : kExitFailed;
}

}  // namespace

void add_service_commands(CLI::App& app, GlobalOptions& global, Action& action) {
  auto wait_jobs = std::make_shared<std::vector<std::string>>();
  CLI::App* wait = app.add_subcommand("wait", "wait for several jobs to end, a line each (exit 0 only when all succeeded)");
  wait->add_option("JOB", *wait_jobs, "job ids")->required();
  wait->callback([wait_jobs, &global, &action] { action = [wait_jobs, &global] { return run_wait(global, *wait_jobs); }; });

  CLI::App* servers = app.add_subcommand("servers", "live servers and their load");
  auto verbose = std::make_shared<bool>(false);
  servers->add_flag("--verbose,-v", *verbose, "also each server's per-analyst budget");
  servers->callback([&global, &action, verbose] { action = [&global, verbose] { return run_servers(global, *verbose); }; });

  auto ja = std::make_shared<JobsArgs>();
  CLI::App* jobs = app.add_subcommand("jobs", "this client's jobs on every live server (--all: every client's)");
  jobs->add_flag("--all", ja->all, "every client's jobs that this client may see");
  jobs->add_flag("--watch", ja->watch, "refresh (in place on a terminal, a table per refresh otherwise)");
  jobs->add_option("--interval", ja->interval_s, "seconds between refreshes with --watch (default 1)")
      ->check(CLI::PositiveNumber);
  jobs->add_option("--count", ja->count, "stop after this many refreshes (default: until interrupted)")
      ->check(CLI::PositiveNumber);
  jobs->callback([ja, &global, &action] { action = [ja, &global] { return run_jobs(global, *ja); }; });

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
    bool no_wait = false;
  };
  for (const char* name : {"status", "cancel", "result"}) {
    auto j = std::make_shared<JobArgs>();
    const std::string command = name;
    CLI::App* c = app.add_subcommand(command, command == "status"   ? "a job's state and progress"
                                              : command == "cancel" ? "cancel a job and say what became of it (exit 0 only when it ended cancelled)"
                                                                    : "a job's result; waits for a queued or running job");
    c->add_option("JOB", j->job, "the job id")->required();
    if (command == "result") {
      c->add_option("-o,--out", j->out, "write a reduced model (.json or .mat)");
      c->add_option("--plot", j->plot, "draw the result's figure (.svg, .png or .pdf)")
          ->check(CLI::Validator(check_figure_path, "FIGURE"));
      c->add_flag("--no-wait", j->no_wait,
                  "a job still queued or running: print its state and progress and exit 3 instead of waiting");
    }
    c->callback([j, command, &global, &action] {
      action = [j, command, &global] { return run_status(global, command, j->job, j->out, j->plot, j->no_wait); };
    });
  }
}

}  // namespace ase::cli
