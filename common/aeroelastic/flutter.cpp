#include "aeroelastic/flutter.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/errors.h"
#include "core/thread_pool.h"

namespace ase {

FlightCondition sweep_condition(const AseModel& m, SweepVariable v, double x) {
  if (v == SweepVariable::kVelocity) return FlightCondition::from_density(x, m.density);
  return FlightCondition{m.flight.velocity, x};
}

namespace {

FlightCondition condition(const AseModel& m, SweepVariable v, double x) { return sweep_condition(m, v, x); }

Eigen::VectorXcd eigenvalues_at(const AseModel& m, SweepVariable v, double x) {
  try {
    const StateSpace sys = assemble(m, condition(m, v, x));
    Eigen::EigenSolver<Eigen::MatrixXd> es(sys.A, false);
    if (es.info() != Eigen::Success) {
      throw NumericalError("the eigenvalue iteration did not converge");
    }
    return es.eigenvalues();
  } catch (const Cancelled&) {
    throw;
  } catch (const std::exception& e) {
    throw InvalidInput("analyze_flutter: at " + to_string(v) + " = " + format_number(x) + ": " + e.what());
  }
}

double max_growth(const Eigen::VectorXcd& ev, double threshold, int* arg = nullptr) {
  double best = -std::numeric_limits<double>::infinity();
  for (int i = 0; i < ev.size(); ++i) {
    const double g = ev(i).real() - threshold * std::max(1.0, std::abs(ev(i)));
    if (g > best) {
      best = g;
      if (arg != nullptr) *arg = i;
    }
  }
  return best;
}

// Reorders `next` to follow `prev` branch by branch: repeatedly pairs the
// closest remaining (prev, next) eigenvalues (greedy assignment on the
// distance relative to the eigenvalue size).
Eigen::VectorXcd track(const Eigen::VectorXcd& prev, const Eigen::VectorXcd& next) {
  const int n = static_cast<int>(prev.size());
  struct Pair {
    double d;
    int i, j;
  };
  std::vector<Pair> pairs;
  pairs.reserve(static_cast<size_t>(n) * n);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      pairs.push_back({std::abs(prev(i) - next(j)) / (1.0 + std::abs(prev(i))), i, j});
    }
  }
  std::sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) { return a.d < b.d; });
  std::vector<char> used_i(n, 0), used_j(n, 0);
  Eigen::VectorXcd out(n);
  int assigned = 0;
  for (const Pair& p : pairs) {
    if (used_i[p.i] || used_j[p.j]) continue;
    used_i[p.i] = used_j[p.j] = 1;
    out(p.i) = next(p.j);
    if (++assigned == n) break;
  }
  return out;
}

}  // namespace

std::string to_string(SweepVariable v) { return v == SweepVariable::kVelocity ? "V" : "q"; }

SweepVariable parse_sweep_variable(const std::string& text) {
  if (text == "V" || text == "v" || text == "velocity") return SweepVariable::kVelocity;
  if (text == "q" || text == "Q" || text == "dynamic_pressure") return SweepVariable::kDynamicPressure;
  throw InvalidInput("unknown sweep variable '" + text + "' (expected V or q)");
}

