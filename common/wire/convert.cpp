#include "wire/text.h"
#include "wire/convert.h"

#include <algorithm>

#include <cmath>
#include <cstring>
#include <sstream>
#include <tuple>
#include <utility>

#include "core/errors.h"
#include "io/ase_json.h"
#include "reduction/frequency_limited.h"

namespace ase::wire {

ase_wire::DenseMatrix to_wire(const Eigen::MatrixXd& M) {
  ase_wire::DenseMatrix w;
  w.rows(static_cast<uint32_t>(M.rows()));
  w.cols(static_cast<uint32_t>(M.cols()));
  w.values(std::vector<double>(M.data(), M.data() + M.size()));
  return w;
}

Eigen::MatrixXd from_wire(const ase_wire::DenseMatrix& w, const std::string& field) {
  const uint64_t expected = static_cast<uint64_t>(w.rows()) * w.cols();
  if (w.values().size() != expected) {
    std::ostringstream os;
    os << field << ": " << w.values().size() << " values for a " << w.rows() << " x " << w.cols()
       << " matrix";
    throw InvalidInput(os.str());
  }
  Eigen::MatrixXd M(w.rows(), w.cols());
  if (expected > 0) std::memcpy(M.data(), w.values().data(), expected * sizeof(double));
  return M;
}

namespace {

// FNV-1a 64 over raw bytes: the model cache's content hashes.
class Fnv1a {
 public:
  void mix(const void* data, size_t bytes) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (size_t i = 0; i < bytes; ++i) {
      h_ ^= p[i];
      h_ *= 1099511628211ULL;
    }
  }
  void matrix(const Eigen::MatrixXd& M) {
    const int64_t shape[2] = {M.rows(), M.cols()};
    mix(shape, sizeof shape);
    mix(M.data(), sizeof(double) * M.size());
  }
  void kinds(const std::vector<StateKind>& state_kinds, OutputKind output) {
    for (StateKind k : state_kinds) {
      const int v = static_cast<int>(k);
      mix(&v, sizeof v);
    }
    const int ok = static_cast<int>(output);
    mix(&ok, sizeof ok);
  }
  std::string hex() const {
    char buf[17];
    std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h_));
    return buf;
  }

 private:
  uint64_t h_ = 1469598103934665603ULL;
};


StateKind kind_from_wire(ase_wire::WireStateKind k, const std::string& ctx) {
  switch (k) {
    case ase_wire::SK_DISPLACEMENT: return StateKind::kDisplacement;
    case ase_wire::SK_VELOCITY: return StateKind::kVelocity;
    case ase_wire::SK_ACCELERATION: return StateKind::kAcceleration;
    case ase_wire::SK_LAG: return StateKind::kLag;
    case ase_wire::SK_ACTUATOR: return StateKind::kActuator;
    case ase_wire::SK_GUST: return StateKind::kGust;
    case ase_wire::SK_OTHER: return StateKind::kOther;
  }
  throw InvalidInput(ctx + ": unknown state kind value " + std::to_string(static_cast<int>(k)));
}

ase_wire::WireStateKind kind_to_wire(StateKind k) {
  switch (k) {
    case StateKind::kDisplacement: return ase_wire::SK_DISPLACEMENT;
    case StateKind::kVelocity: return ase_wire::SK_VELOCITY;
    case StateKind::kAcceleration: return ase_wire::SK_ACCELERATION;
    case StateKind::kLag: return ase_wire::SK_LAG;
    case StateKind::kActuator: return ase_wire::SK_ACTUATOR;
    case StateKind::kGust: return ase_wire::SK_GUST;
    case StateKind::kOther: return ase_wire::SK_OTHER;
  }
  return ase_wire::SK_OTHER;
}

std::vector<ase_wire::WireStateKind> kinds_to_wire(const std::vector<StateKind>& kinds) {
  std::vector<ase_wire::WireStateKind> w;
  for (StateKind k : kinds) w.push_back(kind_to_wire(k));
  return w;
}

OutputKind output_from_wire(ase_wire::WireOutputKind k, const std::string& ctx) {
  switch (k) {
    case ase_wire::OK_DISPLACEMENT: return OutputKind::kDisplacement;
    case ase_wire::OK_VELOCITY: return OutputKind::kVelocity;
    case ase_wire::OK_ACCELERATION: return OutputKind::kAcceleration;
    case ase_wire::OK_UNSPECIFIED: return OutputKind::kUnspecified;
  }
  throw InvalidInput(ctx + ": unknown output kind value " + std::to_string(static_cast<int>(k)));
}

ase_wire::WireOutputKind output_to_wire(OutputKind k) {
  switch (k) {
    case OutputKind::kDisplacement: return ase_wire::OK_DISPLACEMENT;
    case OutputKind::kVelocity: return ase_wire::OK_VELOCITY;
    case OutputKind::kAcceleration: return ase_wire::OK_ACCELERATION;
    case OutputKind::kUnspecified: return ase_wire::OK_UNSPECIFIED;
  }
  return ase_wire::OK_UNSPECIFIED;
}

