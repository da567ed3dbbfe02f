#include "sparse/lowrank_adi.h"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "core/errors.h"
#include "linalg/lapack.h"

namespace ase {

std::string to_string(AdiShiftStrategy s) {
  switch (s) {
    case AdiShiftStrategy::kPenzl: return "penzl";
    case AdiShiftStrategy::kProjection: return "projection";
    case AdiShiftStrategy::kGiven: return "given";
  }
  return "unknown";
}

AdiShiftStrategy parse_adi_shift_strategy(const std::string& text) {
  if (text == "projection") return AdiShiftStrategy::kProjection;
  if (text == "penzl") return AdiShiftStrategy::kPenzl;
  throw InvalidInput("ADI shift strategy '" + text + "' is not projection or penzl");
}

namespace {

using cplx = std::complex<double>;
constexpr double kEps = std::numeric_limits<double>::epsilon();
/// AdiProjectionSpace::kAdaptive: the latest block's shifts are taken to
/// stall when the residual falls by less than a factor 10 over this many
/// iterations (the rail models gain that in about 5, heat-cont in 3; the
/// lightly damped ISS12A, CDplayer and iss need 200 to 500 per digit).
constexpr int kStallWindow = 25;

std::string num(double x) {
  std::ostringstream os;
  os.precision(6);
  os << x;
  return os.str();
}
std::string num(cplx z) {
  std::ostringstream os;
  os.precision(17);
  os << z.real();
  if (z.imag() != 0) os << (z.imag() < 0 ? " - " : " + ") << std::abs(z.imag()) << "i";
  return os.str();
}

/// Ritz values of op by k Arnoldi steps (modified Gram-Schmidt, one
/// reorthogonalization) from the all-ones start vector; fewer on breakdown.
template <typename Op>
std::vector<cplx> arnoldi_ritz_values(int n, int k, Op op) {
  Eigen::MatrixXd V = Eigen::MatrixXd::Zero(n, k + 1);
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(k + 1, k);
  V.col(0).setOnes();
  V.col(0) /= std::sqrt(static_cast<double>(n));
  int steps = 0;
  for (int j = 0; j < k; ++j) {
    Eigen::VectorXd w = op(V.col(j));
    const double wnorm0 = w.norm();
    for (int pass = 0; pass < 2; ++pass) {
      for (int i = 0; i <= j; ++i) {
        const double h = V.col(i).dot(w);
        H(i, j) += h;
        w -= h * V.col(i);
      }
    }
    H(j + 1, j) = w.norm();
    steps = j + 1;
    if (!(H(j + 1, j) > n * kEps * std::max(wnorm0, 1e-300))) break;  // invariant subspace found
    V.col(j + 1) = w / H(j + 1, j);
  }
  Eigen::EigenSolver<Eigen::MatrixXd> es(H.topLeftCorner(steps, steps), false);
  if (es.info() != Eigen::Success) {
    throw NumericalError("penzl_shifts: the eigenvalues of the " + std::to_string(steps) +
                         " x " + std::to_string(steps) + " Arnoldi Hessenberg matrix did not converge");
  }
  std::vector<cplx> out;
  for (Eigen::Index i = 0; i < es.eigenvalues().size(); ++i) out.push_back(es.eigenvalues()(i));
  return out;
}

/// Moves unstable values to the left half plane (-|Re| + i Im) and drops
/// zero and non-finite ones; *mirrored counts the unstable ones.
std::vector<cplx> stabilize(const std::vector<cplx>& values, int* mirrored) {
  std::vector<cplx> out;
  for (cplx z : values) {
    if (!std::isfinite(z.real()) || !std::isfinite(z.imag()) || z.real() == 0) continue;
    if (z.real() > 0) {
      z = cplx(-z.real(), z.imag());
      ++*mirrored;
    }
    out.push_back(z);
  }
  return out;
}

void append_note(std::string* notes, const std::string& note) {
  if (notes != nullptr) *notes += std::string(notes->empty() ? "" : "; ") + note;
}

std::string mirrored_note(int mirrored, const char* source) {
  return std::to_string(mirrored) + " unstable " + source + " mirrored to the left half plane";
}

/// max_{t in R} prod_{p in P} |(t - p)/(t + p)| and the index of the maximizer.
std::pair<double, int> lp_s(const std::vector<cplx>& P, const std::vector<cplx>& R) {
  double best = -1;
  int arg = 0;
  for (std::size_t i = 0; i < R.size(); ++i) {
    double s = 1;
    for (cplx p : P) s *= std::abs((R[i] - p) / (R[i] + p));
    if (s > best) {
      best = s;
      arg = static_cast<int>(i);
    }
  }
  return {best, arg};
}

void append_with_conjugate(std::vector<cplx>& P, cplx p) {
  if (p.imag() == 0) {
    P.push_back(p);
  } else {
    const cplx up(p.real(), std::abs(p.imag()));
    P.push_back(up);
    P.push_back(std::conj(up));
  }
}

/// Checks a shift list: finite, Re p < 0, each complex shift followed by its conjugate.
void check_shift_list(const std::vector<cplx>& s, const std::string& fn) {
  if (s.empty()) throw InvalidInput(fn + ": options.shifts is empty (shift_strategy = given)");
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (!std::isfinite(s[i].real()) || !std::isfinite(s[i].imag()) || !(s[i].real() < 0)) {
      throw InvalidInput(fn + ": options.shifts[" + std::to_string(i) + "] = " + num(s[i]) +
                         " must be finite with a negative real part");
    }
    if (s[i].imag() != 0) {
      if (i + 1 >= s.size() || s[i + 1] != std::conj(s[i])) {
        throw InvalidInput(fn + ": options.shifts[" + std::to_string(i) + "] = " + num(s[i]) +
                           " is complex and not followed by its conjugate");
      }
      ++i;
    }
  }
}

/// Orthonormal basis of the range of M (DGESDD; singular values below
/// n * eps * s_1 dropped).
Eigen::MatrixXd orth(const Eigen::Ref<const Eigen::MatrixXd>& M) {
  const lapack::Svd s = lapack::svd(M);
  if (s.s.size() == 0 || s.s(0) == 0) return Eigen::MatrixXd(M.rows(), 0);
  int r = 0;
  while (r < s.s.size() && s.s(r) > M.rows() * kEps * s.s(0)) ++r;
  return s.U.leftCols(r);
}

/// [BKS14]: eigenvalues of the pencil projected onto range(U):
/// (Q^T op(A) Q, Q^T op(E) Q), stable-mirrored (*mirrored counts them). Q
/// from the SVD of U (which may be rank deficient), or from its QR when
/// full_rank (a column-compressed factor: singular values above
/// compression_tol * s_1). The projected problem by DGEEV when E = I (then
/// Q^T Q = I), else DGGEV: both LAPACK's blocked reductions, since the whole
/// factor of a lightly damped model has ~n columns (1220 for ISS12A).
std::vector<cplx> projection_shifts(ShiftedSparseSolver& solver, const Eigen::Ref<const Eigen::MatrixXd>& U,
                                    bool transpose, bool full_rank, int* mirrored) {
  const Eigen::MatrixXd Q = full_rank ? lapack::qr_q(U) : orth(U);
  if (Q.cols() == 0) return {};
  const Eigen::MatrixXd Ah = Q.transpose() * solver.apply_A(Q, transpose);
  std::vector<cplx> vals;
  try {
    if (solver.identity_E()) {
      const Eigen::VectorXcd ev = lapack::eigenvalues(Ah);
      vals.assign(ev.data(), ev.data() + ev.size());
    } else {
      const Eigen::MatrixXd Eh = Q.transpose() * solver.apply_E(Q, transpose);
      const lapack::GeneralizedEigenvalues ge = lapack::generalized_eigenvalues(Ah, Eh);
      const double scale = Eh.norm();
      for (Eigen::Index i = 0; i < ge.beta.size(); ++i) {
        const double beta = ge.beta(i);
        if (std::abs(beta) <= Q.cols() * kEps * scale) continue;  // infinite eigenvalue
        vals.emplace_back(ge.alpha(i) / beta);
      }
    }
  } catch (const NumericalError&) {
    return {};  // no convergence: the caller keeps its previous shifts
  }
  vals = stabilize(vals, mirrored);
  // One representative per conjugate pair, then the pair in order.
  std::vector<cplx> out;
  for (cplx z : vals) {
    if (z.imag() < 0) continue;
    append_with_conjugate(out, z);
  }
  return out;
}

double top_eigenvalue_of_gram(const Eigen::MatrixXd& W) {
  const Eigen::MatrixXd G = W.transpose() * W;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(G, Eigen::EigenvaluesOnly);
  return std::max(0.0, es.eigenvalues().maxCoeff());
}

Eigen::MatrixXd concat(const std::vector<Eigen::MatrixXd>& blocks, int n) {
  Eigen::Index k = 0;
  for (const auto& b : blocks) k += b.cols();
  Eigen::MatrixXd Z(n, k);
  Eigen::Index c = 0;
  for (const auto& b : blocks) {
    Z.middleCols(c, b.cols()) = b;
    c += b.cols();
  }
  return Z;
}

}  // namespace

