#include "bench/experiment.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <sstream>

#include "../test_util.h"
#include "optim/benchmarks.h"
#include "stats/stats.h"

namespace bench {
namespace {

Variant Make(const std::string& name, const std::string& a, int pop = 10, int gens = 20) {
  Variant v{name, {}, ""};
  v.options.algorithm = a;
  v.options.population = pop;
  v.options.generations = gens;
  return v;
}

// F1 and F9 in four dimensions with serial evaluators: the problems of the experiment tests.
struct TwoProblems {
  std::unique_ptr<optim::Problem> f1 = optim::MakeBenchmark("F1", 4), f9 = optim::MakeBenchmark("F9", 4);
  optim::SerialEvaluator e1{*f1}, e9{*f9};
};

TEST(Experiment, RunsAreDeterministicAndSeedsDiffer) {
  auto f = optim::MakeBenchmark("F10", 5);
  optim::SerialEvaluator ev(*f);
  const Variant v = Make("dgwoa", "dgwoa");
  const auto a = RunSeeds(*f, "F10", ev, v, {}, 3, 4, 1e-3);
  const auto b = RunSeeds(*f, "F10", ev, v, {}, 3, 4, 1e-3);
  ASSERT_EQ(a.size(), 4u);
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].seed, 3 + i);
    EXPECT_EQ(a[i].f, b[i].f);
    EXPECT_EQ(a[i].best_x, b[i].best_x);
    EXPECT_EQ(a[i].evaluations, 200u);
    EXPECT_EQ(a[i].curve.size(), 20u);
    EXPECT_EQ(a[i].curve.back(), a[i].f);
    EXPECT_EQ(a[i].algorithm, "dgwoa");
  }
  EXPECT_NE(a[0].f, a[1].f);
  EXPECT_NE(testutil::ErrorOf([&] { RunSeeds(*f, "F10", ev, v, {}, 1, 0, 0); }).find("0"), std::string::npos);
}

TEST(Experiment, CompareAgreesWithTheStatisticsLibrary) {
  auto f = optim::MakeBenchmark("F9", 6);
  optim::SerialEvaluator ev(*f);
  std::vector<SeedRun> runs;
  const Variant names[3] = {Make("gwo-like", "gwo"), Make("dgwoa", "dgwoa"),
                            Make("short", "gwo", 10, 3)};
  for (const Variant& v : names) {
    Variant w = v;
    // Put all three in one group (one algorithm) so they are compared with each other.
    w.options.algorithm = "gwo";
    const auto r = RunSeeds(*f, "F9", ev, w, {}, 1, 12, 0);
    runs.insert(runs.end(), r.begin(), r.end());
  }
  const std::vector<Summary> s = Compare(runs, 20.0, "");
  ASSERT_EQ(s.size(), 3u);
  EXPECT_TRUE(s[0].reference);
  EXPECT_FALSE(s[1].reference);
  std::vector<double> ref, other, shorter;
  for (const auto& r : runs) (r.variant == "gwo-like" ? ref : r.variant == "dgwoa" ? other : shorter).push_back(r.f);
  EXPECT_EQ(s[0].median, stats::Median(ref));
  EXPECT_EQ(s[2].a12, stats::VarghaDelaneyA12(shorter, ref));
  EXPECT_EQ(s[2].p_mann_whitney, stats::MannWhitneyU(shorter, ref).p);
  EXPECT_EQ(s[2].p_wilcoxon, stats::WilcoxonSignedRank(shorter, ref).p);
  const auto holm = stats::Holm({s[1].p_wilcoxon, s[2].p_wilcoxon});
  EXPECT_EQ(s[1].p_wilcoxon_holm, holm[0]);
  EXPECT_EQ(s[2].p_wilcoxon_holm, holm[1]);
  EXPECT_EQ(s[2].paired, 12);
  int above = 0;
  for (double x : shorter) above += x > 20.0 ? 1 : 0;
  EXPECT_EQ(s[2].above, above);
  // Three generations end clearly worse than twenty: the tests see it.
  EXPECT_GT(s[2].a12, 0.9);
  EXPECT_LT(s[2].p_wilcoxon, 0.01);
  // An explicit reference.
  const std::vector<Summary> t = Compare(runs, NAN, "short");
  EXPECT_TRUE(t[2].reference);
  EXPECT_EQ(t[0].reference_name, "short");
}

