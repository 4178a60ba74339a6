#include "bench/cases.h"
#include "report/report.h"

#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "../test_util.h"

namespace bench {
namespace {

TEST(Cases, VariantsAreNamedFieldsAndBadOnesAreNamed) {
  const auto v = ParseVariants({"lit=contraction: \"literal\"", "big=population: 60"});
  ASSERT_EQ(v.size(), 2u);
  EXPECT_EQ(v[0].name, "lit");
  EXPECT_EQ(v[0].fields.contraction(), "literal");
  EXPECT_EQ(v[1].fields.population(), 60u);
  for (const char* bad : {"nofields", "=population: 3", "x=population: -"}) {
    try {
      ParseVariants({bad});
      ADD_FAILURE() << bad << " was accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("--variant"), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(ParseVariants({"a=population: 3", "a=population: 4"}), std::invalid_argument);
}

TEST(Cases, AlgorithmsVariantsAndTheirCrossResolveOntoTheBase) {
  CaseRequest r;
  r.problems = {"F1", "F15"};
  r.algorithms = {"dgwoa", "pso"};
  r.dim = 5;
  r.generations = 7;
  auto set = BuildCases(r);
  ASSERT_EQ(set->cases.size(), 2u);
  const Case& f1 = set->cases[0];
  EXPECT_EQ(f1.objective->Dim(), 5);            // --dim reaches the scalable functions
  EXPECT_EQ(set->cases[1].objective->Dim(), 4);  // F15 keeps its own
  ASSERT_EQ(f1.variants.size(), 2u);
  EXPECT_EQ(f1.variants[0].name, "dgwoa");
  EXPECT_EQ(f1.variants[1].options.algorithm, "pso");
  EXPECT_EQ(f1.variants[0].options.population, 30);  // Mirjalili et al.'s base
  EXPECT_EQ(f1.variants[0].options.generations, 7);   // the override
  EXPECT_DOUBLE_EQ(f1.target, f1.objective->KnownMinimum() + 1e-3);

  r.variants = ParseVariants({"lit=contraction: \"literal\" population: 12", "off=contraction: \"off\""});
  r.cross_algorithms = true;  // algorithm by algorithm, each with every variant
  set = BuildCases(r);
  ASSERT_EQ(set->cases[0].variants.size(), 4u);
  const char* labels[] = {"dgwoa/lit", "dgwoa/off", "pso/lit", "pso/off"};
  for (int k = 0; k < 4; ++k) EXPECT_EQ(set->cases[0].variants[k].label, labels[k]);
  EXPECT_EQ(set->cases[0].variants[2].options.algorithm, "pso");
  EXPECT_EQ(set->cases[0].variants[2].options.population, 12);
  EXPECT_EQ(set->cases[0].variants[3].options.population, 30);

  r.cross_algorithms = false;  // the variants alone, with the base's algorithm
  r.target = 0.5;
  set = BuildCases(r);
  ASSERT_EQ(set->cases[0].variants.size(), 2u);
  EXPECT_TRUE(set->cases[0].variants[0].label.empty());
  EXPECT_EQ(set->cases[0].variants[0].options.algorithm, optim::OptimizerOptions{}.algorithm);
  EXPECT_EQ(set->cases[0].target, 0.5);

  r.problems = {"F3sr"};  // a shifted and rotated function scales with the dimension too
  EXPECT_EQ(BuildCases(r)->cases[0].objective->Dim(), 5);
  r.problems = {"all"};
  EXPECT_EQ(BuildCases(r)->problems.size(), 23u);
  r.problems = {"F99"};
  EXPECT_THROW(BuildCases(r), std::invalid_argument);
}

TEST(Cases, TheQuadProblemIsTheJobFilesWithItsOptimizer) {
  CaseRequest r;
  r.problems = {"quad"};
  r.algorithms = {"gwo"};
  EXPECT_THROW(BuildCases(r), std::invalid_argument);  // no job file
  r.job_file = std::string(TUNER_SOURCE_DIR) + "/deploy/jobs/quick.textproto";
  const auto set = BuildCases(r);
  ASSERT_NE(set->quad, nullptr);
  const Case& c = set->cases[0];
  EXPECT_EQ(c.objective, set->quad.get());
  EXPECT_EQ(static_cast<size_t>(c.objective->Dim()), set->quad_job.space.FreeLower().size());
  EXPECT_EQ(c.variants[0].options.algorithm, "gwo");
  EXPECT_EQ(c.variants[0].options.population, 20);   // the job's
  EXPECT_EQ(c.variants[0].options.generations, 30);
  EXPECT_EQ(c.target, -INFINITY);  // no known minimum
}

using testutil::Slurp;

size_t Lines(const std::string& text) { return static_cast<size_t>(std::count(text.begin(), text.end(), '\n')); }

TEST(Cases, RunAndReportWritesWhatIsAskedForAndReturnsTheTableAndComparison) {
  const auto dir = std::filesystem::temp_directory_path() / ("cases-report-" + std::to_string(getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  CaseRequest r;
  r.problems = {"F1", "F9"};
  r.algorithms = {"dgwoa", "gwo"};
  r.dim = 4;
  r.population = 8;
  r.generations = 6;
  const auto set = BuildCases(r);
  ReportRequest out;
  out.first_seed = 3;
  out.seeds = 4;
  out.quiet = true;
  out.curves = (dir / "curves.csv").string();
  out.plot = (dir / "plot.svg").string();
  out.per_seed = (dir / "runs.csv").string();
  out.summary_csv = (dir / "summary.csv").string();
  out.summary_md = (dir / "summary.md").string();
  out.best_params = (dir / "best.txt").string();  // no quad problem: not written
  std::ostringstream printed;
  RunAndReport(*set, r, out, printed);
  const std::string text = printed.str();
  EXPECT_EQ(Lines(Slurp(out.curves)), 1u + 2 * 2 * 4 * 6);  // header, problems x algorithms x seeds x gens
  EXPECT_EQ(Lines(Slurp(out.per_seed)), 1u + 2 * 2 * 4);
  EXPECT_NE(Slurp(out.plot).find("<svg"), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(out.best_params));
  const std::string md = Slurp(out.summary_md);
  EXPECT_NE(md.find("gwo"), std::string::npos);
  EXPECT_GT(Lines(Slurp(out.summary_csv)), 1u);
  // The table (a header and a line per problem and algorithm), then the same comparison.
  const std::string table = text.substr(0, text.find("\n\n") + 1);
  EXPECT_EQ(Lines(table), 1u + 2 * 2);
  EXPECT_EQ(table.rfind("prob", 0), 0u);
  EXPECT_NE(table.find("F9    gwo"), std::string::npos) << table;
  EXPECT_NE(text.find(md), std::string::npos);

  out.json = true;
  out.summary_md.clear();
  std::ostringstream json_out;
  RunAndReport(*set, r, out, json_out);
  const std::string json = json_out.str();
  EXPECT_EQ(json.front(), '[');
  EXPECT_EQ(json.find("| "), std::string::npos);  // no Markdown after the JSON

  // A file that cannot be written: the curves' before anything runs, another once the table is out.
  out.json = false;
  out.per_seed = (dir / "no-such-dir" / "runs.csv").string();
  std::ostringstream late;
  EXPECT_THROW(RunAndReport(*set, r, out, late), std::invalid_argument);
  EXPECT_EQ(late.str().rfind("prob", 0), 0u);
  out.curves = (dir / "no-such-dir" / "curves.csv").string();
  std::ostringstream early;
  EXPECT_THROW(RunAndReport(*set, r, out, early), std::invalid_argument);
  EXPECT_TRUE(early.str().empty());
  std::filesystem::remove_all(dir);
}

TEST(Cases, RunAndReportWritesTheBestQuadParametersForQuadsim) {
  const auto dir = std::filesystem::temp_directory_path() / ("cases-quad-" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  CaseRequest r;
  r.problems = {"quad"};
  r.algorithms = {"dgwoa", "pso"};
  r.job_file = std::string(TUNER_SOURCE_DIR) + "/deploy/jobs/quick.textproto";
  r.population = 4;
  r.generations = 2;
  const auto set = BuildCases(r);
  ReportRequest out;
  out.seeds = 2;
  out.quiet = true;
  out.best_params = (dir / "best.txt").string();
  std::ostringstream printed;
  RunAndReport(*set, r, out, printed);
  // The best run's vector over both algorithms and seeds (the runs are deterministic).
  const Experiment again = RunExperiment(set->cases, 1, 2);
  const CaseRow* best = BestRow(again.rows, "quad");
  ASSERT_NE(best, nullptr);
  const std::string file = Slurp(out.best_params);
  EXPECT_EQ(file, report::ParameterFile(set->quad_job.space, best->stats.best_x));
  EXPECT_EQ(Lines(file), 1 + set->quad_job.space.FreeLower().size());
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace bench
