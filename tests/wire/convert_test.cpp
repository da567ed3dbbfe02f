// The wire conversion (common/wire/convert.h): every sweep and reduce option
// survives to_wire / from_wire, unknown values are refused naming the field,
// and a job's typed result reaches the wire unchanged.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include <nlohmann/json.hpp>

#include "aeroelastic/wing_generator.h"
#include "core/errors.h"
#include "jobs/job.h"
#include "wire/convert.h"
#include "wire/request_limits.h"
#include "wire/text.h"

namespace {

using ::testing::HasSubstr;

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const ase::InvalidInput& e) {
    return e.what();
  }
  return "";
}

TEST(WireConvert, EverySweepOptionSurvivesTheRoundTrip) {
  ase::SweepJob job;  // every field away from its default
  job.options.alphas = {0.5, 7.0, 300.0};
  job.options.alpha_min = 2.0;
  job.options.alpha_max = 4e4;
  job.options.points = 17;
  job.options.output_kinds = {ase::OutputKind::kVelocity, ase::OutputKind::kDisplacement};
  job.options.sensitivity = false;
  job.options.lyapunov = ase::LyapunovMethod::kBartelsStewart;
  job.path = ase::ReducePath::kLowRank;
  job.adi.tol = 3e-9;
  job.adi.max_iterations = 77;
  job.adi.shift_strategy = ase::AdiShiftStrategy::kPenzl;
  const ase::SweepJob back = ase::wire::from_wire(ase::wire::to_wire(job));
  EXPECT_EQ(back.options.alphas, job.options.alphas);
  EXPECT_EQ(back.options.alpha_min, job.options.alpha_min);
  EXPECT_EQ(back.options.alpha_max, job.options.alpha_max);
  EXPECT_EQ(back.options.points, job.options.points);
  EXPECT_EQ(back.options.output_kinds, job.options.output_kinds);
  EXPECT_EQ(back.options.sensitivity, job.options.sensitivity);
  EXPECT_EQ(back.options.lyapunov, job.options.lyapunov);
  EXPECT_EQ(back.path, job.path);
  EXPECT_EQ(back.adi.tol, job.adi.tol);
  EXPECT_EQ(back.adi.max_iterations, job.adi.max_iterations);
  EXPECT_EQ(back.adi.shift_strategy, ase::AdiShiftStrategy::kPenzl);
}

TEST(WireConvert, EveryReduceOptionSurvivesTheRoundTrip) {
  for (int rule = 0; rule < 3; ++rule) {
    ase::ReduceJob job;
    job.options.method = ase::BalanceMethod::kSpa;
    if (rule == 0) job.options.order = 7;
    if (rule == 1) job.options.hsv_tol = 1e-6;
    if (rule == 2) job.options.error_bound = 2.5e-3;
    job.options.alpha = 1234.5;
    job.options.stability_boundary = -0.25;
    job.options.marginal_tol = 1e-8;
    job.options.lyapunov = ase::LyapunovMethod::kBartelsStewart;
    job.auto_alpha = true;
    job.path = ase::ReducePath::kDense;
    job.adi.tol = 1e-7;
    job.adi.max_iterations = 31;
    job.adi.shift_strategy = ase::AdiShiftStrategy::kPenzl;
    job.bands = {{0.0, 150.0}, {300.0, std::numeric_limits<double>::infinity()}};
    const ase::ReduceJob back = ase::wire::from_wire(ase::wire::to_wire(job));
    ASSERT_EQ(back.bands.size(), 2u);
    EXPECT_EQ(back.bands[0].high, 150.0);
    EXPECT_EQ(back.bands[1].low, 300.0);
    EXPECT_TRUE(std::isinf(back.bands[1].high));
    EXPECT_EQ(back.options.method, job.options.method);
    EXPECT_EQ(back.options.order, job.options.order);
    EXPECT_EQ(back.options.hsv_tol, job.options.hsv_tol);
    EXPECT_EQ(back.options.error_bound, job.options.error_bound);
    EXPECT_EQ(back.options.alpha, job.options.alpha);
    EXPECT_EQ(back.options.stability_boundary, job.options.stability_boundary);
    EXPECT_EQ(back.options.marginal_tol, job.options.marginal_tol);
    EXPECT_EQ(back.options.lyapunov, job.options.lyapunov);
    EXPECT_EQ(back.auto_alpha, job.auto_alpha);
    EXPECT_EQ(back.path, job.path);
    EXPECT_EQ(back.adi.tol, job.adi.tol);
    EXPECT_EQ(back.adi.max_iterations, job.adi.max_iterations);
    EXPECT_EQ(back.adi.shift_strategy, job.adi.shift_strategy);
  }
}

