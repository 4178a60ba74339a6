// Tuning over drawn plants (tuning/uncertainty.h): the draws are the same numbers everywhere and
// stay within their tolerances, the controller keeps believing the nominal vehicle, and a group's
// draws combine by its rule before the job's aggregate.
#include "tuning/uncertainty.h"

#include <gtest/gtest.h>

#include <set>

#include "../test_util.h"
#include "jobspec/jobspec.h"
#include "tuning/fingerprint.h"
#include "tuning/tuning_problem.h"
#include "stability/stability.h"

namespace tuning {
namespace {

quadsim::Params DocumentedParams() {
  return quadsim::TuningSpace::Preset("nlpid-gains").Expand(
      testutil::ReadParameterFile(TUNER_SOURCE_DIR "/deploy/params/helical-nlpid-gains.txt"));
}

TuningJob Job(const std::string& text) { return jobspec::ToTuningJob(jobspec::ParseJobText(text, "test")); }

TEST(Uncertainty, TheDrawsAreReproducibleWithinTheirTolerancesAndTheControllerBelievesTheNominal) {
  quadsim::Scenario nominal = quadsim::PresetScenario("helical");
  nominal.plant = quadsim::AirframePreset("x500");
  nominal.controller.delay_periods = 1;
  Uncertainty u;
  u.mass_pct = 20;
  u.inertia_pct = 30;
  u.thrust_coeff_pct = 5;
  u.motor_tau_pct = 50;
  u.delay_periods = 2;
  u.samples = 400;
  u.seed = 7;
  const std::vector<quadsim::Scenario> a = DrawScenarios(nominal, u), b = DrawScenarios(nominal, u);
  ASSERT_EQ(a.size(), 400u);
  double lo = 1e9, hi = 0;
  std::set<int> delays;
  for (size_t k = 0; k < a.size(); ++k) {
    const quadsim::PlantParams &p = a[k].plant, &q = b[k].plant, &n = nominal.plant;
    EXPECT_EQ(p.mass_kg, q.mass_kg);
    EXPECT_EQ(p.ixx, q.ixx);
    EXPECT_LE(std::abs(p.mass_kg / n.mass_kg - 1), 0.2 + 1e-12);
    for (double r : {p.ixx / n.ixx, p.iyy / n.iyy, p.izz / n.izz}) EXPECT_LE(std::abs(r - 1), 0.3 + 1e-12);
    EXPECT_LE(std::abs(p.thrust_coeff / n.thrust_coeff - 1), 0.05 + 1e-12);
    EXPECT_LE(std::abs(p.motor_tau_up_s / n.motor_tau_up_s - 1), 0.5 + 1e-12);
    EXPECT_EQ(p.motor_tau_up_s / n.motor_tau_up_s, p.motor_tau_down_s / n.motor_tau_down_s);
    lo = std::min(lo, p.mass_kg / n.mass_kg);
    hi = std::max(hi, p.mass_kg / n.mass_kg);
    delays.insert(a[k].controller.delay_periods);
    // The controller's model is the nominal vehicle, whatever was drawn.
    const quadsim::BelievedModel m = quadsim::BelievedModelOf(p, a[k].controller);
    EXPECT_EQ(m.mass_kg, n.mass_kg);
    EXPECT_EQ(m.inertia[0], n.ixx);
    EXPECT_EQ(m.drag[0], n.drag_x);
    EXPECT_EQ(a[k].name, "helical draw " + std::to_string(k + 1) + "/400");
  }
  // 400 uniform draws cover the band.
  EXPECT_LT(lo, 0.82);
  EXPECT_GT(hi, 1.18);
  EXPECT_EQ(delays, (std::set<int>{1, 2, 3}));
  // Another seed, other plants.
  u.seed = 8;
  EXPECT_NE(DrawScenarios(nominal, u)[0].plant.mass_kg, a[0].plant.mass_kg);
}

TEST(Uncertainty, WorstMeanAndCvarCombineTheDraws) {
  DrawGroup g;
  const std::vector<double> f = {3, 9, 1, 7, 5, 2, 8, 4};
  g.aggregate = DrawAggregate::kWorst;
  EXPECT_EQ(AggregateDraws(g, f), 9);
  g.aggregate = DrawAggregate::kMean;
  EXPECT_EQ(AggregateDraws(g, f), 39.0 / 8);
  g.aggregate = DrawAggregate::kCvar;
  g.cvar_alpha = 0.25;  // the worst 2 of 8
  EXPECT_EQ(AggregateDraws(g, f), 8.5);
  g.cvar_alpha = 0.3;  // ceil(2.4) = 3
  EXPECT_EQ(AggregateDraws(g, f), 8.0);
  g.cvar_alpha = 1;
  EXPECT_EQ(AggregateDraws(g, f), 39.0 / 8);
}

TEST(Uncertainty, AJobScoresEachCandidateByItsGroupsRuleAndTheJobsAggregate) {
  const TuningJob job = Job(R"(
    scenario { trajectory { preset: "helical" } t_final_s: 10
               uncertainty { mass_pct: 20 inertia_pct: 30 samples: 5 seed: 3 aggregate: "worst" } }
    scenario { trajectory { preset: "square" } t_final_s: 10 weight: 2 }
    objective { preset: "paper-itae" }
  )");
  ASSERT_EQ(job.scenarios.size(), 6u);
  ASSERT_EQ(job.groups.size(), 1u);
  EXPECT_EQ(job.groups[0].first, 0);
  EXPECT_EQ(job.groups[0].count, 5);
  const quadsim::Params p = DocumentedParams();
  std::vector<quadsim::Metrics> m;
  double worst = 0;
  for (size_t s = 0; s < job.scenarios.size(); ++s) {
    m.push_back(quadsim::EvaluateOne(*quadsim::Prepare(job.scenarios[s]), p));
    if (s < 5) worst = std::max(worst, m.back().f);
  }
  // The draws fly different plants; the group scores the worst of them, and the sum weighs it 1.
  EXPECT_NE(m[0].f, m[1].f);
  const optim::Evaluation e = CombineMetrics(job, p, m);
  EXPECT_DOUBLE_EQ(e.f, worst + 2 * m[5].f);
  // The problem the optimiser sees scores the same.
  const TuningProblem problem(job);
  const optim::Vector x = job.space.Contract(p);
  EXPECT_DOUBLE_EQ(problem.Evaluate(x).f, e.f);
  // The draws are part of the fingerprint: another seed is another job.
  const TuningJob other = Job(R"(
    scenario { trajectory { preset: "helical" } t_final_s: 10
               uncertainty { mass_pct: 20 inertia_pct: 30 samples: 5 seed: 4 aggregate: "worst" } }
    scenario { trajectory { preset: "square" } t_final_s: 10 weight: 2 }
    objective { preset: "paper-itae" }
  )");
  EXPECT_NE(JobFingerprint(job), JobFingerprint(other));
}

TEST(Uncertainty, AGroupAfterStandaloneScenariosAndTheMaxAggregate) {
  const TuningJob job = Job(R"(
    scenario { trajectory { preset: "square" } t_final_s: 10 }
    scenario { trajectory { preset: "helical" } t_final_s: 10 uncertainty { mass_pct: 10 samples: 3 aggregate: "mean" } }
    aggregate: "max"
    objective { preset: "paper-itae" }
  )");
  ASSERT_EQ(job.scenarios.size(), 4u);
  ASSERT_EQ(job.groups.size(), 1u);
  EXPECT_EQ(job.groups[0].first, 1);
  std::vector<quadsim::Metrics> m(4);
  m[0].f = 10;
  m[1].f = 3;
  m[2].f = 30;
  m[3].f = 6;  // the group's mean: 13
  EXPECT_DOUBLE_EQ(CombineMetrics(job, DocumentedParams(), m).f, 13);
  m[0].f = 20;
  EXPECT_DOUBLE_EQ(CombineMetrics(job, DocumentedParams(), m).f, 20);
}

// Draws that differ only in what the hover analysis holds beyond the plant (the rotors' lag here)
// are each analysed: the worst of them is the job's.
TEST(Uncertainty, TheHoverIsCheckedOnEveryDrawEvenWhenOnlyTheRotorLagDiffers) {
  const TuningJob job = Job(R"(
    scenario { trajectory { preset: "helical" } t_final_s: 5 plant { motor_tau_up_s: 0.05 motor_tau_down_s: 0.05 }
               uncertainty { motor_tau_pct: 80 samples: 4 seed: 2 } }
  )");
  const quadsim::Params p = DocumentedParams();
  std::vector<quadsim::Metrics> m;
  double worst = -INFINITY;
  for (const auto& s : job.scenarios) {
    m.push_back(quadsim::EvaluateOne(*quadsim::Prepare(s), p));
    worst = std::max(worst, stability::LinearizeAtHover(s, p).spectral_abscissa);
  }
  EXPECT_NE(stability::LinearizeAtHover(job.scenarios[0], p).spectral_abscissa,
            stability::LinearizeAtHover(job.scenarios[1], p).spectral_abscissa);
  EXPECT_EQ(CheckQuality(job, p, m).spectral_abscissa, worst);
}

TEST(Uncertainty, BadTolerancesAreRefusedNamingTheField) {
  auto error = [](const std::string& u) {
    return testutil::ErrorOf([&] { Job("scenario { trajectory { preset: \"helical\" } uncertainty { " + u + " } }"); });
  };
  EXPECT_NE(error("mass_pct: 20").find("scenario[0].uncertainty.samples is missing"), std::string::npos);
  EXPECT_NE(error("mass_pct: 120 samples: 4").find("scenario[0].uncertainty.mass_pct must lie in [0, 100) %, got 120"),
            std::string::npos);
  EXPECT_NE(error("samples: 5000").find("scenario[0].uncertainty.samples must lie in [1, 1000], got 5000"),
            std::string::npos);
  EXPECT_NE(error("samples: 4 aggregate: \"median\"").find("scenario[0].uncertainty.aggregate must be 'worst', 'mean' or 'cvar'"),
            std::string::npos);
  EXPECT_NE(error("samples: 4 aggregate: \"cvar\" cvar_alpha: 0").find("cvar_alpha must lie in (0, 1]"),
            std::string::npos);
  // A draw that cannot hover is refused with the draw's name: the paper's rotors carry at most
  // 1.2 kg at 80 %.
  const std::string heavy = testutil::ErrorOf([] {
    Job("scenario { trajectory { preset: \"helical\" } plant { mass_kg: 0.95 } uncertainty { mass_pct: 30 samples: 50 } }");
  });
  EXPECT_NE(heavy.find("scenario[0].uncertainty: helical draw"), std::string::npos) << heavy;
  EXPECT_NE(heavy.find("narrow the tolerances"), std::string::npos) << heavy;
}

}  // namespace
}  // namespace tuning