LyapunovMethod lyap_from_wire(ase_wire::WireLyapunov l) {
  if (l == ase_wire::LYAP_HAMMARLING) return LyapunovMethod::kHammarling;
  if (l == ase_wire::LYAP_BARTELS_STEWART) return LyapunovMethod::kBartelsStewart;
  throw InvalidInput("job parameters: unknown Lyapunov method value " +
                     std::to_string(static_cast<int>(l)));
}
ase_wire::WireLyapunov lyap_to_wire(LyapunovMethod m) {
  return m == LyapunovMethod::kHammarling ? ase_wire::LYAP_HAMMARLING
                                          : ase_wire::LYAP_BARTELS_STEWART;
}

// A number of a study point's or check's document: nlohmann::json writes a
// NaN as null, which is read back as NaN.
double number_or_nan(const nlohmann::json& v) { return v.is_null() ? std::nan("") : v.get<double>(); }

}  // namespace

ase_wire::StateSpaceData to_wire(const StateSpace& sys) {
  ase_wire::StateSpaceData w;
  w.name(sys.name);
  w.time_unit(sys.time_unit);
  w.a(to_wire(sys.A));
  w.b(to_wire(sys.B));
  w.c(to_wire(sys.C));
  w.d(to_wire(sys.D));
  w.state_kinds(kinds_to_wire(sys.state_kinds));
  w.output_kind(output_to_wire(sys.output_kind));
  w.sparse(false);
  w.has_e(false);
  return w;
}

StateSpace from_wire(const ase_wire::StateSpaceData& w, const std::string& ctx, int max_states) {
  const int64_t n = w.sparse() ? w.a_sparse().rows() : w.a().rows();
  if (max_states > 0 && n > max_states) {
    std::ostringstream os;
    os << ctx << ": the model has " << n << " states, above this server's limit of " << max_states
       << " (asered --max-states)";
    throw InvalidInput(os.str());
  }
  if (w.has_e()) {
    throw InvalidInput(ctx + ": a descriptor model (E x' = A x + B u) is not a plain state space "
                             "(it is kept sparse: sparse_from_wire)");
  }
  StateSpace s;
  s.name = wire::text(w.name());
  s.time_unit = wire::text(w.time_unit());
  if (s.time_unit.empty()) s.time_unit = "s";
  if (w.sparse()) {
    const auto& sp = w.a_sparse();
    s.A = Eigen::MatrixXd(sparse_from_triplets(
        sp.rows(), sp.cols(), std::vector<long long>(sp.row_index().begin(), sp.row_index().end()),
        std::vector<long long>(sp.col_index().begin(), sp.col_index().end()), sp.values(), ctx + ": sparse A"));
  } else {
    s.A = from_wire(w.a(), ctx + ": A");
  }
  s.B = from_wire(w.b(), ctx + ": B");
  s.C = from_wire(w.c(), ctx + ": C");
  s.D = from_wire(w.d(), ctx + ": D");
  if (s.D.size() == 0) s.D = Eigen::MatrixXd::Zero(s.C.rows(), s.B.cols());
  for (auto k : w.state_kinds()) s.state_kinds.push_back(kind_from_wire(k, ctx));
  s.output_kind = output_from_wire(w.output_kind(), ctx);
  s.validate(ctx);
  return s;
}

ase_wire::ReduceParameters to_wire(const ReduceJob& job) {
  ase_wire::ReduceParameters p;
  const BalancedTruncationOptions& o = job.options;
  switch (o.method) {
    case BalanceMethod::kEig: p.method(ase_wire::BT_EIG); break;
    case BalanceMethod::kSqrt: p.method(ase_wire::BT_SQRT); break;
    case BalanceMethod::kBfSqrt: p.method(ase_wire::BT_BFSQRT); break;
    case BalanceMethod::kSpa: p.method(ase_wire::BT_SPA); break;
  }
  if (o.order) {
    p.order_rule(ase_wire::ORDER_FIXED);
    p.order(*o.order);
  } else if (o.hsv_tol) {
    p.order_rule(ase_wire::ORDER_HSV_TOL);
    p.hsv_tol(*o.hsv_tol);
  } else {
    p.order_rule(ase_wire::ORDER_ERROR_BOUND);
    p.error_bound(o.error_bound.value_or(0.0));
  }
  p.auto_alpha(job.auto_alpha);
  p.alpha(o.alpha);
  p.stability_boundary(o.stability_boundary);
  p.lyapunov(lyap_to_wire(o.lyapunov));
  p.path(to_string(job.path));
  p.adi_tol(job.adi.tol);
  p.adi_max_iterations(job.adi.max_iterations);
  p.adi_shifts(to_string(job.adi.shift_strategy));
  p.marginal_tol(o.marginal_tol);
  std::vector<double> bands;
  for (const FrequencyBand& b : job.bands) {
    bands.push_back(b.low);
    bands.push_back(b.high);
  }
  p.bands(bands);
  return p;
}