TEST(WireConvert, UnknownValuesAreRefusedNamingTheField) {
  ase_wire::SweepParameters sweep = ase::wire::to_wire(ase::SweepJob{});
  sweep.adi_shifts("bogus");
  EXPECT_THAT(error_of([&] { ase::wire::from_wire(sweep); }), HasSubstr("sweep parameters: adi_shifts 'bogus'"));
  sweep.adi_shifts("");
  sweep.adi_tol(2.0);
  EXPECT_THAT(error_of([&] { ase::wire::from_wire(sweep); }), HasSubstr("sweep parameters: adi_tol 2"));
  ase_wire::ReduceParameters reduce = ase::wire::to_wire(ase::ReduceJob{});
  reduce.bands({0.0, 10.0, 5.0});
  EXPECT_THAT(error_of([&] { ase::wire::from_wire(reduce); }), HasSubstr("bands has 3 numbers; it takes pairs"));
  reduce.bands({0.0, 10.0, 5.0, 20.0});
  EXPECT_THAT(error_of([&] { ase::wire::from_wire(reduce); }), HasSubstr("bands 0:10 and 5:20 overlap"));
  reduce.bands({std::nan(""), 10.0});
  EXPECT_THAT(error_of([&] { ase::wire::from_wire(reduce); }), HasSubstr("is not 0 <= W1 < W2"));
  ase_wire::JobRequest r;
  r.kind(static_cast<ase_wire::JobKind>(42));
  EXPECT_THAT(error_of([&] { ase::wire::parameters_from_wire(r); }),
              HasSubstr("unknown job kind value 42 (supported: sweep, reduce, analyze, synthesize, study)"));
}

// Found by tests/fuzz/fuzz_wire_samples (regressions/wire_samples/
// crash-ase-name-not-utf8): an ASE model sample whose name held the byte
// 0x8D reached the content hash, whose JSON writer threw a type_error the
// model cache did not expect. Every text of a request or a model is now
// checked at admission, naming the field.
TEST(WireConvert, TextThatIsNotUtf8IsRefusedAtAdmissionNamingTheField) {
  EXPECT_TRUE(ase::wire::valid_utf8("wing \xC3\xA9\xE2\x82\xAC\xF0\x9F\x9B\xA9"));  // e-acute, euro, airplane
  size_t at = 0;
  for (const auto& [bad, offset] : std::vector<std::pair<std::string, size_t>>{
           {"ab\x8D", 2}, {"\xC0\xAF", 0}, {"x\xED\xA0\x80", 1}, {"\xF4\x90\x80\x80", 0}, {"\xE2\x82", 0}}) {
    EXPECT_FALSE(ase::wire::valid_utf8(bad, &at)) << bad;
    EXPECT_EQ(at, offset) << bad;
  }
  const ase::wire::RequestLimits limits;
  ase_wire::AseModelData ase = ase::wire::to_wire(ase::generate_wing(ase::wing_preset("goland")).model);
  ase.name("wi\x8Dng");
  EXPECT_THAT(error_of([&] { ase::wire::check_model(ase, limits, "model 'g'"); }),
              HasSubstr("model 'g': name is not valid UTF-8 (byte 2 of 5)"));
  ase_wire::JobRequest r;
  r.kind(ase_wire::JOB_REDUCE);
  r.reduce(ase::wire::to_wire(ase::ReduceJob{}));
  r.client_id("al\xFFice");
  EXPECT_THAT(error_of([&] { ase::wire::check_request(r, limits); }),
              HasSubstr("request: client_id is not valid UTF-8 (byte 2 of 6)"));
}