std::vector<cplx> penzl_minmax_selection(const std::vector<cplx>& candidates, int l0) {
  if (l0 < 1) throw InvalidInput("penzl_minmax_selection: l0 = " + std::to_string(l0) + " must be >= 1");
  if (candidates.empty()) throw NumericalError("penzl_minmax_selection: no candidate shifts (no stable Ritz values)");
  // [P] lp_mnmx: the single shift (or pair) with the smallest worst-case factor...
  double best = std::numeric_limits<double>::infinity();
  cplx p0 = candidates[0];
  for (cplx c : candidates) {
    std::vector<cplx> P;
    append_with_conjugate(P, c);
    const double v = lp_s(P, candidates).first;
    if (v < best) {
      best = v;
      p0 = c;
    }
  }
  std::vector<cplx> P;
  append_with_conjugate(P, p0);
  // ...then repeatedly the candidate where the rational function is largest.
  while (static_cast<int>(P.size()) < l0) {
    const auto [v, i] = lp_s(P, candidates);
    const cplx c = candidates[i];
    const bool used = std::any_of(P.begin(), P.end(), [c](cplx p) { return p == c || p == std::conj(c); });
    if (v <= 0 || used) break;  // every candidate already a shift
    append_with_conjugate(P, c);
  }
  return P;
}