namespace {

void adi_from_wire(double tol, int64_t max_iterations, const std::string& shifts, LowRankAdiOptions& adi,
                   const std::string& ctx) {
  if (tol != 0) {
    if (!(tol > 0 && tol < 1)) throw InvalidInput(ctx + ": adi_tol " + format_number(tol) + " is not in (0, 1)");
    adi.tol = tol;
  }
  if (max_iterations < 0 || max_iterations > 100000) {
    throw InvalidInput(ctx + ": adi_max_iterations " + std::to_string(max_iterations) + " is not in [1, 100000]");
  }
  if (max_iterations > 0) adi.max_iterations = static_cast<int>(max_iterations);
  if (shifts.empty()) return;
  try {
    adi.shift_strategy = parse_adi_shift_strategy(shifts);
  } catch (const InvalidInput&) {
    throw InvalidInput(ctx + ": adi_shifts '" + shifts + "' is not projection or penzl");
  }
}

ase_wire::SparseMatrix sparse_to_wire(const Eigen::SparseMatrix<double>& S) {
  ase_wire::SparseMatrix w;
  w.rows(static_cast<uint32_t>(S.rows()));
  w.cols(static_cast<uint32_t>(S.cols()));
  std::vector<uint32_t> ri, ci;
  std::vector<double> v;
  ri.reserve(S.nonZeros());
  ci.reserve(S.nonZeros());
  v.reserve(S.nonZeros());
  for (int j = 0; j < S.outerSize(); ++j) {
    for (Eigen::SparseMatrix<double>::InnerIterator it(S, j); it; ++it) {
      ri.push_back(static_cast<uint32_t>(it.row()));
      ci.push_back(static_cast<uint32_t>(it.col()));
      v.push_back(it.value());
    }
  }
  w.row_index(std::move(ri));
  w.col_index(std::move(ci));
  w.values(std::move(v));
  return w;
}

Eigen::SparseMatrix<double> sparse_from_wire(const ase_wire::SparseMatrix& w, const std::string& what) {
  return sparse_from_triplets(w.rows(), w.cols(), std::vector<long long>(w.row_index().begin(), w.row_index().end()),
                              std::vector<long long>(w.col_index().begin(), w.col_index().end()), w.values(), what);
}

}  // namespace

bool is_sparse(const ase_wire::StateSpaceData& w) { return w.sparse() || w.has_e(); }

ase_wire::StateSpaceData to_wire(const SparseDescriptorModel& m) {
  m.validate("to_wire");
  ase_wire::StateSpaceData w;
  w.name(m.name);
  w.time_unit("s");
  w.sparse(true);
  w.a_sparse(sparse_to_wire(m.A));
  w.has_e(!m.identity_E());
  if (!m.identity_E()) w.e_sparse(sparse_to_wire(m.E));
  w.b(to_wire(m.B));
  w.c(to_wire(m.C));
  w.d(to_wire(m.feedthrough()));
  w.state_kinds(kinds_to_wire(m.state_kinds));
  w.output_kind(output_to_wire(m.output_kind));
  return w;
}

SparseDescriptorModel sparse_from_wire(const ase_wire::StateSpaceData& w, const std::string& ctx,
                                       int max_states) {
  const int64_t n = w.sparse() ? w.a_sparse().rows() : w.a().rows();
  if (max_states > 0 && n > max_states) {
    std::ostringstream os;
    os << ctx << ": the sparse model has " << n << " states, above this server's limit of " << max_states
       << " (asered --max-sparse-states)";
    throw InvalidInput(os.str());
  }
  SparseDescriptorModel m;
  m.name = wire::text(w.name());
  m.A = w.sparse() ? sparse_from_wire(w.a_sparse(), ctx + ": sparse A")
                   : Eigen::SparseMatrix<double>(from_wire(w.a(), ctx + ": A").sparseView());
  if (w.has_e()) m.E = sparse_from_wire(w.e_sparse(), ctx + ": sparse E");
  m.B = from_wire(w.b(), ctx + ": B");
  m.C = from_wire(w.c(), ctx + ": C");
  m.D = from_wire(w.d(), ctx + ": D");
  for (auto k : w.state_kinds()) m.state_kinds.push_back(kind_from_wire(k, ctx));
  m.output_kind = output_from_wire(w.output_kind(), ctx);
  m.validate(ctx);
  return m;
}

std::string content_hash(const SparseDescriptorModel& m) {
  Fnv1a h;
  for (const Eigen::SparseMatrix<double>* S : {&m.A, &m.E}) {
    Eigen::SparseMatrix<double> c = *S;
    c.makeCompressed();
    const int64_t shape[3] = {c.rows(), c.cols(), c.nonZeros()};
    h.mix(shape, sizeof shape);
    h.mix(c.outerIndexPtr(), sizeof(int) * (c.outerSize() + (c.rows() ? 1 : 0)));
    h.mix(c.innerIndexPtr(), sizeof(int) * c.nonZeros());
    h.mix(c.valuePtr(), sizeof(double) * c.nonZeros());
  }
  for (const Eigen::MatrixXd* M : {&m.B, &m.C, &m.D}) h.matrix(*M);
  h.kinds(m.state_kinds, m.output_kind);
  return h.hex();
}