TEST(WireConvert, OnlyTheRequestedKindsParametersAreRead) {
  ase_wire::JobRequest r;
  r.kind(ase_wire::JOB_REDUCE);
  r.reduce(ase::wire::to_wire(ase::ReduceJob{}));
  r.sweep().adi_shifts("bogus");  // not a sweep: never read
  EXPECT_EQ(ase::wire::parameters_from_wire(r).kind, ase::JobKind::kReduce);
  for (ase::JobKind k : {ase::JobKind::kSweep, ase::JobKind::kReduce, ase::JobKind::kAnalyze,
                         ase::JobKind::kSynthesize, ase::JobKind::kStudy}) {
    EXPECT_EQ(ase::wire::from_wire(ase::wire::to_wire(k)), k);
  }
}

TEST(WireConvert, AStudysGridOrderAndOptionsSurviveTheRoundTripAndABadOneIsNamed) {
  ase::StudyJob j;
  j.variable = ase::SweepVariable::kDynamicPressure;
  j.values = {1000, 2000, 3500};
  j.reduce.order = 7;
  j.reduce.alpha = 20;
  j.frequency_points = 90;
  j.flutter = false;
  const ase::StudyJob back = ase::wire::from_wire(ase::wire::to_wire(j));
  EXPECT_EQ(back.variable, j.variable);
  EXPECT_EQ(back.values, j.values);
  ASSERT_TRUE(back.reduce.order.has_value());
  EXPECT_EQ(*back.reduce.order, 7);
  EXPECT_EQ(back.reduce.alpha, 20);
  EXPECT_EQ(back.frequency_points, 90);
  EXPECT_FALSE(back.flutter);
  EXPECT_EQ(back.basis, ase::StudyBasis::kAligned);  // the default
  j.basis = ase::StudyBasis::kGlobal;
  EXPECT_EQ(ase::wire::from_wire(ase::wire::to_wire(j)).basis, ase::StudyBasis::kGlobal);
  ase_wire::StudyParameters bad = ase::wire::to_wire(j);
  bad.frequency_points(-3);
  EXPECT_THAT(error_of([&] { ase::wire::from_wire(bad); }), HasSubstr("frequency_points = -3 is not in [0, 100000]"));
  ase_wire::StudyParameters odd_basis = ase::wire::to_wire(j);
  odd_basis.basis("pod");
  EXPECT_THAT(error_of([&] { ase::wire::from_wire(odd_basis); }), HasSubstr("basis 'pod' is not aligned or global"));
}

// Over a Mach axis a point or check job carries the model of its Mach
// number inline, and not the whole axis (each point would carry every model).
TEST(WireConvert, AStudyPointOverAMachAxisCarriesItsOwnMachModelOnly) {
  ase::WingParameters w = ase::wing_preset("goland");
  const ase::AseModel m0 = ase::generate_wing(w).model;
  w.mach = 0.7;
  const ase::AseModel m7 = ase::generate_wing(w).model;
  ase::StudyJob j;
  j.values = {80, 100, 120};
  j.reduce.order = 6;
  j.mach = {0, 0.7};
  j.mach_models = {m7};
  ase_wire::JobRequest study;
  study.job_id("s1");
  study.client_id("ann");
  study.kind(ase_wire::JOB_STUDY);
  study.has_inline_ase(true);
  study.inline_ase(ase::wire::to_wire(m0));
  study.study(ase::wire::to_wire(j));
  const ase_wire::JobRequest p0 = ase::wire::study_point_request(study, "s1.p1", 1, 100, 0);
  const ase_wire::JobRequest p1 = ase::wire::study_point_request(study, "s1.p4", 4, 100, 1);
  for (const ase_wire::JobRequest* r : {&p0, &p1}) {
    EXPECT_TRUE(r->study().mach_models().empty());
    EXPECT_TRUE(r->study().mach().empty());
    ASSERT_TRUE(r->has_inline_ase());
  }
  const ase::AseModel back0 = ase::wire::from_wire(p0.inline_ase(), "p0"), back1 = ase::wire::from_wire(p1.inline_ase(), "p1");
  const ase::StateSpace a0 = ase::assemble(back0), a7 = ase::assemble(m7), b1 = ase::assemble(back1);
  EXPECT_EQ(b1.A, a7.A);  // Mach 0.7's model, bit for bit
  EXPECT_GT((a0.A - a7.A).norm(), 1e-3 * a7.A.norm());
  ase::StudyCheckTask t;
  t.index = 7;
  t.mach_index = 1;
  t.value = 110;
  t.V = t.W = Eigen::MatrixXd::Identity(a7.n(), 6);
  const ase_wire::JobRequest c = ase::wire::study_check_request(study, "s1.c7", t);
  EXPECT_EQ(ase::assemble(ase::wire::from_wire(c.inline_ase(), "c")).A, a7.A);
  EXPECT_THROW(ase::wire::study_point_request(study, "s1.p9", 9, 100, 2), std::out_of_range);
}

