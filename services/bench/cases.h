// What tunebench runs, built from its command line: the problems (benchmark functions, or the
// quadcopter tuning job of a job file), each with its variants (algorithms, named option sets, or
// each algorithm with each named set) and an evaluator. Kept out of the executable so that the
// resolution of a variant's options is tested.
#pragma once

#include <cmath>
#include <cstdint>
#include <memory>
#include <ostream>
#include <string>
#include <vector>

#include "bench/experiment.h"
#include "job.pb.h"
#include "tuning/tuning_problem.h"

namespace bench {

// --variant NAME=FIELDS: optimiser fields in protobuf text form, merged onto a problem's base.
struct NamedFields {
  std::string name;
  tuner::v1::OptimizerSpec fields;
};
// Throws std::invalid_argument naming the argument that is not NAME=FIELDS, whose fields do not
// parse, or whose name is given twice.
std::vector<NamedFields> ParseVariants(const std::vector<std::string>& args);

struct CaseRequest {
  std::vector<std::string> problems;    // F1..F23, F1sr..F13sr, "quad"; {"all"}: F1..F23
  std::vector<std::string> algorithms;  // names of optim/registry.h
  // With named variants: run each for each algorithm (labelled "algorithm/variant") instead of
  // with the base's algorithm.
  bool cross_algorithms = false;
  std::vector<NamedFields> variants;
  std::string job_file;  // the job of "quad"
  int dim = 0;           // of the scalable functions F1-F13; 0: their default
  int population = 0, generations = 0;  // 0: the job's, or Mirjalili et al.'s 30 x 500
  int threads = 1;
  double target = NAN;      // NaN: a function's known minimum + target_gap (else -inf)
  double target_gap = 1e-3;
};

// The cases and what they point to (problems, evaluators), which live as long as this does.
struct CaseSet {
  std::vector<std::string> problems;  // as run ("all" expanded)
  std::vector<Case> cases;
  tuning::TuningJob quad_job;  // of "quad", when it is among the problems
  std::unique_ptr<tuning::TuningProblem> quad;
  std::vector<std::unique_ptr<optim::Problem>> functions;
  std::vector<std::unique_ptr<optim::BatchEvaluator>> evaluators;
};
// Throws std::invalid_argument naming what is wrong (an unknown algorithm or function, "quad"
// without a job file, a job file that does not parse).
std::unique_ptr<CaseSet> BuildCases(const CaseRequest& r);

// Per problem, each variant's median best f over the seeds and its interquartile band, against
// evaluations (SVG).
std::string ConvergencePlot(const std::vector<CaseRow>& rows, const std::vector<std::string>& problems, int seeds);

// What tunebench writes besides its table (an empty path is not written), and over which seeds.
struct ReportRequest {
  std::uint64_t first_seed = 1;
  int seeds = 30;
  std::string curves, plot, best_params, per_seed, summary_csv, summary_md;
  bool json = false;   // the table as JSON, and no Markdown comparison after it
  bool quiet = false;  // no progress bar on stderr
  double fail_above = NAN;  // runs ending with f above it count as failures
  std::string reference;    // the variant the others are compared with; empty: the first
};
// Runs every case over the seeds (with a progress bar on stderr unless quiet) and prints on `os`
// the table (or JSON), then writes the files asked for and, when variants are compared, prints
// the comparison in Markdown. Throws std::invalid_argument naming a file that cannot be written:
// the curves' before anything runs, the others once the table is out.
void RunAndReport(const CaseSet& set, const CaseRequest& req, const ReportRequest& out, std::ostream& os);

}  // namespace bench
