#include "bench/experiment.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>
#include <tuple>
#include <stdexcept>

#include "common/json_writer.h"
#include "stats/stats.h"

namespace bench {
namespace {

std::string Num(double v, const char* fmt = "%.10g") {
  char buf[48];
  std::snprintf(buf, sizeof buf, fmt, v);
  return buf;
}

// p-values and A12 in a table: three significant digits, with small p in exponent form.
std::string P(double p) { return p < 1e-3 ? Num(p, "%.2e") : Num(p, "%.3f"); }

}  // namespace

std::vector<SeedRun> RunSeeds(const optim::Problem& problem, const std::string& problem_name,
                              optim::BatchEvaluator& evaluator, const Variant& variant,
                              const optim::Termination& termination, std::uint64_t first_seed, int seeds,
                              double target, const GenerationCallback& on_generation) {
  if (seeds < 1) throw std::invalid_argument("seeds must be at least 1, got " + std::to_string(seeds));
  std::vector<SeedRun> out;
  const optim::Vector lower = problem.Lower(), upper = problem.Upper();
  for (int s = 0; s < seeds; ++s) {
    optim::OptimizerOptions opt = variant.options;
    opt.seed = first_seed + static_cast<std::uint64_t>(s);
    optim::Optimizer o(opt, lower, upper);
    SeedRun run;
    run.problem = problem_name;
    run.variant = variant.name;
    run.algorithm = opt.algorithm;
    run.seed = opt.seed;
    auto observer = [&](const optim::GenerationReport& r) {
      if (run.evaluations_to_target == 0 && r.stats.best_feasible && r.stats.best_f <= target) {
        run.evaluations_to_target = r.stats.evaluations;
      }
      run.contractions += r.stats.box_contracted ? 1 : 0;
      run.expansions += r.stats.box_expanded ? 1 : 0;
      run.curve.push_back(r.stats.best_f);
      if (on_generation) on_generation(variant, opt.seed, r);
      return true;
    };
    const optim::RunResult res = optim::Run(o, evaluator, termination, observer);
    run.has_best = res.has_best;
    run.f = res.has_best ? res.best.eval.f : NAN;
    run.feasible = res.has_best && res.best.eval.Feasible();
    if (res.has_best) run.best_x = res.best.x;
    run.evaluations = res.evaluations;
    run.generations = res.generations;
    run.wall_s = res.elapsed_s;
    double frac = 0;
    int dims = 0;
    for (size_t d = 0; d < lower.size(); ++d) {
      const double full = upper[d] - lower[d];
      if (full > 0) {
        frac += (o.box().upper[d] - o.box().lower[d]) / full;
        ++dims;
      }
    }
    run.final_box_fraction = dims > 0 ? frac / dims : 1.0;
    out.push_back(std::move(run));
  }
  return out;
}

std::vector<Summary> Compare(const std::vector<SeedRun>& runs, double fail_above, const std::string& reference,
                             bool across_algorithms) {
  // Groups and variants in order of first appearance.
  std::vector<std::pair<std::string, std::string>> groups;
  std::map<std::pair<std::string, std::string>, std::vector<std::string>> variants;
  std::map<std::tuple<std::string, std::string, std::string>, std::vector<const SeedRun*>> by;
  for (const SeedRun& r : runs) {
    if (!r.has_best) {
      throw std::invalid_argument("run " + r.problem + "/" + r.variant + " seed " + std::to_string(r.seed) +
                                  " has no result to compare");
    }
    const auto g = std::make_pair(r.problem, across_algorithms ? std::string() : r.algorithm);
    if (!variants.count(g)) groups.push_back(g);
    auto& vs = variants[g];
    if (std::find(vs.begin(), vs.end(), r.variant) == vs.end()) vs.push_back(r.variant);
    by[{g.first, g.second, r.variant}].push_back(&r);
  }
  std::vector<Summary> out;
  for (const auto& g : groups) {
    const auto& vs = variants[g];
    const std::string ref = std::find(vs.begin(), vs.end(), reference) != vs.end() ? reference : vs.front();
    const auto& ref_runs = by[{g.first, g.second, ref}];
    std::vector<double> ref_f;
    for (const SeedRun* r : ref_runs) ref_f.push_back(r->f);
    std::vector<double> p_mw, p_w;
    std::vector<size_t> compared;
    for (const std::string& v : vs) {
      const auto& rs = by[{g.first, g.second, v}];
      Summary s;
      s.problem = g.first;
      s.algorithm = rs.front()->algorithm;
      s.variant = v;
      s.reference_name = ref;
      s.reference = v == ref;
      s.runs = static_cast<int>(rs.size());
      std::vector<double> f;
      for (const SeedRun* r : rs) {
        f.push_back(r->f);
        const bool above = !r->feasible || (std::isfinite(fail_above) && r->f > fail_above);
        s.above += above ? 1 : 0;
      }
      double sum = 0;
      for (double x : f) sum += x;
      s.mean = sum / f.size();
      double var = 0;
      for (double x : f) var += (x - s.mean) * (x - s.mean);
      s.std = f.size() > 1 ? std::sqrt(var / (f.size() - 1)) : 0.0;
      const stats::Quartiles q = stats::QuartilesOf(f);
      s.q1 = q.q1;
      s.median = q.median;
      s.q3 = q.q3;
      s.best = *std::min_element(f.begin(), f.end());
      s.worst = *std::max_element(f.begin(), f.end());
      if (!s.reference) {
        s.p_mann_whitney = stats::MannWhitneyU(f, ref_f).p;
        s.a12 = stats::VarghaDelaneyA12(f, ref_f);
        std::map<std::uint64_t, double> ref_by_seed;
        for (const SeedRun* r : ref_runs) ref_by_seed[r->seed] = r->f;
        std::vector<double> a, b;
        for (const SeedRun* r : rs) {
          const auto it = ref_by_seed.find(r->seed);
          if (it == ref_by_seed.end()) continue;
          a.push_back(r->f);
          b.push_back(it->second);
        }
        s.paired = static_cast<int>(a.size());
        s.p_wilcoxon = a.empty() ? 1.0 : stats::WilcoxonSignedRank(a, b).p;
        p_mw.push_back(s.p_mann_whitney);
        p_w.push_back(s.p_wilcoxon);
        compared.push_back(out.size());
      }
      out.push_back(s);
    }
    const std::vector<double> h_mw = stats::Holm(p_mw), h_w = stats::Holm(p_w);
    for (size_t k = 0; k < compared.size(); ++k) {
      out[compared[k]].p_mann_whitney_holm = h_mw[k];
      out[compared[k]].p_wilcoxon_holm = h_w[k];
    }
  }
  return out;
}

std::string LabelOf(const Variant& v) { return v.label.empty() ? v.name : v.label; }

std::string CurvesCsvHeader() {
  return "problem,algorithm,seed,generation,evaluations,best_f,mean_f,std_f,infeasible,elapsed_s\n";
}

std::string CurvesCsvLine(const ExperimentProgress& p) {
  const optim::GenerationReport& r = *p.generation;
  std::ostringstream os;
  os << p.c.problem << ',' << LabelOf(p.variant) << ',' << p.seed << ',' << r.stats.generation << ','
     << r.stats.evaluations << ',' << r.stats.best_f << ',' << r.stats.mean_f << ',' << r.stats.std_f << ','
     << r.stats.infeasible << ',' << r.elapsed_s << '\n';
  return os.str();
}

const CaseRow* BestRow(const std::vector<CaseRow>& rows, const std::string& problem) {
  const CaseRow* best = nullptr;
  for (const CaseRow& r : rows) {
    if (r.problem == problem && (!best || r.stats.best < best->stats.best)) best = &r;
  }
  return best;
}

std::string PerSeedCsv(const std::vector<SeedRun>& runs) {
  std::ostringstream os;
  os << "problem,algorithm,variant,seed,f,feasible,evaluations,generations,wall_s,evaluations_to_target,"
        "contractions,expansions,final_box_fraction\n";
  for (const SeedRun& r : runs) {
    os << r.problem << ',' << r.algorithm << ',' << r.variant << ',' << r.seed << ',' << Num(r.f, "%.17g") << ','
       << (r.feasible ? 1 : 0) << ',' << r.evaluations << ',' << r.generations << ',' << Num(r.wall_s, "%.4f")
       << ',' << r.evaluations_to_target << ',' << r.contractions << ',' << r.expansions << ','
       << Num(r.final_box_fraction, "%.6g") << '\n';
  }
  return os.str();
}

std::vector<SeedRun> ReadPerSeedCsv(const std::string& text, const std::string& origin) {
  std::istringstream in(text);
  std::string line;
  std::vector<SeedRun> out;
  std::map<std::string, size_t> col;
  int line_no = 0;
  for (; std::getline(in, line); ++line_no) {
    if (line.empty()) continue;
    std::vector<std::string> cells;
    std::stringstream ls(line);
    for (std::string cell; std::getline(ls, cell, ',');) cells.push_back(cell);
    if (!cells.empty() && cells[0] == "problem") {  // a header (each concatenated file has one)
      col.clear();
      for (size_t i = 0; i < cells.size(); ++i) col[cells[i]] = i;
      for (const char* need : {"problem", "algorithm", "variant", "seed", "f", "feasible", "evaluations",
                               "generations", "wall_s", "evaluations_to_target"}) {
        if (!col.count(need)) throw std::invalid_argument(origin + ":" + std::to_string(line_no + 1) + ": no column " + need);
      }
      continue;
    }
    const std::string where = origin + ":" + std::to_string(line_no + 1);
    if (col.empty()) throw std::invalid_argument(where + ": a row before the header");
    auto cell = [&](const char* name) -> const std::string& {
      const size_t i = col.at(name);
      if (i >= cells.size()) throw std::invalid_argument(where + ": no value for " + name);
      return cells[i];
    };
    SeedRun r;
    try {
      r.problem = cell("problem");
      r.algorithm = cell("algorithm");
      r.variant = cell("variant");
      r.seed = std::stoull(cell("seed"));
      r.f = std::stod(cell("f"));
      r.has_best = std::isfinite(r.f);
      r.feasible = cell("feasible") == "1";
      r.evaluations = std::stoull(cell("evaluations"));
      r.generations = std::stoi(cell("generations"));
      r.wall_s = std::stod(cell("wall_s"));
      r.evaluations_to_target = std::stoull(cell("evaluations_to_target"));
    } catch (const std::invalid_argument& e) {
      if (std::string(e.what()).rfind(origin, 0) == 0) throw;
      throw std::invalid_argument(where + ": a value does not parse");
    } catch (const std::out_of_range&) {
      throw std::invalid_argument(where + ": a value is out of range");
    }
    out.push_back(std::move(r));
  }
  return out;
}

std::string SummaryCsv(const std::vector<Summary>& rows) {
  std::ostringstream os;
  os << "problem,algorithm,variant,reference,runs,median,q1,q3,mean,std,best,worst,above,paired,"
        "p_mann_whitney,p_mann_whitney_holm,p_wilcoxon,p_wilcoxon_holm,a12\n";
  for (const Summary& s : rows) {
    os << s.problem << ',' << s.algorithm << ',' << s.variant << ',' << s.reference_name << ',' << s.runs << ','
       << Num(s.median) << ',' << Num(s.q1) << ',' << Num(s.q3) << ',' << Num(s.mean) << ',' << Num(s.std) << ','
       << Num(s.best) << ',' << Num(s.worst) << ',' << s.above << ',';
    if (s.reference) {
      os << ",,,,,\n";
    } else {
      os << s.paired << ',' << Num(s.p_mann_whitney) << ',' << Num(s.p_mann_whitney_holm) << ','
         << Num(s.p_wilcoxon) << ',' << Num(s.p_wilcoxon_holm) << ',' << Num(s.a12, "%.4f") << '\n';
    }
  }
  return os.str();
}

std::string SummaryMarkdown(const std::vector<Summary>& rows, double fail_above) {
  std::ostringstream os;
  const std::string above = std::isfinite(fail_above) ? "f > " + Num(fail_above, "%g") : "infeasible";
  os << "| problem | algorithm | variant | runs | median | [q1, q3] | best | worst | " << above
     << " | vs | p MWU (Holm) | p Wilcoxon (Holm) | A12 |\n";
  os << "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const Summary& s : rows) {
    os << "| " << s.problem << " | " << s.algorithm << " | " << s.variant << " | " << s.runs << " | "
       << Num(s.median, "%.4g") << " | [" << Num(s.q1, "%.4g") << ", " << Num(s.q3, "%.4g") << "] | "
       << Num(s.best, "%.4g") << " | " << Num(s.worst, "%.4g") << " | " << s.above << " | ";
    if (s.reference) {
      os << "(reference) | | | |\n";
    } else {
      os << s.reference_name << " | " << P(s.p_mann_whitney) << " (" << P(s.p_mann_whitney_holm) << ") | "
         << P(s.p_wilcoxon) << " (" << P(s.p_wilcoxon_holm) << ") | " << Num(s.a12, "%.3f") << " |\n";
    }
  }
  return os.str();
}

