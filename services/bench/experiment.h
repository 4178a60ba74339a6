// Experiments in process: a problem, optimiser variants and seeds; the final value of every run,
// and a comparison of each variant with a reference by rank tests and effect size. tunebench is a
// thin command line over this library, so what it reports is what the tests check.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "optim/problem.h"
#include "optim/run.h"

namespace bench {

// A named set of optimiser options; the seed is set per run.
struct Variant {
  std::string name;
  optim::OptimizerOptions options;
  std::string label;  // how an experiment's rows name it (empty: the name)
};

struct SeedRun {
  std::string problem, variant, algorithm;
  std::uint64_t seed = 0;
  bool has_best = false;
  double f = 0;  // final best f (NaN when no generation ran)
  bool feasible = false;
  std::uint64_t evaluations = 0;
  int generations = 0;
  double wall_s = 0;
  std::uint64_t evaluations_to_target = 0;  // 0: target not reached
  int contractions = 0, expansions = 0;     // generations after which the box shrank / grew
  double final_box_fraction = 1;            // mean over dimensions of box width / original width
  optim::Vector best_x;
  std::vector<double> curve;  // best f after every generation
};

// Called after every generation of every run (progress bars, convergence files).
using GenerationCallback =
    std::function<void(const Variant&, std::uint64_t seed, const optim::GenerationReport&)>;

// Runs seeds first_seed .. first_seed + seeds - 1 of one variant. `target` is the f at which
// evaluations_to_target is recorded (a feasible best at or below it).
std::vector<SeedRun> RunSeeds(const optim::Problem& problem, const std::string& problem_name,
                              optim::BatchEvaluator& evaluator, const Variant& variant,
                              const optim::Termination& termination, std::uint64_t first_seed, int seeds,
                              double target, const GenerationCallback& on_generation = nullptr);

// One variant's runs on one problem, and (unless it is the reference) its comparison with the
// reference variant of its group: Mann-Whitney U (independent samples), Wilcoxon signed-rank on
// the runs paired by seed (a seed gives every variant the same initial population), both with
// Holm's correction over the variants compared with the same reference, and A12 of the variant
// against the reference (below 0.5: the variant tends to end lower, i.e. better).
struct Summary {
  std::string problem, algorithm, variant;
  int runs = 0;
  double mean = 0, std = 0, median = 0, q1 = 0, q3 = 0, best = 0, worst = 0;
  int above = 0;  // runs whose final f is above the failure threshold (or infeasible)
  bool reference = false;
  std::string reference_name;
  int paired = 0;  // seeds present in both
  double p_mann_whitney = 0, p_mann_whitney_holm = 0, p_wilcoxon = 0, p_wilcoxon_holm = 0, a12 = 0;
};

// Groups runs by (problem, algorithm) in order of first appearance; the reference of a group is
// the variant named `reference` if it is in the group, else the group's first variant. A run
// counts as "above" when it is infeasible or, when fail_above is finite, its f exceeds it. Runs
// without a best (zero generations) are refused: there is nothing to compare. With
// `across_algorithms`, runs are grouped by problem only, so that algorithms (each a variant) are
// compared with each other.
std::vector<Summary> Compare(const std::vector<SeedRun>& runs, double fail_above, const std::string& reference,
                             bool across_algorithms = false);

// One variant's row of tunebench's table over its runs (in seed order): the final f's mean, sample
// standard deviation, median, best and worst; the runs that reached the target and their mean
// evaluations to it; the mean wall time; the best run's vector (the first of equal ones).
struct Row {
  int runs = 0;
  double mean = 0, std = 0, median = 0, best = 0, worst = 0;
  int reached = 0;
  double mean_evaluations_to_target = 0;  // over the runs that reached it; 0 when none did
  double mean_wall_s = 0;
  optim::Vector best_x;
};
Row Tabulate(const std::vector<SeedRun>& runs);

// ---- an experiment: problems x variants x seeds -------------------------------------------

// One problem of an experiment and the variants run on it, each over the same seeds.
struct Case {
  std::string problem;  // its name in the tables
  const optim::Problem* objective = nullptr;
  optim::BatchEvaluator* evaluator = nullptr;  // over `objective`
  optim::Termination termination;
  double target = 0;              // the f that counts as reached (evaluations_to_target)
  std::vector<Variant> variants;
};

// A variant's runs on a case, tabulated, with every run's convergence curve.
struct CaseRow {
  std::string problem, variant;
  int dim = 0, seeds = 0, population = 0, generations = 0;
  double target = 0;
  Row stats;
  std::vector<std::vector<double>> curves;  // best f after every generation, per seed
};

struct Experiment {
  std::vector<CaseRow> rows;  // case by case, variant by variant
  std::vector<SeedRun> runs;  // in the order they ran
};

// Where an experiment is, for progress bars and convergence files: after every generation of
// every run (`generation` set) and after every run (`generation` null, `runs_done` counting it).
struct ExperimentProgress {
  const Case& c;
  const Variant& variant;
  std::uint64_t seed;
  int runs_done, total_runs;
  const optim::GenerationReport* generation;
};
using ExperimentCallback = std::function<void(const ExperimentProgress&)>;

// A variant as tables show it: its label ("algorithm/variant") when it has one, else its name.
std::string LabelOf(const Variant& v);
// tunebench --curves: the header line, and the line of one generation (p.generation set).
std::string CurvesCsvHeader();
std::string CurvesCsvLine(const ExperimentProgress& p);
// The row of `problem` whose best f over its seeds is lowest; nullptr when there is none.
const CaseRow* BestRow(const std::vector<CaseRow>& rows, const std::string& problem);

// Runs every case's variants over seeds first_seed .. first_seed + seeds - 1.
Experiment RunExperiment(const std::vector<Case>& cases, std::uint64_t first_seed, int seeds,
                         const ExperimentCallback& on_progress = nullptr);

// tunebench's table of the rows (a line each), and the same as a JSON array.
std::string RowsTable(const std::vector<CaseRow>& rows);
std::string RowsJson(const std::vector<CaseRow>& rows);

// problem,algorithm,variant,seed,f,feasible,evaluations,generations,wall_s,evaluations_to_target,
// contractions,expansions,final_box_fraction
std::string PerSeedCsv(const std::vector<SeedRun>& runs);
// Reads runs back from that form (several files may be concatenated, each with its header); the
// curves and best vectors are not in it. Throws std::invalid_argument naming the line of a row
// that does not parse.
std::vector<SeedRun> ReadPerSeedCsv(const std::string& text, const std::string& origin);
std::string SummaryCsv(const std::vector<Summary>& rows);
// A Markdown table of the same, for docs/.
std::string SummaryMarkdown(const std::vector<Summary>& rows, double fail_above);

}  // namespace bench