ReduceJob from_wire(const ase_wire::ReduceParameters& p) {
  ReduceJob job;
  BalancedTruncationOptions& o = job.options;
  switch (p.method()) {
    case ase_wire::BT_EIG: o.method = BalanceMethod::kEig; break;
    case ase_wire::BT_SQRT: o.method = BalanceMethod::kSqrt; break;
    case ase_wire::BT_BFSQRT: o.method = BalanceMethod::kBfSqrt; break;
    case ase_wire::BT_SPA: o.method = BalanceMethod::kSpa; break;
    default:
      throw InvalidInput("reduce parameters: unknown method value " +
                         std::to_string(static_cast<int>(p.method())));
  }
  switch (p.order_rule()) {
    case ase_wire::ORDER_FIXED: o.order = p.order(); break;
    case ase_wire::ORDER_HSV_TOL: o.hsv_tol = p.hsv_tol(); break;
    case ase_wire::ORDER_ERROR_BOUND: o.error_bound = p.error_bound(); break;
    default:
      throw InvalidInput("reduce parameters: unknown order rule value " +
                         std::to_string(static_cast<int>(p.order_rule())));
  }
  job.auto_alpha = p.auto_alpha();
  if (p.alpha() != 0) o.alpha = p.alpha();  // 0: the default (1, no time-scale change)
  o.stability_boundary = p.stability_boundary();
  o.lyapunov = lyap_from_wire(p.lyapunov());
  job.path = parse_reduce_path(wire::text(p.path()));
  if (p.marginal_tol() != 0) {
    if (!(p.marginal_tol() > 0 && p.marginal_tol() < 1)) {
      throw InvalidInput("reduce parameters: marginal_tol " + format_number(p.marginal_tol()) + " is not in (0, 1)");
    }
    o.marginal_tol = p.marginal_tol();
  }
  adi_from_wire(p.adi_tol(), p.adi_max_iterations(), wire::text(p.adi_shifts()), job.adi, "reduce parameters");
  if (p.bands().size() % 2 != 0) {
    throw InvalidInput("reduce parameters: bands has " + std::to_string(p.bands().size()) +
                       " numbers; it takes pairs W1, W2");
  }
  for (size_t k = 0; k + 1 < p.bands().size(); k += 2) job.bands.push_back({p.bands()[k], p.bands()[k + 1]});
  if (!job.bands.empty()) validate_bands(job.bands, "reduce parameters");
  return job;
}

ase_wire::SweepParameters to_wire(const SweepJob& job) {
  const AlphaSweepOptions& o = job.options;
  ase_wire::SweepParameters p;
  p.alphas(o.alphas);
  p.alpha_min(o.alpha_min);
  p.alpha_max(o.alpha_max);
  p.points(o.points);
  std::vector<ase_wire::WireOutputKind> kinds;
  for (OutputKind k : o.output_kinds) kinds.push_back(output_to_wire(k));
  p.output_kinds(kinds);
  p.sensitivity(o.sensitivity);
  p.lyapunov(lyap_to_wire(o.lyapunov));
  p.path(to_string(job.path));
  p.adi_tol(job.adi.tol);
  p.adi_max_iterations(job.adi.max_iterations);
  p.adi_shifts(to_string(job.adi.shift_strategy));
  return p;
}

SweepJob from_wire(const ase_wire::SweepParameters& p) {
  SweepJob job;
  AlphaSweepOptions& o = job.options;
  o.alphas = p.alphas();
  // 0 means the default for each (AlphaSweepOptions: 1, 1e5, 11 points).
  if (p.alpha_min() != 0) o.alpha_min = p.alpha_min();
  if (p.alpha_max() != 0) o.alpha_max = p.alpha_max();
  if (p.points() != 0) o.points = p.points();
  for (auto k : p.output_kinds()) o.output_kinds.push_back(output_from_wire(k, "sweep parameters"));
  o.sensitivity = p.sensitivity();
  o.lyapunov = lyap_from_wire(p.lyapunov());
  job.path = parse_reduce_path(wire::text(p.path()));
  adi_from_wire(p.adi_tol(), p.adi_max_iterations(), wire::text(p.adi_shifts()), job.adi, "sweep parameters");
  return job;
}

JobKind from_wire(ase_wire::JobKind kind) {
  switch (kind) {
    case ase_wire::JOB_SWEEP: return JobKind::kSweep;
    case ase_wire::JOB_REDUCE: return JobKind::kReduce;
    case ase_wire::JOB_ANALYZE: return JobKind::kAnalyze;
    case ase_wire::JOB_SYNTHESIZE: return JobKind::kSynthesize;
    case ase_wire::JOB_STUDY: return JobKind::kStudy;
  }
  throw InvalidInput("job request: unknown job kind value " + std::to_string(static_cast<int>(kind)) +
                     " (supported: sweep, reduce, analyze, synthesize, study)");
}

ase_wire::JobKind to_wire(JobKind kind) {
  switch (kind) {
    case JobKind::kSweep: return ase_wire::JOB_SWEEP;
    case JobKind::kReduce: return ase_wire::JOB_REDUCE;
    case JobKind::kAnalyze: return ase_wire::JOB_ANALYZE;
    case JobKind::kSynthesize: return ase_wire::JOB_SYNTHESIZE;
    case JobKind::kStudy: return ase_wire::JOB_STUDY;
  }
  return ase_wire::JOB_REDUCE;
}