// A study's point job (server/study_points.h) from the study's request: the
// study's model and parameters with one value; its result carries the
// point's balanced bases V, W and every HSV back bit for bit.
TEST(WireConvert, AStudyPointJobRunsOneConditionAndItsBasesComeBackThroughTheWire) {
  ase::StudyJob j;
  j.values = {80, 100, 120};
  j.reduce.order = 6;
  ase_wire::JobRequest study;
  study.job_id("s1");
  study.client_id("ann");
  study.kind(ase_wire::JOB_STUDY);
  study.has_inline_ase(true);
  study.inline_ase(ase::wire::to_wire(ase::generate_wing(ase::wing_preset("goland")).model));
  study.study(ase::wire::to_wire(j));
  const ase_wire::JobRequest point = ase::wire::study_point_request(study, "s1.p1", 1, 100);
  EXPECT_EQ(point.kind(), ase_wire::JOB_REDUCE);
  EXPECT_EQ(ase::wire::text(point.study_id()), "s1");
  EXPECT_EQ(ase::wire::text(point.client_id()), "ann");
  const ase::JobParameters p = ase::wire::parameters_from_wire(point);
  ASSERT_TRUE(p.study_point.has_value());
  EXPECT_EQ(*p.study_point, 1);
  ASSERT_EQ(p.study.values, std::vector<double>{100});
  ase::JobModel model;
  model.ase = std::make_shared<ase::AseModel>(ase::wire::from_wire(point.inline_ase(), "test"));
  model.name = "goland";
  const ase::JobResult result = ase::run_job(p, model, nullptr, ase::JobLimits{});
  ASSERT_TRUE(result.study_point.has_value());
  ase_wire::JobResult w = ase::wire::to_wire(result);
  w.job_id("s1.p1");
  w.server_id("srv");
  const ase::StudyPointResult back = ase::wire::study_point_from_wire(w);
  EXPECT_EQ(back.index, 1);
  EXPECT_EQ(back.value, 100);
  EXPECT_EQ(back.V, result.study_point->V);  // bit for bit
  EXPECT_EQ(back.W, result.study_point->W);
  EXPECT_EQ(back.hsv, result.study_point->hsv);
  EXPECT_EQ(back.server, "srv");
  // Twice the order (the family's basis is built from these), W^T V = I.
  EXPECT_EQ(back.V.cols(), 12);
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(12, 12);
  EXPECT_LE((back.W.transpose() * back.V - I).norm(), 1e-9);
  // The order-6 truncation's bound (2 sum of the discarded HSVs) and its
  // measured relative error, as the point computed them.
  EXPECT_NEAR(back.local_bound, 2 * back.hsv.tail(back.hsv.size() - 6).sum(), 1e-12 * back.local_bound);
  EXPECT_GT(back.local_error, 0);
  EXPECT_LT(back.local_error, 1);
  // ||G||inf travels too; the measured error (a lower bound of the true
  // one) is within the a-priori bound 2 sum sigma_i (Glover 1984).
  EXPECT_EQ(back.norm, result.study_point->norm);
  EXPECT_GT(back.norm, 0);
  // (Slack: G - G_r in floating point carries about 1e4 eps of ||G||.)
  EXPECT_LE(back.local_error, back.local_bound / back.norm + 1e-12);
  // Not a point's result: refused naming it.
  ase_wire::JobResult plain = w;
  plain.factors({});
  EXPECT_THAT(error_of([&] { ase::wire::study_point_from_wire(plain); }), HasSubstr("s1.p1: not a study point"));
  // study_id on another kind of job.
  ase_wire::JobRequest odd = point;
  odd.kind(ase_wire::JOB_SWEEP);
  EXPECT_THAT(error_of([&] { ase::wire::parameters_from_wire(odd); }), HasSubstr("study_id is set on a sweep job"));
}