Experiment RunExperiment(const std::vector<Case>& cases, std::uint64_t first_seed, int seeds,
                         const ExperimentCallback& on_progress) {
  int total_runs = 0;
  for (const Case& c : cases) total_runs += static_cast<int>(c.variants.size()) * seeds;
  Experiment e;
  int runs_done = 0;
  for (const Case& c : cases) {
    for (const Variant& v : c.variants) {
      CaseRow row;
      row.problem = c.problem;
      row.variant = LabelOf(v);
      row.dim = c.objective->Dim();
      row.seeds = seeds;
      row.population = v.options.population;
      row.generations = v.options.generations;
      row.target = c.target;
      std::vector<SeedRun> runs;
      for (int s = 0; s < seeds; ++s) {
        const std::uint64_t seed = first_seed + static_cast<std::uint64_t>(s);
        GenerationCallback on_generation;
        if (on_progress) {
          on_generation = [&](const Variant&, std::uint64_t, const optim::GenerationReport& r) {
            on_progress({c, v, seed, runs_done, total_runs, &r});
          };
        }
        SeedRun run =
            RunSeeds(*c.objective, c.problem, *c.evaluator, v, c.termination, seed, 1, c.target, on_generation).front();
        ++runs_done;
        if (on_progress) on_progress({c, v, seed, runs_done, total_runs, nullptr});
        row.curves.push_back(run.curve);
        runs.push_back(run);
        e.runs.push_back(std::move(run));
      }
      row.stats = Tabulate(runs);
      e.rows.push_back(std::move(row));
    }
  }
  return e;
}