FlutterResult analyze_flutter(const AseModel& model, const FlutterOptions& o, ThreadPool* pool,
                              const JobControl* control) {
  const std::string ctx = "analyze_flutter";
  model.validate(ctx);
  if (!std::isfinite(o.from) || !std::isfinite(o.to) || !(o.from < o.to)) {
    throw InvalidInput(ctx + ": the sweep range [" + format_number(o.from) + ", " + format_number(o.to) +
                       "] must be finite with from < to");
  }
  if (o.variable == SweepVariable::kVelocity && !(o.from > 0.0)) {
    throw InvalidInput(ctx + ": a velocity sweep must start above 0 m/s (at V = 0 the lag "
                       "poles -2V beta/c sit at the origin)");
  }
  if (o.variable == SweepVariable::kDynamicPressure && !(o.from >= 0.0)) {
    throw InvalidInput(ctx + ": a dynamic-pressure sweep must start at q >= 0");
  }
  if (o.points < 2 || o.points > 100000) {
    throw InvalidInput(ctx + ": points = " + std::to_string(o.points) + " must be in [2, 100000]");
  }
  FlutterResult res;
  res.variable = o.variable;
  const int P = o.points;
  std::vector<Eigen::VectorXcd> ev(P);
  std::vector<double> x(P);
  for (int i = 0; i < P; ++i) x[i] = o.from + (o.to - o.from) * i / (P - 1);
  std::atomic<int> done{0};
  auto body = [&](int i) {
    if (control != nullptr) control->check("the flutter sweep");
    ev[i] = eigenvalues_at(model, o.variable, x[i]);
    const int d = ++done;
    if (control != nullptr) control->report(0.9 * d / P, "root locus");
  };
  if (pool != nullptr) {
    pool->parallel_for(P, body);
  } else {
    for (int i = 0; i < P; ++i) body(i);
  }
  // Tracking: order the first point by frequency, then follow each branch.
  {
    std::vector<int> idx(ev[0].size());
    std::iota(idx.begin(), idx.end(), 0);
    std::sort(idx.begin(), idx.end(), [&](int a, int b) {
      const double fa = std::abs(ev[0](a).imag()), fb = std::abs(ev[0](b).imag());
      if (fa != fb) return fa < fb;
      return ev[0](a).imag() > ev[0](b).imag();
    });
    Eigen::VectorXcd sorted(ev[0].size());
    for (size_t i = 0; i < idx.size(); ++i) sorted(static_cast<int>(i)) = ev[0](idx[i]);
    ev[0] = sorted;
    for (int i = 1; i < P; ++i) ev[i] = track(ev[i - 1], ev[i]);
  }
  std::vector<int> branches;  // oscillatory branches in the upper half plane at the start
  for (int j = 0; j < ev[0].size(); ++j) {
    if (ev[0](j).imag() > 0.0) branches.push_back(j);
  }
  for (int i = 0; i < P; ++i) {
    RootLocusPoint pt;
    pt.value = x[i];
    const FlightCondition fc = condition(model, o.variable, x[i]);
    pt.velocity = fc.velocity;
    pt.dynamic_pressure = fc.dynamic_pressure;
    pt.eigenvalues = ev[i];
    pt.max_real = ev[i].real().maxCoeff();
    for (int j : branches) {
      TrackedMode m;
      m.eigenvalue = ev[i](j).imag() >= 0 ? ev[i](j) : std::conj(ev[i](j));
      m.frequency = std::abs(ev[i](j).imag());
      const double mag = std::abs(ev[i](j));
      m.damping = mag > 0 ? -ev[i](j).real() / mag : 0.0;
      pt.modes.push_back(m);
    }
    res.points.push_back(std::move(pt));
  }
  // First crossing.
  if (max_growth(ev[0], o.threshold) > 0.0) {
    res.unstable_at_start = true;
    return res;
  }
  int first = -1;
  for (int i = 1; i < P; ++i) {
    if (max_growth(ev[i], o.threshold) > 0.0) {
      first = i;
      break;
    }
  }
  if (first < 0) return res;
  double lo = x[first - 1], hi = x[first];
  Eigen::VectorXcd ev_hi = ev[first];
  while (hi - lo > o.tolerance * std::max(1.0, std::abs(hi))) {
    if (control != nullptr) control->check("the flutter bisection");
    const double mid = 0.5 * (lo + hi);
    Eigen::VectorXcd e = eigenvalues_at(model, o.variable, mid);
    if (max_growth(e, o.threshold) > 0.0) {
      hi = mid;
      ev_hi = e;
    } else {
      lo = mid;
    }
    ++res.bisection_steps;
    if (res.bisection_steps > 200) break;
  }
  res.bisection.iterations = res.bisection_steps;
  const bool bracketed = hi - lo <= o.tolerance * std::max(1.0, std::abs(hi));
  res.bisection.termination = bracketed ? Termination::kConverged : Termination::kMaxIterations;
  res.bisection.message = std::string("flutter bisection: bracket ") + format_number(hi - lo) +
                          (bracketed ? " <= " : " > ") + "tolerance * max(1, |hi|) = " +
                          format_number(o.tolerance * std::max(1.0, std::abs(hi))) + " after " +
                          std::to_string(res.bisection_steps) + " halvings";
  int arg = -1;
  max_growth(ev_hi, o.threshold, &arg);
  FlutterPoint fp;
  const FlightCondition fc = condition(model, o.variable, 0.5 * (lo + hi));
  fp.velocity = fc.velocity;
  fp.dynamic_pressure = fc.dynamic_pressure;
  fp.frequency = std::abs(ev_hi(arg).imag());
  fp.divergence = fp.frequency <= 1e-8 * std::max(1.0, std::abs(ev_hi(arg)));
  // The branch: the tracked eigenvalue at the first unstable grid point closest to it.
  double best = std::numeric_limits<double>::infinity();
  for (int j = 0; j < ev[first].size(); ++j) {
    const double d = std::abs(ev[first](j) - ev_hi(arg));
    if (d < best) {
      best = d;
      fp.branch = j;
    }
  }
  res.flutter = fp;
  if (control != nullptr) control->report(1.0, "flutter located");
  return res;
}

}  // namespace ase
