#include "jobs/study_job.h"

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <chrono>
#include <complex>
#include <map>
#include <optional>
#include <utility>
#include <sstream>

#include "core/errors.h"
#include "io/json.h"
#include "reduction/frequency_response.h"
#include "jobs/jobs.h"
#include "reduction/parametric.h"

namespace ase {

namespace {

// A full model with its frequency grid and ||G||_inf, computed once for the
// several reduced models measured against it.
struct Reference {
  Reference(const StateSpace& full, int points)
      : grid(default_frequency_grid(full, points)), hinf(full, grid), norm(hinf.norm().value) {}
  /// Relative ||G - Gr||_inf (absolute when ||G||_inf is 0).
  double error(const StateSpace& Gr) const {
    const double e = hinf.error(Gr).value;
    return norm > 0 ? e / norm : e;
  }
  Eigen::VectorXd grid;
  HinfReference hinf;  // G's Hessenberg form and pole frequencies, once for every Gr
  double norm;
};

// The least-damped oscillatory mode (largest Re / |lambda| with Im > 0).
struct Mode {
  double frequency = 0, damping = 0;
  double max_real = -1e300;  ///< over every eigenvalue
};
Mode least_damped(const Eigen::MatrixXd& A) {
  Eigen::EigenSolver<Eigen::MatrixXd> es(A, false);
  if (es.info() != Eigen::Success) throw NumericalError("study: the eigenvalue iteration did not converge");
  Mode m;
  double best = -1e300;
  for (Eigen::Index i = 0; i < es.eigenvalues().size(); ++i) {
    const std::complex<double> l = es.eigenvalues()(i);
    m.max_real = std::max(m.max_real, l.real());
    if (l.imag() <= 1e-9 * std::abs(l)) continue;
    const double zeta = -l.real() / std::abs(l);
    if (-zeta > best) {
      best = -zeta;
      m.frequency = l.imag();
      m.damping = zeta;
    }
  }
  return m;
}

nlohmann::json stack(const std::vector<StateSpace>& family, Eigen::MatrixXd StateSpace::*M) {
  nlohmann::json out = nlohmann::json::array();
  for (const StateSpace& s : family) {
    const Eigen::MatrixXd& X = s.*M;
    nlohmann::json rows = nlohmann::json::array();
    for (Eigen::Index i = 0; i < X.rows(); ++i) {
      nlohmann::json row = nlohmann::json::array();
      for (Eigen::Index j = 0; j < X.cols(); ++j) row.push_back(X(i, j));
      rows.push_back(std::move(row));
    }
    out.push_back(std::move(rows));
  }
  return out;
}

}  // namespace

std::vector<double> parse_grid(const std::string& text) {
  std::vector<double> out;
  auto number = [&](const std::string& t) {
    try {
      size_t used = 0;
      const double v = std::stod(t, &used);
      if (used != t.size() || !std::isfinite(v)) throw std::invalid_argument(t);
      return v;
    } catch (const std::exception&) {
      throw InvalidInput("study grid '" + text + "': '" + t + "' is not a number (A:B:N or a,b,c)");
    }
  };
  if (text.find(':') != std::string::npos) {
    std::vector<std::string> parts;
    std::stringstream ss(text);
    for (std::string p; std::getline(ss, p, ':');) parts.push_back(p);
    if (parts.size() != 3) throw InvalidInput("study grid '" + text + "': expected FIRST:LAST:COUNT");
    const double a = number(parts[0]), b = number(parts[1]), n = number(parts[2]);
    if (n < 2 || n > 10000 || n != std::floor(n)) throw InvalidInput("study grid '" + text + "': COUNT must be an integer in [2, 10000]");
    for (int i = 0; i < static_cast<int>(n); ++i) out.push_back(a + (b - a) * i / (n - 1));
  } else {
    std::stringstream ss(text);
    for (std::string p; std::getline(ss, p, ',');) out.push_back(number(p));
  }
  return out;
}

void check_study(const StudyJob& job) {
  const std::vector<double>& grid = job.values;
  const size_t N = grid.size();
  if (N < 3) throw InvalidInput("study: " + std::to_string(N) + " flight conditions; at least 3 (cubic interpolation)");
  for (size_t k = 0; k < N; ++k) {
    if (!(std::isfinite(grid[k]) && grid[k] > 0)) throw InvalidInput("study: grid value " + std::to_string(grid[k]) + " is not positive");
    if (k > 0 && !(grid[k] > grid[k - 1])) throw InvalidInput("study: the grid is not strictly ascending at point " + std::to_string(k + 1));
  }
  if (!job.reduce.order) throw InvalidInput("study: the reduced order is required (--order)");
}

namespace {

StateSpace model_at(const AseModel& model, SweepVariable variable, double x) {
  try {
    return assemble(model, sweep_condition(model, variable, x));
  } catch (const std::exception& e) {
    throw InvalidInput("study: the model at " + to_string(variable) + " = " + std::to_string(x) + ": " + e.what());
  }
}

}  // namespace

const AseModel& study_model(const AseModel& model, const StudyJob& job, int mach_index) {
  if (mach_index == 0) return model;
  if (mach_index < 0 || static_cast<size_t>(mach_index) > job.mach_models.size()) {
    throw InvalidInput("study: no model at Mach index " + std::to_string(mach_index) + " (" +
                       std::to_string(job.mach_models.size() + 1) + " models)");
  }
  return job.mach_models[static_cast<size_t>(mach_index) - 1];
}

StudyPointResult run_study_point(const AseModel& model, const StudyJob& job, int index, double value,
                                 const JobControl* ctl) {
  if (!job.reduce.order) throw InvalidInput("study point: the reduced order is required");
  const int r = *job.reduce.order;
  const StateSpace full = model_at(model, job.variable, value);
  BalancedTruncationOptions wide = job.reduce;
  wide.order = std::min<int>(full.n(), 2 * r);
  const BalancedTruncationResult bt = balanced_truncation(full, wide, ctl);
  const int nu = bt.unstable_states, cols = static_cast<int>(bt.V.cols());
  if (nu > r || cols < r) {
    throw InvalidInput("study: at " + to_string(job.variable) + " = " + std::to_string(value) + " the model has " +
                       std::to_string(nu) + " unstable states and a reduction of " + std::to_string(cols) +
                       " states; the order " + std::to_string(r) + " does not fit");
  }
  StudyPointResult out;
  out.index = index;
  out.value = value;
  out.V = bt.V;
  out.W = bt.W;
  out.hsv = bt.hsv;
  out.unstable_states = nu;
  for (Eigen::Index i = r - nu; i < bt.hsv.size(); ++i) out.local_bound += 2 * bt.hsv(i);
  // The point's own order-r balanced truncation, for comparison.
  const Reference ref(full, job.frequency_points);
  out.local_error = ref.error(project(full, bt.V.leftCols(r), bt.W.leftCols(r)));
  out.norm = ref.norm;
  return out;
}

StudyCheckResult run_study_check(const AseModel& model, const StudyJob& job, const StudyCheckTask& task,
                                 const JobControl* ctl) {
  const StateSpace G = model_at(model, job.variable, task.value);
  if (task.V.rows() != G.n() || task.W.rows() != G.n() || task.V.cols() != task.W.cols() || task.V.cols() == 0) {
    throw InvalidInput("study check at " + to_string(job.variable) + " = " + std::to_string(task.value) + ": a pair V " +
                       std::to_string(task.V.rows()) + " x " + std::to_string(task.V.cols()) + ", W " +
                       std::to_string(task.W.rows()) + " x " + std::to_string(task.W.cols()) + " for a model of " +
                       std::to_string(G.n()) + " states");
  }
  StudyCheckResult out;
  out.index = task.index;
  out.value = task.value;
  if (ctl) ctl->check("study check");
  const Reference ref(G, job.frequency_points);
  out.projection_error = ref.error(project(G, task.V, task.W));
  if (task.modes) {
    const Mode m = least_damped(G.A);
    out.full_mode = {m.frequency, m.damping};
  }
  for (const StateSpace& c : task.candidates) {
    if (ctl) ctl->check("study check");
    if (c.m() != G.m() || c.p() != G.p()) {
      throw InvalidInput("study check: a candidate with " + std::to_string(c.m()) + " inputs and " +
                         std::to_string(c.p()) + " outputs for a model of " + std::to_string(G.m()) + " and " +
                         std::to_string(G.p()));
    }
    out.errors.push_back(ref.error(c));
    if (task.modes) {
      const Mode m = least_damped(c.A);
      out.modes.push_back({m.frequency, m.damping});
    }
  }
  return out;
}

namespace {

class LocalPoints : public StudyPointRunner {
 public:
  std::vector<StudyPointResult> run_points(const AseModel& model, const StudyJob& job, const JobControl* ctl) override {
    std::vector<StudyPointResult> out;
    const size_t Nv = job.values.size(), N = Nv * (job.mach_models.size() + 1);
    for (size_t i = 0; i < N; ++i) {
      if (ctl) {
        ctl->check("study: local reductions");
        ctl->report(0.6 * i / N, "local balanced truncation " + std::to_string(i + 1) + " of " + std::to_string(N));
      }
      const auto start = std::chrono::steady_clock::now();
      out.push_back(run_study_point(study_model(model, job, static_cast<int>(i / Nv)), job, static_cast<int>(i),
                                    job.values[i % Nv], ctl));
      out.back().elapsed_s = out.back().run_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    }
    return out;
  }
  std::vector<nlohmann::json> run_analyses(const std::vector<const AseModel*>& models, const StudyJob& job,
                                           const FlutterOptions& sweep, const JobControl* ctl) override {
    std::vector<nlohmann::json> out;
    for (size_t k = 0; k < models.size(); ++k) {
      if (ctl) ctl->report(0.9 * k / models.size(), "flutter sweep at Mach " + std::to_string(job.mach[k]));
      out.push_back(run_analyze_job(*models[k], sweep, nullptr, ctl));
    }
    return out;
  }
  std::vector<nlohmann::json> run_syntheses(const AseModel& model, const StudyJob& job,
                                            const JobControl* ctl) override {
    std::vector<nlohmann::json> out;
    for (size_t k = 0; k < job.values.size(); ++k) {
      if (ctl) ctl->report(0.9 * k / job.values.size(), "synthesis at q = " + std::to_string(job.values[k]));
      SynthesizeJob s = job.synthesis;
      s.design_q = job.values[k];
      out.push_back(run_synthesize_job(model, s, ctl));
    }
    return out;
  }
  std::vector<StudyCheckResult> run_checks(const AseModel& model, const StudyJob& job,
                                           const std::vector<StudyCheckTask>& tasks, const JobControl* ctl) override {
    std::vector<StudyCheckResult> out;
    for (size_t k = 0; k < tasks.size(); ++k) {
      if (ctl) ctl->report(0.6 + 0.35 * k / tasks.size(), "checks " + std::to_string(k) + " / " + std::to_string(tasks.size()));
      const auto start = std::chrono::steady_clock::now();
      out.push_back(run_study_check(study_model(model, job, tasks[k].mach_index), job, tasks[k], ctl));
      out.back().elapsed_s = out.back().run_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    }
    return out;
  }
};

// The Mach axis: one Mach number per model, ascending (none without mach_models).
void check_mach_axis(const StudyJob& job) {
  if (job.mach.empty() && job.mach_models.empty()) return;
  if (job.mach.size() != job.mach_models.size() + 1) {
    throw InvalidInput("study: " + std::to_string(job.mach.size()) + " Mach numbers for " +
                       std::to_string(job.mach_models.size() + 1) + " models (the model and --mach-models)");
  }
  for (size_t k = 0; k < job.mach.size(); ++k) {
    if (!(job.mach[k] >= 0 && job.mach[k] < 5) || (k > 0 && !(job.mach[k] > job.mach[k - 1]))) {
      throw InvalidInput("study: the Mach numbers are not ascending in [0, 5) at " + std::to_string(k + 1));
    }
  }
}

// The first crossing of max Re lambda = 0 by the cubic interpolant of a
// family over the grid (bisected to 1e-9 relative): the family's flutter point.
std::optional<std::pair<double, double>> family_flutter(const std::vector<double>& grid,
                                                        const std::vector<StateSpace>& family) {
  auto growth = [&](double x) { return least_damped(interpolate(grid, family, x, Interpolation::kCubic).A).max_real; };
  const int scan = 20 * static_cast<int>(grid.size());
  double lo = grid.front(), g_lo = growth(lo);
  for (int i = 1; i <= scan; ++i) {
    const double hi = grid.front() + (grid.back() - grid.front()) * i / scan, g_hi = growth(hi);
    if (g_lo < 0 && g_hi >= 0) {
      double a = lo, b = hi;
      for (int it = 0; it < 100 && b - a > 1e-9 * b; ++it) {
        const double c = 0.5 * (a + b);
        (growth(c) < 0 ? a : b) = c;
      }
      const double x = 0.5 * (a + b);
      return std::make_pair(x, least_damped(interpolate(grid, family, x, Interpolation::kCubic).A).frequency);
    }
    lo = hi;
    g_lo = g_hi;
  }
  return std::nullopt;
}

const char* to_string(StudyBasis b) { return b == StudyBasis::kAligned ? "aligned" : "global"; }

// A reduce study: the family over the grid (and the Mach axis), checked.
nlohmann::json run_family_study(const AseModel& model, const StudyJob& job, const JobControl* ctl,
                                StudyPointRunner& runner) {
  check_study(job);
  check_mach_axis(job);
  const std::vector<double>& grid = job.values;
  const size_t Nv = grid.size(), M = job.mach_models.size() + 1, N = M * Nv;
  const int r = *job.reduce.order;
  auto model_of = [&](size_t i) -> const AseModel& { return study_model(model, job, static_cast<int>(i / Nv)); };
  // 1. Each point's own balanced truncation at twice the order (its point
  // job, run_study_point, wherever the runner puts it): the point's
  // truncated Gramian factors L_c = V Sigma^{1/2}, L_o = W Sigma^{1/2}
  // (reduction/parametric.h). Kept unstable states come first in V and W
  // and are weighted above every stable direction, so that the global pair
  // keeps them.
  using Seconds = std::chrono::duration<double>;
  const auto points_start = std::chrono::steady_clock::now();
  const std::vector<StudyPointResult> local = runner.run_points(model, job, ctl);
  const double points_wall = Seconds(std::chrono::steady_clock::now() - points_start).count();
  if (local.size() != N) throw NumericalError("study: " + std::to_string(local.size()) + " point results for " + std::to_string(N) + " points");
  std::vector<StateSpace> full, local_reduced;
  std::vector<Eigen::MatrixXd> Lc, Lo;
  for (size_t i = 0; i < N; ++i) {
    if (ctl) ctl->check("study: global basis");
    const StudyPointResult& pt = local[i];
    full.push_back(model_at(model_of(i), job.variable, grid[i % Nv]));
    const int nu = pt.unstable_states, cols = static_cast<int>(pt.V.cols());
    if (pt.V.rows() != full.back().n() || pt.W.rows() != pt.V.rows() || pt.W.cols() != cols || cols < r ||
        pt.hsv.size() < cols - nu || pt.hsv.size() == 0 || (i > 0 && full.back().n() != full.front().n())) {
      throw NumericalError("study: the result of point " + std::to_string(i + 1) + " does not fit the model (V " +
                           std::to_string(pt.V.rows()) + " x " + std::to_string(cols) + ", " +
                           std::to_string(pt.hsv.size()) + " HSVs, " + std::to_string(full.back().n()) +
                           " states; every model of a study has as many states as the first)");
    }
    Eigen::VectorXd weight(cols);
    // Each point's Gramians scaled by its sigma_1: every flight condition
    // counts by its relative Hankel singular values, as the relative error
    // is measured (unscaled, the high-gain points near flutter dominate).
    for (int j = 0; j < cols; ++j) weight(j) = j < nu ? 10.0 : std::sqrt(pt.hsv(j - nu) / pt.hsv(0));
    Lc.push_back(pt.V * weight.asDiagonal());
    Lo.push_back(pt.W * weight.asDiagonal());
    local_reduced.push_back(project(full.back(), pt.V.leftCols(r), pt.W.leftCols(r)));
  }
  // 2. One Petrov-Galerkin pair for every point, and the family on it.
  const GlobalBasis basis = global_basis(Lc, Lo, r);
  std::vector<StateSpace> global;
  for (size_t i = 0; i < N; ++i) global.push_back(project(full[i], basis.V, basis.W));
  // 2b. Each point's own order-r balanced truncation in consistent
  // coordinates (Amsallem & Farhat, "An online method for interpolating
  // linear parametric reduced-order models", SIAM J. Sci. Comput. 33(5),
  // 2011, sec. 3): the local pair made orthonormal on the V side (V_i =
  // Q_i R_i, V'_i = Q_i, W'_i = W_i R_i^T: the same transfer function), then
  // turned by the orthogonal T_i closest to its predecessor's aligned basis
  // (orthogonal Procrustes: Q_i^T V~_prev = U S Z^T, T_i = U Z^T, V~_i =
  // Q_i T_i, W~_i = W'_i T_i), the predecessor being the previous grid point
  // (the first point of the previous Mach number for a grid's first point):
  // neighbours, which are interpolated together, are aligned with each
  // other. Orthogonal turns keep each local model as well conditioned as
  // its R_i. Measured against the global pair in parametric.h's comment.
  std::vector<StateSpace> aligned(N);
  double worst_cond_R = 1;
  {
    std::vector<Eigen::MatrixXd> V_aligned(N);
    for (size_t i = 0; i < N; ++i) {
      const Eigen::HouseholderQR<Eigen::MatrixXd> qr(local[i].V.leftCols(r));
      const Eigen::MatrixXd Q = qr.householderQ() * Eigen::MatrixXd::Identity(full[i].n(), r);
      const Eigen::MatrixXd R = qr.matrixQR().topRows(r).triangularView<Eigen::Upper>();
      const Eigen::JacobiSVD<Eigen::MatrixXd> sr(R);
      worst_cond_R = std::max(worst_cond_R, sr.singularValues()(0) / sr.singularValues()(r - 1));
      Eigen::MatrixXd T = Eigen::MatrixXd::Identity(r, r);
      const std::optional<size_t> prev = i % Nv > 0 ? std::optional<size_t>(i - 1)
                                         : i >= Nv  ? std::optional<size_t>(i - Nv)
                                                    : std::nullopt;
      if (prev) {
        const Eigen::JacobiSVD<Eigen::MatrixXd> sp(Q.transpose() * V_aligned[*prev], Eigen::ComputeFullU | Eigen::ComputeFullV);
        T = sp.matrixU() * sp.matrixV().transpose();
      }
      V_aligned[i] = Q * T;
      aligned[i] = project(full[i], V_aligned[i], local[i].W.leftCols(r) * R.transpose() * T);
    }
  }
  const bool use_aligned = job.basis == StudyBasis::kAligned;
  const std::vector<StateSpace>& family = use_aligned ? aligned : global;
  auto slice = [&](const std::vector<StateSpace>& f, size_t k) {
    return std::vector<StateSpace>(f.begin() + static_cast<std::ptrdiff_t>(k * Nv),
                                   f.begin() + static_cast<std::ptrdiff_t>((k + 1) * Nv));
  };
  // 3. The checks (check jobs, wherever the runner puts them): at every
  // point the global pair's model against the full one (the aligned
  // family's model there is the point's own truncation, measured by its
  // point job), at every midpoint of every Mach number's grid the
  // interpolants of both families against the full model assembled there.
  std::vector<StudyCheckTask> tasks;
  for (size_t i = 0; i < N; ++i) {
    tasks.push_back({static_cast<int>(i), static_cast<int>(i / Nv), grid[i % Nv], basis.V, basis.W, {}, false});
  }
  for (size_t k = 0; k < M; ++k) {
    const std::vector<StateSpace> g = slice(global, k), a = slice(aligned, k);
    for (size_t j = 0; j + 1 < Nv; ++j) {
      const double x = 0.5 * (grid[j] + grid[j + 1]);
      tasks.push_back({static_cast<int>(N + k * (Nv - 1) + j), static_cast<int>(k), x, basis.V, basis.W,
                       {interpolate(grid, g, x, Interpolation::kLinear), interpolate(grid, g, x, Interpolation::kCubic),
                        interpolate(grid, a, x, Interpolation::kLinear), interpolate(grid, a, x, Interpolation::kCubic)},
                       true});
    }
  }
  const auto checks_start = std::chrono::steady_clock::now();
  const std::vector<StudyCheckResult> checks = runner.run_checks(model, job, tasks, ctl);
  const double checks_wall = Seconds(std::chrono::steady_clock::now() - checks_start).count();
  // Each wave's wall time beside the sum of its jobs' own run times, and
  // where they ran: on k servers, (k wall - sum run) / jobs is the time per
  // job beyond the jobs themselves (submission, transport, idle tails).
  auto wave = [&](double wall, const auto& results) {
    double run = 0;
    std::map<std::string, int> where;
    for (const auto& x : results) {
      run += x.run_s;
      ++where[x.server.empty() ? std::string("(this job)") : x.server];
    }
    return nlohmann::json{{"wall_s", wall}, {"jobs", results.size()}, {"run_s", run}, {"jobs_per_server", where}};
  };
  const nlohmann::json waves = {{"points", wave(points_wall, local)}, {"checks", wave(checks_wall, checks)}};
  if (checks.size() != tasks.size()) throw NumericalError("study: " + std::to_string(checks.size()) + " check results for " + std::to_string(tasks.size()) + " checks");
  const bool over_mach = M > 1;
  nlohmann::json points = nlohmann::json::array();
  for (size_t i = 0; i < N; ++i) {
    const StudyPointResult& pt = local[i];
    nlohmann::json hsv = nlohmann::json::array();
    for (Eigen::Index h = 0; h < std::min<Eigen::Index>(pt.hsv.size(), r + 1); ++h) hsv.push_back(pt.hsv(h));
    nlohmann::json point = {{"value", grid[i % Nv]},
                            {"hsv", hsv},
                            {"unstable_states", pt.unstable_states},
                            {"local_bound", pt.local_bound},
                            {"norm", pt.norm},
                            // (absolute where G is 0, as the errors are; null where ||G|| is unknown)
                            {"relative_bound", pt.norm > 0    ? pt.local_bound / pt.norm
                                               : pt.norm == 0 ? pt.local_bound
                                                              : std::nan("")},
                            {"local_error", pt.local_error},
                            {"error", use_aligned ? pt.local_error : checks[i].projection_error},
                            {"global_error", checks[i].projection_error},
                            {"elapsed_s", pt.elapsed_s}};
    if (over_mach) point["mach"] = job.mach[i / Nv];
    if (!pt.server.empty()) {
      point["server"] = pt.server;
      point["job_id"] = pt.job_id;
      point["attempts"] = pt.attempts;
      point["run_s"] = pt.run_s;
      point["started_unix_s"] = pt.started_unix_s;
      point["check"] = {{"server", checks[i].server},
                        {"job_id", checks[i].job_id},
                        {"elapsed_s", checks[i].elapsed_s},
                        {"run_s", checks[i].run_s},
                        {"started_unix_s", checks[i].started_unix_s}};
    }
    points.push_back(std::move(point));
  }
  nlohmann::json midpoints = nlohmann::json::array();
  for (size_t t = N; t < checks.size(); ++t) {
    const StudyCheckResult& c = checks[t];
    if (c.errors.size() != 4 || c.modes.size() != 4) throw NumericalError("study: midpoint check " + std::to_string(t - N + 1) + " is incomplete");
    const size_t lin = use_aligned ? 2 : 0, cub = lin + 1;
    auto mode = [](const StudyMode& m) { return nlohmann::json{{"frequency", m.frequency}, {"damping", m.damping}}; };
    nlohmann::json m = {{"value", c.value},
                        {"projection_error", c.projection_error},
                        {"linear_error", c.errors[lin]},
                        {"cubic_error", c.errors[cub]},
                        {"global_linear_error", c.errors[0]},
                        {"global_cubic_error", c.errors[1]},
                        {"aligned_linear_error", c.errors[2]},
                        {"aligned_cubic_error", c.errors[3]},
                        {"full_mode", mode(c.full_mode)},
                        {"cubic_mode", mode(c.modes[cub])},
                        {"global_cubic_mode", mode(c.modes[1])},
                        {"aligned_cubic_mode", mode(c.modes[3])},
                        {"elapsed_s", c.elapsed_s}};
    if (over_mach) m["mach"] = job.mach[tasks[t].mach_index];
    if (!c.server.empty()) {
      m["server"] = c.server;
      m["job_id"] = c.job_id;
      m["attempts"] = c.attempts;
      m["run_s"] = c.run_s;
      m["started_unix_s"] = c.started_unix_s;
    }
    midpoints.push_back(std::move(m));
  }
  nlohmann::json doc = {
      {"job", "study"},
      {"variable", to_string(job.variable)},
      {"grid", grid},
      {"order", r},
      {"method", use_aligned ? "each point's own balanced truncation in consistent coordinates: V_i = Q_i R_i, "
                               "turned by the orthogonal Procrustes rotation onto its neighbour's basis (Amsallem & "
                               "Farhat 2011); elementwise linear and natural cubic interpolation"
                             : "one Petrov-Galerkin pair: square-root balanced truncation of the summed Gramians "
                               "of the points (their truncated factors V_i Sigma_i^1/2, W_i Sigma_i^1/2; Baur & "
                               "Benner 2009), W^T V = I; elementwise linear and natural cubic interpolation"},
      {"basis",
       {{"kind", to_string(job.basis)},
        {"sigma", std::vector<double>(basis.sigma.data(), basis.sigma.data() + basis.sigma.size())},
        {"cond_V", [&] {
           Eigen::JacobiSVD<Eigen::MatrixXd> sv(basis.V);
           return sv.singularValues()(0) / sv.singularValues()(sv.singularValues().size() - 1);
         }()}}},
      {"points", points},
      {"family", {{"A", stack(family, &StateSpace::A)}, {"B", stack(family, &StateSpace::B)},
                  {"C", stack(family, &StateSpace::C)}, {"D", stack(family, &StateSpace::D)}}},
      {"midpoints", midpoints},
      {"waves", waves},
      {"aligned", {{"worst_cond_R", worst_cond_R}}}};
  if (over_mach) doc["mach"] = job.mach;
  // 4. Each Mach number's family flutter point (the cubic interpolant's
  // first crossing of max Re lambda = 0) against the full model's (flutter.h).
  if (job.flutter) {
    nlohmann::json by_mach = nlohmann::json::array();
    for (size_t k = 0; k < M; ++k) {
      if (ctl) ctl->report(0.95, "flutter of the family");
      FlutterOptions fo;
      fo.variable = job.variable;
      fo.from = grid.front();
      fo.to = grid.back();
      fo.points = static_cast<int>(std::max<size_t>(4 * Nv, 40));
      const FlutterResult fr = analyze_flutter(study_model(model, job, static_cast<int>(k)), fo, nullptr, ctl);
      nlohmann::json fl = nlohmann::json::object();
      if (fr.flutter) fl["full"] = {{"value", job.variable == SweepVariable::kVelocity ? fr.flutter->velocity
                                                                                      : fr.flutter->dynamic_pressure},
                                    {"frequency", fr.flutter->frequency}};
      if (const auto crossing = family_flutter(grid, slice(family, k))) {
        fl["family"] = {{"value", crossing->first}, {"frequency", crossing->second}};
        if (fr.flutter) fl["relative_error"] = std::abs(crossing->first - fl["full"]["value"].get<double>()) / fl["full"]["value"].get<double>();
      }
      if (over_mach) fl["mach"] = job.mach[k];
      by_mach.push_back(std::move(fl));
    }
    if (over_mach) {
      doc["flutter_by_mach"] = by_mach;
    } else {
      doc["flutter"] = by_mach[0];
    }
  }
  return doc;
}

// An analyze study: the flutter boundary over a Mach axis, and with an
// order the reduced family's flutter point at each Mach number beside it.
nlohmann::json run_analyze_study(const AseModel& model, const StudyJob& job, const JobControl* ctl,
                                 StudyPointRunner& runner) {
  if (job.mach.empty() && job.mach_models.empty()) {
    throw InvalidInput("study: an analyze study takes a Mach axis (--mach, and --mach-models for more than one)");
  }
  check_mach_axis(job);
  std::vector<const AseModel*> models{&model};
  for (const AseModel& m : job.mach_models) models.push_back(&m);
  FlutterOptions sweep;
  sweep.variable = job.variable;
  sweep.from = job.values.front();
  sweep.to = job.values.back();
  sweep.points = static_cast<int>(job.values.size());
  const std::vector<nlohmann::json> docs = runner.run_analyses(models, job, sweep, ctl);
  if (docs.size() != models.size()) throw NumericalError("study: " + std::to_string(docs.size()) + " analyses for " + std::to_string(models.size()) + " models");
  nlohmann::json boundary = nlohmann::json::array();
  for (size_t k = 0; k < docs.size(); ++k) {
    nlohmann::json b = {{"mach", job.mach[k]}, {"flutter", docs[k].value("flutter", nlohmann::json())}};
    if (docs[k].contains("server")) b["server"] = docs[k]["server"];
    if (docs[k].contains("job_id")) b["job_id"] = docs[k]["job_id"];
    boundary.push_back(std::move(b));
  }
  nlohmann::json doc = {{"job", "study"},
                        {"do", "analyze"},
                        {"variable", to_string(job.variable)},
                        {"grid", job.values},
                        {"mach", job.mach},
                        {"method", "each Mach model's flutter sweep (analyze job, flutter.h) over the grid; the boundary is "
                                   "the first crossing of each"},
                        {"boundary", boundary},
                        {"analyses", docs}};
  if (job.reduce.order) {
    // The reduced family over the same (Mach, grid) points: its flutter
    // point at each Mach number against the sweep's (the analyze job's).
    StudyJob reduce = job;
    reduce.analyze = false;
    reduce.flutter = true;
    nlohmann::json fam = run_family_study(model, reduce, ctl, runner);
    for (size_t k = 0; k < boundary.size(); ++k) {
      const nlohmann::json& f = fam["flutter_by_mach"].at(k);
      nlohmann::json& b = doc["boundary"][k];
      if (f.contains("family")) {
        b["family"] = f["family"];
        const nlohmann::json& full = b["flutter"];
        const char* key = job.variable == SweepVariable::kVelocity ? "speed" : "dynamic_pressure";
        if (full.is_object() && full.contains(key) && full[key].is_number()) {
          b["family"]["relative_error"] = std::abs(f["family"]["value"].get<double>() - full[key].get<double>()) /
                                          full[key].get<double>();
        }
      }
    }
    doc["order"] = *job.reduce.order;
    doc["family_study"] = std::move(fam);
  }
  return doc;
}

// A synthesize study: [N]'s designs at every dynamic pressure of the grid
// (each an ordinary synthesize job), side by side, and each (method, R_u)'s
// controllers stacked over q. The reoptimized controllers of [N]'s
// parametrization (eqs 21-23) share the plant's key modal states as their
// state, so their stacks are in common coordinates; the others' are each
// design's own (documented per schedule).
nlohmann::json run_synthesize_study(const AseModel& model, const StudyJob& job, const JobControl* ctl,
                                    StudyPointRunner& runner) {
  if (job.variable != SweepVariable::kDynamicPressure) {
    throw InvalidInput("study: a synthesize study is over the dynamic pressure (--q): [N] designs at a q, at the "
                       "model's speed");
  }
  if (!job.mach.empty() || !job.mach_models.empty()) {
    throw InvalidInput("study: a synthesize study takes no Mach axis (one plant, designed at every q)");
  }
  const std::vector<nlohmann::json> docs = runner.run_syntheses(model, job, ctl);
  if (docs.size() != job.values.size()) {
    throw NumericalError("study: " + std::to_string(docs.size()) + " designs for " + std::to_string(job.values.size()) + " points");
  }
  const std::vector<std::string> kept = {"method", "order", "R_u", "J", "J_lqg", "closed_loop_stable",
                                         "closed_loop_spectral_abscissa", "gain_margins_db", "phase_margins_deg",
                                         "closed_loop_flutter_q", "rms", "iterations", "error"};
  nlohmann::json points = nlohmann::json::array();
  // (method, R_u) -> the controllers over the grid, in order.
  std::map<std::pair<std::string, double>, std::vector<nlohmann::json>> schedules;
  std::map<std::pair<std::string, double>, int> stable;
  for (size_t k = 0; k < docs.size(); ++k) {
    const nlohmann::json& d = docs[k];
    nlohmann::json designs = nlohmann::json::array();
    std::map<double, double> j_lqg;  // R_u -> the LQG design's J at this q
    for (const auto& des : d.value("designs", nlohmann::json::array())) {
      if (des.value("method", "") == "lqg" && des.contains("J") && des["J"].is_number()) j_lqg[des.value("R_u", 0.0)] = des["J"];
    }
    for (const auto& des : d.value("designs", nlohmann::json::array())) {
      nlohmann::json s = nlohmann::json::object();
      for (const std::string& key : kept) {
        if (des.contains(key)) s[key] = des[key];
      }
      const double ru = des.value("R_u", 0.0);
      if (j_lqg.count(ru) && des.contains("J") && des["J"].is_number() && j_lqg[ru] > 0) {
        s["J_over_J_lqg"] = des["J"].get<double>() / j_lqg[ru];
      }
      designs.push_back(std::move(s));
      const auto key = std::make_pair(des.value("method", std::string()), ru);
      schedules[key].push_back(des.contains("controller") ? des["controller"] : nlohmann::json());
      if (des.value("closed_loop_stable", false)) ++stable[key];
    }
    nlohmann::json pt = {{"value", job.values[k]},
                         {"design_q", d.value("design_q", nlohmann::json())},
                         {"open_loop_flutter_q", d.value("open_loop_flutter_q", nlohmann::json())},
                         {"designs", designs}};
    for (const char* key : {"server", "job_id", "attempts"}) {
      if (d.contains(key)) pt[key] = d[key];
    }
    if (d.contains("timings")) pt["run_s"] = d["timings"].value("job_s", 0.0);
    points.push_back(std::move(pt));
  }
  nlohmann::json out_schedules = nlohmann::json::array();
  for (const auto& [key, controllers] : schedules) {
    if (controllers.size() != docs.size()) continue;  // not designed at every point
    bool complete = true;
    for (const auto& c : controllers) complete = complete && c.is_object() && c.contains("A");
    nlohmann::json sc = {{"method", key.first},
                         {"R_u", key.second},
                         {"stable_at", stable[key]},
                         {"coordinates", key.first == "reoptimized"
                                             ? "the plant's key modal states ([N] eqs 21-23): common to every q"
                                             : "each design's own"}};
    if (complete) {
      for (const char* M : {"A", "B", "C", "D"}) {
        nlohmann::json stack_m = nlohmann::json::array();
        for (const auto& c : controllers) stack_m.push_back(c[M]);
        sc[M] = std::move(stack_m);
      }
    }
    out_schedules.push_back(std::move(sc));
  }
  return {{"job", "study"},
          {"do", "synthesize"},
          {"variable", to_string(job.variable)},
          {"grid", job.values},
          {"order", job.synthesis.order},
          {"method", "[N]'s designs (synthesize job, synthesis_job.h) at every q of the grid; each (method, R_u)'s "
                     "controllers stacked over q"},
          {"points", points},
          {"schedules", out_schedules}};
}

}  // namespace

nlohmann::json run_study_job(const AseModel& model, const StudyJob& job, const JobControl* ctl,
                             StudyPointRunner* runner) {
  LocalPoints here;
  StudyPointRunner& run = runner ? *runner : here;
  if (job.synthesize) {
    if (job.values.empty()) throw InvalidInput("study: a synthesize study needs at least one q");
    for (size_t k = 0; k < job.values.size(); ++k) {
      if (!(std::isfinite(job.values[k]) && job.values[k] > 0)) throw InvalidInput("study: q = " + std::to_string(job.values[k]) + " is not positive");
    }
    return run_synthesize_study(model, job, ctl, run);
  }
  if (job.analyze) {
    if (job.values.size() < 2) throw InvalidInput("study: an analyze study needs a grid of at least 2 values");
    return run_analyze_study(model, job, ctl, run);
  }
  return run_family_study(model, job, ctl, run);
}

}  // namespace ase