std::string RowsTable(const std::vector<CaseRow>& rows) {
  std::string out;
  char line[256];
  std::snprintf(line, sizeof line, "%-5s %-6s %4s %12s %12s %12s %12s %9s %12s %9s\n", "prob", "alg", "dim", "mean",
                "std", "median", "best", "reached", "evals->tgt", "wall [s]");
  out += line;
  for (const CaseRow& r : rows) {
    const Row& t = r.stats;
    std::snprintf(line, sizeof line, "%-5s %-6s %4d %12.5g %12.5g %12.5g %12.5g %4d/%-4d %12.0f %9.3f\n",
                  r.problem.c_str(), r.variant.c_str(), r.dim, t.mean, t.std, t.median, t.best, t.reached, r.seeds,
                  t.mean_evaluations_to_target, t.mean_wall_s);
    out += line;
  }
  return out;
}

std::string RowsJson(const std::vector<CaseRow>& rows) {
  common::JsonWriter w;
  w.BeginArray();
  for (const CaseRow& r : rows) {
    const Row& t = r.stats;
    w.BeginObject();
    w.Field("problem", r.problem).Field("algorithm", r.variant).Field("dim", r.dim);
    w.Field("seeds", r.seeds).Field("population", r.population).Field("generations", r.generations);
    w.Field("mean", t.mean).Field("std", t.std).Field("median", t.median).Field("best", t.best);
    w.Field("worst", t.worst).Field("target", r.target).Field("reached", t.reached);
    w.Field("mean_evaluations_to_target", t.mean_evaluations_to_target).Field("mean_wall_s", t.mean_wall_s);
    w.ArrayField("best_x", t.best_x);
    w.EndObject();
  }
  w.EndArray();
  return w.str();
}