JobParameters parameters_from_wire(const ase_wire::JobRequest& r) {
  JobParameters p;
  p.kind = from_wire(r.kind());
  switch (p.kind) {
    case JobKind::kSweep: p.sweep = from_wire(r.sweep()); break;
    case JobKind::kReduce: p.reduce = from_wire(r.reduce()); break;
    case JobKind::kAnalyze: p.analyze = from_wire(r.analyze()); break;
    case JobKind::kSynthesize: p.synthesize = from_wire(r.synthesize()); break;
    case JobKind::kStudy:
      p.study = from_wire(r.study());
      // A synthesize study's designs: the request's synthesize parameters.
      if (p.study.synthesize) p.study.synthesis = from_wire(r.synthesize());
      break;
  }
  if (!text(r.study_id()).empty() && (p.kind == JobKind::kAnalyze || p.kind == JobKind::kSynthesize)) {
    // An analyze or synthesize study's point: an ordinary job (its own parameters).
  } else if (!text(r.study_id()).empty()) {
    if (p.kind != JobKind::kReduce) {
      throw InvalidInput("study_id is set on a " + to_string(r.kind()) + " job; a study's points are reduce, analyze "
                         "or synthesize jobs");
    }
    p.study = from_wire(r.study());
    if (p.study.values.size() != 1 || !p.study.reduce.order || r.study_point() < 0) {
      throw InvalidInput("study point " + std::to_string(r.study_point()) + " of " + text(r.study_id()) +
                         ": expected one flight condition, an order and an index >= 0");
    }
    if (r.study_check()) {
      StudyCheckTask t;
      t.index = r.study_point();
      t.value = p.study.values[0];
      t.modes = r.study_modes();
      if (r.study_basis().size() != 2) {
        throw InvalidInput("study check " + text(r.job_id()) + ": study_basis holds " +
                           std::to_string(r.study_basis().size()) + " matrices, expected V and W");
      }
      t.V = from_wire(r.study_basis()[0], "study check " + text(r.job_id()) + ": V");
      t.W = from_wire(r.study_basis()[1], "study check " + text(r.job_id()) + ": W");
      if (!t.V.allFinite() || !t.W.allFinite()) throw InvalidInput("study check " + text(r.job_id()) + ": V or W is not finite");
      for (size_t i = 0; i < r.study_models().size(); ++i) {
        t.candidates.push_back(from_wire(r.study_models()[i], "study check " + text(r.job_id()) + ": model " + std::to_string(i + 1)));
      }
      p.study_check = std::move(t);
    } else {
      p.study_point = r.study_point();
    }
  }
  return p;
}

ase_wire::JobRequest study_analyze_request(const ase_wire::JobRequest& study, const std::string& job_id, int index,
                                           const FlutterOptions& sweep) {
  ase_wire::JobRequest r;
  r.job_id(job_id);
  r.client_id(study.client_id());
  r.kind(ase_wire::JOB_ANALYZE);
  r.time_limit_s(study.time_limit_s());
  if (index == 0) {
    r.model_id(study.model_id());
    r.has_inline_ase(study.has_inline_ase());
    if (study.has_inline_ase()) r.inline_ase(study.inline_ase());
  } else {
    r.has_inline_ase(true);
    r.inline_ase(study.study().mach_models().at(static_cast<size_t>(index - 1)));
  }
  r.analyze(to_wire(sweep));
  r.study_id(study.job_id());
  r.study_point(index);
  return r;
}

ase_wire::JobRequest study_synthesize_request(const ase_wire::JobRequest& study, const std::string& job_id, int index,
                                              double q) {
  ase_wire::JobRequest r;
  r.job_id(job_id);
  r.client_id(study.client_id());
  r.kind(ase_wire::JOB_SYNTHESIZE);
  r.time_limit_s(study.time_limit_s());
  r.model_id(study.model_id());
  r.has_inline_ase(study.has_inline_ase());
  if (study.has_inline_ase()) r.inline_ase(study.inline_ase());
  ase_wire::SynthesizeParameters sp = study.synthesize();
  sp.has_design_q(true);
  sp.design_q(q);
  r.synthesize(sp);
  r.study_id(study.job_id());
  r.study_point(index);
  return r;
}

ase_wire::JobRequest study_check_request(const ase_wire::JobRequest& study, const std::string& job_id,
                                         const StudyCheckTask& task) {
  ase_wire::JobRequest r = study_point_request(study, job_id, task.index, task.value, task.mach_index);
  r.study_check(true);
  r.study_modes(task.modes);
  r.study_basis({to_wire(task.V), to_wire(task.W)});
  std::vector<ase_wire::StateSpaceData> models;
  for (const StateSpace& c : task.candidates) models.push_back(to_wire(c));
  r.study_models(models);
  return r;
}

namespace {
// A study job's own run time and start (its document's timings.job_s and
// started_unix_s; 0 where a server did not send them).
std::pair<double, double> run_and_start(const nlohmann::json& doc) {
  if (!doc.contains("timings") || !doc["timings"].is_object()) return {0.0, 0.0};
  return {doc["timings"].value("job_s", 0.0), doc["timings"].value("started_unix_s", 0.0)};
}
}  // namespace

StudyCheckResult study_check_from_wire(const ase_wire::JobResult& w) {
  const nlohmann::json doc = nlohmann::json::parse(w.document(), nullptr, false);
  const std::string context = "study check result " + text(w.job_id());
  if (doc.is_discarded() || !doc.contains("study_check")) throw InvalidInput(context + ": not a study check's result");
  const nlohmann::json& d = doc["study_check"];
  StudyCheckResult c;
  try {
    c.index = d.at("index").get<int>();
    c.value = d.at("value").get<double>();
    c.projection_error = number_or_nan(d.at("projection_error"));
    for (const auto& e : d.at("errors")) c.errors.push_back(number_or_nan(e));
    c.full_mode = {number_or_nan(d.at("full_mode").at("frequency")), number_or_nan(d.at("full_mode").at("damping"))};
    for (const auto& m : d.at("modes")) c.modes.push_back({number_or_nan(m.at("frequency")), number_or_nan(m.at("damping"))});
  } catch (const std::exception& e) {
    throw InvalidInput(context + ": " + e.what());
  }
  c.job_id = text(w.job_id());
  c.server = text(w.server_id());
  c.elapsed_s = w.elapsed_s();
  std::tie(c.run_s, c.started_unix_s) = run_and_start(doc);
  return c;
}

