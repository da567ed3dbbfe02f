// ase-client --embedded: the job runs in this process, through the checks,
// conversions and document of asered's workers (server/job_execution.h) but
// without DDS, so a command without a server costs its job, not a
// participant and discovery (measured: 0.8 s median through an in-process
// server over DDS before; see the service table of docs/benchmarks.md).
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <mutex>
#include <sstream>
#include <thread>

#include "cli/commands.h"
#include "core/blas_threads.h"
#include "core/errors.h"
#include "core/thread_pool.h"
#include "job_execution.h"
#include "reduction_server.h"
#include "wire/convert.h"

namespace ase::cli {

JobOutcome run_embedded(const JobSpec& spec, const std::string& client_id,
                        const std::function<void(double, const std::string&)>& progress) {
  using Clock = std::chrono::steady_clock;
  const server::ServerOptions defaults;  // asered's limits, time limit included
  JobOutcome out;
  out.server_id = "embedded-" + std::to_string(getpid());
  out.job_id = new_job_id();
  const ase_wire::JobRequest r = job_request(spec, out.job_id, client_id, out.server_id);
  const auto received = Clock::now();
  try {
    server::check_admissible(r, defaults.limits);
  } catch (const InvalidInput& e) {
    out.state = ase_wire::JOB_REJECTED;
    out.message = std::string(e.what()) + " (" + out.server_id + ")";
    return out;
  }
  // One job on the whole machine: BLAS may use every core (asered divides
  // them among its workers), unless OPENBLAS_NUM_THREADS says otherwise.
  lapack::set_blas_threads_by_policy(ThreadPool::hardware_cores());
  // The time limit as asered applies it: a request may lower it, never raise it.
  const double requested = r.time_limit_s();
  const bool lowered = std::isfinite(requested) && requested > 0 && requested < defaults.time_limit_s;
  const double limit = lowered ? requested : defaults.time_limit_s;
  std::atomic<bool> cancel{false};
  std::mutex mu;
  std::condition_variable cv;
  bool done = false;
  std::thread watchdog([&] {
    std::unique_lock<std::mutex> lock(mu);
    const auto deadline =
        Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(limit));
    if (!cv.wait_until(lock, deadline, [&] { return done; })) cancel = true;
  });
  auto finish_watchdog = [&] {
    {
      std::lock_guard<std::mutex> lock(mu);
      done = true;
    }
    cv.notify_all();
    if (watchdog.joinable()) watchdog.join();
  };
  JobControl ctl;
  ctl.cancel = &cancel;
  auto last = Clock::now() - std::chrono::seconds(1);
  std::string last_stage;
  ctl.progress = [&](double f, const std::string& stage) {
    const auto now = Clock::now();
    if (progress && (stage != last_stage || now - last >= std::chrono::milliseconds(200))) {
      last = now;
      last_stage = stage;
      progress(std::min(1.0, std::max(0.0, f)), stage);
    }
  };
  try {
    const auto start = Clock::now();
    const std::optional<server::ModelRef> model = server::inline_model(r, defaults.limits);
    if (!model) {
      throw InvalidInput("--embedded runs the job in this process on a model file; '" + spec.model_id +
                         "' names a published model, which lives on a server (drop --embedded)");
    }
    server::RunContext context;
    context.server_id = out.server_id;
    context.workers = 1;
    context.received = received;
    context.start = start;
    context.model_conversion_s = std::chrono::duration<double>(Clock::now() - start).count();
    const JobResult result = server::execute(r, *model, &ctl, defaults.limits, context);
    out.document = wire::to_wire(result).document();
    out.state = ase_wire::JOB_SUCCEEDED;
  } catch (const Cancelled&) {
    std::ostringstream why;
    why << "time limit of " << limit << " s exceeded ("
        << (lowered ? "the request's time_limit_s" : "the server's --time-limit") << ")";
    out.state = ase_wire::JOB_FAILED;
    out.message = why.str();
  } catch (const std::exception& e) {
    out.state = ase_wire::JOB_FAILED;
    out.message = e.what();
  }
  finish_watchdog();
  return out;
}

}  // namespace ase::cli
