// tunebench: algorithms (or named option variants) x problems x seeds, in process. Reports the
// final objective's mean, std, median and best, the evaluations needed to reach a target, and wall
// time; writes convergence curves, per-seed results and a statistical comparison of the variants
// (services/bench).
#include <CLI/CLI.hpp>

#include <cmath>
#include <iostream>

#include "bench/cases.h"
#include "common/guarded.h"
#include "common/strings.h"
#include "optim/registry.h"

int main(int argc, char** argv) {
  std::string names;
  for (const optim::AlgorithmInfo& a : optim::Algorithms()) names += (names.empty() ? "" : ", ") + a.name;
  CLI::App app{"Run the optimisers (" + names + ") over seeds on a benchmark function or on the quadcopter "
               "tuning problem, in process."};
  std::string algorithms = "dgwoa,gwo,pso", problems = "F1", job_file, curves_file, params_out, plot_file;
  int seeds = 30, dim = 0, threads = 1, first_seed = 1;
  int population = 0, generations = 0;
  double target = NAN, target_gap = 1e-3;
  bool json = false, quiet = false;
  std::vector<std::string> variant_args;
  std::string per_seed_file, summary_file, summary_md_file, reference;
  double fail_above = NAN;
  CLI::Option* algorithms_opt =
      app.add_option("--algorithms", algorithms, "Comma-separated: " + names)->capture_default_str();
  app.add_option("--problem", problems,
                 "Comma-separated benchmark functions (F1..F23, 'all'; F1sr..F13sr shifted and rotated), or 'quad' "
                 "for the job of --job")
      ->capture_default_str();
  app.add_option("--job", job_file, "Tuning job file (protobuf text format) for --problem quad");
  app.add_option("--dim", dim, "Dimension of F1-F13 (default 30)");
  app.add_option("--seeds", seeds, "Number of seeds")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--first-seed", first_seed, "First seed")->capture_default_str();
  app.add_option("--population", population, "Population (default: the job's, or 30 for benchmarks)");
  app.add_option("--generations", generations, "Generations (default: the job's, or 500 for benchmarks)");
  app.add_option("--threads", threads, "Evaluation threads")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--target", target, "Target f for 'evaluations to target' (default: known minimum + gap)");
  app.add_option("--target-gap", target_gap, "Gap above the known minimum that counts as reached")
      ->capture_default_str();
  app.add_option("--curves", curves_file, "Write convergence curves (CSV)");
  app.add_option("--plot", plot_file, "Write each algorithm's median convergence curve and its interquartile band (SVG)");
  app.add_option("--best-params", params_out, "Write the best parameter vector found (quad problem)");
  app.add_option("--variant", variant_args,
                 "NAME=FIELDS: a named variant whose optimizer fields (text format, e.g. "
                 "'contraction: \"literal\"') are merged onto the job's or the benchmark default; "
                 "repeatable. Variants are run for each of --algorithms when that is given too, and "
                 "each is compared with the reference by rank tests");
  app.add_option("--reference", reference, "Variant the others are compared with (default: the first)");
  app.add_option("--fail-above", fail_above, "Count runs ending with f above this as failures");
  app.add_option("--per-seed", per_seed_file, "Write every run's final result (CSV)");
  app.add_option("--summary", summary_file, "Write the comparison table (CSV)");
  app.add_option("--summary-md", summary_md_file, "Write the comparison table (Markdown)");
  app.add_flag("--json", json, "Print the summary as JSON");
  app.add_flag("--quiet", quiet, "No progress bar");
  CLI11_PARSE(app, argc, argv);

  return common::Guarded("tunebench", [&] {
    bench::CaseRequest req;
    req.problems = common::SplitList(problems);
    req.algorithms = common::SplitList(algorithms);
    req.cross_algorithms = algorithms_opt->count() > 0;
    req.variants = bench::ParseVariants(variant_args);
    req.job_file = job_file;
    req.dim = dim;
    req.population = population;
    req.generations = generations;
    req.threads = threads;
    req.target = target;
    req.target_gap = target_gap;
    const bench::ReportRequest out{static_cast<std::uint64_t>(first_seed), seeds, curves_file, plot_file, params_out,
                                   per_seed_file, summary_file, summary_md_file, json, quiet, fail_above, reference};
    bench::RunAndReport(*bench::BuildCases(req), req, out, std::cout);
    return 0;
  });
}
