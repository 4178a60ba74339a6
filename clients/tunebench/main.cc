// tunebench: algorithms (or named option variants) x problems x seeds, in process. Reports the
// final objective's mean, std, median and best, the evaluations needed to reach a target, and wall
// time; writes convergence curves, per-seed results and a statistical comparison of the variants
// (services/bench).
#include <CLI/CLI.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>

#include "common/strings.h"
#include "bench/experiment.h"
#include "common/progress.h"
#include "jobspec/jobspec.h"
#include "optim/benchmarks.h"
#include "optim/run.h"
#include "parallel/thread_pool_evaluator.h"
#include "report/plots.h"
#include "report/report.h"
#include "report/reproduction.h"
#include "report/svg_plot.h"
#include "tuning/tuning_problem.h"

int main(int argc, char** argv) {
  CLI::App app{"Run GWO, DGWOA and PSO over seeds on a benchmark function or on the quadcopter "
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
      app.add_option("--algorithms", algorithms, "Comma-separated: dgwoa, gwo, pso")->capture_default_str();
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
  // `tunebench report`: the reproduction report from the data deploy/reproduce.sh keeps.
  auto* report_cmd = app.add_subcommand("report", "Write the reproduction report from the kept per-run data");
  std::string report_data, report_out, report_plan = "full";
  int report_seeds = 0;
  report_cmd->add_option("--data", report_data, "The plan's data folder (one folder per experiment)")->required();
  report_cmd->add_option("--out", report_out, "The report (Markdown); its pictures go to img/ beside it")->required();
  report_cmd->add_option("--plan", report_plan, "The plan's name: full or quick")->capture_default_str();
  report_cmd->add_option("--seeds", report_seeds, "Seeds per algorithm the plan runs (default: 30 full, 5 quick)");
  CLI11_PARSE(app, argc, argv);

  if (*report_cmd) {
    try {
      if (report_plan != "full" && report_plan != "quick") {
        throw std::invalid_argument("--plan must be full or quick, got '" + report_plan + "'");
      }
      if (report_seeds <= 0) report_seeds = report_plan == "full" ? 30 : 5;
      // The per-run table goes into the data folder, beside the experiments' folders it is made from.
      report::WriteReproductionReport(report::ReadExperiments(report_data), report_plan, report_seeds, report_data,
                                      report_out, (std::filesystem::path(report_data) / "runs.csv").string());
      return 0;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "tunebench report: %s\n", e.what());
      return 2;
    }
  }

  try {
    std::vector<std::string> problem_names = common::SplitList(problems);
    if (problem_names.size() == 1 && problem_names[0] == "all") {
      problem_names.clear();
      for (const auto& b : optim::BenchmarkList()) problem_names.push_back(b.name);
    }
    std::vector<std::string> alg_names;
    for (const auto& a : common::SplitList(algorithms)) alg_names.push_back(optim::AlgorithmName(optim::ParseAlgorithm(a)));

    // Named variants: optimizer fields merged onto the base options of each problem.
    struct NamedSpec {
      std::string name;
      tuner::v1::OptimizerSpec spec;
    };
    std::vector<NamedSpec> variant_specs;
    for (const std::string& arg : variant_args) {
      const size_t eq = arg.find('=');
      if (eq == std::string::npos || eq == 0) {
        throw std::invalid_argument("--variant '" + arg + "' is not NAME=FIELDS");
      }
      NamedSpec v{arg.substr(0, eq), jobspec::ParseOptimizerText(arg.substr(eq + 1), "--variant " + arg.substr(0, eq))};
      for (const auto& other : variant_specs) {
        if (other.name == v.name) throw std::invalid_argument("--variant name '" + v.name + "' is given twice");
      }
      variant_specs.push_back(std::move(v));
    }
    const bool cross = !variant_specs.empty() && algorithms_opt->count() > 0;

    std::ofstream curves;
    if (!curves_file.empty()) {
      curves.open(curves_file);
      if (!curves) throw std::invalid_argument("cannot write '" + curves_file + "'");
      curves << "problem,algorithm,seed,generation,evaluations,best_f,mean_f,std_f,infeasible,elapsed_s\n";
    }
    std::unique_ptr<tuning::TuningProblem> quad;
    tuning::TuningJob quad_job;
    tuner::v1::OptimizerSpec quad_spec;
    if (std::find(problem_names.begin(), problem_names.end(), "quad") != problem_names.end()) {
      if (job_file.empty()) throw std::invalid_argument("--problem quad needs --job FILE");
      const tuner::v1::JobSpec pb = jobspec::ParseJobText(jobspec::ReadFile(job_file), job_file);
      quad_job = jobspec::ToTuningJob(pb);
      quad_spec = pb.optimizer();
      quad = std::make_unique<tuning::TuningProblem>(quad_job);
    }

    // Each problem with its variants: the named ones, the algorithms, or each algorithm with each
    // named variant.
    std::vector<std::unique_ptr<optim::Problem>> functions;
    std::vector<std::unique_ptr<optim::BatchEvaluator>> evaluators;
    std::vector<bench::Case> cases;
    for (const std::string& pname : problem_names) {
      bench::Case c;
      c.problem = pname;
      tuner::v1::OptimizerSpec base;
      if (pname == "quad") {
        c.objective = quad.get();
        base = quad_spec;
        c.termination = quad_job.termination;
      } else {
        // --dim applies to the scalable functions F1-F13; F14-F23 keep their fixed dimension.
        const auto list = optim::BenchmarkList();
        const auto it = std::find_if(list.begin(), list.end(), [&](const auto& b) { return b.name == pname; });
        functions.push_back(optim::MakeBenchmark(pname, it != list.end() && !it->fixed_dim ? dim : 0));
        c.objective = functions.back().get();
        base.set_population(30);  // Mirjalili et al. 2014: 30 search agents, 500 iterations
        base.set_generations(500);
      }
      auto resolve = [&](const std::string& name, const tuner::v1::OptimizerSpec* fields, const std::string* alg) {
        tuner::v1::OptimizerSpec spec = base;
        if (fields) spec.MergeFrom(*fields);
        if (alg) spec.set_algorithm(*alg);
        if (population > 0) spec.set_population(static_cast<std::uint32_t>(population));
        if (generations > 0) spec.set_generations(static_cast<std::uint32_t>(generations));
        bench::Variant v{name, jobspec::ToOptimizerOptions(spec), ""};
        if (cross) v.label = std::string(optim::AlgorithmName(v.options.algorithm)) + "/" + name;
        c.variants.push_back(std::move(v));
      };
      if (variant_specs.empty()) {
        for (const auto& a : alg_names) resolve(a, nullptr, &a);
      } else if (cross) {
        for (const auto& a : alg_names) {
          for (const auto& v : variant_specs) resolve(v.name, &v.spec, &a);
        }
      } else {
        for (const auto& v : variant_specs) resolve(v.name, &v.spec, nullptr);
      }
      c.target = !std::isnan(target)                ? target
                 : c.objective->HasKnownMinimum() ? c.objective->KnownMinimum() + target_gap
                                                  : -INFINITY;
      if (threads > 1) {
        evaluators.push_back(std::make_unique<parallel::ThreadPoolEvaluator>(*c.objective, threads));
      } else {
        evaluators.push_back(std::make_unique<optim::SerialEvaluator>(*c.objective));
      }
      c.evaluator = evaluators.back().get();
      cases.push_back(std::move(c));
    }

    const auto t_start = std::chrono::steady_clock::now();
    const bench::Experiment ex =
        bench::RunExperiment(cases, static_cast<std::uint64_t>(first_seed), seeds, [&](const bench::ExperimentProgress& p) {
          const std::string label = p.variant.label.empty() ? p.variant.name : p.variant.label;
          if (const optim::GenerationReport* r = p.generation) {
            if (curves.is_open()) {
              curves << p.c.problem << ',' << label << ',' << p.seed << ',' << r->stats.generation << ','
                     << r->stats.evaluations << ',' << r->stats.best_f << ',' << r->stats.mean_f << ','
                     << r->stats.std_f << ',' << r->stats.infeasible << ',' << r->elapsed_s << '\n';
            }
            if (!quiet && p.c.problem == "quad") {
              common::DrawProgress(
                  (p.runs_done + static_cast<double>(r->stats.generation) / p.variant.options.generations) / p.total_runs,
                  label + " seed " + std::to_string(p.seed) + " gen " + std::to_string(r->stats.generation) + " best " +
                      std::to_string(r->stats.best_f));
            }
          } else if (!quiet) {
            const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
            const double eta = el / p.runs_done * (p.total_runs - p.runs_done);
            common::DrawProgress(static_cast<double>(p.runs_done) / p.total_runs,
                                 p.c.problem + " " + label + " seed " + std::to_string(p.seed) + "  ETA " +
                                     std::to_string(static_cast<int>(eta)) + " s");
          }
        });
    if (!quiet) common::EndProgress();
    const std::vector<bench::CaseRow>& rows = ex.rows;
    const std::vector<bench::SeedRun>& all_runs = ex.runs;

    if (!plot_file.empty()) {
      // Per problem, each variant's median best f across the seeds and its interquartile band.
      std::vector<report::Chart> charts;
      for (const auto& pname : problem_names) {
        std::vector<report::AlgorithmCurves> curves;
        for (const auto& r : rows) {
          if (r.problem != pname) continue;
          report::AlgorithmCurves a{r.variant, {}, r.curves};
          size_t longest = 0;
          for (const auto& c : r.curves) longest = std::max(longest, c.size());
          for (size_t g = 0; g < longest; ++g) a.x.push_back(static_cast<double>((g + 1) * r.population));
          curves.push_back(std::move(a));
        }
        charts.push_back(report::ConvergenceBandsChart(
            curves, pname + ": best f over " + std::to_string(seeds) + " seeds", "evaluations"));
      }
      report::WriteTextFile(plot_file, report::RenderSvg(charts));
    }
    if (!params_out.empty() && quad) {
      const bench::CaseRow* best = nullptr;
      for (const auto& r : rows) {
        if (r.problem == "quad" && (!best || r.stats.best < best->stats.best)) best = &r;
      }
      if (best) {
        std::ofstream out(params_out);
        out << report::ParameterFile(quad_job.space, best->stats.best_x);
      }
    }
    std::cout << (json ? bench::RowsJson(rows) + "\n" : bench::RowsTable(rows));
    if (!per_seed_file.empty()) report::WriteTextFile(per_seed_file, bench::PerSeedCsv(all_runs));
    const bool compare = !variant_specs.empty() || !summary_file.empty() || !summary_md_file.empty();
    bool have_runs = true;
    for (const auto& r : all_runs) have_runs = have_runs && r.has_best;
    if (compare && have_runs && !all_runs.empty()) {
      // Without named variants the algorithms are the variants, and are compared with each other.
      const std::vector<bench::Summary> summary =
          bench::Compare(all_runs, fail_above, reference, variant_specs.empty() && alg_names.size() > 1);
      if (!summary_file.empty()) report::WriteTextFile(summary_file, bench::SummaryCsv(summary));
      const std::string md = bench::SummaryMarkdown(summary, fail_above);
      if (!summary_md_file.empty()) report::WriteTextFile(summary_md_file, md);
      if (!json) std::printf("\n%s", md.c_str());
    }
    return 0;
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "tunebench: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "tunebench: %s\n", e.what());
    return 1;
  } catch (...) {
    std::fprintf(stderr, "tunebench: unexpected error\n");
    return 1;
  }
}
