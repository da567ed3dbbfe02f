// The analyze (flutter / root locus) job (jobs.h).
#include "jobs/jobs.h"

#include <Eigen/Eigenvalues>

#include <fstream>

#include "core/errors.h"
#include "reduction/frequency_response.h"
#include "io/json.h"
#include "io/mat.h"
#include "sparse/lowrank_balanced_truncation.h"

#include <chrono>
#include <cmath>
#include "jobs/job_support.h"

namespace ase {

using namespace jobs_detail;

nlohmann::json run_analyze_job(const AseModel& model, const FlutterOptions& job, ThreadPool* pool,
                               const JobControl* ctl) {
  const FlutterResult r = [&] {
    TimedStage t(ctl, "root locus and flutter bisection");
    return analyze_flutter(model, job, pool, ctl);
  }();
  const StateSpace nominal = assemble(model);
  nlohmann::json points = nlohmann::json::array();
  for (const RootLocusPoint& p : r.points) {
    nlohmann::json modes = nlohmann::json::array(), ev = nlohmann::json::array();
    for (const TrackedMode& m : p.modes) {
      modes.push_back({{"frequency", m.frequency}, {"damping", m.damping},
                       {"re", m.eigenvalue.real()}, {"im", m.eigenvalue.imag()}});
    }
    for (int i = 0; i < p.eigenvalues.size(); ++i) {
      ev.push_back({p.eigenvalues(i).real(), p.eigenvalues(i).imag()});
    }
    points.push_back({{"value", p.value}, {"velocity", p.velocity},
                      {"dynamic_pressure", p.dynamic_pressure}, {"max_real", p.max_real},
                      {"modes", modes}, {"eigenvalues", ev}});
  }
  nlohmann::json flutter = nullptr;
  if (r.flutter) {
    flutter = {{"speed", r.flutter->velocity},
               {"dynamic_pressure", r.flutter->dynamic_pressure},
               {"frequency", r.flutter->frequency},
               {"divergence", r.flutter->divergence},
               {"branch", r.flutter->branch}};
  }
  return {{"job", "analyze"},
          {"model", {{"name", model.name}, {"form", to_string(model.form)},
                     {"modes", model.n_modes()}, {"states", nominal.n()},
                     {"lags", model.aero.lags}}},
          {"sweep", {{"variable", to_string(job.variable)}, {"from", job.from}, {"to", job.to},
                     {"points", job.points}}},
          {"density", model.density},
          {"velocity", model.flight.velocity},
          {"points", points},
          {"flutter", flutter},
          {"unstable_at_start", r.unstable_at_start},
          {"bisection_steps", r.bisection_steps},
          {"bisection_termination", r.flutter ? to_string(r.bisection.termination) : "none"}};
}


}  // namespace ase
