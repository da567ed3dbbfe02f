// Google Benchmark program for the dense Gramian / balanced-truncation path.
//
//   build/tests/ase_benchmark                        # everything (about 4 minutes on 2 cores)
//   build/tests/ase_benchmark --benchmark_filter=BM_BalancedTruncation
//   build/tests/ase_benchmark --benchmark_filter=Synthe   # controller synthesis, ~1.5 min
//
// What is measured (all times are wall-clock per call; the model is built
// once per size, outside the timed loop):
//   BM_Schur/n                    real_schur(A) alone (DGEES with vectors)
//   BM_GramiansShared/n           real_schur(A) + compute_gramians(schur, A, B, C,
//                                 Hammarling): ONE Schur form, two Hammarling
//                                 factors, W = L L^T, residuals, HSVs (SVD of L_o^T L_c)
//   BM_GramiansSharedBS/n         the same with LyapunovMethod::kBartelsStewart
//   BM_BalancedTruncation/n       balanced_truncation(sys, {sqrt, order 20,
//                                 alpha 1, Hammarling}): the headline number
//   BM_BalancedTruncationOneBlasThread/n  the same on one BLAS thread (the
//                                 cost of bit-identical results; counter
//                                 rel_diff_2t: its distance to the 2-thread one)
//   BM_TwoDenseLyapunovSolves/n   baseline: solve_lyapunov(A, B B^T, ctrb) +
//                                 solve_lyapunov(A, C^T C, obsv), each one-shot
//                                 (its own DGEES, then Bartels-Stewart/DTRSYL3),
//                                 i.e. what calling a dense solver twice costs
//   BM_LyapunovFactorGivenSchur/n one Hammarling factor (B) on a given Schur form
//   BM_BothFactorsGivenSchur/n    both Hammarling factors on a given Schur form
//                                 (U = I, B and C in Schur coordinates: the job)
//   BM_SolveLyapunovGivenSchur/n  one Bartels-Stewart solve (B B^T) on a given Schur form
//   BM_Cond2/n                    cond2(A) (DGESDD, values only), which
//                                 balanced_truncation computes for its diagnostics
//   BM_*_ISS12A                   the NICONET ISS12A model (n = 1412, m = p = 3):
//                                 Schur, GramiansShared, BalancedTruncation,
//                                 TwoDenseLyapunovSolves, LyapunovFactorGivenSchur,
//                                 SolveLyapunovGivenSchur; skipped with an error
//                                 when the data is absent
//
// Counters: n; hsv1 (sigma_1); res_c / res_o, the scale-invariant relative
// Lyapunov residuals ||A W + W A^T + Q||_F / (2 ||A||_F ||W||_F + ||Q||_F)
// (about n * eps when the Gramian is right: speed is only worth reporting
// together with them); for BT also order (of the reduced model) and err_bound
// (2 * sum of the truncated HSVs).
//
// Random test models (deterministic): for size n, std::mt19937 seeded with
// kSeed + n (so a model does not depend on which benchmarks ran before it):
//   A = Q (D + N) Q^T, where
//   * D is block diagonal: scanning i = 0, 1, ..., with probability 0.8 a real
//     eigenvalue D(i,i) = -10^u, else (when two places remain) a complex pair as
//     the 2x2 rotation block [a b; -b a] with a = -10^u, b = |a| 10^v;
//     u ~ U(-1, 2) (real parts from -0.1 to -100: three decades), v ~ U(-1, 1);
//     about a third of the states end up in complex pairs;
//   * N is strictly upper triangular outside the 2x2 blocks, entries
//     N(0, 1) * 0.5 / sqrt(n) (||N||_2 = O(1): mildly non-normal; the
//     eigenvalues of A are exactly those of D);
//   * Q is the orthogonal factor of a Householder QR of an n x n N(0, 1) matrix;
//   B is n x 2 and C is 2 x n with N(0, 1) entries, D = 0, no state kinds.
// (std::mt19937 is portable; std::normal_distribution is the C++ library's,
// so the matrices are reproducible with libstdc++, which Debian uses.)
//
// BLAS threads are set to 2 at start (ase::lapack::set_blas_threads) and
// reported in the context. LAPACK (DGEES, DTRSYL3, DGESDD) uses OpenBLAS's
// threads; Eigen's large products do too when ase_core is built with
// EIGEN_USE_BLAS (the context says "eigen_use_blas"), else they run on one thread.

#include <benchmark/benchmark.h>

