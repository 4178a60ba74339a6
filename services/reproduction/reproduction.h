// The reproduction report: the paper's claims beside what this project measures, from the raw
// per-run data that deploy/reproduce.sh keeps (one per-seed row and one convergence curve per run,
// in docs/data/repro/PLAN/EXPERIMENT/). Everything in the report is computed here from that data and
// from the model: nothing is rerun, so the report regenerates from the data alone.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "bench/experiment.h"
#include "quadsim/evaluate.h"
#include "quadsim/plant.h"
#include "reproduction/curves.h"

namespace reproduction {

// The percentage by which `ours` is below `reference` (100 (ref - ours) / ref).
double ImprovementPercent(double reference, double ours);

// One experiment's data: every run's final result and its convergence curve.
struct ExperimentData {
  std::string name;
  std::vector<bench::SeedRun> runs;
  std::vector<AlgorithmCurves> curves;
  // Each run's tuned gains (ALGORITHM-seedNN.params, the form quadsim reads), by algorithm and seed.
  std::map<std::pair<std::string, std::uint64_t>, quadsim::Params> params;
  // The controller options of the job each arm was tuned with (ARM.job.textproto); an arm without
  // one was tuned with the defaults.
  std::map<std::string, quadsim::ControllerOptions> controller;
  // The tuning space of that job, by arm (absent: the nlpid-gains preset).
  std::map<std::string, quadsim::TuningSpace> space;
};

// Reads EXPERIMENT/*.csv and EXPERIMENT/*.curves.csv under `data_dir`, one experiment per folder,
// in name order. Throws std::invalid_argument naming a file that does not parse.
std::vector<ExperimentData> ReadExperiments(const std::string& data_dir);

// Generations a run needs to come within `fraction` of `reference` (best f <= (1 + fraction) *
// reference), counting from 1; 0 when it never does.
int GenerationsToWithin(const std::vector<double>& curve, double reference, double fraction);

// Writes the report (Markdown) to `out_path` and its pictures (SVG) beside it, in `out_path`'s
// folder under img/. `plan` names the plan ("full" or "quick"), `seeds_planned` how many seeds
// of each algorithm the plan runs (an experiment with fewer is reported as incomplete).
// With `runs_csv_path`, also writes one row per run there: the run, its final result and every
// quantity the report measured by flying its gains again (a table for scripts).
void WriteReproductionReport(const std::vector<ExperimentData>& experiments, const std::string& plan,
                             int seeds_planned, const std::string& data_dir_shown, const std::string& out_path,
                             const std::string& runs_csv_path = "");

}  // namespace reproduction