Row Tabulate(const std::vector<SeedRun>& runs) {
  Row row;
  row.runs = static_cast<int>(runs.size());
  if (runs.empty()) return row;
  std::vector<double> finals;
  double evals_sum = 0, wall_sum = 0, best_seen = INFINITY;
  for (const SeedRun& r : runs) {
    finals.push_back(r.f);
    if (r.has_best && r.f < best_seen) {
      best_seen = r.f;
      row.best_x = r.best_x;
    }
    wall_sum += r.wall_s;
    if (r.evaluations_to_target > 0) {
      ++row.reached;
      evals_sum += static_cast<double>(r.evaluations_to_target);
    }
  }
  std::vector<double> sorted = finals;
  std::sort(sorted.begin(), sorted.end());
  double sum = 0;
  for (double f : finals) sum += f;
  row.mean = sum / static_cast<double>(finals.size());
  double var = 0;
  for (double f : finals) var += (f - row.mean) * (f - row.mean);
  row.std = finals.size() > 1 ? std::sqrt(var / static_cast<double>(finals.size() - 1)) : 0.0;
  row.median = sorted.size() % 2 ? sorted[sorted.size() / 2]
                                 : 0.5 * (sorted[sorted.size() / 2 - 1] + sorted[sorted.size() / 2]);
  row.best = sorted.front();
  row.worst = sorted.back();
  row.mean_evaluations_to_target = row.reached > 0 ? evals_sum / row.reached : 0;
  row.mean_wall_s = wall_sum / static_cast<double>(runs.size());
  return row;
}

}  // namespace bench
