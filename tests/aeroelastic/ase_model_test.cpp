// ASE modelling: strip aerodynamics, Roger RFA fit, assembly in both papers'
// forms, flutter from the eigenvalues, and the Goland wing reference values.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <filesystem>

#include "aeroelastic/aero_strip.h"
#include "aeroelastic/ase_model.h"
#include "core/errors.h"
#include "aeroelastic/flutter.h"
#include "io/ase_json.h"
#include "io/json.h"
#include "io/model_file.h"
#include "aeroelastic/rfa.h"
#include "support/test_models.h"
#include "reduction/time_scaling.h"
#include "aeroelastic/wing_generator.h"

namespace ase {
namespace {

using ::testing::HasSubstr;

constexpr double kPi = 3.14159265358979323846;

using test::error_of;

Eigen::VectorXcd eig(const Eigen::MatrixXd& A) {
  return Eigen::EigenSolver<Eigen::MatrixXd>(A, false).eigenvalues();
}

// Largest distance from each of `want` to its nearest in `have`, relative to |want|.
double max_nearest_rel(const Eigen::VectorXcd& want, const Eigen::VectorXcd& have) {
  double worst = 0.0;
  for (int i = 0; i < want.size(); ++i) {
    double best = std::numeric_limits<double>::infinity();
    for (int j = 0; j < have.size(); ++j) best = std::min(best, std::abs(want(i) - have(j)));
    worst = std::max(worst, best / std::max(1.0, std::abs(want(i))));
  }
  return worst;
}

WingParameters goland(AseForm form, int modes, int lags) {
  WingParameters p = wing_preset("goland");
  p.form = form;
  p.modes = modes;
  p.lags = lags;
  return p;
}

// --- Strip aerodynamics ---------------------------------------------------

TEST(Theodorsen, TabulatedValues) {
  // Theodorsen's function as tabulated (e.g. Bisplinghoff, Ashley, Halfman,
  // "Aeroelasticity", Table 5-1): C = F + iG.
  EXPECT_EQ(theodorsen_function(0.0), cdouble(1.0, 0.0));
  const cdouble c01 = theodorsen_function(0.1), c1 = theodorsen_function(1.0);
  EXPECT_NEAR(c01.real(), 0.8319, 5e-4);
  EXPECT_NEAR(c01.imag(), -0.1723, 5e-4);
  EXPECT_NEAR(c1.real(), 0.5394, 5e-4);
  EXPECT_NEAR(c1.imag(), -0.1003, 5e-4);
  // Limit k -> infinity: C -> 1/2.
  EXPECT_NEAR(std::abs(theodorsen_function(200.0) - 0.5), 0.0, 2e-3);
  EXPECT_THAT(error_of([] { theodorsen_function(-1.0); }), HasSubstr("reduced frequency"));
}

TEST(Theodorsen, QuasiSteadyLiftSlopeIsTwoPi) {
  // At k = 0 the lift per unit q and span due to alpha is 2 pi c.
  const AirfoilSection sec{0.5, -0.2, 1.0};
  const auto S = section_loads(sec, 0.0);
  EXPECT_NEAR(S(0, 1).real(), 2.0 * kPi * 1.0, 1e-12);
  // Moment about the elastic axis: lift at the quarter chord, arm b (a + 1/2).
  EXPECT_NEAR(S(1, 1).real(), 2.0 * kPi * 1.0 * 0.5 * (-0.2 + 0.5), 1e-12);
  // No flap: its column and row vanish.
  EXPECT_EQ(S.col(2).norm(), 0.0);
  EXPECT_EQ(S.row(2).norm(), 0.0);
}

TEST(Theodorsen, FlapHingedAtTheLeadingEdgeIsPitchAboutTheLeadingEdge) {
  // With the hinge at the leading edge (c_h = -1) and the elastic axis there
  // too (a = -1), a flap rotation is a pitch rotation, so every T-function
  // term must reproduce the pitch terms: column beta == column alpha, row
  // M_beta == row M_alpha ([T] eqs for P, M_alpha, M_beta). This checks all
  // fourteen T-functions' combinations at once.
  const AirfoilSection sec{0.7, -1.0 + 1e-12, -1.0};
  for (double k : {0.0, 0.05, 0.3, 1.0, 2.5}) {
    const auto S = section_loads(sec, k);
    const double scale = S.norm();
    EXPECT_LT(std::abs(S(0, 2) - S(0, 1)), 1e-9 * scale) << "k " << k;
    EXPECT_LT(std::abs(S(1, 2) - S(1, 1)), 1e-9 * scale) << "k " << k;
    EXPECT_LT(std::abs(S(2, 2) - S(1, 1)), 1e-9 * scale) << "k " << k;
    EXPECT_LT(std::abs(S(2, 1) - S(1, 1)), 1e-9 * scale) << "k " << k;
    EXPECT_LT(std::abs(S(2, 0) - S(1, 0)), 1e-9 * scale) << "k " << k;
    EXPECT_LT(std::abs(S(2, 3) - S(1, 3)), 1e-9 * scale) << "k " << k;
  }
}

TEST(Theodorsen, FlapEffectivenessMatchesThinAirfoilTheory) {
  // Steady lift of a flap hinged at x_h: C_L_delta = 2 (pi - theta_h + sin theta_h),
  // cos theta_h = -c_h (thin-airfoil theory, e.g. Abbott & von Doenhoff ch. 8).
  for (double ch : {0.0, 0.4, 0.6}) {
    const AirfoilSection sec{1.0, -0.3, ch};
    const auto S = section_loads(sec, 0.0);
    const double th = std::acos(-ch);
    EXPECT_NEAR(S(0, 2).real() / 2.0, 2.0 * (kPi - th + std::sin(th)), 1e-12) << ch;
  }
}

// --- Roger RFA --------------------------------------------------------------

RogerRfa random_rfa(int nm, int nc, int ng, std::vector<double> lags, unsigned seed) {
  std::srand(seed);
  RogerRfa r;
  r.n_modes = nm;
  r.n_controls = nc;
  r.n_gusts = ng;
  const int cols = nm + nc + ng;
  r.A0 = Eigen::MatrixXd::Random(nm, cols);
  r.A1 = Eigen::MatrixXd::Random(nm, cols);
  r.A2 = Eigen::MatrixXd::Random(nm, cols);
  r.A2.rightCols(ng).setZero();
  r.lags = lags;
  for (size_t l = 0; l < lags.size(); ++l) r.B.push_back(Eigen::MatrixXd::Random(nm, cols));
  return r;
}

GafTable table_of(const RogerRfa& r, const std::vector<double>& k) {
  GafTable t;
  t.k = k;
  t.n_modes = r.n_modes;
  t.n_controls = r.n_controls;
  t.n_gusts = r.n_gusts;
  for (double kk : k) t.Q.push_back(r.evaluate(cdouble(0.0, kk)));
  return t;
}

TEST(RogerFit, RecoversAnExactRationalFunction) {
  const RogerRfa truth = random_rfa(3, 1, 1, {0.1, 0.45, 1.2}, 7);
  const GafTable t = table_of(truth, {0.0, 0.02, 0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 1.0, 1.5});
  RfaFitOptions o;
  o.lags = truth.lags;
  const RfaFit fit = fit_roger(t, o);
  const double scale = truth.A0.norm() + truth.A1.norm() + truth.A2.norm();
  EXPECT_LT((fit.rfa.A0 - truth.A0).norm(), 1e-9 * scale);
  EXPECT_LT((fit.rfa.A1 - truth.A1).norm(), 1e-9 * scale);
  EXPECT_LT((fit.rfa.A2 - truth.A2).norm(), 1e-9 * scale);
  for (int l = 0; l < 3; ++l) EXPECT_LT((fit.rfa.B[l] - truth.B[l]).norm(), 1e-8 * scale);
  EXPECT_LT(fit.report.overall, 1e-10);
}

TEST(RogerFit, MatchesTheSteadyValueExactly) {
  const RogerRfa truth = random_rfa(2, 0, 0, {0.2, 0.9}, 3);
  GafTable t = table_of(truth, {0.0, 0.1, 0.3, 0.6, 1.0});
  for (auto& Q : t.Q) Q(0, 1) += cdouble(0.01, -0.02);  // a perturbation no RFA can fit
  t.Q[0](0, 1) = cdouble(t.Q[0](0, 1).real(), 0.0);
  RfaFitOptions o;
  o.lags = {0.2, 0.9};
  const RfaFit fit = fit_roger(t, o);
  EXPECT_NEAR(fit.rfa.evaluate(0.0)(0, 1).real(), t.Q[0](0, 1).real(), 1e-14);
  EXPECT_GT(fit.report.overall, 1e-4);  // the perturbation shows in the report
}

TEST(RogerFit, RejectsBadTablesAndLags) {
  const RogerRfa truth = random_rfa(2, 0, 0, {0.2}, 1);
  GafTable t = table_of(truth, {0.0, 0.1, 0.3, 0.6});
  RfaFitOptions o;
  o.lags = {0.3, 0.3};
  EXPECT_THAT(error_of([&] { fit_roger(t, o); }), HasSubstr("are equal"));
  o.lags = {-0.1};
  EXPECT_THAT(error_of([&] { fit_roger(t, o); }), HasSubstr("> 0"));
  o.lags = {0.1, 0.2, 0.4, 0.8, 1.6, 3.2};
  EXPECT_THAT(error_of([&] { fit_roger(t, o); }), HasSubstr("unknowns"));
  GafTable bad = t;
  bad.k[2] = bad.k[1];
  EXPECT_THAT(error_of([&] { fit_roger(bad, {}); }), HasSubstr("increase strictly"));
  bad = t;
  bad.Q[1](0, 0) = cdouble(NAN, 0);
  EXPECT_THAT(error_of([&] { fit_roger(bad, {}); }), HasSubstr("not finite"));
  bad = t;
  bad.Q[1] = Eigen::MatrixXcd::Zero(2, 3);
  EXPECT_THAT(error_of([&] { fit_roger(bad, {}); }), HasSubstr("expected 2 x 2"));
}

TEST(RogerFit, GolandErrorBelowFivePercentWithTwoLagsAndFallingWithMore) {
  // Issue requirement: per column class, relative to max |Q| over k <= 1.5.
  double previous[3] = {1, 1, 1};
  for (int lags : {2, 4, 6}) {
    const GeneratedWing g = generate_wing(goland(AseForm::kNasa, 5, lags));
    const double e[3] = {g.fit.modes, g.fit.controls, g.fit.gusts};
    for (int c = 0; c < 3; ++c) {
      EXPECT_LT(e[c], 0.05) << lags << " lags, class " << c;
      EXPECT_GT(e[c], 0.0);
      EXPECT_LT(e[c], previous[c]) << lags << " lags, class " << c;
      previous[c] = e[c];
    }
  }
}

// --- Structure ----------------------------------------------------------------

TEST(ModalReduction, MassNormalizedModesDiagonalizeTheStiffness) {
  const WingStructure s = wing_structure(wing_preset("goland"), true);
  const ModalReduction r =
      modal_reduction(s.M, Eigen::MatrixXd::Zero(s.M.rows(), s.M.cols()), s.K, 6);
  // [H] eqs 2, 4 with eq 5's mass-normalized eigenvectors.
  EXPECT_LT((r.mass - Eigen::MatrixXd::Identity(6, 6)).norm(), 1e-10);
  const Eigen::MatrixXd W2 = r.omega.array().square().matrix().asDiagonal();
  EXPECT_LT((r.stiffness - W2).norm(), 1e-9 * W2.norm());
  EXPECT_LT(r.omega(0), 1e-3);  // the free-hinge flap: a rigid rotation
  EXPECT_THAT(error_of([&] { modal_reduction(s.M, s.K, s.K, 0); }), HasSubstr("modes requested"));
}

TEST(GolandWing, NaturalFrequenciesWithinFivePercentOfPublished) {
  // Goland (1945): 49.6 rad/s (first bending) and 97.0 rad/s (first torsion).
  const GeneratedWing g = generate_wing(goland(AseForm::kNasa, 4, 2));
  EXPECT_NEAR(g.natural_frequencies(0), 49.6, 0.05 * 49.6);
  EXPECT_NEAR(g.natural_frequencies(1), 97.0, 0.05 * 97.0);
}

// --- Assembly -------------------------------------------------------------------

TEST(Assembly, StateCountsOfThePresets) {
  EXPECT_EQ(assemble(generate_wing(wing_preset("wing40")).model).n(), 40);
  const StateSpace s4t = assemble(generate_wing(wing_preset("s4t120")).model);
  EXPECT_EQ(s4t.n(), 120);
  EXPECT_EQ(s4t.m(), 3);
  EXPECT_EQ(s4t.p(), 8);
  // [N]: 5 modes, 2 lags, third-order actuator, second-order Dryden = 25.
  const StateSpace nasa = assemble(generate_wing(goland(AseForm::kNasa, 5, 2)).model);
  EXPECT_EQ(nasa.n(), 25);
  EXPECT_EQ(nasa.m(), 2);  // actuator command, gust noise
}

TEST(Assembly, AtZeroDynamicPressureTheEigenvaluesAreStructuralPlusLagPoles) {
  for (AseForm form : {AseForm::kHammerand, AseForm::kNasa}) {
    const GeneratedWing g = generate_wing(goland(form, 5, 2));
    const AseModel& m = g.model;
    const double V = 120.0;
    const StateSpace sys = assemble(m, FlightCondition{V, 0.0});
    // Expected: +-i omega of K^ (with the actuator spring for the [H] form),
    // the lag poles -2V beta / c (N per lag), the actuator and gust poles.
    Eigen::MatrixXd K = m.stiffness, C = m.damping;
    for (const auto& s : m.controls) {
      if (form == AseForm::kHammerand) {
        K += s.stiffness * s.r.transpose() * s.r;
        C += s.stiffness * s.rate_feedback * s.r.transpose() * s.r;
      }
    }
    const int N = m.n_modes();
    Eigen::MatrixXd S = Eigen::MatrixXd::Zero(2 * N, 2 * N);
    S.topRightCorner(N, N).setIdentity();
    S.bottomLeftCorner(N, N) = -m.mass.llt().solve(K);
    S.bottomRightCorner(N, N) = -m.mass.llt().solve(C);
    std::vector<cdouble> want;
    const Eigen::VectorXcd es = eig(S);
    for (int i = 0; i < es.size(); ++i) want.push_back(es(i));
    for (double b : m.aero.lags) {
      const int dim = form == AseForm::kHammerand ? N + m.aero.n_gusts : N;
      for (int i = 0; i < dim; ++i) want.push_back(-2.0 * V / m.reference_chord * b);
    }
    Eigen::VectorXcd w(static_cast<int>(want.size()));
    for (size_t i = 0; i < want.size(); ++i) w(static_cast<int>(i)) = want[i];
    const Eigen::VectorXcd have = eig(sys.A);
    EXPECT_LT(max_nearest_rel(w, have), 1e-6) << to_string(form);
    if (form == AseForm::kNasa) {
      // Actuator poles of [N] eq 27: -214, roots of s^2 + 179.45 s + 89450.
      const cdouble p1(-89.725, std::sqrt(89450.0 - 89.725 * 89.725));
      Eigen::VectorXcd act(3);
      act << cdouble(-214.0, 0.0), p1, std::conj(p1);
      EXPECT_LT(max_nearest_rel(act, have), 1e-8);
      // Dryden double pole at -V/l.
      Eigen::VectorXcd dry(1);
      dry << cdouble(-V / m.gust.scale_length, 0.0);
      EXPECT_LT(max_nearest_rel(dry, have), 1e-6);
    }
  }
}

TEST(Assembly, TimeScaledEigenvaluesAreTheOriginalsDividedByAlpha) {
  // [H] eq 49: lambda~ = lambda / alpha.
  const StateSpace sys = assemble(generate_wing(wing_preset("wing40")).model);
  const Eigen::VectorXcd ev = eig(sys.A);
  for (double alpha : {10.0, 1000.0}) {
    const TimeScaledSystem ts = time_scale(sys, alpha);
    const Eigen::VectorXcd evs = eig(ts.sys.A);
    EXPECT_LT(max_nearest_rel(ev / alpha, evs), 1e-9) << alpha;
  }
}

TEST(Assembly, AccelerationIsTheDerivativeOfVelocityAlongAResponse) {
  // Simulate x' = A x + B u with u = sin(40 t) by RK4 and compare the
  // acceleration output (eq 21) with the central difference of the velocity
  // output (eq 28), and the velocity with the difference of the displacement
  // (eq 27).
  for (AseForm form : {AseForm::kHammerand, AseForm::kNasa}) {
    const AseModel m = generate_wing(goland(form, 4 + (form == AseForm::kHammerand), 2)).model;
    const FlightCondition fc = FlightCondition::from_density(110.0, 1.225);
    AssembleOptions od, ov, oa;
    od.output_kind = OutputKind::kDisplacement;
    ov.output_kind = OutputKind::kVelocity;
    oa.output_kind = OutputKind::kAcceleration;
    const StateSpace sd = assemble(m, fc, od), sv = assemble(m, fc, ov), sa = assemble(m, fc, oa);
    ASSERT_EQ((sd.A - sa.A).norm(), 0.0);
    const double h = 2e-6;
    auto u = [&](double t) {
      Eigen::VectorXd v = Eigen::VectorXd::Zero(sd.m());
      v(0) = std::sin(40.0 * t);
      return v;
    };
    auto f = [&](double t, const Eigen::VectorXd& x) { return (sd.A * x + sd.B * u(t)).eval(); };
    Eigen::VectorXd x = Eigen::VectorXd::Zero(sd.n());
    std::vector<Eigen::VectorXd> yd, yv, ya;
    const int steps = 20000;  // 0.04 s
    for (int i = 0; i <= steps; ++i) {
      const double t = i * h;
      yd.push_back(sd.C * x + sd.D * u(t));
      yv.push_back(sv.C * x + sv.D * u(t));
      ya.push_back(sa.C * x + sa.D * u(t));
      const Eigen::VectorXd k1 = f(t, x), k2 = f(t + h / 2, x + h / 2 * k1),
                            k3 = f(t + h / 2, x + h / 2 * k2), k4 = f(t + h, x + h * k3);
      x += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
    }
    double err_a = 0, max_a = 0, err_v = 0, max_v = 0;
    for (int i = 1; i < steps; ++i) {
      const Eigen::VectorXd da = (yv[i + 1] - yv[i - 1]) / (2 * h);
      const Eigen::VectorXd dv = (yd[i + 1] - yd[i - 1]) / (2 * h);
      err_a = std::max(err_a, (da - ya[i]).cwiseAbs().maxCoeff());
      max_a = std::max(max_a, ya[i].cwiseAbs().maxCoeff());
      err_v = std::max(err_v, (dv - yv[i]).cwiseAbs().maxCoeff());
      max_v = std::max(max_v, yv[i].cwiseAbs().maxCoeff());
    }
    EXPECT_GT(max_a, 0.0);
    EXPECT_LT(err_a, 1e-5 * max_a) << to_string(form);
    EXPECT_LT(err_v, 1e-5 * max_v) << to_string(form);
  }
}

TEST(Assembly, ParametricInTheFlightCondition) {
  // Assembling a model generated at 100 m/s at 130 m/s gives the same state
  // space as the model generated at 130 m/s: nothing but V and q changes.
  WingParameters p = goland(AseForm::kNasa, 4, 2);
  p.lag_values = {0.1, 0.6};
  const AseModel m100 = generate_wing(p).model;
  p.velocity = 130.0;
  const AseModel m130 = generate_wing(p).model;
  const StateSpace a = assemble(m100, m130.flight), b = assemble(m130);
  EXPECT_LT((a.A - b.A).norm(), 1e-12 * b.A.norm());
  EXPECT_LT((a.B - b.B).norm(), 1e-12 * b.B.norm());
  EXPECT_LT((a.C - b.C).norm(), 1e-12 * b.C.norm());
}

TEST(Assembly, FilterRealizationReproducesTheTransferFunctionAndItsDerivatives) {
  for (const TransferFunction& tf : {nasa_actuator(), dryden_filter(1.0, 30.48, 150.0)}) {
    const FilterRealization f = realize_filter(tf, "test");
    for (cdouble s : {cdouble(0.0, 3.0), cdouble(-1.0, 50.0), cdouble(0.0, 400.0)}) {
      cdouble n = 0, d = 0;
      for (double c : tf.num) n = n * s + c;
      for (double c : tf.den) d = d * s + c;
      const cdouble g = n / d;
      const Eigen::MatrixXcd R =
          (s * Eigen::MatrixXcd::Identity(f.A.rows(), f.A.rows()) - f.A.cast<cdouble>())
              .partialPivLu()
              .solve(f.B.cast<cdouble>());
      for (int j = 0; j < (f.has_second_derivative ? 3 : 2); ++j) {
        const cdouble y = (f.C.row(j).cast<cdouble>() * R)(0, 0) + f.D(j, 0);
        EXPECT_LT(std::abs(y - std::pow(s, j) * g), 1e-10 * std::abs(std::pow(s, j) * g));
      }
    }
  }
  EXPECT_FALSE(realize_filter(dryden_filter(1, 30, 100), "t").has_second_derivative);
  EXPECT_THAT(error_of([] { realize_filter({{1, 2, 3}, {1, 1}}, "t"); }), HasSubstr("improper"));
}

TEST(Assembly, BadModelsNameTheProblem) {
  const AseModel good = generate_wing(goland(AseForm::kNasa, 4, 2)).model;
  AseModel m = good;
  m.mass(1, 2) = NAN;
  EXPECT_THAT(error_of([&] { assemble(m); }), HasSubstr("mass(1,2) is NaN"));
  m = good;
  m.mass(0, 0) = -1.0;
  EXPECT_THAT(error_of([&] { assemble(m); }), HasSubstr("not positive definite"));
  m = good;
  m.sensors = Eigen::MatrixXd::Ones(1, 3);
  EXPECT_THAT(error_of([&] { assemble(m); }), HasSubstr("sensors is 1 x 3"));
  m = good;
  m.form = AseForm::kHammerand;
  EXPECT_THAT(error_of([&] { assemble(m); }), HasSubstr("no control columns"));
  m = good;
  m.controls[0].actuator.den = {1.0, -5.0};
  EXPECT_THAT(error_of([&] { assemble(m); }), HasSubstr("not stable"));
  m = good;
  m.aero.lags[0] = 0.0;
  EXPECT_THAT(error_of([&] { assemble(m); }), HasSubstr("lag 0"));
  EXPECT_THAT(error_of([&] { assemble(good, FlightCondition{-3.0, 100.0}); }),
              HasSubstr("velocity -3"));
  EXPECT_THAT(error_of([&] { assemble(good, FlightCondition{100.0, NAN}); }),
              HasSubstr("dynamic pressure"));
  m = good;
  m.aero.A2.leftCols(4) = m.mass / (0.5 * 1.225 * 0.9144 * 0.9144);  // M^ = 0 at any V
  EXPECT_THAT(error_of([&] { assemble(m); }), HasSubstr("singular"));
}

// --- Flutter ----------------------------------------------------------------------

TEST(GolandFlutter, WithinThreePercentOfPublished) {
  // Goland (1945) / strip theory: 137.2 m/s, 70.7 rad/s. From the
  // eigenvalues of the assembled state space, 4 elastic modes, 2 lags, in
  // both forms.
  for (AseForm form : {AseForm::kHammerand, AseForm::kNasa}) {
    const int modes = form == AseForm::kHammerand ? 5 : 4;  // + the flap mode
    const AseModel m = generate_wing(goland(form, modes, 2)).model;
    FlutterOptions o;
    o.variable = SweepVariable::kVelocity;
    o.from = 60.0;
    o.to = 200.0;
    o.points = 29;
    const FlutterResult r = analyze_flutter(m, o);
    ASSERT_TRUE(r.flutter.has_value()) << to_string(form);
    // The bisection reports how it ended, on the enum (core/termination.h).
    EXPECT_EQ(r.bisection.termination, Termination::kConverged) << r.bisection.message;
    EXPECT_EQ(r.bisection.iterations, r.bisection_steps);
    EXPECT_GT(r.bisection.iterations, 0);
    EXPECT_NEAR(r.flutter->velocity, 137.2, 0.03 * 137.2) << to_string(form);
    EXPECT_NEAR(r.flutter->frequency, 70.7, 0.03 * 70.7) << to_string(form);
    EXPECT_FALSE(r.flutter->divergence);
    EXPECT_NEAR(r.flutter->dynamic_pressure, 0.5 * 1.225 * std::pow(r.flutter->velocity, 2), 1e-6);
    // The crossing is real: stable just below, unstable just above.
    const double v = r.flutter->velocity;
    const auto below = eig(assemble(m, FlightCondition::from_density(v * 0.995, 1.225)).A);
    const auto above = eig(assemble(m, FlightCondition::from_density(v * 1.005, 1.225)).A);
    EXPECT_LT(below.real().maxCoeff(), 0.0);
    EXPECT_GT(above.real().maxCoeff(), 0.0);
    // The tracked flutter branch loses damping through zero.
    ASSERT_GE(r.flutter->branch, 0);
    EXPECT_GT(r.points.front().eigenvalues(r.flutter->branch).real(), -1e3);
    EXPECT_GT(r.points.back().eigenvalues(r.flutter->branch).real(), 0.0);
  }
}

TEST(GolandFlutter, DynamicPressureSweepFindsTheSamePoint) {
  const AseModel m = generate_wing(goland(AseForm::kNasa, 4, 2)).model;
  FlutterOptions ov;
  ov.from = 60.0;
  ov.to = 200.0;
  ov.points = 15;
  const FlutterResult rv = analyze_flutter(m, ov);
  ASSERT_TRUE(rv.flutter);
  AseModel mq = m;
  mq.flight.velocity = rv.flutter->velocity;  // sweep q at the flutter speed
  FlutterOptions oq;
  oq.variable = SweepVariable::kDynamicPressure;
  oq.from = 1000.0;
  oq.to = 20000.0;
  oq.points = 20;
  const FlutterResult rq = analyze_flutter(mq, oq);
  ASSERT_TRUE(rq.flutter);
  EXPECT_NEAR(rq.flutter->dynamic_pressure, rv.flutter->dynamic_pressure,
              1e-5 * rv.flutter->dynamic_pressure);
  EXPECT_NEAR(rq.flutter->frequency, rv.flutter->frequency, 1e-3 * rv.flutter->frequency);
}

TEST(GolandFlutter, NoCrossingInRangeAndBadRanges) {
  const AseModel m = generate_wing(goland(AseForm::kNasa, 4, 2)).model;
  FlutterOptions o;
  o.from = 50.0;
  o.to = 100.0;
  o.points = 6;
  const FlutterResult r = analyze_flutter(m, o);
  EXPECT_FALSE(r.flutter.has_value());
  EXPECT_FALSE(r.unstable_at_start);
  ASSERT_EQ(r.points.size(), 6u);
  EXPECT_EQ(r.points[0].modes.size(), r.points[5].modes.size());
  for (const auto& pt : r.points) EXPECT_LT(pt.max_real, 0.0);
  o.from = 100.0;
  o.to = 50.0;
  EXPECT_THAT(error_of([&] { analyze_flutter(m, o); }), HasSubstr("from < to"));
  o.from = 0.0;
  o.to = 50.0;
  EXPECT_THAT(error_of([&] { analyze_flutter(m, o); }), HasSubstr("above 0 m/s"));
  o.from = 10.0;
  o.points = 1;
  EXPECT_THAT(error_of([&] { analyze_flutter(m, o); }), HasSubstr("points = 1"));
}

TEST(WingParameters, OverridesAreCheckedByName) {
  WingParameters p = wing_preset("goland");
  apply_wing_overrides(p, nlohmann::json{{"GJ", 1.2e6}, {"flap_span", {0.4, 0.7}}});
  EXPECT_EQ(p.GJ, 1.2e6);
  EXPECT_EQ(p.flaps[0].span_start, 0.4);
  EXPECT_THAT(error_of([&] { apply_wing_overrides(p, nlohmann::json{{"gj", 1.0}}); }),
              HasSubstr("unknown parameter 'gj'"));
  EXPECT_THAT(error_of([&] { apply_wing_overrides(p, nlohmann::json{{"EI", "big"}}); }),
              HasSubstr("'EI' must be a number"));
  p.cg = 1.3;
  EXPECT_THAT(error_of([&] { generate_wing(p); }), HasSubstr("cg = 1.3"));
  EXPECT_THAT(error_of([] { wing_preset("cessna"); }), HasSubstr("unknown example model"));
}

// --- File formats ------------------------------------------------------------------

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("ase_model_test_" + name)).string();
}