TEST(Experiment, TablesHaveOneLinePerRunOrVariant) {
  auto f = optim::MakeBenchmark("F1", 3);
  optim::SerialEvaluator ev(*f);
  auto runs = RunSeeds(*f, "F1", ev, Make("a", "pso"), {}, 1, 3, 0);
  const auto more = RunSeeds(*f, "F1", ev, Make("b", "pso", 10, 5), {}, 1, 3, 0);
  runs.insert(runs.end(), more.begin(), more.end());
  auto lines = [](const std::string& text) {
    std::istringstream is(text);
    std::string line;
    int n = 0;
    while (std::getline(is, line)) ++n;
    return n;
  };
  EXPECT_EQ(lines(PerSeedCsv(runs)), 7);
  const auto s = Compare(runs, NAN, "");
  EXPECT_EQ(lines(SummaryCsv(s)), 3);
  EXPECT_EQ(lines(SummaryMarkdown(s, NAN)), 4);
  EXPECT_NE(PerSeedCsv(runs).find("F1,pso,b,2,"), std::string::npos);
}

TEST(Experiment, AlgorithmsAreComparedWithEachOtherWhenAskedTo) {
  auto f = optim::MakeBenchmark("F1", 5);
  optim::SerialEvaluator ev(*f);
  auto runs = RunSeeds(*f, "F1", ev, Make("dgwoa", "dgwoa"), {}, 1, 6, 0);
  const auto pso = RunSeeds(*f, "F1", ev, Make("pso", "pso"), {}, 1, 6, 0);
  runs.insert(runs.end(), pso.begin(), pso.end());
  // Grouped by algorithm, each is its own reference; across algorithms PSO is compared with DGWOA.
  for (const Summary& s : Compare(runs, NAN, "")) EXPECT_TRUE(s.reference) << s.variant;
  const auto across = Compare(runs, NAN, "dgwoa", true);
  ASSERT_EQ(across.size(), 2u);
  EXPECT_TRUE(across[0].reference);
  EXPECT_EQ(across[0].algorithm, "dgwoa");
  EXPECT_FALSE(across[1].reference);
  EXPECT_EQ(across[1].algorithm, "pso");
  EXPECT_EQ(across[1].reference_name, "dgwoa");
  EXPECT_EQ(across[1].paired, 6);
  std::vector<double> a, b;
  for (int i = 0; i < 6; ++i) {
    a.push_back(pso[i].f);
    b.push_back(runs[i].f);
  }
  EXPECT_DOUBLE_EQ(across[1].a12, stats::VarghaDelaneyA12(a, b));
  EXPECT_DOUBLE_EQ(across[1].p_wilcoxon, stats::WilcoxonSignedRank(a, b).p);
}

// tunebench's row: mean, sample std, median (the mean of the middle two for an even count), best,
// worst, the target's reach, the mean wall time and the best run's vector (the first of equals).
// An experiment is its cases' variants run seed by seed: each row is what RunSeeds and Tabulate
// give for the same variant alone, labelled as asked, and the progress callback sees every
// generation and every run in order.
TEST(Experiment, RunsEveryCasesVariantsOverTheSeedsInOrder) {
  TwoProblems two;
  Variant a = Make("dgwoa", "dgwoa", 8, 6);
  Variant b = Make("gwo", "gwo", 8, 6);
  b.label = "gwo/plain";
  const std::vector<Case> cases = {{"F1", two.f1.get(), &two.e1, {}, 1e-3, {a, b}},
                                   {"F9", two.f9.get(), &two.e9, {}, 1e-3, {a, b}}};
  int generations = 0, runs = 0;
  const Experiment ex = RunExperiment(cases, 5, 3, [&](const ExperimentProgress& p) {
    EXPECT_EQ(p.total_runs, 12);
    if (p.generation) {
      ++generations;
      EXPECT_EQ(p.runs_done, runs);
    } else {
      EXPECT_EQ(p.runs_done, ++runs);
      EXPECT_EQ(p.seed, 5u + static_cast<unsigned>((runs - 1) % 3));
    }
  });
  EXPECT_EQ(runs, 12);
  EXPECT_EQ(generations, 12 * 6);
  ASSERT_EQ(ex.rows.size(), 4u);
  ASSERT_EQ(ex.runs.size(), 12u);
  const char* labels[] = {"dgwoa", "gwo/plain", "dgwoa", "gwo/plain"};
  for (size_t r = 0; r < 4; ++r) {
    const Case& c = cases[r / 2];
    const Variant& v = c.variants[r % 2];
    const CaseRow& row = ex.rows[r];
    EXPECT_EQ(row.problem, c.problem);
    EXPECT_EQ(row.variant, labels[r]);
    EXPECT_EQ(row.dim, 4);
    EXPECT_EQ(row.seeds, 3);
    EXPECT_EQ(row.population, 8);
    EXPECT_EQ(row.generations, 6);
    ASSERT_EQ(row.curves.size(), 3u);
    const std::vector<SeedRun> alone = RunSeeds(*c.objective, c.problem, *c.evaluator, v, {}, 5, 3, 1e-3);
    const Row t = Tabulate(alone);
    EXPECT_EQ(row.stats.mean, t.mean);
    EXPECT_EQ(row.stats.median, t.median);
    EXPECT_EQ(row.stats.best_x, t.best_x);
    for (size_t s = 0; s < 3; ++s) {
      EXPECT_EQ(row.curves[s], alone[s].curve);
      EXPECT_EQ(ex.runs[r * 3 + s].f, alone[s].f);
      EXPECT_EQ(ex.runs[r * 3 + s].variant, v.name);  // runs keep the variant's name for comparisons
    }
  }
  const std::string table = RowsTable(ex.rows);
  EXPECT_EQ(std::count(table.begin(), table.end(), '\n'), 5);
  EXPECT_NE(table.find("gwo/plain"), std::string::npos);
  const std::string json = RowsJson(ex.rows);
  EXPECT_EQ(json.front(), '[');
  size_t objects = 0;
  for (size_t at = json.find("\"problem\":"); at != std::string::npos; at = json.find("\"problem\":", at + 1)) ++objects;
  EXPECT_EQ(objects, 4u);
  EXPECT_NE(json.find("\"algorithm\":\"gwo/plain\""), std::string::npos);
}