std::vector<cplx> penzl_shifts(ShiftedSparseSolver& solver, int kp, int km, int l0, std::string* notes) {
  const std::string fn = "penzl_shifts";
  if (kp < 1) throw InvalidInput(fn + ": penzl_kp = " + std::to_string(kp) + " must be >= 1");
  if (km < 1) throw InvalidInput(fn + ": penzl_km = " + std::to_string(km) + " must be >= 1");
  if (l0 < 1) throw InvalidInput(fn + ": penzl_l0 = " + std::to_string(l0) + " must be >= 1");
  const int n = solver.n();
  const int kp_eff = std::min(kp, std::max(1, n - 1)), km_eff = std::min(km, std::max(1, n - 1));
  std::vector<cplx> rp = arnoldi_ritz_values(n, kp_eff, [&solver](const Eigen::VectorXd& v) {
    return Eigen::VectorXd(solver.solve_E(solver.apply_A(v)).col(0));
  });
  std::vector<cplx> rm = arnoldi_ritz_values(n, km_eff, [&solver](const Eigen::VectorXd& v) {
    return Eigen::VectorXd(solver.solve_A(solver.apply_E(v)).col(0));
  });
  std::vector<cplx> all = rp;
  for (cplx z : rm) {
    if (std::abs(z) > 0) all.push_back(1.0 / z);
  }
  int mirrored = 0;
  std::vector<cplx> cand = stabilize(all, &mirrored);
  if (mirrored > 0) append_note(notes, mirrored_note(mirrored, "Ritz values") + " (is the pencil stable?)");
  if (cand.empty()) throw NumericalError(fn + ": no usable Ritz value (all zero or not finite)");
  return penzl_minmax_selection(cand, l0);
}

Eigen::MatrixXd compress_columns(const Eigen::Ref<const Eigen::MatrixXd>& Z, double rel_tol) {
  if (Z.cols() == 0) return Z;
  Eigen::MatrixXd R = lapack::qr_r(Z);
  const lapack::Svd s = lapack::svd(R);
  if (s.s.size() == 0 || s.s(0) == 0) return Eigen::MatrixXd(Z.rows(), 0);
  int r = 0;
  while (r < s.s.size() && s.s(r) >= rel_tol * s.s(0)) ++r;
  return Z * s.V.leftCols(r);
}