TEST(AseFiles, ModelRoundTripIsExactAndReadModelFileAssemblesIt) {
  for (AseForm form : {AseForm::kHammerand, AseForm::kNasa}) {
    const AseModel m = generate_wing(goland(form, 4 + (form == AseForm::kHammerand), 2)).model;
    const std::string path = temp_path("model_" + to_string(form) + ".json");
    write_ase_model_file(path, m);
    const AseModel back = read_ase_model_file(path);
    const StateSpace a = assemble(m), b = assemble(back);
    EXPECT_EQ((a.A - b.A).norm(), 0.0);
    EXPECT_EQ((a.B - b.B).norm(), 0.0);
    EXPECT_EQ((a.C - b.C).norm(), 0.0);
    EXPECT_EQ((a.D - b.D).norm(), 0.0);
    EXPECT_EQ(back.metadata["kind"], "goland");
    const ModelFile f = read_model_file(path);
    ASSERT_TRUE(f.ase.has_value());
    EXPECT_EQ((f.sys.A - a.A).norm(), 0.0);
    EXPECT_EQ(f.sys.state_kinds, a.state_kinds);
    std::filesystem::remove(path);
  }
}

TEST(AseFiles, BadModelDocumentsNameTheKey) {
  const AseModel m = generate_wing(goland(AseForm::kNasa, 4, 2)).model;
  nlohmann::json doc = ase_model_to_json(m);
  nlohmann::json bad = doc;
  bad["structure"]["stifness"] = bad["structure"]["stiffness"];
  EXPECT_THAT(error_of([&] { ase_model_from_json(bad, "t"); }), HasSubstr("unknown key \"stifness\""));
  bad = doc;
  bad["structure"].erase("mass");
  EXPECT_THAT(error_of([&] { ase_model_from_json(bad, "t"); }), HasSubstr("\"mass\" is missing"));
  bad = doc;
  bad["aerodynamics"]["B"][1][0][0] = "NaN";
  EXPECT_THAT(error_of([&] { ase_model_from_json(bad, "t"); }), HasSubstr("aerodynamics.B[1]"));
  bad = doc;
  bad["form"] = "zaero";
  EXPECT_THAT(error_of([&] { ase_model_from_json(bad, "t"); }), HasSubstr("unknown ASE form 'zaero'"));
  bad = doc;
  bad["controls"][0]["r"] = nlohmann::json::array({nlohmann::json::array({1, 2})});
  EXPECT_THAT(error_of([&] { ase_model_from_json(bad, "t"); }), HasSubstr("hammerand form"));
  bad = doc;
  bad["aerodynamics"]["n_gusts"] = 0;
  EXPECT_THAT(error_of([&] { ase_model_from_json(bad, "t"); }), HasSubstr("gust"));
  bad = doc;
  bad["flight"]["velocity"] = -5;
  EXPECT_NO_THROW(ase_model_from_json(bad, "t"));  // the nominal V is checked at assembly
  EXPECT_THAT(error_of([&] { assemble(ase_model_from_json(bad, "t")); }), HasSubstr("velocity -5"));
}