TEST(Experiment, CurvesHaveALinePerGenerationAndTheBestRowIsTheLowest) {
  TwoProblems two;
  Variant a = Make("dgwoa", "dgwoa", 8, 5);
  Variant b = Make("gwo", "gwo", 8, 5);
  b.label = "gwo/plain";
  const std::vector<Case> cases = {{"F1", two.f1.get(), &two.e1, {}, 1e-3, {a, b}},
                                   {"F9", two.f9.get(), &two.e9, {}, 1e-3, {a}}};
  std::string csv = CurvesCsvHeader();
  const Experiment ex = RunExperiment(cases, 1, 2, [&](const ExperimentProgress& p) {
    if (p.generation) csv += CurvesCsvLine(p);
  });
  std::istringstream in(csv);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "problem,algorithm,seed,generation,evaluations,best_f,mean_f,std_f,infeasible,elapsed_s");
  std::vector<std::string> lines;
  while (std::getline(in, line)) lines.push_back(line);
  ASSERT_EQ(lines.size(), 3u * 2u * 5u);  // variants x seeds x generations
  EXPECT_EQ(lines[0].rfind("F1,dgwoa,1,1,8,", 0), 0u) << lines[0];
  EXPECT_EQ(lines[10].rfind("F1,gwo/plain,1,1,8,", 0), 0u) << lines[10];
  EXPECT_EQ(lines.back().rfind("F9,dgwoa,2,5,40,", 0), 0u) << lines.back();
  for (const std::string& l : lines) EXPECT_EQ(std::count(l.begin(), l.end(), ','), 9) << l;

  const CaseRow* best = BestRow(ex.rows, "F1");
  ASSERT_NE(best, nullptr);
  EXPECT_EQ(best->problem, "F1");
  for (const CaseRow& r : ex.rows) {
    if (r.problem == "F1") {
      EXPECT_LE(best->stats.best, r.stats.best);
    }
  }
  EXPECT_EQ(BestRow(ex.rows, "F9"), &ex.rows[2]);
  EXPECT_EQ(BestRow(ex.rows, "quad"), nullptr);
}

TEST(Tabulate, ComputesTheTablesRow) {
  std::vector<SeedRun> runs(4);
  const double f[4] = {3, 1, 4, 1};
  for (int k = 0; k < 4; ++k) {
    runs[k].has_best = true;
    runs[k].f = f[k];
    runs[k].wall_s = 0.5 * (k + 1);
    runs[k].best_x = {static_cast<double>(k)};
    runs[k].evaluations_to_target = k % 2 ? 100 * k : 0;
  }
  const Row r = Tabulate(runs);
  EXPECT_EQ(r.runs, 4);
  EXPECT_EQ(r.mean, 2.25);
  EXPECT_DOUBLE_EQ(r.std, std::sqrt((0.75 * 0.75 + 1.25 * 1.25 + 1.75 * 1.75 + 1.25 * 1.25) / 3));
  EXPECT_EQ(r.median, 2.0);
  EXPECT_EQ(r.best, 1.0);
  EXPECT_EQ(r.worst, 4.0);
  EXPECT_EQ(r.reached, 2);
  EXPECT_EQ(r.mean_evaluations_to_target, 200.0);  // (100 + 300) / 2
  EXPECT_EQ(r.mean_wall_s, 1.25);
  EXPECT_EQ(r.best_x, optim::Vector{1.0});  // the first run with f = 1
  EXPECT_EQ(Tabulate({}).runs, 0);
}

}  // namespace
}  // namespace bench