TEST(WireConvert, ReduceResultReachesTheWireTyped) {
  ase::JobParameters p;
  p.kind = ase::JobKind::kReduce;
  p.reduce.options.order = 2;
  p.reduce.options.alpha = 1000;
  ase::JobModel model;
  model.state_space = std::make_shared<ase::StateSpace>(ase::hammerand_three_state());
  model.name = "hammerand3";
  const ase::JobResult result = ase::run_job(p, model, nullptr, ase::JobLimits{});
  ASSERT_TRUE(result.reduced.has_value());
  const ase_wire::JobResult w = ase::wire::to_wire(result);
  EXPECT_EQ(w.kind(), ase_wire::JOB_REDUCE);
  ASSERT_TRUE(w.has_reduced());
  const ase::StateSpace back = ase::wire::from_wire(w.reduced(), "test");
  EXPECT_EQ(back.A, result.reduced->A);  // bit for bit
  EXPECT_EQ(back.B, result.reduced->B);
  EXPECT_EQ(back.C, result.reduced->C);
  EXPECT_EQ(back.D, result.reduced->D);
  ASSERT_EQ(w.hsv().size(), 3u);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(w.hsv()[i], result.hsv(i));
  EXPECT_EQ(nlohmann::json::parse(w.document()), result.document);
  EXPECT_EQ(result.document["order"], 2);
}

TEST(WireConvert, SweepPointsFollowTheDocumentsOrderOfOutputKinds) {
  ase::JobParameters p;
  p.kind = ase::JobKind::kSweep;
  p.sweep.options.alphas = {1.0, 1000.0};
  p.sweep.options.output_kinds = {ase::OutputKind::kVelocity, ase::OutputKind::kDisplacement};
  p.sweep.options.sensitivity = false;
  ase::JobModel model;
  model.state_space = std::make_shared<ase::StateSpace>(ase::hammerand_three_state());
  const ase::JobResult result = ase::run_job(p, model, nullptr, ase::JobLimits{});
  const ase_wire::JobResult w = ase::wire::to_wire(result);
  ASSERT_EQ(w.sweep_points().size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    const nlohmann::json& doc_point = result.document["points"][i];
    const ase_wire::SweepPointData& wp = w.sweep_points()[i];
    EXPECT_EQ(wp.alpha(), doc_point["alpha"].get<double>());
    EXPECT_EQ(wp.cond_a_tilde(), doc_point["cond_A_tilde"].get<double>());
    ASSERT_EQ(wp.eps_o().size(), 2u);
    size_t k = 0;
    for (auto it = doc_point["eps_o"].begin(); it != doc_point["eps_o"].end(); ++it, ++k) {
      EXPECT_EQ(wp.eps_o()[k], it.value().get<double>()) << it.key();
    }
  }
}

TEST(JobDispatch, AnalyzeAndSynthesizeRefuseModelsThatAreNotAse) {
  ase::JobModel plain;
  plain.state_space = std::make_shared<ase::StateSpace>(ase::hammerand_three_state());
  plain.name = "h3";
  ase::JobParameters p;
  p.kind = ase::JobKind::kAnalyze;
  EXPECT_THAT(error_of([&] { ase::run_job(p, plain, nullptr, {}); }),
              HasSubstr("analyze needs an ASE model (ase-aeroelastic/1"));
  p.kind = ase::JobKind::kSynthesize;
  EXPECT_THAT(error_of([&] { ase::run_job(p, plain, nullptr, {}); }),
              HasSubstr("synthesize needs an ASE plant of the nasa form"));
  ase::JobModel none;
  none.name = "nothing";
  p.kind = ase::JobKind::kReduce;
  EXPECT_THAT(error_of([&] { ase::run_job(p, none, nullptr, {}); }), HasSubstr("'nothing' has no state-space form"));
}

}  // namespace
