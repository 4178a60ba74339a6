#include "tuning/tuning_problem.h"

#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <sstream>

#include "../test_util.h"
#include "jobspec/jobspec.h"

namespace tuning {
namespace {

quadsim::Params DocumentedParams() {
  return quadsim::TuningSpace::Preset("nlpid-gains").Expand(
      testutil::ReadParameterFile(TUNER_SOURCE_DIR "/deploy/params/helical-nlpid-gains.txt"));
}

TuningJob Job(const std::string& extra) {
  return jobspec::ToTuningJob(jobspec::ParseJobText(
      "scenario { trajectory { preset: \"helical\" } t_final_s: 30 }\n" + extra, "test"));
}

std::vector<quadsim::Metrics> Simulate(const TuningJob& job, const quadsim::Params& p) {
  std::vector<quadsim::Metrics> out;
  for (const auto& s : job.scenarios) out.push_back(quadsim::EvaluateOne(*quadsim::Prepare(s), p));
  return out;
}

// The paper's objective keeps the paper's numbers exactly: f is the simulation's f.
TEST(Objective, PaperPresetIsThePureItae) {
  const TuningJob job = Job("objective { preset: \"paper-itae\" }");
  const auto p = DocumentedParams();
  const auto m = Simulate(job, p);
  const optim::Evaluation e = CombineMetrics(job, p, m);
  EXPECT_EQ(e.f, m[0].f);
  EXPECT_EQ(e.violation, 0.0);
  EXPECT_EQ(e.status, optim::EvalStatus::kOk);
}

// The documented set overshoots 48 % and its least-damped mode has zeta 0.06: the engineering
// default calls it infeasible, and the violation is the normalised distance to each limit.
TEST(Objective, EngineeringPresetSeesOvershootAndDamping) {
  const TuningJob job = Job("");
  EXPECT_EQ(job.objective.preset, "engineering");
  const auto p = DocumentedParams();
  const auto m = Simulate(job, p);
  ASSERT_GT(m[0].max_overshoot_pct, 40);
  const QualityCheck q = CheckQuality(job, p, m);
  EXPECT_LT(q.spectral_abscissa, -0.02);
  EXPECT_LT(q.min_damping_ratio, 0.1);
  EXPECT_NEAR(q.violation, (m[0].max_overshoot_pct - 10) / 100 + (0.1 - q.min_damping_ratio), 1e-12);
  const optim::Evaluation e = CombineMetrics(job, p, m);
  EXPECT_EQ(e.status, optim::EvalStatus::kInfeasible);
  EXPECT_NEAR(e.violation, q.violation / (1 + q.violation), 1e-15);  // below any divergence
  auto diverged = m;
  diverged[0].status = quadsim::SimStatus::kDiverged;
  diverged[0].t_end_s = 29.9;
  EXPECT_GT(CombineMetrics(job, p, diverged).violation, 1.0);
  EXPECT_EQ(e.f, m[0].f);  // limits constrain; they do not change f
  // Relaxed limits make the same set feasible.
  const TuningJob relaxed = Job("objective { max_overshoot_pct: 60 min_damping_ratio: 0.05 }");
  EXPECT_EQ(CombineMetrics(relaxed, p, m).status, optim::EvalStatus::kOk);
}

// The tuned set the docs show for the example job (docs/model.md) flies as they say: feasible under
// the job's own objective with f = 4.5975, stable at hover with the margin, the x step within 10 %,
// and no divergence on the guards or through the held-out wind and noise. The job's position loops
// are PD, and the set has x's and y's integral gains at exactly 0.
TEST(Objective, TheExampleJobsTunedSetMeetsEveryLimitOfItsJob) {
  const TuningJob job = jobspec::ToTuningJob(
      jobspec::ParseJobText(jobspec::ReadFile(TUNER_SOURCE_DIR "/deploy/jobs/helical-dgwoa.textproto"), "job"));
  EXPECT_EQ(job.space.NumFree(), 32);
  const quadsim::Params p = quadsim::ParseParameterVector(
      job.space, testutil::ReadParameterFile(TUNER_SOURCE_DIR "/deploy/params/helical-engineering.txt"));
  for (const char* name : {"x.K31", "x.K32", "y.K31", "y.K32"}) {
    const int i = quadsim::ParamIndex(name);
    ASSERT_GE(i, 0) << name;
    EXPECT_TRUE(job.space.Spec(i).fixed) << name;
    EXPECT_EQ(p[i], 0.0) << name;
  }
  const auto m = Simulate(job, p);
  const optim::Evaluation e = CombineMetrics(job, p, m);
  EXPECT_EQ(e.status, optim::EvalStatus::kOk) << "violation " << e.violation;
  EXPECT_NEAR(e.f, 4.5975, 5e-4);
  const QualityCheck q = CheckQuality(job, p, m);
  EXPECT_LT(q.spectral_abscissa, -job.objective.stability_margin_per_s);
  EXPECT_GE(q.min_damping_ratio, job.objective.min_damping_ratio);
  for (size_t s = 0; s < m.size(); ++s) {
    EXPECT_EQ(m[s].status, quadsim::SimStatus::kOk) << job.scenarios[s].name;
    EXPECT_LE(m[s].max_overshoot_pct, 10.0) << job.scenarios[s].name;
  }
  ASSERT_EQ(job.holdout.size(), 2u);
  for (const quadsim::Scenario& h : job.holdout) {
    EXPECT_EQ(quadsim::EvaluateOne(*quadsim::Prepare(h), p).status, quadsim::SimStatus::kOk) << h.name;
  }
}

TEST(Objective, PenaltiesAddToF) {
  const TuningJob job = Job("objective { preset: \"paper-itae\" overshoot_penalty_per_pct: 2 tilt_penalty_per_rad: 1 }");
  const auto p = DocumentedParams();
  const auto m = Simulate(job, p);
  EXPECT_DOUBLE_EQ(CombineMetrics(job, p, m).f, m[0].f + 2 * m[0].max_overshoot_pct + m[0].peak_tilt_rad);
}

TEST(Objective, UnstableLoopIsInfeasible) {
  TuningJob job = Job("objective { preset: \"paper-itae\" require_stable_hover: true }");
  auto p = DocumentedParams();
  p[quadsim::IndexK1(quadsim::kChTheta, 1)] = 0;  // no attitude damping
  p[quadsim::IndexK2(quadsim::kChTheta, 1)] = 0;
  const QualityCheck q = CheckQuality(job, p, Simulate(job, p));
  EXPECT_GT(q.spectral_abscissa, 0);
  EXPECT_NEAR(q.violation, q.spectral_abscissa, 1e-12);
}

// Scenarios with the same plant share one hover analysis; another plant is analysed too, and the
// worst of them counts.
TEST(Objective, StabilityIsCheckedOnEveryPlant) {
  const auto p = DocumentedParams();
  const TuningJob one = Job("");
  const TuningJob same = Job("scenario { trajectory { preset: \"square\" } t_final_s: 30 }");
  const TuningJob heavy = Job("scenario { trajectory { preset: \"square\" } t_final_s: 30 plant { mass_kg: 0.8 } }");
  const QualityCheck a = CheckQuality(one, p, {});
  const QualityCheck b = CheckQuality(same, p, {});
  const QualityCheck c = CheckQuality(heavy, p, {});
  EXPECT_EQ(a.spectral_abscissa, b.spectral_abscissa);
  EXPECT_EQ(a.min_damping_ratio, b.min_damping_ratio);
  EXPECT_GE(c.spectral_abscissa, a.spectral_abscissa);
  EXPECT_NE(c.min_damping_ratio, a.min_damping_ratio);
}

TEST(Objective, WorstKMeanAggregates) {
  TuningJob job = Job("scenario { trajectory { preset: \"square\" } t_final_s: 30 }\n"
                      "scenario { trajectory { preset: \"circular\" } t_final_s: 30 }\n"
                      "aggregate: \"worst-k\" worst_k: 2 objective { preset: \"paper-itae\" }");
  ASSERT_EQ(job.scenarios.size(), 3u);
  std::vector<quadsim::Metrics> m(3);
  m[0].f = 5;
  m[1].f = 1;
  m[2].f = 9;
  EXPECT_DOUBLE_EQ(CombineMetrics(job, DocumentedParams(), m).f, 7.0);
}

// The margin limits act on the hover's loops: the shipped engineering set has 3.0 dB of roll gain
// margin down, 29.2 deg of phase margin and 132 ms of delay margin (docs/model.md "Margins").
TEST(Objective, MarginLimitsMakeACandidateWithTooLittleMarginInfeasible) {
  const quadsim::Params p = quadsim::ParseParameterVector(
      quadsim::TuningSpace::Preset("nlpid-gains"),
      testutil::ReadParameterFile(TUNER_SOURCE_DIR "/deploy/params/helical-engineering.txt"));
  const TuningJob base = Job("");
  const auto flown = Simulate(base, p);
  EXPECT_EQ(CheckQuality(base, p, flown).violation, 0.0);
  const TuningJob loose = Job("objective { min_gain_margin_db: 2 min_phase_margin_deg: 25 min_delay_margin_ms: 100 }");
  const QualityCheck ql = CheckQuality(loose, p, flown);
  EXPECT_EQ(ql.violation, 0.0);
  EXPECT_NEAR(ql.gain_margin_db, 3.0, 0.05);
  EXPECT_NEAR(ql.phase_margin_deg, 27.1, 0.1);  // pitch's
  EXPECT_NEAR(ql.delay_margin_ms, 132.2, 0.5);
  for (const char* limit : {"min_gain_margin_db: 6", "min_phase_margin_deg: 45", "min_delay_margin_ms: 150",
                            "min_disk_margin: 0.5", "max_sensitivity_peak: 2"}) {
    const TuningJob strict = Job(std::string("objective { ") + limit + " }");
    const QualityCheck q = CheckQuality(strict, p, flown);
    EXPECT_GT(q.violation, 0.0) << limit;
    EXPECT_EQ(CombineMetrics(strict, p, flown).status, optim::EvalStatus::kInfeasible) << limit;
  }
  // Without a margin limit nothing of it is computed: the figures stay unset.
  EXPECT_TRUE(std::isinf(CheckQuality(base, p, flown).gain_margin_db));
}

TEST(Objective, BadValuesNameTheField) {
  using testutil::ErrorOf;
  EXPECT_EQ(ErrorOf([] { Job("objective { max_overshoot_pct: -1 }"); }),
            "objective.max_overshoot_pct must be >= 0, got -1");
  EXPECT_EQ(ErrorOf([] { Job("objective { preset: \"fast\" }"); }),
            "objective.preset 'fast' is unknown; expected engineering or paper-itae");
  EXPECT_EQ(ErrorOf([] { Job("objective { min_damping_ratio: 2 }"); }),
            "objective.min_damping_ratio must lie in [-1, 1], got 2");
  EXPECT_NE(ErrorOf([] { Job("aggregate: \"worst-k\" worst_k: 3"); }).find("worst_k must lie in [1, number of scenarios = 1]"),
            std::string::npos);
  EXPECT_NE(ErrorOf([] { Job("holdout { trajectory { preset: \"helix\" } }"); }).find("holdout[0]"), std::string::npos);
}

// The benchmark kind (bench_sleep_ms): refused out of range with the field and the value named.
TEST(BenchSleep, OutOfRangeValuesNameTheField) {
  using testutil::ErrorOf;
  EXPECT_EQ(ErrorOf([] { Job("bench_sleep_ms: -1"); }),
            "bench_sleep_ms must lie in [0, 1000] (milliseconds per candidate; benchmark only), got -1");
  EXPECT_EQ(ErrorOf([] { Job("bench_sleep_ms: 1000.5"); }),
            "bench_sleep_ms must lie in [0, 1000] (milliseconds per candidate; benchmark only), got 1000.5");
  EXPECT_NE(ErrorOf([] { Job("bench_sleep_ms: nan"); }).find("bench_sleep_ms must lie in [0, 1000]"),
            std::string::npos);
  EXPECT_NE(ErrorOf([] { Job("bench_sleep_ms: inf"); }).find("got inf"), std::string::npos);
  EXPECT_EQ(ErrorOf([] { Job("bench_sleep_ms: 0"); }), "");
  EXPECT_EQ(ErrorOf([] { Job("bench_sleep_ms: 1000"); }), "");
  EXPECT_FALSE(Job("").bench_sleep_ms.has_value());
  EXPECT_EQ(*Job("bench_sleep_ms: 2.5").bench_sleep_ms, 2.5);
}

// It scores by the scaled sphere, not by simulation: 0 at the box centre, 1 per dimension at a
// face, the same bits whether candidates come one at a time or in a batch.
TEST(BenchSleep, ScoresTheScaledSphereDeterministically) {
  const TuningProblem problem(Job("bench_sleep_ms: 0"));
  const optim::Vector lo = problem.Lower(), hi = problem.Upper();
  const size_t dim = lo.size();
  optim::Vector centre(dim), face = lo, mixed(dim);
  double expected = 0;
  for (size_t i = 0; i < dim; ++i) {
    centre[i] = 0.5 * (lo[i] + hi[i]);
    mixed[i] = lo[i] + (0.1 + 0.8 * static_cast<double>(i) / static_cast<double>(dim)) * (hi[i] - lo[i]);
    const double z = 2.0 * (mixed[i] - centre[i]) / (hi[i] - lo[i]);
    expected += z * z;
  }
  const std::vector<optim::Evaluation> batch = problem.EvaluateBatch({centre, face, mixed});
  ASSERT_EQ(batch.size(), 3u);
  EXPECT_EQ(batch[0].f, 0.0);
  EXPECT_DOUBLE_EQ(batch[1].f, static_cast<double>(dim));
  EXPECT_DOUBLE_EQ(batch[2].f, expected);
  for (const optim::Evaluation& e : batch) {
    EXPECT_EQ(e.status, optim::EvalStatus::kOk);
    EXPECT_EQ(e.violation, 0.0);
  }
  EXPECT_EQ(problem.Evaluate(mixed).f, batch[2].f);
  EXPECT_EQ(BenchSphere(mixed, lo, hi).f, batch[2].f);
  // Not the simulation's score: the same candidate simulated scores otherwise.
  const TuningProblem simulated(Job(""));
  EXPECT_NE(simulated.Evaluate(mixed).f, batch[2].f);
}

// Each candidate costs at least the set time, one after the other (a lower bound only: the
// scheduler may wake the thread late, never early).
TEST(BenchSleep, EachCandidateTakesAtLeastTheSetTime) {
  const TuningProblem problem(Job("bench_sleep_ms: 10"));
  const std::vector<optim::Vector> xs(4, problem.Lower());
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<optim::Evaluation> out = problem.EvaluateBatch(xs);
  const double elapsed_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(out.size(), 4u);
  EXPECT_GE(elapsed_ms, 40.0);
}

}  // namespace
}  // namespace tuning