ase_wire::JobRequest study_point_request(const ase_wire::JobRequest& study, const std::string& job_id, int index,
                                         double value, int mach_index) {
  ase_wire::JobRequest r;
  r.job_id(job_id);
  r.client_id(study.client_id());
  r.kind(ase_wire::JOB_REDUCE);
  if (mach_index == 0) {
    r.model_id(study.model_id());
    r.has_inline_model(study.has_inline_model());
    if (study.has_inline_model()) r.inline_model(study.inline_model());
    r.has_inline_ase(study.has_inline_ase());
    if (study.has_inline_ase()) r.inline_ase(study.inline_ase());
  } else {
    r.has_inline_ase(true);
    r.inline_ase(study.study().mach_models().at(static_cast<size_t>(mach_index - 1)));
  }
  r.time_limit_s(study.time_limit_s());
  ase_wire::StudyParameters sp = study.study();
  sp.values({value});
  sp.mach({});  // the point's model is the request's own
  sp.mach_models({});
  r.study(sp);
  r.study_id(study.job_id());
  r.study_point(index);
  return r;
}

StudyPointResult study_point_from_wire(const ase_wire::JobResult& w) {
  const nlohmann::json doc = nlohmann::json::parse(w.document(), nullptr, false);
  const std::string context = "study point result " + text(w.job_id());
  if (doc.is_discarded() || !doc.contains("study_point") || w.factors().size() != 2) {
    throw InvalidInput(context + ": not a study point's result (document or factors missing)");
  }
  const nlohmann::json& d = doc["study_point"];
  StudyPointResult p;
  try {
    p.index = d.at("index").get<int>();
    p.value = d.at("value").get<double>();
    p.unstable_states = d.at("unstable_states").get<int>();
    p.local_bound = number_or_nan(d.at("local_bound"));
    p.local_error = number_or_nan(d.at("local_error"));
    p.norm = number_or_nan(d.value("norm", nlohmann::json()));  // absent from servers before it was sent
  } catch (const std::exception& e) {
    throw InvalidInput(context + ": " + e.what());
  }
  p.V = from_wire(w.factors()[0], context + ": V");
  p.W = from_wire(w.factors()[1], context + ": W");
  p.hsv = Eigen::Map<const Eigen::VectorXd>(w.hsv().data(), static_cast<Eigen::Index>(w.hsv().size()));
  p.job_id = text(w.job_id());
  p.server = text(w.server_id());
  p.elapsed_s = w.elapsed_s();
  std::tie(p.run_s, p.started_unix_s) = run_and_start(doc);
  if (p.V.rows() != p.W.rows() || p.V.cols() != p.W.cols() || !p.V.allFinite() || !p.W.allFinite() ||
      !p.hsv.allFinite()) {
    throw InvalidInput(context + ": V and W differ in shape or hold non-finite values");
  }
  return p;
}

ase_wire::JobResult to_wire(const JobResult& result) {
  ase_wire::JobResult w;
  w.kind(to_wire(result.kind));
  w.document(result.document.dump());
  if (result.reduced) {
    w.has_reduced(true);
    w.reduced(to_wire(*result.reduced));
  }
  if (result.kind == JobKind::kReduce) {
    w.hsv(std::vector<double>(result.hsv.data(), result.hsv.data() + result.hsv.size()));
  }
  if (result.study_point) w.factors({to_wire(result.study_point->V), to_wire(result.study_point->W)});
  if (result.sweep) {
    std::vector<ase_wire::SweepPointData> points;
    for (const AlphaPoint& p : result.sweep->points) {
      ase_wire::SweepPointData d;
      d.alpha(p.alpha);
      d.cond_a_tilde(p.cond_A_tilde);
      d.eps_c(p.eps_c);
      d.rel_residual_c(p.rel_residual_c);
      // In the order of the output kinds' names, as the document lists them.
      std::vector<const OutputPoint*> outputs;
      for (const OutputPoint& op : p.outputs) outputs.push_back(&op);
      std::sort(outputs.begin(), outputs.end(), [](const OutputPoint* a, const OutputPoint* b) {
        return to_string(a->kind) < to_string(b->kind);
      });
      std::vector<double> eps_o, residual_o;
      for (const OutputPoint* op : outputs) {
        eps_o.push_back(op->eps_o);
        residual_o.push_back(op->rel_residual_o);
      }
      d.eps_o(eps_o);
      d.rel_residual_o(residual_o);
      d.lhs(p.sensitivity ? p.sensitivity->lhs : 0.0);
      d.rhs(p.sensitivity ? p.sensitivity->rhs : 0.0);
      d.error(p.error);
      points.push_back(d);
    }
    w.sweep_points(points);
  }
  return w;
}

std::string content_hash(const StateSpace& sys) {
  Fnv1a h;
  for (const Eigen::MatrixXd* M : {&sys.A, &sys.B, &sys.C, &sys.D}) h.matrix(*M);
  h.kinds(sys.state_kinds, sys.output_kind);
  return h.hex();
}