TEST(AseFiles, FiniteElementStructureIsReducedByEqs2To5) {
  // The same Goland model written with its FE matrices and mode shapes
  // (sensor and control rows over the FE DOFs) assembles to the same state
  // space as the modal file; with "modes" instead of Phi, eq 5 gives the same
  // natural frequencies.
  WingParameters p = goland(AseForm::kHammerand, 5, 2);
  p.lag_values = {0.05, 0.3};
  const AseModel m = generate_wing(p).model;
  const WingStructure s = wing_structure(p, true);
  const ModalReduction r = modal_reduction(s.M, Eigen::MatrixXd::Zero(s.M.rows(), s.M.cols()), s.K, 5);
  nlohmann::json doc = ase_model_to_json(m);
  doc["structure"] = {{"fe", {{"M", matrix_to_json(s.M)}, {"K", matrix_to_json(s.K)}, {"Phi", matrix_to_json(r.Phi)}}}};
  // Sensor and control rows over the FE DOFs: Phi (Phi^T M Phi = I) maps back by Phi^T M.
  const Eigen::MatrixXd back = r.Phi.transpose() * s.M;  // 5 x ndof, back * Phi = I
  doc["sensors"]["phi"] = matrix_to_json(m.sensors * back);
  doc["controls"][0]["r"] = matrix_to_json(m.controls[0].r * back);
  const AseModel fe = ase_model_from_json(doc, "t");
  const StateSpace a = assemble(m), b = assemble(fe);
  EXPECT_LT((a.A - b.A).norm(), 1e-9 * a.A.norm());
  EXPECT_LT((a.B - b.B).norm(), 1e-9 * a.B.norm());
  EXPECT_LT((a.C - b.C).norm(), 1e-9 * a.C.norm());
  doc["structure"]["fe"].erase("Phi");
  doc["structure"]["fe"]["modes"] = 5;
  const AseModel fe2 = ase_model_from_json(doc, "t");
  EXPECT_LT((fe2.stiffness.diagonal() - r.omega.array().square().matrix()).norm(), 1e-9 * r.omega.squaredNorm());
  doc["structure"]["mass"] = matrix_to_json(m.mass);
  EXPECT_THAT(error_of([&] { ase_model_from_json(doc, "t"); }), HasSubstr("not both"));
}

TEST(AseFiles, GafTableRoundTripsThroughJsonAndMat) {
  const GafTable t = generate_wing(goland(AseForm::kNasa, 3, 2)).table;
  for (const char* ext : {".json", ".mat"}) {
    const std::string path = temp_path(std::string("gaf") + ext);
    write_gaf_file(path, t);
    const GafTable back = read_gaf_file(path);
    ASSERT_EQ(back.k, t.k);
    EXPECT_EQ(back.n_modes, 3);
    EXPECT_EQ(back.n_controls, 1);
    EXPECT_EQ(back.n_gusts, 1);
    for (size_t j = 0; j < t.k.size(); ++j) EXPECT_EQ((back.Q[j] - t.Q[j]).norm(), 0.0) << ext;
    std::filesystem::remove(path);
  }
  nlohmann::json doc = gaf_table_to_json(t);
  doc["imag"][0][1].erase(0);
  EXPECT_THAT(error_of([&] { gaf_table_from_json(doc, "t"); }), HasSubstr("imag[0][1] has 15 frequencies"));
  EXPECT_THAT(error_of([&] { read_gaf_file(temp_path("none.mat")); }), HasSubstr("none.mat"));
}

}  // namespace
}  // namespace ase
