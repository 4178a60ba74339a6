// robust_study: does tuning over drawn plants (a scenario's uncertainty { }) give gains that hold
// on plants it never flew? The job is run over seeds as written (robust) and with every
// uncertainty removed (tuned on the nominal plant alone); each tuned set then flies fresh draws,
// made with the job's tolerances and another seed, and a draw fails when the flight diverges or a
// step overshoots more than --max-overshoot. Writes the per-seed results (CSV), a summary with
// Mann-Whitney U tests (Holm over the two figures compared) and Vargha-Delaney A12 (Markdown), and
// the worst held-out flight of each variant's median set (SVG).
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <mutex>

#include "bench/experiment.h"
#include "common/guarded.h"
#include "jobspec/jobspec.h"
#include "job.pb.h"
#include "parallel/thread_pool_evaluator.h"
#include "report/plots.h"
#include "report/report.h"
#include "report/svg_plot.h"
#include "stats/stats.h"
#include "tuning/tuning_problem.h"

namespace {

struct HeldOut {
  int failures = 0, diverged = 0;
  double worst_overshoot = 0, median_overshoot = 0;
  int worst_draw = 0;
};

struct Run {
  std::string variant;
  std::uint64_t seed = 0;
  double train_f = 0;
  bool train_feasible = false;
  double wall_s = 0;
  quadsim::Params params{};
  HeldOut held;
};

HeldOut FlyHeldOut(const quadsim::Params& p, const std::vector<std::shared_ptr<const quadsim::PreparedScenario>>& draws,
                   double max_overshoot, parallel::ThreadPool& pool) {
  std::vector<quadsim::Metrics> m(draws.size());
  pool.ParallelFor(static_cast<int>(draws.size()), [&](int i) { m[static_cast<size_t>(i)] = quadsim::EvaluateOne(*draws[static_cast<size_t>(i)], p); });
  HeldOut h;
  std::vector<double> os;
  for (size_t i = 0; i < m.size(); ++i) {
    const bool diverged = m[i].status != quadsim::SimStatus::kOk;
    // A diverged flight counts as an unbounded overshoot.
    const double o = diverged ? INFINITY : m[i].max_overshoot_pct;
    os.push_back(o);
    h.diverged += diverged;
    h.failures += diverged || !(o <= max_overshoot);
    if (o > os[static_cast<size_t>(h.worst_draw)]) h.worst_draw = static_cast<int>(i);
  }
  h.worst_overshoot = *std::max_element(os.begin(), os.end());
  h.median_overshoot = stats::Median(os);
  return h;
}

std::string Fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Tune a job with uncertainty over seeds, and the same job on its nominal plant alone; fly both "
               "variants' tuned sets on fresh plant draws."};
  std::string job_file = TUNER_SOURCE_DIR "/deploy/jobs/x500-robust.textproto", out_dir = "robust-study";
  int seeds = 30, threads = 2, heldout = 200;
  std::uint64_t heldout_seed = 1011;
  double max_overshoot = 15;
  app.add_option("--job", job_file, "Job whose first scenario has an uncertainty { }")->capture_default_str();
  app.add_option("--seeds", seeds, "Seeds per variant")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--threads", threads, "Evaluation threads")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--heldout", heldout, "Fresh plant draws each tuned set flies")->capture_default_str()->check(CLI::Range(1, 1000));
  app.add_option("--heldout-seed", heldout_seed, "Seed of the fresh draws (not the job's)")->capture_default_str();
  app.add_option("--max-overshoot", max_overshoot, "A held-out draw fails above this step overshoot [%]")->capture_default_str();
  app.add_option("--out", out_dir, "Folder for per-seed.csv, summary.md and the pictures")->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  return common::Guarded("robust_study", [&] {
    const tuner::v1::JobSpec pb = jobspec::ParseJobText(jobspec::ReadFile(job_file), job_file);
    if (pb.scenario_size() == 0 || !pb.scenario(0).uncertainty().has_samples()) {
      throw std::invalid_argument(job_file + ": its first scenario has no uncertainty { samples: ... }");
    }
    tuner::v1::JobSpec nominal_pb = pb;
    for (auto& s : *nominal_pb.mutable_scenario()) s.clear_uncertainty();
    const tuning::TuningJob robust = jobspec::ToTuningJob(pb), nominal = jobspec::ToTuningJob(nominal_pb);
    const std::uint64_t train_seed = pb.scenario(0).uncertainty().has_seed() ? pb.scenario(0).uncertainty().seed() : 1;
    if (heldout_seed == train_seed) {
      throw std::invalid_argument("--heldout-seed is the job's own seed: the held-out draws would be trained on");
    }

    // The fresh draws: the job's tolerances about its nominal plant, with another seed.
    const auto& u_pb = pb.scenario(0).uncertainty();
    tuning::Uncertainty u;
    u.mass_pct = u_pb.mass_pct();
    u.inertia_pct = u_pb.inertia_pct();
    u.thrust_coeff_pct = u_pb.thrust_coeff_pct();
    u.motor_tau_pct = u_pb.motor_tau_pct();
    u.delay_periods = static_cast<int>(u_pb.delay_periods());
    u.samples = heldout;
    u.seed = heldout_seed;
    const std::vector<quadsim::Scenario> draws = tuning::DrawScenarios(nominal.scenarios[0], u);
    std::vector<std::shared_ptr<const quadsim::PreparedScenario>> prepared;
    for (const auto& d : draws) prepared.push_back(quadsim::Prepare(d));

    parallel::ThreadPool pool(threads);
    std::vector<Run> runs;
    for (const auto* job : {&robust, &nominal}) {
      const std::string name = job == &robust ? "robust" : "nominal";
      const tuning::TuningProblem problem(*job);
      parallel::ThreadPoolEvaluator evaluator(problem, threads);
      bench::Variant v;
      v.name = name;
      v.options = job->optimizer;
      std::fprintf(stderr, "%s: %d seeds of %s (%zu scenarios a candidate)\n", name.c_str(), seeds, job->name.c_str(),
                   job->scenarios.size());
      const std::vector<bench::SeedRun> sr =
          bench::RunSeeds(problem, job->name, evaluator, v, job->termination, 1, seeds, NAN);
      for (const bench::SeedRun& s : sr) {
        Run r;
        r.variant = name;
        r.seed = s.seed;
        r.train_f = s.f;
        r.train_feasible = s.feasible;
        r.wall_s = s.wall_s;
        r.params = job->space.Expand(s.best_x);
        r.held = FlyHeldOut(r.params, prepared, max_overshoot, pool);
        std::fprintf(stderr, "  %s seed %2llu: train f %.4g (%s), held-out failures %d/%d, worst overshoot %.3g %%\n",
                     name.c_str(), static_cast<unsigned long long>(r.seed), r.train_f,
                     r.train_feasible ? "feasible" : "infeasible", r.held.failures, heldout, r.held.worst_overshoot);
        runs.push_back(r);
      }
    }

    std::filesystem::create_directories(out_dir);
    {
      std::ofstream csv(out_dir + "/per-seed.csv");
      csv << "variant,seed,train_f,train_feasible,wall_s,heldout_draws,heldout_failures,heldout_diverged,"
             "heldout_worst_overshoot_pct,heldout_median_overshoot_pct\n";
      for (const Run& r : runs) {
        csv << r.variant << ',' << r.seed << ',' << Fmt("%.9g", r.train_f) << ',' << (r.train_feasible ? 1 : 0) << ','
            << Fmt("%.3f", r.wall_s) << ',' << heldout << ',' << r.held.failures << ',' << r.held.diverged << ','
            << Fmt("%.6g", r.held.worst_overshoot) << ',' << Fmt("%.6g", r.held.median_overshoot) << '\n';
      }
    }
    auto column = [&](const std::string& variant, auto get) {
      std::vector<double> v;
      for (const Run& r : runs) {
        if (r.variant == variant) v.push_back(get(r));
      }
      return v;
    };
    const auto fail_r = column("robust", [](const Run& r) { return double(r.held.failures); });
    const auto fail_n = column("nominal", [](const Run& r) { return double(r.held.failures); });
    // A diverged draw's overshoot is infinite; rank tests take it as the largest value.
    const auto os_r = column("robust", [](const Run& r) { return std::min(r.held.worst_overshoot, 1e9); });
    const auto os_n = column("nominal", [](const Run& r) { return std::min(r.held.worst_overshoot, 1e9); });
    const stats::TestResult t_fail = stats::MannWhitneyU(fail_r, fail_n), t_os = stats::MannWhitneyU(os_r, os_n);
    const std::vector<double> holm = stats::Holm({t_fail.p, t_os.p});
    auto quart = [](const std::vector<double>& v) {
      const stats::Quartiles q = stats::QuartilesOf(v);
      return Fmt("%.4g", q.median) + " [" + Fmt("%.4g", q.q1) + ", " + Fmt("%.4g", q.q3) + "]";
    };
    auto count_if = [](const std::vector<double>& v, auto pred) {
      return static_cast<int>(std::count_if(v.begin(), v.end(), pred));
    };
    std::ostringstream md;
    md << "# " << robust.name << ": tuned over drawn plants against tuned on the nominal plant\n\n"
       << "Job `" << std::filesystem::path(job_file).filename().string() << "`, " << seeds
       << " seeds per variant (seeds 1.." << seeds << "); each tuned set flies " << heldout
       << " fresh plant draws (the job's tolerances, seed " << heldout_seed
       << "); a draw fails when the flight diverges or a step overshoots more than " << max_overshoot << " %.\n\n"
       << "| variant | trained feasible | held-out failures per set, median [IQR] | sets with no failure | "
          "failures, all sets | worst held-out overshoot per set [%], median [IQR] |\n|---|---|---|---|---|---|\n";
    for (const char* v : {"robust", "nominal"}) {
      const auto f = v == std::string("robust") ? fail_r : fail_n;
      const auto o = v == std::string("robust") ? os_r : os_n;
      int feasible = 0, total = 0;
      for (const Run& r : runs) {
        if (r.variant == v) feasible += r.train_feasible;
      }
      for (double x : f) total += static_cast<int>(x);
      md << "| " << v << " | " << feasible << "/" << seeds << " | " << quart(f) << " | "
         << count_if(f, [](double x) { return x == 0; }) << "/" << seeds << " | " << total << "/" << seeds * heldout
         << " | " << quart(o) << " |\n";
    }
    md << "\nRobust against nominal, Mann-Whitney U (two-sided), Holm over the two figures; A12 < 0.5: robust "
          "tends lower (better).\n\n| figure | U | p | p (Holm) | A12 |\n|---|---|---|---|---|\n"
       << "| held-out failures | " << Fmt("%.1f", t_fail.statistic) << " | " << Fmt("%.3g", t_fail.p) << " | "
       << Fmt("%.3g", holm[0]) << " | " << Fmt("%.3f", stats::VarghaDelaneyA12(fail_r, fail_n)) << " |\n"
       << "| worst held-out overshoot | " << Fmt("%.1f", t_os.statistic) << " | " << Fmt("%.3g", t_os.p) << " | "
       << Fmt("%.3g", holm[1]) << " | " << Fmt("%.3f", stats::VarghaDelaneyA12(os_r, os_n)) << " |\n";

    // The worst held-out flight of each variant's median set (by its worst held-out overshoot).
    for (const char* v : {"robust", "nominal"}) {
      std::vector<const Run*> rs;
      for (const Run& r : runs) {
        if (r.variant == v) rs.push_back(&r);
      }
      std::sort(rs.begin(), rs.end(), [](const Run* a, const Run* b) { return a->held.worst_overshoot < b->held.worst_overshoot; });
      const Run& med = *rs[rs.size() / 2];
      const quadsim::Scenario& d = draws[static_cast<size_t>(med.held.worst_draw)];
      const quadsim::DetailedResult r = quadsim::EvaluateDetailed(*prepared[static_cast<size_t>(med.held.worst_draw)], med.params, true);
      std::vector<quadsim::TraceRow> thin;
      for (size_t k = 0; k < r.trace.size(); k += 10) thin.push_back(r.trace[k]);
      const std::string title = std::string(v) + " seed " + std::to_string(med.seed) + ", " + d.name + " (mass " +
                                Fmt("%.3f", d.plant.mass_kg) + " kg)";
      const std::string file = std::string("worst-heldout-") + v + ".svg";
      report::WriteTextFile(out_dir + "/" + file, report::TrackingErrorSvg(thin, r.steps, title));
      md << "\n" << v << ": the median set (seed " << med.seed << ") on its worst held-out draw, " << d.name
         << ": mass " << Fmt("%.3f", d.plant.mass_kg) << " kg, inertias " << Fmt("%.4f", d.plant.ixx) << ", "
         << Fmt("%.4f", d.plant.iyy) << ", " << Fmt("%.4f", d.plant.izz) << " kg m^2; "
         << (r.metrics.status == quadsim::SimStatus::kOk ? "worst step overshoot " + Fmt("%.3g", r.metrics.max_overshoot_pct) + " %"
                                                         : std::string("DIVERGED"))
         << ". ![" << v << "](" << file << ")\n";
    }
    {
      std::ofstream o(out_dir + "/summary.md");
      o << md.str();
    }
    std::cout << md.str();
    return 0;
  });
}