ase_wire::AseModelData to_wire(const AseModel& m) {
  m.validate("to_wire");
  ase_wire::AseModelData w;
  w.name(m.name);
  w.form(to_string(m.form));
  w.mass(to_wire(m.mass));
  w.damping(to_wire(m.damping));
  w.stiffness(to_wire(m.stiffness));
  w.sensors(to_wire(m.sensors));
  w.sensor_output(output_to_wire(m.output_kind));
  w.rfa_a0(to_wire(m.aero.A0));
  w.rfa_a1(to_wire(m.aero.A1));
  w.rfa_a2(to_wire(m.aero.A2));
  std::vector<ase_wire::DenseMatrix> b;
  for (const auto& B : m.aero.B) b.push_back(to_wire(B));
  w.rfa_b(b);
  w.lags(m.aero.lags);
  w.n_controls(m.aero.n_controls);
  w.n_gusts(m.aero.n_gusts);
  w.reference_chord(m.reference_chord);
  std::vector<ase_wire::ControlSurfaceData> cs;
  for (const auto& c : m.controls) {
    ase_wire::ControlSurfaceData d;
    d.name(c.name);
    d.r(std::vector<double>(c.r.data(), c.r.data() + c.r.size()));
    d.stiffness(c.stiffness);
    d.rate_feedback(c.rate_feedback);
    d.actuator().num(c.actuator.num);
    d.actuator().den(c.actuator.den);
    cs.push_back(d);
  }
  w.controls(cs);
  w.gust_enabled(m.gust.enabled);
  w.gust_sigma(m.gust.sigma);
  w.gust_scale_length(m.gust.scale_length);
  w.velocity(m.flight.velocity);
  w.dynamic_pressure(m.flight.dynamic_pressure);
  w.density(m.density);
  return w;
}

AseModel from_wire(const ase_wire::AseModelData& w, const std::string& ctx, int max_states) {
  AseModel m;
  m.name = wire::text(w.name());
  m.form = parse_ase_form(wire::text(w.form()));
  m.mass = from_wire(w.mass(), ctx + ": mass");
  m.damping = from_wire(w.damping(), ctx + ": damping");
  m.stiffness = from_wire(w.stiffness(), ctx + ": stiffness");
  m.sensors = from_wire(w.sensors(), ctx + ": sensors");
  m.output_kind = output_from_wire(w.sensor_output(), ctx + ": sensor_output");
  m.aero.A0 = from_wire(w.rfa_a0(), ctx + ": rfa_a0");
  m.aero.A1 = from_wire(w.rfa_a1(), ctx + ": rfa_a1");
  m.aero.A2 = from_wire(w.rfa_a2(), ctx + ": rfa_a2");
  for (size_t l = 0; l < w.rfa_b().size(); ++l) {
    m.aero.B.push_back(from_wire(w.rfa_b()[l], ctx + ": rfa_b[" + std::to_string(l) + "]"));
  }
  m.aero.lags = w.lags();
  m.aero.n_modes = static_cast<int>(m.aero.A0.rows());
  m.aero.n_controls = w.n_controls();
  m.aero.n_gusts = w.n_gusts();
  m.reference_chord = w.reference_chord();
  for (const auto& d : w.controls()) {
    ControlSurface c;
    c.name = wire::text(d.name());
    c.r = Eigen::Map<const Eigen::RowVectorXd>(d.r().data(), static_cast<int>(d.r().size()));
    c.stiffness = d.stiffness();
    c.rate_feedback = d.rate_feedback();
    c.actuator.num = d.actuator().num();
    c.actuator.den = d.actuator().den();
    m.controls.push_back(c);
  }
  m.gust.enabled = w.gust_enabled();
  m.gust.sigma = w.gust_sigma();
  m.gust.scale_length = w.gust_scale_length();
  m.flight.velocity = w.velocity();
  m.flight.dynamic_pressure = w.dynamic_pressure();
  m.density = w.density();
  m.validate(ctx);
  const int n = 2 * m.n_modes() +
                static_cast<int>(m.aero.lags.size()) *
                    (m.form == AseForm::kHammerand ? m.n_modes() + m.aero.n_gusts : m.n_modes());
  if (max_states > 0 && n > max_states) {
    throw InvalidInput(ctx + ": the ASE model assembles to at least " + std::to_string(n) +
                       " states, above this server's limit of " + std::to_string(max_states));
  }
  return m;
}

ase_wire::AnalyzeParameters to_wire(const FlutterOptions& o) {
  ase_wire::AnalyzeParameters p;
  p.variable(to_string(o.variable));
  p.from(o.from);
  p.to(o.to);
  p.points(o.points);
  return p;
}