#include <Eigen/Dense>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <random>
#include <string>

#include "reduction/balanced_truncation.h"
#include "reduction/conditioning.h"
#include "reduction/gramians.h"
#include "linalg/lapack.h"
#include "linalg/lyapunov.h"
#include "core/state_space.h"
#include "support/test_data.h"
#include "bench/random_model.h"
#include "aeroelastic/flutter.h"
#include "core/thread_pool.h"
#include "aeroelastic/wing_generator.h"
#include "control/controller_synthesis.h"
#include "jobs/synthesis_job.h"

namespace {

using ase::bench::make_random_stable_model;
constexpr int kBlasThreads = 2;
constexpr int kReducedOrder = 20;

// Models are built once per size and kept for the whole run.
const ase::StateSpace& random_model(int n) {
  static std::map<int, std::unique_ptr<ase::StateSpace>> cache;
  auto& slot = cache[n];
  if (!slot) slot = std::make_unique<ase::StateSpace>(make_random_stable_model(n));
  return *slot;
}

// nullptr (after state.SkipWithError) when the NICONET data is absent.
const ase::StateSpace* iss12a(benchmark::State& state) {
  static std::unique_ptr<ase::StateSpace> model;
  static std::string error;
  if (!model && error.empty()) {
    const std::string path = ase::test::data_path("niconet/ISS12A.mat");
    if (!ase::test::data_file_present(path)) {
      error = "reference data absent: " + path;
    } else {
      try {
        model = std::make_unique<ase::StateSpace>(ase::test::load_niconet("ISS12A").sys);
      } catch (const std::exception& e) {
        error = std::string("cannot read ISS12A: ") + e.what();
      }
    }
  }
  if (!model) {
    state.SkipWithError(error.c_str());
    return nullptr;
  }
  return model.get();
}

ase::BalancedTruncationOptions bt_options() {
  ase::BalancedTruncationOptions o;
  o.method = ase::BalanceMethod::kSqrt;
  o.alpha = 1.0;
  o.order = kReducedOrder;
  o.lyapunov = ase::LyapunovMethod::kHammarling;
  return o;
}

// ---------------------------------------------------------------------------
// The measured operations, on a given model.

void run_schur(benchmark::State& state, const ase::StateSpace& sys) {
  for (auto _ : state) {
    ase::lapack::RealSchur s = ase::lapack::real_schur(sys.A);
    benchmark::DoNotOptimize(s.T.data());
    benchmark::ClobberMemory();
  }
  state.counters["n"] = sys.n();
}

void run_gramians_shared(benchmark::State& state, const ase::StateSpace& sys,
                         ase::LyapunovMethod method) {
  double hsv1 = 0, res_c = 0, res_o = 0;
  for (auto _ : state) {
    const ase::lapack::RealSchur schur = ase::lapack::real_schur(sys.A);
    ase::GramianResult g = ase::compute_gramians(schur, sys.A, sys.B, sys.C, method);
    benchmark::DoNotOptimize(g.hsv.data());
    benchmark::ClobberMemory();
    hsv1 = g.hsv.size() ? g.hsv(0) : 0.0;
    res_c = g.residual_c.relative;
    res_o = g.residual_o.relative;
  }
  state.counters["n"] = sys.n();
  state.counters["hsv1"] = hsv1;
  // Scale-invariant Lyapunov residuals (about n * eps for a backward-stable
  // solve): a fast but wrong Gramian shows up here.
  state.counters["res_c"] = res_c;
  state.counters["res_o"] = res_o;
}

void run_balanced_truncation(benchmark::State& state, const ase::StateSpace& sys) {
  const ase::BalancedTruncationOptions o = bt_options();
  int order = 0;
  double bound = 0, res_c = 0, res_o = 0;
  for (auto _ : state) {
    ase::BalancedTruncationResult r = ase::balanced_truncation(sys, o);
    benchmark::DoNotOptimize(r.reduced.A.data());
    benchmark::ClobberMemory();
    order = r.order;
    bound = r.error_bound;
    res_c = r.diagnostics.rel_residual_c;
    res_o = r.diagnostics.rel_residual_o;
  }
  state.counters["n"] = sys.n();
  state.counters["order"] = order;
  state.counters["err_bound"] = bound;  // 2 * sum of the truncated HSVs
  state.counters["res_c"] = res_c;
  state.counters["res_o"] = res_o;
}

void run_two_dense_solves(benchmark::State& state, const ase::StateSpace& sys) {
  const Eigen::MatrixXd BBt = sys.B * sys.B.transpose();
  const Eigen::MatrixXd CtC = sys.C.transpose() * sys.C;
  for (auto _ : state) {
    Eigen::MatrixXd Wc = ase::solve_lyapunov(sys.A, BBt, ase::LyapunovForm::kControllability);
    Eigen::MatrixXd Wo = ase::solve_lyapunov(sys.A, CtC, ase::LyapunovForm::kObservability);
    benchmark::DoNotOptimize(Wc.data());
    benchmark::DoNotOptimize(Wo.data());
    benchmark::ClobberMemory();
  }
  state.counters["n"] = sys.n();
}

// ---------------------------------------------------------------------------
// Random models, n = state.range(0).

int iterations_for(int n) {
  if (n <= 200) return 10;
  if (n <= 500) return 4;
  if (n <= 1000) return 2;
  return 1;
}

void BM_Schur(benchmark::State& state) {
  run_schur(state, random_model(static_cast<int>(state.range(0))));
}

void BM_GramiansShared(benchmark::State& state) {
  run_gramians_shared(state, random_model(static_cast<int>(state.range(0))),
                      ase::LyapunovMethod::kHammarling);
}

void BM_GramiansSharedBS(benchmark::State& state) {
  run_gramians_shared(state, random_model(static_cast<int>(state.range(0))),
                      ase::LyapunovMethod::kBartelsStewart);
}

void BM_BalancedTruncation(benchmark::State& state) {
  run_balanced_truncation(state, random_model(static_cast<int>(state.range(0))));
}

// What bit-identical results would cost (issue 31): the same balanced
// truncation on ONE BLAS thread, as every job would have to run for its
// result not to depend on the thread count (the two Gramian factors then run
// one after the other too: compute_gramians overlaps them only with >= 2
// BLAS threads). Counter rel_diff_2t: max over A_r, B_r, C_r of
// ||X_1 - X_2||_F / ||X_2||_F against the result on kBlasThreads threads,
// computed once outside the timed loop.
void BM_BalancedTruncationOneBlasThread(benchmark::State& state) {
  const ase::StateSpace sys = random_model(static_cast<int>(state.range(0)));
  const ase::BalancedTruncationOptions o = bt_options();
  const ase::StateSpace two = ase::balanced_truncation(sys, o).reduced;
  ase::lapack::set_blas_threads(1);
  ase::StateSpace one;
  for (auto _ : state) {
    ase::BalancedTruncationResult r = ase::balanced_truncation(sys, o);
    benchmark::DoNotOptimize(r.reduced.A.data());
    benchmark::ClobberMemory();
    one = std::move(r.reduced);
  }
  ase::lapack::set_blas_threads(kBlasThreads);
  double diff = 0;
  for (const auto& [x, y] : {std::pair{&one.A, &two.A}, {&one.B, &two.B}, {&one.C, &two.C}}) {
    diff = std::max(diff, (*x - *y).norm() / y->norm());
  }
  state.counters["n"] = sys.n();
  state.counters["rel_diff_2t"] = diff;
}

void BM_TwoDenseLyapunovSolves(benchmark::State& state) {
  run_two_dense_solves(state, random_model(static_cast<int>(state.range(0))));
}

void run_factor_given_schur(benchmark::State& state, const ase::StateSpace& sys) {
  const ase::lapack::RealSchur schur = ase::lapack::real_schur(sys.A);
  for (auto _ : state) {
    Eigen::MatrixXd L = ase::lyapunov_factor(schur, sys.B, ase::LyapunovForm::kControllability);
    benchmark::DoNotOptimize(L.data());
    benchmark::ClobberMemory();
  }
  state.counters["n"] = sys.n();
}

void run_solve_given_schur(benchmark::State& state, const ase::StateSpace& sys) {
  const ase::lapack::RealSchur schur = ase::lapack::real_schur(sys.A);
  const Eigen::MatrixXd BBt = sys.B * sys.B.transpose();
  for (auto _ : state) {
    Eigen::MatrixXd X = ase::solve_lyapunov(schur, BBt, ase::LyapunovForm::kControllability);
    benchmark::DoNotOptimize(X.data());
    benchmark::ClobberMemory();
  }
  state.counters["n"] = sys.n();
}

// Both Cholesky factors on a given real Schur form, as the reduce job uses
// them: the stable part is already quasi-triangular (U = I), B and C are in
// its coordinates. Issue 17's goal: at most one DGEES of the same matrix.
void run_both_factors_given_schur(benchmark::State& state, const ase::StateSpace& sys) {
  const ase::lapack::RealSchur full = ase::lapack::real_schur(sys.A);
  ase::lapack::RealSchur schur = full;
  schur.U = Eigen::MatrixXd::Identity(sys.n(), sys.n());
  const Eigen::MatrixXd B = full.U.transpose() * sys.B, C = sys.C * full.U;
  for (auto _ : state) {
    Eigen::MatrixXd Lc = ase::lyapunov_factor(schur, B, ase::LyapunovForm::kControllability);
    Eigen::MatrixXd Lo = ase::lyapunov_factor(schur, C, ase::LyapunovForm::kObservability);
    benchmark::DoNotOptimize(Lc.data());
    benchmark::DoNotOptimize(Lo.data());
    benchmark::ClobberMemory();
  }
  state.counters["n"] = sys.n();
}

void BM_BothFactorsGivenSchur(benchmark::State& state) {
  run_both_factors_given_schur(state, random_model(static_cast<int>(state.range(0))));
}

void BM_LyapunovFactorGivenSchur(benchmark::State& state) {
  run_factor_given_schur(state, random_model(static_cast<int>(state.range(0))));
}

void BM_SolveLyapunovGivenSchur(benchmark::State& state) {
  run_solve_given_schur(state, random_model(static_cast<int>(state.range(0))));
}

void BM_Cond2(benchmark::State& state) {
  const ase::StateSpace& sys = random_model(static_cast<int>(state.range(0)));
  double c = 0;
  for (auto _ : state) {
    c = ase::cond2(sys.A);
    benchmark::DoNotOptimize(c);
  }
  state.counters["n"] = sys.n();
  state.counters["cond2"] = c;
}

// ---------------------------------------------------------------------------
// NICONET ISS12A (n = 1412).

void BM_BalancedTruncation_ISS12A(benchmark::State& state) {
  if (const ase::StateSpace* sys = iss12a(state)) run_balanced_truncation(state, *sys);
}

void BM_GramiansShared_ISS12A(benchmark::State& state) {
  if (const ase::StateSpace* sys = iss12a(state))
    run_gramians_shared(state, *sys, ase::LyapunovMethod::kHammarling);
}

void BM_Schur_ISS12A(benchmark::State& state) {
  if (const ase::StateSpace* sys = iss12a(state)) run_schur(state, *sys);
}

void BM_TwoDenseLyapunovSolves_ISS12A(benchmark::State& state) {
  if (const ase::StateSpace* sys = iss12a(state)) run_two_dense_solves(state, *sys);
}

void BM_LyapunovFactorGivenSchur_ISS12A(benchmark::State& state) {
  if (const ase::StateSpace* sys = iss12a(state)) run_factor_given_schur(state, *sys);
}

void BM_SolveLyapunovGivenSchur_ISS12A(benchmark::State& state) {
  if (const ase::StateSpace* sys = iss12a(state)) run_solve_given_schur(state, *sys);
}

void register_sized(const char* name, void (*fn)(benchmark::State&)) {
  for (int n : {200, 500, 1000, 2000}) {
    benchmark::RegisterBenchmark(name, fn)
        ->Arg(n)
        ->Unit(benchmark::kMillisecond)
        ->Iterations(iterations_for(n))
        ->UseRealTime();
  }
}

void register_iss(const char* name, void (*fn)(benchmark::State&)) {
  benchmark::RegisterBenchmark(name, fn)
      ->Unit(benchmark::kMillisecond)
      ->Iterations(2)
      ->UseRealTime();
}

}  // namespace

