// Reduced-order controller synthesis (NASA TP-1876, [N]): gradients against
// finite differences, the full-order limit (Appendix C), the optimizer, the
// comparison controllers, loop margins and the 25-state flutter plant.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <complex>
#include <functional>
#include <map>
#include <random>

#include "control/closed_loop.h"
#include "control/controller_synthesis.h"
#include "linalg/lyapunov.h"
#include "support/test_models.h"
#include "jobs/synthesis_job.h"
#include "aeroelastic/wing_generator.h"

namespace ase {
namespace {

using ::testing::HasSubstr;

using test::error_of;

double abscissa(const Eigen::MatrixXd& A) {
  return Eigen::EigenSolver<Eigen::MatrixXd>(A, false).eigenvalues().real().maxCoeff();
}

SynthesisPlant random_plant(int n, unsigned seed, double shift = 0.5) {
  std::mt19937 gen(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  SynthesisPlant p;
  p.F = Eigen::MatrixXd::NullaryExpr(n, n, [&] { return g(gen); });
  p.F -= (abscissa(p.F) + shift) * Eigen::MatrixXd::Identity(n, n);  // stable, margin `shift`
  p.Gu = Eigen::MatrixXd::NullaryExpr(n, 1, [&] { return g(gen); });
  p.Gw = Eigen::MatrixXd::NullaryExpr(n, 1, [&] { return g(gen); });
  p.H = Eigen::MatrixXd::NullaryExpr(1, n, [&] { return g(gen); });
  p.HD = p.H;
  return p;
}

SynthesisWeights unit_weights() {
  SynthesisWeights w;
  w.Q1 = w.Q2 = w.Rw = w.Rv = Eigen::MatrixXd::Identity(1, 1);
  return w;
}

// Central differences of J over every entry of B and C; relative agreement
// with eq 26 (total gradients with A tied by eq 24).
void check_gradient(const ReducedOrderProblem& prob, const Eigen::MatrixXd& B, const Eigen::MatrixXd& C,
                    double rel) {
  const auto v = prob.evaluate(B, C);
  ASSERT_TRUE(v.stable);
  const double scale = std::max(v.dJdB.cwiseAbs().maxCoeff(), v.dJdC.cwiseAbs().maxCoeff());
  for (int which = 0; which < 2; ++which) {
    const Eigen::MatrixXd& X = which == 0 ? B : C;
    const Eigen::MatrixXd& G = which == 0 ? v.dJdB : v.dJdC;
    for (int i = 0; i < X.rows(); ++i) {
      for (int j = 0; j < X.cols(); ++j) {
        // Central differences with one Richardson step (error O(h^4)), h
        // relative to the entry (the wing's C entries are ~1e-4).
        auto central = [&](double h) {
          Eigen::MatrixXd Bp = B, Bm = B, Cp = C, Cm = C;
          (which == 0 ? Bp : Cp)(i, j) += h;
          (which == 0 ? Bm : Cm)(i, j) -= h;
          return (prob.evaluate(Bp, Cp).J - prob.evaluate(Bm, Cm).J) / (2 * h);
        };
        const double h = 1e-4 * std::max(X.cwiseAbs().maxCoeff(), 1e-300);
        const double fd = (4.0 * central(h / 2) - central(h)) / 3.0;
        EXPECT_NEAR(G(i, j), fd, rel * std::max(std::abs(fd), 1e-3 * scale))
            << (which == 0 ? "dJ/dB(" : "dJ/dC(") << i << "," << j << ")";
      }
    }
  }
}

TEST(Synthesis, GradientsAgreeWithCentralDifferencesOnRandomPlants) {
  for (unsigned seed : {1u, 2u, 3u}) {
    const SynthesisPlant p = random_plant(6, seed);
    const SynthesisWeights w = unit_weights();
    const Eigen::MatrixXd Ru = Eigen::MatrixXd::Constant(1, 1, 0.1);
    const ReducedOrderProblem prob(p, w, Ru, {0, 2, 3});
    const LqgDesign lqg = design_lqg(p, w, Ru);
    Eigen::MatrixXd B, C;
    prob.initial(lqg, &B, &C);
    check_gradient(prob, B, C, 1e-6);
  }
}

SynthesisPlant wing_plant(double q_factor, double* q_flutter = nullptr) {
  WingParameters p = wing_preset("goland");
  p.form = AseForm::kNasa;
  p.modes = 5;
  p.lags = 2;
  p.velocity = 160.0;
  AseModel m = generate_wing(p).model;
  // Open-loop flutter q at V = 160 m/s for this model: 1.035e4 Pa (from analyze).
  const double qf = 10348.9;
  if (q_flutter) *q_flutter = qf;
  return plant_from_state_space(assemble(m, FlightCondition{160.0, q_factor * qf}), 1);
}

SynthesisWeights wing_weights() {
  SynthesizeJob job;
  SynthesisWeights w;
  w.Q1 = Eigen::MatrixXd::Constant(1, 1, job.Q1);
  w.Q2 = Eigen::MatrixXd::Constant(1, 1, job.Q2);
  w.Rw = Eigen::MatrixXd::Identity(1, 1);
  w.Rv = Eigen::MatrixXd::Identity(1, 1);
  return w;
}

TEST(Synthesis, DefaultKeyStatesAreTheLowestStructuralModesAndTheirRates) {
  // [N]'s choice: the bending (~48 rad/s) and torsion/flutter (~70-96 rad/s)
  // modes of the wing, not the gust filter's double pole at -V/l or the lag
  // poles, although those drive the structure.
  const SynthesisPlant phys = wing_plant(1.3);
  const ModalBasis basis = modal_basis(phys);
  const std::vector<int> keys = default_key_states(basis, 4);
  ASSERT_EQ(keys.size(), 4u);
  for (int k : keys) {
    const std::complex<double> ev = basis.eigenvalue[k];
    EXPECT_GT(std::abs(ev.imag()), 30.0) << ev;
    EXPECT_LT(std::abs(ev.imag()), 120.0) << ev;
    EXPECT_GE(basis.structural_share[k], 0.5);
  }
  // The Dryden pole pair is not structural.
  bool found_gust = false;
  for (size_t c = 0; c < basis.eigenvalue.size(); ++c) {
    if (std::abs(basis.eigenvalue[c] + std::complex<double>(160.0 / 30.48, 0.0)) < 1e-3) {
      found_gust = true;
      EXPECT_LT(basis.structural_share[c], 0.5);
    }
  }
  EXPECT_TRUE(found_gust);
}

TEST(Synthesis, ModalBasisOfADefectiveEigenvalueIsAWellConditionedBlock) {
  // A double eigenvalue with one eigenvector (a 2x2 Jordan block, as the
  // Dryden filter of [N] eq 28 at -V/L) next to ordinary real and complex
  // eigenvalues, in a random orthogonal basis. The eigenvectors make no
  // basis; the cluster gets its invariant subspace, and T^-1 F T is block
  // diagonal with a well-conditioned T.
  std::mt19937 gen(7);
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::MatrixXd D = Eigen::MatrixXd::Zero(6, 6);
  D(0, 0) = D(1, 1) = -5.0;
  D(0, 1) = 3.0;  // the Jordan coupling
  D.block(2, 2, 2, 2) << -0.5, 4.0, -4.0, -0.5;
  D(4, 4) = -2.0;
  D(5, 5) = -9.0;
  const Eigen::MatrixXd Q = Eigen::MatrixXd::NullaryExpr(6, 6, [&] { return g(gen); }).householderQr().householderQ();
  SynthesisPlant p = random_plant(6, 4);
  p.F = Q * D * Q.transpose();
  const ModalBasis b = modal_basis(p);
  const double condT = b.T.norm() * b.Tinv.norm();
  EXPECT_LT(condT, 1e3);
  EXPECT_LT((b.T * b.Tinv - Eigen::MatrixXd::Identity(6, 6)).norm(), 1e3 * 6 * 1e-16 * condT);
  const Eigen::MatrixXd Fz = b.Tinv * p.F * b.T;
  // Blocks by |lambda|: -2 (1x1), -0.5 +- 4i (2x2), the Jordan pair at -5 (2x2 cluster), -9 (1x1).
  ASSERT_EQ(b.block_start, (std::vector<int>{0, 1, 3, 5}));
  const std::vector<int> ends{1, 3, 5, 6};
  for (int blk = 0; blk < 4; ++blk) {
    for (int r = b.block_start[blk]; r < ends[blk]; ++r) {
      for (int c = 0; c < 6; ++c) {
        if (c < b.block_start[blk] || c >= ends[blk]) {
          EXPECT_LT(std::abs(Fz(r, c)), 1e-12 * p.F.norm()) << r << "," << c;
        }
      }
    }
  }
  EXPECT_NEAR(b.eigenvalue[3].real(), -5.0, 1e-6);
  EXPECT_NEAR(b.eigenvalue[4].real(), -5.0, 1e-6);
  EXPECT_NEAR(std::abs(b.eigenvalue[1].imag()), 4.0, 1e-12);
  // The cluster's block has the double eigenvalue: trace -10, determinant 25.
  const Eigen::Matrix2d J = Fz.block(3, 3, 2, 2);
  EXPECT_NEAR(J.trace(), -10.0, 1e-10);
  EXPECT_NEAR(J.determinant(), 25.0, 1e-8);
}

TEST(Synthesis, GradientsAgreeWithCentralDifferencesOnTheWingPlant) {
  const SynthesisPlant phys = wing_plant(0.8);
  const ModalBasis basis = modal_basis(phys);
  const SynthesisPlant p = transform(phys, basis);
  const SynthesisWeights w = wing_weights();
  const Eigen::MatrixXd Ru = Eigen::MatrixXd::Zero(1, 1);
  const ReducedOrderProblem prob(p, w, Ru, default_key_states(basis, 4));
  Eigen::MatrixXd B, C;
  prob.initial(design_lqg(p, w, Ru), &B, &C);
  // Below flutter the LQG state feedback is ~1e-14 (doing nothing is almost
  // optimal with [N]'s Q2), so take a feedback of a meaningful size.
  C << 2e-5, -1e-5, 1.5e-5, 0.5e-5;
  check_gradient(prob, B, C, 1e-6);
}

TEST(Synthesis, FullOrderWithLqgValuesHasZeroGradientAndTheLqgCost) {
  // [N] Appendix C: with M = N_s, R = I and A = F - B H + G_u C, the optimum
  // is the LQG solution, and J equals the LQG cost (eq C25).
  const SynthesisPlant p = random_plant(7, 11);
  const SynthesisWeights w = unit_weights();
  for (double ru : {0.0, 1.0}) {
    const Eigen::MatrixXd Ru = Eigen::MatrixXd::Constant(1, 1, ru);
    const LqgDesign lqg = design_lqg(p, w, Ru);
    EXPECT_NEAR(lqg.J, lqg.J_alt, 1e-9 * lqg.J);
    std::vector<int> all(7);
    for (int i = 0; i < 7; ++i) all[i] = i;
    const ReducedOrderProblem prob(p, w, Ru, all);
    Eigen::MatrixXd B, C;
    prob.initial(lqg, &B, &C);
    const auto v = prob.evaluate(B, C);
    ASSERT_TRUE(v.stable);
    EXPECT_NEAR(v.J, lqg.J, 1e-9 * lqg.J);
    // Gradient relative to J / |theta|: round-off level.
    const double gscale = v.J / std::max(B.norm(), C.norm());
    EXPECT_LT(v.dJdB.norm(), 1e-8 * gscale) << ru;
    EXPECT_LT(v.dJdC.norm(), 1e-8 * gscale) << ru;
    // Far from the optimum the gradient is not small (the check can fail).
    const auto v2 = prob.evaluate(1.3 * B, C);
    if (v2.stable) {
      EXPECT_GT(v2.dJdB.norm(), 1e-4 * gscale);
    }
  }
}

TEST(Synthesis, OptimizerDecreasesJMonotonicallyAndStaysStable) {
  const SynthesisPlant p = random_plant(8, 5);
  const SynthesisWeights w = unit_weights();
  const Eigen::MatrixXd Ru = Eigen::MatrixXd::Zero(1, 1);
  const ReducedOrderProblem prob(p, w, Ru, {0, 1, 2});
  const LqgDesign lqg = design_lqg(p, w, Ru);
  Eigen::MatrixXd B, C;
  prob.initial(lqg, &B, &C);
  for (OptimizerMethod m : {OptimizerMethod::kBfgs, OptimizerMethod::kConjugateGradient}) {
    OptimizeOptions o;
    o.method = m;
    const OptimizeResult r = optimize_controller(prob, B, C, o);
    ASSERT_GE(r.J_history.size(), 2u);
    for (size_t i = 1; i < r.J_history.size(); ++i) {
      EXPECT_TRUE(std::isfinite(r.J_history[i]));
      EXPECT_LE(r.J_history[i], r.J_history[i - 1]);
    }
    EXPECT_LT(r.J, r.J_history.front());
    EXPECT_GE(r.J, lqg.J * (1 - 1e-9));  // a reduced controller cannot beat LQG
    EXPECT_LT(abscissa(closed_loop(p, prob.controller(r.B, r.C))), 0.0);
  }
}

TEST(Synthesis, BfgsAndConjugateGradientsEndAtTheSameLocalMinimumOnTheWingPlant) {
  // The 25-state plant at 1.3 q_f with R_u = 1e-5, where eqs 21-23
  // stabilize: from the same start both methods, each followed by the
  // Newton refinement, end at one certified local minimum (predicted
  // decrease below 1e-9 J, Hessian positive definite), with the same J. Without the refinement [N]'s rule (1e-5 J_0) stops
  // BFGS 0.14% above it.
  double qf = 0.0;
  const SynthesisPlant phys = wing_plant(1.3, &qf);
  const ModalBasis basis = modal_basis(phys);
  const SynthesisPlant p = transform(phys, basis);
  const SynthesisWeights w = wing_weights();
  const Eigen::MatrixXd Ru = Eigen::MatrixXd::Constant(1, 1, 1e-5);
  const ReducedOrderProblem prob(p, w, Ru, default_key_states(basis, 4));
  Eigen::MatrixXd B, C;
  prob.initial(design_lqg(p, w, Ru), &B, &C);
  ASSERT_TRUE(prob.evaluate(B, C).stable);
  std::vector<OptimizeResult> r;
  for (OptimizerMethod m : {OptimizerMethod::kBfgs, OptimizerMethod::kConjugateGradient}) {
    OptimizeOptions o;
    o.method = m;
    r.push_back(optimize_controller(prob, B, C, o));
    EXPECT_TRUE(r.back().converged) << r.back().stop_reason;
    EXPECT_GT(r.back().min_hessian_eigenvalue, 0.0);
    EXPECT_GT(r.back().newton_steps, 0);
  }
  // Each J is within about newton_tolerance = 1e-9 J of the minimum (the
  // predicted decrease). B and C are not compared: the minimum is flat to
  // fourth order along one direction, so they agree to ~1e-4 only.
  EXPECT_NEAR(r[0].J, r[1].J, 1e-8 * r[0].J);
  OptimizeOptions plain;
  plain.newton_refinement = false;
  const OptimizeResult r0 = optimize_controller(prob, B, C, plain);
  EXPECT_GE(r0.J, r[0].J * (1 - 1e-12));
}

TEST(Synthesis, OptimizerRejectsBadOptions) {
  const SynthesisPlant p = random_plant(5, 3);
  const SynthesisWeights w = unit_weights();
  const Eigen::MatrixXd Ru = Eigen::MatrixXd::Zero(1, 1);
  const ReducedOrderProblem prob(p, w, Ru, {0, 1});
  Eigen::MatrixXd B, C;
  prob.initial(design_lqg(p, w, Ru), &B, &C);
  OptimizeOptions o;
  o.max_iterations = 0;
  EXPECT_THAT(error_of([&] { optimize_controller(prob, B, C, o); }), HasSubstr("max_iterations"));
  o = OptimizeOptions{};
  o.newton_tolerance = 0.0;
  EXPECT_THAT(error_of([&] { optimize_controller(prob, B, C, o); }), HasSubstr("newton_tolerance"));
}

TEST(Synthesis, LoopMarginsOfAKnownLoop) {
  // P = 1 / (s + 1)^3 with the static controller u = -2 y: L = 2 / (s + 1)^3.
  // Phase crossover at omega = sqrt(3), |L| = 1/4: gain margin 20 log10 4 =
  // 12.04 dB. |L| = 1 at omega = sqrt(2^(2/3) - 1) = 0.7664, phase margin
  // 180 - 3 atan(0.7664) = 68.4 deg.
  SynthesisPlant p;
  p.F = Eigen::MatrixXd::Zero(3, 3);
  p.F << -1, 1, 0, 0, -1, 1, 0, 0, -1;
  p.Gu = Eigen::MatrixXd::Zero(3, 1);
  p.Gu(2, 0) = 1;
  p.Gw = p.Gu;
  p.H = Eigen::MatrixXd::Zero(1, 3);
  p.H(0, 0) = 1;
  p.HD = p.H;
  Controller k;
  k.A = Eigen::MatrixXd::Constant(1, 1, -1e6);  // a fast first-order roll-off far above
  k.B = Eigen::MatrixXd::Constant(1, 1, 1e6);
  k.C = Eigen::MatrixXd::Constant(1, 1, -2.0);
  k.D = Eigen::MatrixXd::Zero(1, 1);
  const LoopAnalysis la = loop_analysis(p, k, 0.01, 100.0, 3000);
  ASSERT_EQ(la.gain_margins_db.size(), 1u);
  EXPECT_NEAR(la.gain_margins_db[0].value, 20 * std::log10(4.0), 0.01);
  EXPECT_NEAR(la.gain_margins_db[0].frequency, std::sqrt(3.0), 1e-3);
  ASSERT_EQ(la.phase_margins_deg.size(), 1u);
  EXPECT_NEAR(la.phase_margins_deg[0].value, 180 - 3 * std::atan(0.7664) * 180 / M_PI, 0.05);
}

TEST(Synthesis, ControllerTransferFunctionReproducesTheStateSpace) {
  Controller k;
  k.A = Eigen::MatrixXd(3, 3);
  k.A << -1, 2, 0, -2, -1, 1, 0, 0, -5;
  k.B = Eigen::MatrixXd(3, 1);
  k.B << 1, 0.5, 2;
  k.C = Eigen::MatrixXd(1, 3);
  k.C << 0.3, -1, 0.7;
  k.D = Eigen::MatrixXd::Zero(1, 1);
  const TransferFunctionForm tf = controller_transfer_function(k);
  EXPECT_EQ(tf.poles.size(), 3u);
  for (std::complex<double> s : {std::complex<double>(0, 1), std::complex<double>(0.5, 3)}) {
    std::complex<double> num = tf.gain, den = 1;
    for (auto z : tf.zeros) num *= (s - z);
    for (auto pl : tf.poles) den *= (s - pl);
    const std::complex<double> direct =
        (k.C.cast<std::complex<double>>() *
         (s * Eigen::MatrixXcd::Identity(3, 3) - k.A.cast<std::complex<double>>()).partialPivLu().solve(k.B.cast<std::complex<double>>()))(0, 0);
    EXPECT_LT(std::abs(num / den - direct), 1e-10 * std::abs(direct));
  }
}

TEST(Synthesis, ResidualizationKeepsTheSteadyStateGain) {
  const SynthesisPlant p = random_plant(6, 21);
  const LqgDesign lqg = design_lqg(p, unit_weights(), Eigen::MatrixXd::Zero(1, 1));
  const Controller r = residualize_controller(lqg.controller, {0, 1, 2});
  const Controller t = truncate_controller(lqg.controller, {0, 1, 2});
  auto dc = [](const Controller& k) {
    return (k.D - k.C * k.A.partialPivLu().solve(k.B))(0, 0);
  };
  EXPECT_NEAR(dc(r), dc(lqg.controller), 1e-9 * std::abs(dc(lqg.controller)));
  EXPECT_EQ(t.order(), 3);
  EXPECT_EQ(t.D(0, 0), 0.0);
}

// Closed-loop weighted balanced truncation (balanced_controller): the
// weighted Gramians are the closed loop's controller blocks, which must equal
// the Gramians of the cascades K V and W K built explicitly (V = (I - G K)^-1,
// W = (I - K G)^-1) for a stable controller; at full order the controller's
// transfer function is unchanged; the weighted HSVs are invariant under a
// change of the controller's state coordinates.
TEST(Synthesis, BalancedControllerWeightsAreTheClosedLoopCascadesGramians) {
  const SynthesisPlant p = random_plant(6, 21);
  const LqgDesign lqg = design_lqg(p, unit_weights(), Eigen::MatrixXd::Zero(1, 1));
  Controller k = lqg.controller;
  k.D = Eigen::MatrixXd::Constant(1, 1, 0.05);  // exercise the D terms
  ASSERT_LT(abscissa(k.A), 0.0) << "this check needs a stable controller (the cascades' Gramians)";
  ASSERT_LT(abscissa(closed_loop(p, k)), 0.0);
  const int n = p.n(), nc = k.order();
  // V = (I - G K)^-1: input r at the controller's input, output s = H x + r.
  const Eigen::MatrixXd Acl = closed_loop(p, k);
  Eigen::MatrixXd Bv(n + nc, 1), Cv(1, n + nc);
  Bv << p.Gu * k.D, k.B;
  Cv << p.H, Eigen::MatrixXd::Zero(1, nc);
  // K V: [z; xi], xi' = A xi + B (Cv z + r).
  Eigen::MatrixXd Akv = Eigen::MatrixXd::Zero(n + 2 * nc, n + 2 * nc), Bkv(n + 2 * nc, 1);
  Akv.topLeftCorner(n + nc, n + nc) = Acl;
  Akv.bottomLeftCorner(nc, n + nc) = k.B * Cv;
  Akv.bottomRightCorner(nc, nc) = k.A;
  Bkv << Bv, k.B;
  const Eigen::MatrixXd Pkv = solve_lyapunov(Akv, Bkv * Bkv.transpose(), LyapunovForm::kControllability);
  // W = (I - K G)^-1: input e added to u, output u = C x_c + D H x + e;
  // W K: K's output C xi + D v enters as e.
  Eigen::MatrixXd Bw(n + nc, 1), Cw(1, n + nc);
  Bw << p.Gu, Eigen::MatrixXd::Zero(nc, 1);
  Cw << k.D * p.H, k.C;
  Eigen::MatrixXd Awk = Eigen::MatrixXd::Zero(n + 2 * nc, n + 2 * nc), Cwk(1, n + 2 * nc);
  Awk.topLeftCorner(n + nc, n + nc) = Acl;
  Awk.topRightCorner(n + nc, nc) = Bw * k.C;
  Awk.bottomRightCorner(nc, nc) = k.A;
  Cwk << Cw, k.C;
  const Eigen::MatrixXd Qwk = solve_lyapunov(Awk, Cwk.transpose() * Cwk, LyapunovForm::kObservability);
  // The same blocks from the closed loop alone (what balanced_controller uses).
  Eigen::MatrixXd Cu(1, n + nc);
  Cu << k.D * p.H, k.C;
  const Eigen::MatrixXd P = solve_lyapunov(Acl, Bv * Bv.transpose(), LyapunovForm::kControllability);
  const Eigen::MatrixXd Q = solve_lyapunov(Acl, Cu.transpose() * Cu, LyapunovForm::kObservability);
  const Eigen::MatrixXd Pkv_xi = Pkv.bottomRightCorner(nc, nc), Qwk_xi = Qwk.bottomRightCorner(nc, nc);
  EXPECT_LT((P.bottomRightCorner(nc, nc) - Pkv_xi).norm(), 1e-10 * Pkv_xi.norm());
  EXPECT_LT((Q.bottomRightCorner(nc, nc) - Qwk_xi).norm(), 1e-10 * Qwk_xi.norm());

  Eigen::VectorXd sigma;
  const Controller same = balanced_controller(p, k, nc, &sigma);
  ASSERT_EQ(sigma.size(), nc);
  // sigma_i^2 are the eigenvalues of P_K Q_K.
  Eigen::VectorXd ev = Eigen::EigenSolver<Eigen::MatrixXd>(Pkv_xi * Qwk_xi, false).eigenvalues().real();
  std::sort(ev.data(), ev.data() + ev.size(), std::greater<double>());
  for (int i = 0; i < nc; ++i) EXPECT_NEAR(sigma(i) * sigma(i), ev(i), 1e-9 * ev(0)) << i;
  for (double w : {0.0, 0.5, 3.0, 20.0}) {
    const std::complex<double> s(0, w);
    auto tf = [&](const Controller& c) {
      const Eigen::MatrixXcd Z = s * Eigen::MatrixXcd::Identity(c.order(), c.order()) - c.A.cast<std::complex<double>>();
      return (c.C.cast<std::complex<double>>() * Z.partialPivLu().solve(c.B.cast<std::complex<double>>()))(0, 0) +
             c.D(0, 0);
    };
    EXPECT_LT(std::abs(tf(same) - tf(k)), 1e-9 * std::abs(tf(k))) << w;
  }
  // Coordinates of the controller do not change the weighted HSVs.
  std::mt19937 gen(3);
  std::normal_distribution<double> g(0.0, 1.0);
  const Eigen::MatrixXd T = Eigen::MatrixXd::NullaryExpr(nc, nc, [&] { return g(gen); }) +
                            3 * Eigen::MatrixXd::Identity(nc, nc);
  Controller kt = k;
  kt.A = T.inverse() * k.A * T;
  kt.B = T.inverse() * k.B;
  kt.C = k.C * T;
  Eigen::VectorXd sigma_t;
  balanced_controller(p, kt, 2, &sigma_t);
  EXPECT_LT((sigma_t - sigma).norm(), 1e-8 * sigma(0));
  EXPECT_THAT(error_of([&] { balanced_controller(p, k, 0); }), HasSubstr("order 0 is not in [1, 6]"));
  Controller bad = k;
  bad.C *= -1e3;  // a closed loop that is not stable
  if (abscissa(closed_loop(p, bad)) >= 0) {
    EXPECT_THAT(error_of([&] { balanced_controller(p, bad, 2); }), HasSubstr("closed loop with the full controller is unstable"));
  }
}

// A controller in eq 24's structure (ReducedOrderProblem::realize): a
// controller built in that structure and then given other state coordinates
// is found again with the same transfer function, and its (B, C) give the
// same J; a controller with a feedthrough is refused by name.
TEST(Synthesis, RealizeFindsEq24CoordinatesWithTheSameTransferFunction) {
  const SynthesisPlant p = random_plant(7, 5);
  const SynthesisWeights w = unit_weights();
  const Eigen::MatrixXd Ru = Eigen::MatrixXd::Constant(1, 1, 1e-3);
  const ReducedOrderProblem prob(p, w, Ru, {0, 2, 3});
  std::mt19937 gen(11);
  std::normal_distribution<double> g(0.0, 1.0);
  const Eigen::MatrixXd B0 = Eigen::MatrixXd::NullaryExpr(3, 1, [&] { return g(gen); });
  const Eigen::MatrixXd C0 = Eigen::MatrixXd::NullaryExpr(1, 3, [&] { return g(gen); });
  const Controller k0 = prob.controller(B0, C0);
  const Eigen::MatrixXd T = Eigen::MatrixXd::NullaryExpr(3, 3, [&] { return g(gen); }) + 2 * Eigen::MatrixXd::Identity(3, 3);
  Controller k = k0;  // other coordinates: A = T^-1 A0 T, B = T^-1 B0, C = C0 T
  k.A = T.inverse() * k0.A * T;
  k.B = T.inverse() * k0.B;
  k.C = k0.C * T;
  Eigen::MatrixXd B, C;
  const ReducedOrderProblem::Realization z = prob.realize(k, &B, &C);
  ASSERT_TRUE(z.found) << z.why;
  EXPECT_LT(z.residual, 1e-8);
  EXPECT_GT(z.subspaces, 0);
  const Controller kr = prob.controller(B, C);
  auto tf = [](const Controller& c, double w) {
    const std::complex<double> s(0, w);
    const Eigen::MatrixXcd Z = s * Eigen::MatrixXcd::Identity(c.order(), c.order()) - c.A.cast<std::complex<double>>();
    return (c.C.cast<std::complex<double>>() * Z.partialPivLu().solve(c.B.cast<std::complex<double>>()))(0, 0);
  };
  for (double om : {0.0, 0.3, 2.0, 15.0}) {
    EXPECT_LT(std::abs(tf(kr, om) - tf(k, om)), 1e-8 * std::abs(tf(k, om))) << om;
  }
  const ReducedOrderProblem::Value v0 = prob.evaluate(B0, C0), v = prob.evaluate(B, C);
  ASSERT_EQ(v0.stable, v.stable);
  if (v0.stable) {
    EXPECT_NEAR(v.J, v0.J, 1e-8 * v0.J);
  }
  Controller with_d = k;
  with_d.D = Eigen::MatrixXd::Constant(1, 1, 0.1);
  const ReducedOrderProblem::Realization zd = prob.realize(with_d, &B, &C);
  EXPECT_FALSE(zd.found);
  EXPECT_THAT(zd.why, HasSubstr("feedthrough"));
}

TEST(Synthesis, FlutterPlantAtTheDesignPointsOfTheIssue) {
  // The 25-state plant (5 modes, 2 lags, [N] eq 27 actuator, eq 28 Dryden)
  // at 1.3 and 1.44 x the open-loop flutter q: LQG and the 4th-order
  // reoptimized controller stabilize; J_reopt within 10% of J_lqg at the same
  // R_u; truncated / residualized are reported (stable or not), and when
  // stable they are no better than the reoptimized controller.
  WingParameters p = wing_preset("goland");
  p.form = AseForm::kNasa;
  p.modes = 5;
  p.lags = 2;
  p.velocity = 160.0;
  const AseModel m = generate_wing(p).model;
  for (double factor : {1.3, 1.44}) {
    SynthesizeJob job;  // default R_u: 0, 1e-5, 4e-4 rad^2 s
    job.design_q_factor = factor;
    const nlohmann::json r = run_synthesize_job(m, job, nullptr);
    EXPECT_EQ(r["plant_order"], 25);
    EXPECT_NEAR(r["design_q"].get<double>(), factor * r["open_loop_flutter_q"].get<double>(), 1e-6);
    std::map<std::pair<std::string, double>, nlohmann::json> by;
    for (const auto& d : r["designs"]) by[{d["method"].get<std::string>(), d["R_u"].get<double>()}] = d;
    for (double ru : job.Ru) {
      const auto& lqg = by.at({"lqg", ru});
      const auto& re = by.at({"reoptimized", ru});
      EXPECT_TRUE(lqg["closed_loop_stable"].get<bool>()) << factor << " " << ru;
      ASSERT_TRUE(re["closed_loop_stable"].get<bool>()) << factor << " " << ru;
      const double ratio = re["J"].get<double>() / lqg["J"].get<double>();
      EXPECT_GE(ratio, 1.0 - 1e-9);
      // Within 10% at every R_u, at 1.3 and at 1.44 q_f (measured at most
      // +9.44% and +8.75%, at R_u = 4e-4).
      EXPECT_LT(ratio, 1.10) << "factor " << factor << " R_u " << ru;
      // The optimizer ends at a certified local minimum (Newton refinement).
      EXPECT_TRUE(re["converged"].get<bool>()) << re["stop_reason"];
      for (const char* cmp : {"truncated", "residualized", "balanced"}) {
        const auto& c = by.at({cmp, ru});
        if (c.value("closed_loop_stable", false) && !c["J"].is_null()) {
          EXPECT_GE(c["J"].get<double>(), re["J"].get<double>() * (1 - 1e-9)) << cmp;
        }
      }
      const auto& h = re["J_history"];
      for (size_t i = 1; i < h.size(); ++i) EXPECT_LE(h[i].get<double>(), h[i - 1].get<double>() * (1 + 1e-12));
      // The closed-loop balanced controller (issue 30): reported at every
      // R_u; stable wherever truncation is, and at R_u = 1e-5 within 1% of
      // LQG (measured +0.41% / +0.49% at 1.3 / 1.44 q_f), at 4e-4 stable
      // where truncation is not.
      const auto& bal = by.at({"balanced", ru});
      EXPECT_EQ(bal["order"], job.order);
      if (by.at({"truncated", ru})["closed_loop_stable"].get<bool>()) {
        EXPECT_TRUE(bal["closed_loop_stable"].get<bool>()) << factor << " " << ru;
      }
      if (ru == 1e-5) {
        EXPECT_LT(bal["J"].get<double>() / lqg["J"].get<double>(), 1.01) << factor;
      }
      if (ru == 4e-4) {
        EXPECT_TRUE(bal["closed_loop_stable"].get<bool>()) << factor;
      }
      // The reoptimization's two starts (issue 30): the balanced controller
      // in eq 24's structure is used wherever it stabilizes (R_u = 1e-5 and
      // 4e-4 here), starts at its own J, and the design is the lower J of the
      // two runs. At 1.3 q_f, R_u = 4e-4 both reach the same J, the balanced
      // start in a quarter of the evaluations (measured 168 against 755); at
      // 1.44 q_f it ends in another minimum (+11.9% against +8.7%).
      const auto& starts = re["starts"];
      const auto& sb = starts["balanced"];
      const auto& sp = starts["paper"];
      EXPECT_LE(re["J"].get<double>(), sp["J"].get<double>() * (1 + 1e-12));
      if (bal["closed_loop_stable"].get<bool>()) {
        ASSERT_TRUE(sb["used"].get<bool>()) << sb.dump();
        EXPECT_NEAR(sb["J_start"].get<double>(), bal["J"].get<double>(), 1e-7 * bal["J"].get<double>());
        EXPECT_LE(sb["J"].get<double>(), sb["J_start"].get<double>() * (1 + 1e-12));
        EXPECT_LE(re["J"].get<double>(), sb["J"].get<double>() * (1 + 1e-12));
        if (factor == 1.3 && ru == 4e-4) {
          EXPECT_NEAR(sb["J"].get<double>(), sp["J"].get<double>(), 1e-6 * sp["J"].get<double>());
          EXPECT_LT(sb["evaluations"].get<int>(), sp["evaluations"].get<int>() / 2);
        }
      } else {
        EXPECT_FALSE(sb["used"].get<bool>());
      }
    }
    if (factor == 1.3) {
      // The issue's robustness target for the largest R_u (the fictitious
      // input noise G_u R_u G_u^T after [N] eq 26): margins of at least
      // -5/+12 dB and +/-45 deg for the 4th-order reoptimized controller, the
      // crossings nearest 0 dB / 0 deg on each side, with J within 10% of the
      // full-order LQG J (asserted above). Measured at R_u = 4e-4: -5.11 /
      // +16.5 dB, -47.3 / +48.3 deg, J +9.44%.
      const double ru_max = *std::max_element(job.Ru.begin(), job.Ru.end());
      const auto& re = by.at({"reoptimized", ru_max});
      double gm_neg = -1e9, gm_pos = 1e9, pm_neg = -1e9, pm_pos = 1e9;
      for (const auto& g : re["gain_margins_db"]) {
        const double v = g["value"];
        if (v < 0) gm_neg = std::max(gm_neg, v);
        else gm_pos = std::min(gm_pos, v);
      }
      for (const auto& g : re["phase_margins_deg"]) {
        const double v = g["value"];
        if (v < 0) pm_neg = std::max(pm_neg, v);
        else pm_pos = std::min(pm_pos, v);
      }
      // Both sides cross (the plant is open-loop unstable at the design q,
      // [N] Tables I-II): a missing crossing must not pass as an infinite margin.
      ASSERT_GT(gm_neg, -1e9);
      ASSERT_LT(gm_pos, 1e9);
      ASSERT_GT(pm_neg, -1e9);
      ASSERT_LT(pm_pos, 1e9);
      EXPECT_LE(gm_neg, -5.0);
      EXPECT_GE(gm_pos, 12.0);
      EXPECT_LE(pm_neg, -45.0);
      EXPECT_GE(pm_pos, 45.0);
      EXPECT_LT(re["J"].get<double>() / by.at({"lqg", ru_max})["J"].get<double>(), 1.10);
      // R_u = 0 has far smaller margins: the adjustment does something.
      double pm0 = 1e9;
      for (const auto& g : by.at({"reoptimized", 0.0})["phase_margins_deg"]) {
        if (g["value"].get<double>() >= 0) pm0 = std::min(pm0, g["value"].get<double>());
      }
      EXPECT_LT(pm0, 30.0);
    }
  }
}

TEST(Synthesis, BadInputNamesTheProblem) {
  const SynthesisPlant p = random_plant(5, 3);
  const SynthesisWeights w = unit_weights();
  const Eigen::MatrixXd Ru = Eigen::MatrixXd::Zero(1, 1);
  EXPECT_THAT(error_of([&] { ReducedOrderProblem(p, w, Ru, {0, 7}); }), HasSubstr("outside"));
  EXPECT_THAT(error_of([&] { ReducedOrderProblem(p, w, Ru, {1, 1}); }), HasSubstr("twice"));
  const ReducedOrderProblem prob(p, w, Ru, {0, 1});
  const Eigen::MatrixXd B = Eigen::MatrixXd::Constant(2, 1, 1e4), C = Eigen::MatrixXd::Constant(1, 2, 1e4);
  if (!prob.evaluate(B, C).stable) {
    EXPECT_THAT(error_of([&] { optimize_controller(prob, B, C); }), HasSubstr("does not stabilize"));
  }
  SynthesisWeights bad = w;
  bad.Q2(0, 0) = -1;
  EXPECT_THAT(error_of([&] { design_lqg(p, bad, Ru); }), HasSubstr("Q2"));
  WingParameters wp = wing_preset("goland");
  const AseModel ham = generate_wing(wp).model;
  EXPECT_THAT(error_of([&] { run_synthesize_job(ham, SynthesizeJob{}, nullptr); }), HasSubstr("nasa form"));
}

}  // namespace
}  // namespace ase
