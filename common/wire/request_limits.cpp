#include "wire/request_limits.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "core/errors.h"
#include "wire/text.h"

namespace ase::wire {

namespace {

[[noreturn]] void refuse(const std::string& context, const std::string& what) {
  throw InvalidInput(context + ": " + what);
}

std::string shape(uint64_t rows, uint64_t cols) {
  return std::to_string(rows) + " x " + std::to_string(cols);
}

void check_count(const std::string& context, const char* field, int64_t value, int64_t max) {
  if (value < 0 || value > max) {
    std::ostringstream os;
    os << field << " = " << value << " is not in [0, " << max << "]";
    refuse(context, os.str());
  }
}

// A dense matrix must carry rows * cols values (checked in 64 bits) and have
// the shape the model implies.
void check_dense(const ase_wire::DenseMatrix& M, const std::string& context, const char* name, int64_t rows,
                 int64_t cols, bool empty_ok = false) {
  const uint64_t r = M.rows(), c = M.cols();
  if (empty_ok && r == 0 && c == 0 && M.values().empty()) return;
  if (static_cast<int64_t>(r) != rows || static_cast<int64_t>(c) != cols) {
    refuse(context, std::string(name) + " is " + shape(r, c) + ", expected " + shape(rows, cols));
  }
  if (M.values().size() != r * c) {
    refuse(context, std::string(name) + " carries " + std::to_string(M.values().size()) + " values for " +
                        shape(r, c));
  }
}

void check_sparse(const ase_wire::SparseMatrix& S, const std::string& context, const char* name, int64_t n) {
  if (static_cast<int64_t>(S.rows()) != n || static_cast<int64_t>(S.cols()) != n) {
    refuse(context, std::string(name) + " is " + shape(S.rows(), S.cols()) + ", the model has " +
                        std::to_string(n) + " states");
  }
  if (S.row_index().size() != S.values().size() || S.col_index().size() != S.values().size()) {
    refuse(context, std::string(name) + ": row_index, col_index and values have " +
                        std::to_string(S.row_index().size()) + ", " + std::to_string(S.col_index().size()) + " and " +
                        std::to_string(S.values().size()) + " entries");
  }
}

// A text that is not UTF-8 is refused here, before it reaches a JSON
// document (nlohmann's writer throws on it: found by fuzz_wire_samples, an
// ASE model's name); the message names the field, not the bytes.
template <class Text>
void check_text(const std::string& context, const std::string& field, const Text& value) {
  size_t at = 0;
  if (!valid_utf8(text(value), &at)) {
    std::ostringstream os;
    os << field << " is not valid UTF-8 (byte " << at << " of " << text(value).size() << ")";
    refuse(context, os.str());
  }
}

}  // namespace

ModelSize check_model(const ase_wire::StateSpaceData& w, const RequestLimits& limits, const std::string& context) {
  check_text(context, "name", w.name());
  check_text(context, "time_unit", w.time_unit());
  ModelSize size;
  size.sparse = w.sparse() || w.has_e();
  size.n = w.sparse() ? w.a_sparse().rows() : w.a().rows();
  const int64_t max_n = size.sparse ? limits.max_sparse_states : limits.max_states;
  if (size.n > max_n) {
    std::ostringstream os;
    os << "the " << (size.sparse ? "sparse " : "") << "model has " << size.n
       << " states, above this server's limit of " << max_n
       << (size.sparse ? " (asered --max-sparse-states)" : " (asered --max-states)");
    refuse(context, os.str());
  }
  size.m = w.b().cols();
  size.p = w.c().rows();
  check_count(context, "inputs (columns of B)", size.m, limits.max_inputs_outputs);
  check_count(context, "outputs (rows of C)", size.p, limits.max_inputs_outputs);
  if (w.sparse()) {
    check_sparse(w.a_sparse(), context, "sparse A", size.n);
    size.nonzeros += static_cast<int64_t>(w.a_sparse().values().size());
    if (!w.a().values().empty() || w.a().rows() != 0 || w.a().cols() != 0) {
      refuse(context, "a sparse model carries A as triplets only (a must be 0 x 0), a is " +
                          shape(w.a().rows(), w.a().cols()));
    }
  } else {
    check_dense(w.a(), context, "A", size.n, size.n);
  }
  if (w.has_e()) {
    check_sparse(w.e_sparse(), context, "sparse E", size.n);
    size.nonzeros += static_cast<int64_t>(w.e_sparse().values().size());
  }
  if (size.nonzeros > limits.max_nonzeros) {
    refuse(context, "A and E have " + std::to_string(size.nonzeros) + " triplets, above the limit of " +
                        std::to_string(limits.max_nonzeros));
  }
  check_dense(w.b(), context, "B", size.n, size.m);
  check_dense(w.c(), context, "C", size.p, size.n);
  check_dense(w.d(), context, "D", size.p, size.m);
  if (!w.state_kinds().empty() && static_cast<int64_t>(w.state_kinds().size()) != size.n) {
    refuse(context, "state_kinds has " + std::to_string(w.state_kinds().size()) + " entries for " +
                        std::to_string(size.n) + " states (give none or one per state)");
  }
  return size;
}

ModelSize check_model(const ase_wire::AseModelData& w, const RequestLimits& limits, const std::string& context) {
  check_text(context, "name", w.name());
  check_text(context, "form", w.form());
  for (const auto& c : w.controls()) check_text(context, "a control surface's name", c.name());
  const int64_t modes = w.mass().rows();
  check_count(context, "modes (rows of mass)", modes, limits.max_states / 2);
  check_dense(w.mass(), context, "mass", modes, modes);
  check_dense(w.damping(), context, "damping", modes, modes, /*empty_ok=*/true);
  check_dense(w.stiffness(), context, "stiffness", modes, modes);
  check_count(context, "lags", static_cast<int64_t>(w.lags().size()), limits.max_lags);
  check_count(context, "rfa_b matrices", static_cast<int64_t>(w.rfa_b().size()), limits.max_lags);
  check_count(context, "n_controls", w.n_controls(), limits.max_inputs_outputs);
  check_count(context, "n_gusts", w.n_gusts(), limits.max_inputs_outputs);
  check_count(context, "controls", static_cast<int64_t>(w.controls().size()), limits.max_inputs_outputs);
  check_count(context, "sensors (rows)", w.sensors().rows(), limits.max_inputs_outputs);
  for (const auto& c : w.controls()) {
    check_count(context, "actuator numerator coefficients", static_cast<int64_t>(c.actuator().num().size()), 16);
    check_count(context, "actuator denominator coefficients", static_cast<int64_t>(c.actuator().den().size()), 16);
  }
  ModelSize size;
  size.n = 2 * modes + static_cast<int64_t>(w.lags().size()) * (modes + w.n_gusts()) + 3 * w.n_controls();
  size.m = w.n_controls() + w.n_gusts();
  size.p = w.sensors().rows();
  if (size.n > limits.max_states) {
    refuse(context, "the ASE model assembles to about " + std::to_string(size.n) +
                        " states, above this server's limit of " + std::to_string(limits.max_states) +
                        " (asered --max-states)");
  }
  return size;
}

ModelSize check_request(const ase_wire::JobRequest& r, const RequestLimits& limits) {
  const std::string ctx = "job parameters";
  check_text("request", "job_id", r.job_id());
  check_text("request", "client_id", r.client_id());
  check_text("request", "target_server", r.target_server());
  check_text("request", "model_id", r.model_id());
  check_text("request", "study_id", r.study_id());
  if (!text(r.study_id()).empty()) {
    check_count("study point", "study.values", static_cast<int64_t>(r.study().values().size()), 1);
    check_count("study point", "study.frequency_points", r.study().frequency_points(), 100000);
    check_count("study point", "study_point", r.study_point(), limits.max_analyze_points);
    check_text("study point", "study.variable", r.study().variable());
    check_count("study check", "study_basis", static_cast<int64_t>(r.study_basis().size()), 2);
    check_count("study check", "study_models", static_cast<int64_t>(r.study_models().size()), 8);
    for (const ase_wire::DenseMatrix& M : r.study_basis()) {
      const int64_t rows = M.rows(), cols = M.cols();
      if (rows > limits.max_states || cols > rows) refuse("study check", "a basis of " + shape(M.rows(), M.cols()));
      check_dense(M, "study check", "a basis matrix", rows, cols);
    }
    for (const ase_wire::StateSpaceData& m : r.study_models()) check_model(m, limits, "study check: a reduced model");
  }
  switch (r.kind()) {
    case ase_wire::JOB_SWEEP: {
      const auto& p = r.sweep();
      check_count("sweep", "points", p.points(), limits.max_sweep_points);
      check_count("sweep", "alphas", static_cast<int64_t>(p.alphas().size()), limits.max_sweep_points);
      check_count("sweep", "output_kinds", static_cast<int64_t>(p.output_kinds().size()), 4);
      check_count("sweep", "adi_max_iterations", p.adi_max_iterations(), limits.max_iterations);
      check_text("sweep", "path", p.path());
      check_text("sweep", "adi_shifts", p.adi_shifts());
      break;
    }
    case ase_wire::JOB_REDUCE:
      check_count("reduce", "adi_max_iterations", r.reduce().adi_max_iterations(), limits.max_iterations);
      check_count("reduce", "bands (numbers, two per band)", static_cast<int64_t>(r.reduce().bands().size()), 32);
      check_text("reduce", "path", r.reduce().path());
      check_text("reduce", "adi_shifts", r.reduce().adi_shifts());
      break;
    case ase_wire::JOB_ANALYZE:
      check_count("analyze", "points", r.analyze().points(), limits.max_analyze_points);
      check_text("analyze", "variable", r.analyze().variable());
      break;
    case ase_wire::JOB_STUDY:
      check_count("study", "values", static_cast<int64_t>(r.study().values().size()), limits.max_analyze_points);
      check_count("study", "frequency_points", r.study().frequency_points(), 100000);
      check_text("study", "variable", r.study().variable());
      check_text("study", "reduce.path", r.study().reduce().path());
      check_text("study", "reduce.adi_shifts", r.study().reduce().adi_shifts());
      check_text("study", "action", r.study().action());
      check_count("study", "mach", static_cast<int64_t>(r.study().mach().size()), 16);
      check_count("study", "mach_models", static_cast<int64_t>(r.study().mach_models().size()), 15);
      for (size_t k = 0; k < r.study().mach_models().size(); ++k) {
        check_model(r.study().mach_models()[k], limits, "study: Mach model " + std::to_string(k + 2));
      }
      check_text("study", "basis", r.study().basis());
      [[fallthrough]];  // a synthesize study's designs: the request's synthesize parameters
    case ase_wire::JOB_SYNTHESIZE: {
      const auto& p = r.synthesize();
      check_count("synthesize", "max_iterations", p.max_iterations(), limits.max_iterations);
      check_count("synthesize", "ru", static_cast<int64_t>(p.ru().size()), limits.max_synthesis_weights);
      check_count("synthesize", "methods", static_cast<int64_t>(p.methods().size()), MAX_METHODS);
      for (const std::string& m : p.methods()) {
        if (m.size() > MAX_WORD_LENGTH) refuse("synthesize", "a method name of " + std::to_string(m.size()) + " characters");
        check_text("synthesize", "a method name", m);
      }
      check_text("synthesize", "optimizer", p.optimizer());
      check_count("synthesize", "key_states", static_cast<int64_t>(p.key_states().size()), limits.max_states);
      break;
    }
    default:
      break;  // the dispatcher names an unknown kind
  }
  if (std::isnan(r.time_limit_s())) {
    refuse(ctx, "time_limit_s is NaN (0 means the server's limit)");
  }
  ModelSize size;
  if (r.has_inline_ase()) size = check_model(r.inline_ase(), limits, "inline ASE model");
  else if (r.has_inline_model()) size = check_model(r.inline_model(), limits, "inline model");
  if (size.n > 0) check_job_memory(r.kind(), size, adi_iterations_of(r), limits);
  return size;
}

int adi_iterations_of(const ase_wire::JobRequest& r) {
  const int32_t k = r.kind() == ase_wire::JOB_SWEEP ? r.sweep().adi_max_iterations() : r.reduce().adi_max_iterations();
  return k > 0 ? k : 500;
}

double estimate_job_bytes(ase_wire::JobKind /*kind*/, const ModelSize& s, int adi_max_iterations) {
  const double n = static_cast<double>(s.n);
  if (!s.sparse) return 20.0 * n * n * sizeof(double);
  const double columns = std::min(n, static_cast<double>(std::max(1, adi_max_iterations)) *
                                         static_cast<double>(std::max<int64_t>(1, s.m + s.p)));
  return 60.0 * static_cast<double>(s.nonzeros + s.n) * 16.0 + n * columns * sizeof(double);
}

void check_job_memory(ase_wire::JobKind kind, const ModelSize& size, int adi_max_iterations,
                      const RequestLimits& limits) {
  const double bytes = estimate_job_bytes(kind, size, adi_max_iterations);
  if (bytes > limits.max_job_memory_bytes) {
    std::ostringstream os;
    os.precision(3);
    os << "the job needs an estimated " << bytes / (1 << 20) << " MiB (" << size.n << " states"
       << (size.sparse ? ", " + std::to_string(size.nonzeros) + " nonzeros, ADI cap " +
                             std::to_string(adi_max_iterations)
                       : std::string())
       << "), above this server's budget of " << limits.max_job_memory_bytes / (1 << 20)
       << " MiB per job (asered --max-job-memory)";
    throw InvalidInput(os.str());
  }
}

}  // namespace ase::wire