LowRankAdiResult lowrank_adi(ShiftedSparseSolver& solver, const Eigen::Ref<const Eigen::MatrixXd>& G,
                             AdiEquation eq, const LowRankAdiOptions& options, const JobControl* ctl) {
  const std::string fn = "lowrank_adi";
  const int n = solver.n();
  const bool trans = eq == AdiEquation::kObservability;
  // --- validate
  if (!trans && G.rows() != n) {
    throw InvalidInput(fn + ": G (= B) has " + std::to_string(G.rows()) + " rows, A has " + std::to_string(n));
  }
  if (trans && G.cols() != n) {
    throw InvalidInput(fn + ": G (= C) has " + std::to_string(G.cols()) + " columns, A has " + std::to_string(n));
  }
  if (G.size() == 0) throw InvalidInput(fn + ": G is empty");
  if (!G.allFinite()) throw InvalidInput(fn + ": G has a NaN or infinite entry");
  if (!(options.tol > 0 && options.tol < 1)) throw InvalidInput(fn + ": options.tol = " + num(options.tol) + " must be in (0, 1)");
  if (options.max_iterations < 1) {
    throw InvalidInput(fn + ": options.max_iterations = " + std::to_string(options.max_iterations) + " must be >= 1");
  }
  if (!(options.compression_tol >= 0 && options.compression_tol < 1)) {
    throw InvalidInput(fn + ": options.compression_tol = " + num(options.compression_tol) + " must be in [0, 1)");
  }
  if (options.shift_strategy == AdiShiftStrategy::kGiven) check_shift_list(options.shifts, fn);

  Eigen::MatrixXd W = trans ? Eigen::MatrixXd(G.transpose()) : Eigen::MatrixXd(G);
  const double norm_G = top_eigenvalue_of_gram(W);
  LowRankAdiResult res;
  if (norm_G == 0) {  // X = 0
    res.Z = Eigen::MatrixXd(n, 0);
    res.residual_history.push_back(0);
    return res;
  }
  // E must be nonsingular (no DAEs): factor it once (also needed by Penzl's Arnoldi).
  try {
    solver.solve_E(W.col(0));
  } catch (const NumericalError& e) {
    throw InvalidInput(fn + ": E is singular; the low-rank ADI needs a nonsingular E (" + e.what() + ")");
  }

  std::vector<cplx> shifts;
  int mirrored = 0;  // unstable projected Ritz values, over all the shift sets
  switch (options.shift_strategy) {
    case AdiShiftStrategy::kGiven: shifts = options.shifts; break;
    case AdiShiftStrategy::kPenzl:
      shifts = penzl_shifts(solver, options.penzl_kp, options.penzl_km, options.penzl_l0, &res.notes);
      break;
    case AdiShiftStrategy::kProjection:
      shifts = projection_shifts(solver, W, trans, false, &mirrored);
      if (shifts.empty()) {
        shifts = penzl_shifts(solver, options.penzl_kp, options.penzl_km, options.penzl_l0, &res.notes);
      }
      break;
  }
  if (shifts.empty()) throw NumericalError(fn + ": no shift parameters could be computed");

  std::vector<Eigen::MatrixXd> blocks;
  std::vector<Eigen::MatrixXd> cycle_blocks;  // kProjection: blocks made with the current shift set
  Eigen::Index columns = 0, last_rank = 0;
  std::size_t idx = 0;
  auto compress = [&]() {
    Eigen::MatrixXd Z = concat(blocks, n);
    res.columns_before_compression = std::max<int>(res.columns_before_compression, static_cast<int>(Z.cols()));
    if (options.compression_tol > 0) Z = compress_columns(Z, options.compression_tol);
    blocks.clear();
    blocks.push_back(std::move(Z));
    columns = blocks.back().cols();
    last_rank = columns;
  };

  double rel = 1, progress = 0;
  bool converged = false;
  bool whole_factor = options.projection_space == AdiProjectionSpace::kWholeFactor;
  std::vector<std::pair<int, double>> set_ends;  // (iterations, residual) at the end of each shift set
  while (true) {
    if (ctl != nullptr) ctl->check("low-rank ADI iteration");
    const cplx p = shifts[idx];
    const int cost = p.imag() == 0 ? 1 : 2;
    if (res.iterations + cost > options.max_iterations) break;
    try {
      if (p.imag() == 0) {
        // [BKS] Alg. 3, real shift.
        const Eigen::MatrixXd V = solver.solve(p.real(), W, trans);
        W.noalias() -= (2 * p.real()) * solver.apply_E(V, trans);
        blocks.push_back(std::sqrt(-2 * p.real()) * V);
      } else {
        // [BKS] Alg. 3, the pair (p, conj p) in real arithmetic from one complex solve.
        const Eigen::MatrixXcd V = solver.solve(p, W.cast<cplx>(), trans);
        const double gamma = 2 * std::sqrt(-p.real()), delta = p.real() / p.imag();
        const Eigen::MatrixXd Vr = V.real() + delta * V.imag();
        W.noalias() += (gamma * gamma) * solver.apply_E(Vr, trans);
        Eigen::MatrixXd blk(n, 2 * Vr.cols());
        blk << gamma * Vr, (gamma * std::sqrt(delta * delta + 1)) * V.imag();
        blocks.push_back(std::move(blk));
      }
    } catch (const NumericalError& e) {
      throw NumericalError(fn + ": iteration " + std::to_string(res.iterations + 1) + ": shifted matrix for p = " +
                           num(p) + " is singular, so -p is an eigenvalue of the pencil (an unstable model?): " +
                           e.what());
    }
    columns += blocks.back().cols();
    if (options.shift_strategy == AdiShiftStrategy::kProjection) cycle_blocks.push_back(blocks.back());
    res.iterations += cost;
    res.shifts_used.push_back(p);
    if (cost == 2) res.shifts_used.push_back(std::conj(p));
    rel = top_eigenvalue_of_gram(W) / norm_G;
    res.residual_history.push_back(rel);
    if (!std::isfinite(rel)) {
      throw NumericalError(fn + ": the residual became " + num(rel) + " at iteration " + std::to_string(res.iterations));
    }
    if (ctl != nullptr) {
      // The residual need not decrease monotonically; the progress does.
      progress = std::max(progress, std::min(1.0, std::max(0.0, std::log(rel) / std::log(options.tol))));
      ctl->report(progress, "low-rank ADI");
    }
    if (rel <= options.tol) {
      converged = true;
      break;
    }
    idx += cost;
    if (idx >= shifts.size()) {
      idx = 0;
      if (options.shift_strategy == AdiShiftStrategy::kProjection) {
        if (!whole_factor && options.projection_space == AdiProjectionSpace::kAdaptive) {
          // Stalled: less than a factor 10 below the lowest residual at a
          // set's end kStallWindow or more iterations ago.
          double then = std::numeric_limits<double>::infinity();
          for (const auto& [it, r] : set_ends) {
            if (it <= res.iterations - kStallWindow) then = std::min(then, r);
          }
          if (rel > 0.1 * then) {
            whole_factor = true;
            append_note(&res.notes, "projection shifts from the whole factor from iteration " +
                                        std::to_string(res.iterations) + " (relative residual " + num(rel) +
                                        ", less than a factor 10 below " + num(then) + ", reached " +
                                        std::to_string(kStallWindow) + " or more iterations before)");
          }
        }
        set_ends.emplace_back(res.iterations, rel);
        std::vector<cplx> fresh;
        if (whole_factor) {
          // All of Z: its Ritz values approximate the modes it has taken
          // up, which on a lightly damped pencil are the ones left in the
          // residual (see AdiProjectionSpace).
          const bool compressed = options.compression_tol > 0;
          if (compressed) compress();
          fresh = projection_shifts(solver, compressed ? blocks.back() : concat(blocks, n), trans, compressed,
                                    &mirrored);
        } else {
          // [BKS14]: new shifts from the latest ADI block (the last 2 m
          // columns: one complex pair, or two real steps). Measured on
          // rail_1357: 50/46 iterations; projecting onto all the columns of
          // the last set (up to 150) took 88/128.
          const Eigen::MatrixXd U = concat(cycle_blocks, n);
          fresh = projection_shifts(solver, U.rightCols(std::min<Eigen::Index>(U.cols(), 2 * W.cols())), trans,
                                    false, &mirrored);
        }
        cycle_blocks.clear();
        if (!fresh.empty()) shifts = fresh;
      }
    }
    if (options.compression_tol > 0 && columns > std::max<Eigen::Index>(options.compress_columns, 2 * last_rank)) {
      compress();
    }
  }
  if (mirrored > 0) append_note(&res.notes, mirrored_note(mirrored, "projected Ritz values"));
  res.residual = rel;
  res.factorizations = solver.factorizations();
  res.summary.iterations = res.iterations;
  if (converged) {
    res.summary.termination = Termination::kConverged;
    res.summary.message = fn + ": relative residual " + num(rel) + " <= tol = " + num(options.tol) + " in " +
                          std::to_string(res.iterations) + " iterations";
  } else {
    res.summary.termination = Termination::kMaxIterations;
    res.summary.message = fn + ": did not converge in " + std::to_string(res.iterations) +
                          " iterations (max_iterations = " + std::to_string(options.max_iterations) +
                          "); relative residual ||W^T W||_2 / ||G^T G||_2 = " + num(rel) + " > tol = " +
                          num(options.tol) + (res.notes.empty() ? std::string() : " (" + res.notes + ")");
  }
  compress();
  res.Z = std::move(blocks.back());
  return res;
}

LowRankAdiResult lowrank_adi(const Eigen::SparseMatrix<double>& A, const Eigen::SparseMatrix<double>& E,
                             const Eigen::Ref<const Eigen::MatrixXd>& G, AdiEquation eq,
                             const LowRankAdiOptions& options, const JobControl* ctl) {
  ShiftedSparseSolver solver(A, E);
  return lowrank_adi(solver, G, eq, options, ctl);
}

}  // namespace ase