int main(int argc, char** argv) {
  ase::lapack::set_blas_threads(kBlasThreads);
  benchmark::AddCustomContext("blas_threads", std::to_string(ase::lapack::blas_threads()));
  benchmark::AddCustomContext("eigen_threads", std::to_string(Eigen::nbThreads()));
#ifdef EIGEN_USE_BLAS
  benchmark::AddCustomContext("eigen_use_blas", "yes");
#else
  benchmark::AddCustomContext("eigen_use_blas", "no");
#endif
  benchmark::AddCustomContext(
      "model", "A = Q (D + N) Q^T, mt19937 seed " + std::to_string(ase::bench::kSeed) +
                   " + n, Re(lambda) in [-100, -0.1], ~1/3 of states in complex pairs, B n x 2, C 2 x n");
  benchmark::AddCustomContext("bt_options", "sqrt, order 20, alpha 1, Hammarling");
  benchmark::AddCustomContext("data_dir", ase::test::shared_data_dir());

  // Order: cheapest first within a size sweep; the headline and its baseline
  // next to each other.
  register_sized("BM_Schur", BM_Schur);
  register_sized("BM_GramiansShared", BM_GramiansShared);
  register_sized("BM_BalancedTruncation", BM_BalancedTruncation);
  register_sized("BM_BalancedTruncationOneBlasThread", BM_BalancedTruncationOneBlasThread);
  register_sized("BM_TwoDenseLyapunovSolves", BM_TwoDenseLyapunovSolves);
  register_sized("BM_GramiansSharedBS", BM_GramiansSharedBS);
  register_sized("BM_LyapunovFactorGivenSchur", BM_LyapunovFactorGivenSchur);
  register_sized("BM_BothFactorsGivenSchur", BM_BothFactorsGivenSchur);
  register_sized("BM_SolveLyapunovGivenSchur", BM_SolveLyapunovGivenSchur);
  register_sized("BM_Cond2", BM_Cond2);
  register_iss("BM_Schur_ISS12A", BM_Schur_ISS12A);
  register_iss("BM_GramiansShared_ISS12A", BM_GramiansShared_ISS12A);
  register_iss("BM_BalancedTruncation_ISS12A", BM_BalancedTruncation_ISS12A);
  register_iss("BM_TwoDenseLyapunovSolves_ISS12A", BM_TwoDenseLyapunovSolves_ISS12A);
  register_iss("BM_LyapunovFactorGivenSchur_ISS12A", BM_LyapunovFactorGivenSchur_ISS12A);
  register_iss("BM_SolveLyapunovGivenSchur_ISS12A", BM_SolveLyapunovGivenSchur_ISS12A);

  // ASE modelling: FE modes + strip GAFs + Roger fit (with lag optimization)
  // per example, assembly, and a flutter sweep (eigenvalues per point).
  for (const char* kind : {"goland", "wing40", "s4t120"}) {
    benchmark::RegisterBenchmark((std::string("BM_GenerateWing/") + kind).c_str(),
                                 [kind](benchmark::State& st) {
                                   const ase::WingParameters p = ase::wing_preset(kind);
                                   for (auto _ : st) benchmark::DoNotOptimize(ase::generate_wing(p));
                                 })
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime();
    benchmark::RegisterBenchmark((std::string("BM_Assemble/") + kind).c_str(),
                                 [kind](benchmark::State& st) {
                                   const ase::AseModel m = ase::generate_wing(ase::wing_preset(kind)).model;
                                   for (auto _ : st) benchmark::DoNotOptimize(ase::assemble(m));
                                 })
        ->Unit(benchmark::kMicrosecond)
        ->UseRealTime();
    benchmark::RegisterBenchmark((std::string("BM_FlutterSweep100/") + kind).c_str(),
                                 [kind](benchmark::State& st) {
                                   const ase::AseModel m = ase::generate_wing(ase::wing_preset(kind)).model;
                                   ase::ThreadPool pool(0);
                                   ase::FlutterOptions o;
                                   o.from = 60;
                                   o.to = 200;
                                   o.points = 100;
                                   for (auto _ : st) benchmark::DoNotOptimize(ase::analyze_flutter(m, o, &pool));
                                 })
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime();
  }

  // Controller synthesis ([N]) for nasa-form Goland plants of order 25
  // (5 modes, 2 lags), 65 (10 modes, 4 lags: [N]'s larger plant) and 200
  // (39 modes, 3 lags, 39 beam elements), V = 160 m/s, order-4 controller:
  //   BM_SynthesisCostAndGradient/N  one J + gradient evaluation (two
  //       Lyapunov solves of order N + 4 on one Schur form, eqs 11, 20, 26),
  //       the unit of an optimizer iteration's cost, at q = 8000 Pa;
  //   BM_SynthesisReoptimize/N/ru:R  the reoptimized controller of
  //       run_synthesize_job at 1.3 q_f for one R_u of the job's default list
  //       (methods = reoptimized): the reported time is the time to
  //       convergence, from the job's "open-loop flutter located" progress
  //       report to its "reoptimized controller found" report (full-order
  //       LQG, the continuation when eqs 21-23 do not stabilize, BFGS at the
  //       design point, Newton refinement; the flutter analysis before and
  //       the closed-loop analysis after are excluded). Counters: BFGS
  //       iterations in all (continuation included), Newton steps, J +
  //       gradient evaluations, ms per optimizer iteration (BFGS iterations
  //       and Newton steps) and per evaluation, J / J_LQG, converged.
  struct PlantSize {
    int modes, lags;
  };
  auto synthesis_model = [](PlantSize ps) {
    ase::WingParameters p = ase::wing_preset("goland");
    p.form = ase::AseForm::kNasa;
    p.modes = ps.modes;
    p.lags = ps.lags;
    p.velocity = 160;
    p.elements = std::max(20, ps.modes);
    return ase::generate_wing(p).model;
  };
  for (PlantSize ps : {PlantSize{5, 2}, PlantSize{10, 4}, PlantSize{39, 3}}) {
    const int ns = ps.modes * (2 + ps.lags) + 5;
    benchmark::RegisterBenchmark(("BM_SynthesisCostAndGradient/" + std::to_string(ns)).c_str(),
                                 [ps, synthesis_model](benchmark::State& st) {
                                   const ase::AseModel m = synthesis_model(ps);
                                   const ase::SynthesisPlant phys = ase::plant_from_state_space(
                                       ase::assemble(m, ase::FlightCondition{160, 8000}), 1);
                                   const ase::ModalBasis b = ase::modal_basis(phys);
                                   const ase::SynthesisPlant pl = ase::transform(phys, b);
                                   ase::SynthesisWeights w;
                                   w.Q1 = Eigen::MatrixXd::Constant(1, 1, 1e-4);
                                   w.Q2 = Eigen::MatrixXd::Constant(1, 1, 1.64e8 * 1e-4);
                                   w.Rw = w.Rv = Eigen::MatrixXd::Identity(1, 1);
                                   const Eigen::MatrixXd Ru = Eigen::MatrixXd::Zero(1, 1);
                                   const ase::ReducedOrderProblem prob(pl, w, Ru, ase::default_key_states(b, 4));
                                   Eigen::MatrixXd B, C;
                                   prob.initial(ase::design_lqg(pl, w, Ru), &B, &C);
                                   for (auto _ : st) benchmark::DoNotOptimize(prob.evaluate(B, C));
                                   st.counters["plant_order"] = pl.n();
                                 })
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime();
    for (double ru : ase::SynthesizeJob{}.Ru) {
      char name[96];
      std::snprintf(name, sizeof name, "BM_SynthesisReoptimize/%d/ru:%g", ns, ru);
      benchmark::RegisterBenchmark(
          name,
          [ps, ru, synthesis_model](benchmark::State& st) {
            const ase::AseModel m = synthesis_model(ps);
            ase::SynthesizeJob job;
            job.Ru = {ru};
            job.methods = {"reoptimized"};
            using Clock = std::chrono::steady_clock;
            Clock::time_point t_start, t_found;
            ase::JobControl ctl;
            ctl.progress = [&](double, const std::string& stage) {
              if (stage.find("open-loop flutter located") != std::string::npos) t_start = Clock::now();
              if (stage.find("reoptimized controller found") != std::string::npos) t_found = Clock::now();
            };
            nlohmann::json d;
            double seconds = 0.0;
            for (auto _ : st) {
              const nlohmann::json r = ase::run_synthesize_job(m, job, &ctl);
              d = r["designs"][0];
              seconds = std::chrono::duration<double>(t_found - t_start).count();
              st.SetIterationTime(seconds);
            }
            const int newton = d["newton_steps"], iterations = d["iterations"].get<int>() - newton;
            const int evaluations = d["evaluations"];
            st.counters["bfgs_iterations"] = iterations;
            st.counters["newton_steps"] = newton;
            st.counters["evaluations"] = evaluations;
            st.counters["ms_per_iteration"] = 1e3 * seconds / std::max(1, iterations + newton);
            st.counters["ms_per_evaluation"] = 1e3 * seconds / std::max(1, evaluations);
            st.counters["J_over_J_lqg"] = d["J"].get<double>() / d["J_lqg"].get<double>();
            st.counters["converged"] = d["converged"].get<bool>() ? 1 : 0;
            st.counters["continuation_steps"] = d["continuation_steps"];
          })
          ->Unit(benchmark::kMillisecond)
          ->UseManualTime()
          ->Iterations(1);
    }
  }

  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