StudyJob from_wire(const ase_wire::StudyParameters& p) {
  StudyJob j;
  j.variable = parse_sweep_variable(wire::text(p.variable()));
  j.values = p.values();
  if (!p.reduce().bands().empty()) {
    throw InvalidInput("study parameters: a study takes no frequency bands (frequency-limited balanced truncation "
                       "runs in reduce jobs)");
  }
  j.reduce = from_wire(p.reduce()).options;
  if (p.frequency_points() < 0 || p.frequency_points() > 100000) {
    throw InvalidInput("study parameters: frequency_points = " + std::to_string(p.frequency_points()) +
                       " is not in [0, 100000]");
  }
  if (p.frequency_points() > 0) j.frequency_points = p.frequency_points();
  j.flutter = p.flutter();
  const std::string action = text(p.action());
  if (action != "" && action != "reduce" && action != "analyze" && action != "synthesize") {
    throw InvalidInput("study parameters: action '" + action + "' is not reduce, analyze or synthesize");
  }
  j.analyze = action == "analyze";
  j.synthesize = action == "synthesize";
  j.mach = p.mach();
  for (size_t k = 0; k < p.mach_models().size(); ++k) {
    j.mach_models.push_back(from_wire(p.mach_models()[k], "study parameters: Mach model " + std::to_string(k + 2)));
  }
  const std::string basis = text(p.basis());
  if (basis != "" && basis != "aligned" && basis != "global") {
    throw InvalidInput("study parameters: basis '" + basis + "' is not aligned or global");
  }
  j.basis = basis == "global" ? StudyBasis::kGlobal : StudyBasis::kAligned;
  return j;
}

ase_wire::StudyParameters to_wire(const StudyJob& j) {
  ase_wire::StudyParameters p;
  p.variable(to_string(j.variable));
  p.values(j.values);
  ReduceJob r;
  r.options = j.reduce;
  p.reduce(to_wire(r));
  p.frequency_points(j.frequency_points);
  p.flutter(j.flutter);
  p.action(j.analyze ? "analyze" : j.synthesize ? "synthesize" : "reduce");
  p.basis(j.basis == StudyBasis::kGlobal ? "global" : "aligned");
  p.mach(j.mach);
  std::vector<ase_wire::AseModelData> models;
  for (const AseModel& m : j.mach_models) models.push_back(to_wire(m));
  p.mach_models(models);
  return p;
}

FlutterOptions from_wire(const ase_wire::AnalyzeParameters& p) {
  FlutterOptions o;
  o.variable = parse_sweep_variable(wire::text(p.variable()));
  o.from = p.from();
  o.to = p.to();
  o.points = p.points();
  return o;
}

ase_wire::SynthesizeParameters to_wire(const SynthesizeJob& j) {
  ase_wire::SynthesizeParameters p;
  p.order(j.order);
  p.has_design_q(j.design_q.has_value());
  p.design_q(j.design_q.value_or(0.0));
  p.design_q_factor(j.design_q_factor);
  p.q1(j.Q1);
  p.q2(j.Q2);
  p.rw(j.Rw);
  p.rv(j.Rv);
  p.ru(j.Ru);
  p.key_states(std::vector<int32_t>(j.key_states.begin(), j.key_states.end()));
  p.methods(j.methods);
  p.optimizer(j.optimizer.method == OptimizerMethod::kBfgs ? "bfgs" : "cg");
  p.max_iterations(j.optimizer.max_iterations);
  p.tolerance(j.optimizer.tolerance);
  return p;
}

SynthesizeJob from_wire(const ase_wire::SynthesizeParameters& p) {
  SynthesizeJob j;
  j.order = p.order();
  if (p.has_design_q()) j.design_q = p.design_q();
  j.design_q_factor = p.design_q_factor();
  j.Q1 = p.q1();
  j.Q2 = p.q2();
  j.Rw = p.rw();
  j.Rv = p.rv();
  j.Ru = p.ru();
  j.key_states.assign(p.key_states().begin(), p.key_states().end());
  j.methods = p.methods();
  if (wire::text(p.optimizer()) == "bfgs") j.optimizer.method = OptimizerMethod::kBfgs;
  else if (wire::text(p.optimizer()) == "cg") j.optimizer.method = OptimizerMethod::kConjugateGradient;
  else throw InvalidInput("synthesize: unknown optimizer '" + wire::text(p.optimizer()) + "' (expected bfgs or cg)");
  j.optimizer.max_iterations = p.max_iterations();
  j.optimizer.tolerance = p.tolerance();
  for (const auto& m : j.methods) {
    if (m != "lqg" && m != "reoptimized" && m != "truncated" && m != "residualized" && m != "balanced") {
      throw InvalidInput("synthesize: unknown method '" + m +
                         "' (expected lqg, reoptimized, truncated, residualized, balanced)");
    }
  }
  return j;
}

std::string content_hash(const AseModel& m) {
  const std::string text = ase_model_to_json(m).dump();
  Fnv1a h;
  h.mix(text.data(), text.size());
  return h.hex();
}

std::string to_string(ase_wire::JobState s) {
  switch (s) {
    case ase_wire::JOB_QUEUED: return "queued";
    case ase_wire::JOB_RUNNING: return "running";
    case ase_wire::JOB_SUCCEEDED: return "succeeded";
    case ase_wire::JOB_FAILED: return "failed";
    case ase_wire::JOB_CANCELLED: return "cancelled";
    case ase_wire::JOB_REJECTED: return "rejected";
  }
  return "unknown";
}

std::string to_string(ase_wire::JobKind k) {
  try {
    return ase::to_string(from_wire(k));  // the job layer's one kind <-> name map
  } catch (const InvalidInput&) {
    return "unknown";
  }
}

bool is_terminal(ase_wire::JobState s) {
  return s == ase_wire::JOB_SUCCEEDED || s == ase_wire::JOB_FAILED ||
         s == ase_wire::JOB_CANCELLED || s == ase_wire::JOB_REJECTED;
}

}  // namespace ase::wire
