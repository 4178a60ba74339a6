#include "bench/cases.h"

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <fstream>
#include <stdexcept>

#include "common/progress.h"
#include "jobspec/jobspec.h"
#include "optim/benchmarks.h"
#include "optim/optimizer.h"
#include "parallel/thread_pool_evaluator.h"
#include "reproduction/curves.h"
#include "report/report.h"
#include "report/svg_plot.h"

namespace bench {

std::vector<NamedFields> ParseVariants(const std::vector<std::string>& args) {
  std::vector<NamedFields> out;
  for (const std::string& arg : args) {
    const size_t eq = arg.find('=');
    if (eq == std::string::npos || eq == 0) throw std::invalid_argument("--variant '" + arg + "' is not NAME=FIELDS");
    NamedFields v{arg.substr(0, eq), jobspec::ParseOptimizerText(arg.substr(eq + 1), "--variant " + arg.substr(0, eq))};
    for (const auto& other : out) {
      if (other.name == v.name) throw std::invalid_argument("--variant name '" + v.name + "' is given twice");
    }
    out.push_back(std::move(v));
  }
  return out;
}

std::unique_ptr<CaseSet> BuildCases(const CaseRequest& r) {
  auto set = std::make_unique<CaseSet>();
  set->problems = r.problems;
  if (set->problems.size() == 1 && set->problems[0] == "all") {
    set->problems.clear();
    for (const auto& b : optim::BenchmarkList()) set->problems.push_back(b.name);
  }
  std::vector<std::string> algorithms;
  for (const auto& a : r.algorithms) algorithms.push_back(optim::ParseAlgorithm(a));
  const bool cross = !r.variants.empty() && r.cross_algorithms;
  tuner::v1::OptimizerSpec quad_spec;
  if (std::find(set->problems.begin(), set->problems.end(), "quad") != set->problems.end()) {
    if (r.job_file.empty()) throw std::invalid_argument("--problem quad needs --job FILE");
    const tuner::v1::JobSpec pb = jobspec::ParseJobText(jobspec::ReadFile(r.job_file), r.job_file);
    set->quad_job = jobspec::ToTuningJob(pb);
    quad_spec = pb.optimizer();
    set->quad = std::make_unique<tuning::TuningProblem>(set->quad_job);
  }
  for (const std::string& pname : set->problems) {
    Case c;
    c.problem = pname;
    tuner::v1::OptimizerSpec base;
    if (pname == "quad") {
      c.objective = set->quad.get();
      base = quad_spec;
      c.termination = set->quad_job.termination;
    } else {
      // The dimension applies to the scalable functions F1-F13 and their shifted and rotated forms;
      // F14-F23 keep their fixed one.
      const bool sr = pname.size() > 2 && pname.compare(pname.size() - 2, 2, "sr") == 0;
      const std::string unshifted = sr ? pname.substr(0, pname.size() - 2) : pname;
      const auto list = optim::BenchmarkList();
      const auto it = std::find_if(list.begin(), list.end(), [&](const auto& b) { return b.name == unshifted; });
      set->functions.push_back(optim::MakeBenchmark(pname, it != list.end() && !it->fixed_dim ? r.dim : 0));
      c.objective = set->functions.back().get();
      base.set_population(30);  // Mirjalili et al. 2014: 30 search agents, 500 iterations
      base.set_generations(500);
    }
    auto add = [&](const std::string& name, const tuner::v1::OptimizerSpec* fields, const std::string* alg) {
      tuner::v1::OptimizerSpec spec = base;
      if (fields) spec.MergeFrom(*fields);
      if (alg) spec.set_algorithm(*alg);
      if (r.population > 0) spec.set_population(static_cast<std::uint32_t>(r.population));
      if (r.generations > 0) spec.set_generations(static_cast<std::uint32_t>(r.generations));
      Variant v{name, jobspec::ToOptimizerOptions(spec), ""};
      if (pname == "quad") jobspec::ResolveStart(set->quad_job.space, v.options);
      if (cross) v.label = v.options.algorithm + "/" + name;
      c.variants.push_back(std::move(v));
    };
    if (r.variants.empty()) {
      for (const auto& a : algorithms) add(a, nullptr, &a);
    } else if (cross) {
      for (const auto& a : algorithms) {
        for (const auto& v : r.variants) add(v.name, &v.fields, &a);
      }
    } else {
      for (const auto& v : r.variants) add(v.name, &v.fields, nullptr);
    }
    c.target = !std::isnan(r.target)                 ? r.target
               : c.objective->HasKnownMinimum() ? c.objective->KnownMinimum() + r.target_gap
                                                : -INFINITY;
    if (r.threads > 1) {
      set->evaluators.push_back(std::make_unique<parallel::ThreadPoolEvaluator>(*c.objective, r.threads));
    } else {
      set->evaluators.push_back(std::make_unique<optim::SerialEvaluator>(*c.objective));
    }
    c.evaluator = set->evaluators.back().get();
    set->cases.push_back(std::move(c));
  }
  return set;
}

std::string ConvergencePlot(const std::vector<CaseRow>& rows, const std::vector<std::string>& problems, int seeds) {
  std::vector<report::Chart> charts;
  for (const auto& pname : problems) {
    std::vector<reproduction::AlgorithmCurves> curves;
    for (const auto& r : rows) {
      if (r.problem != pname) continue;
      reproduction::AlgorithmCurves a{r.variant, {}, r.curves};
      size_t longest = 0;
      for (const auto& c : r.curves) longest = std::max(longest, c.size());
      for (size_t g = 0; g < longest; ++g) a.x.push_back(static_cast<double>((g + 1) * r.population));
      curves.push_back(std::move(a));
    }
    charts.push_back(reproduction::ConvergenceBandsChart(curves, pname + ": best f over " + std::to_string(seeds) + " seeds",
                                                   "evaluations"));
  }
  return report::RenderSvg(charts);
}

void RunAndReport(const CaseSet& set, const CaseRequest& req, const ReportRequest& out, std::ostream& os) {
  std::ofstream curves;
  if (!out.curves.empty()) {
    curves.open(out.curves);
    if (!curves) throw std::invalid_argument("cannot write '" + out.curves + "'");
    curves << CurvesCsvHeader();
  }
  const auto t_start = std::chrono::steady_clock::now();
  const Experiment ex = RunExperiment(set.cases, out.first_seed, out.seeds, [&](const ExperimentProgress& p) {
    if (const optim::GenerationReport* r = p.generation) {
      if (curves.is_open()) curves << CurvesCsvLine(p);
      // A quadcopter run takes minutes: its bar moves with every generation.
      if (!out.quiet && p.c.problem == "quad") {
        common::DrawProgress(
            (p.runs_done + static_cast<double>(r->stats.generation) / p.variant.options.generations) / p.total_runs,
            LabelOf(p.variant) + " seed " + std::to_string(p.seed) + " gen " + std::to_string(r->stats.generation) +
                " best " + std::to_string(r->stats.best_f));
      }
    } else if (!out.quiet) {
      const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
      const double eta = el / p.runs_done * (p.total_runs - p.runs_done);
      common::DrawProgress(static_cast<double>(p.runs_done) / p.total_runs,
                           p.c.problem + " " + LabelOf(p.variant) + " seed " + std::to_string(p.seed) + "  ETA " +
                               std::to_string(static_cast<int>(eta)) + " s");
    }
  });
  if (!out.quiet) common::EndProgress();
  os << (out.json ? RowsJson(ex.rows) + "\n" : RowsTable(ex.rows)) << std::flush;
  if (!out.plot.empty()) report::WriteTextFile(out.plot, ConvergencePlot(ex.rows, set.problems, out.seeds));
  if (const CaseRow* best = BestRow(ex.rows, "quad"); best && !out.best_params.empty()) {
    report::WriteTextFile(out.best_params, report::ParameterFile(set.quad_job.space, best->stats.best_x));
  }
  if (!out.per_seed.empty()) report::WriteTextFile(out.per_seed, PerSeedCsv(ex.runs));
  const bool compare = !req.variants.empty() || !out.summary_csv.empty() || !out.summary_md.empty();
  const bool have_runs =
      !ex.runs.empty() && std::all_of(ex.runs.begin(), ex.runs.end(), [](const SeedRun& r) { return r.has_best; });
  if (compare && have_runs) {
    // Without named variants the algorithms are the variants, and are compared with each other.
    const std::vector<Summary> summary =
        Compare(ex.runs, out.fail_above, out.reference, req.variants.empty() && req.algorithms.size() > 1);
    if (!out.summary_csv.empty()) report::WriteTextFile(out.summary_csv, SummaryCsv(summary));
    const std::string md = SummaryMarkdown(summary, out.fail_above);
    if (!out.summary_md.empty()) report::WriteTextFile(out.summary_md, md);
    if (!out.json) os << "\n" << md;
  }
}

}  // namespace bench
