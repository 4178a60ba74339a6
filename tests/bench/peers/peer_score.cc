// peer_score: the project's tuning problem for the peer-comparison bench (run.sh), in three forms.
//   --describe  the free vector of the job: dimension, names and bounds (JSON), for a peer that
//               declares its own search space (Optuna);
//   --serve     scores free vectors read from stdin, one per line, and answers each with
//               "f violation penalised sim_s", so that a peer's trial costs one line on a pipe
//               instead of a process start;
//   --run       the project's in-process loop (optim::Run with the thread-pool evaluator, as
//               tunebench runs it) with the simulation timed, printing the outcome as JSON.
#include <CLI/CLI.hpp>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>

#include "common/json_writer.h"
#include "optim/optimizer.h"
#include "optim/run.h"
#include "parallel/thread_pool_evaluator.h"
#include "timed_problem.h"

namespace {

int Describe(const tuning::TuningProblem& problem) {
  common::JsonWriter w;
  w.BeginObject();
  w.Field("name", problem.Name()).Field("dim", problem.Dim());
  w.ArrayField("names", problem.job().space.FreeNames());
  w.ArrayField("lower", problem.Lower()).ArrayField("upper", problem.Upper());
  w.Field("violation_penalty", peers::kViolationPenalty);
  w.EndObject();
  std::cout << w.str() << "\n";
  return 0;
}

int Serve(const peers::TimedProblem& problem) {
  const size_t dim = static_cast<size_t>(problem.Dim());
  std::string line;
  for (long line_no = 1; std::getline(std::cin, line); ++line_no) {
    if (line.empty()) break;
    std::istringstream is(line);
    optim::Vector x;
    double v;
    while (is >> v) x.push_back(v);
    if (!is.eof() || x.size() != dim) {
      std::fprintf(stderr, "peer_score: stdin line %ld: expected %zu numbers, got '%s'\n", line_no, dim,
                   line.c_str());
      return 2;
    }
    const double before = problem.sim_seconds();
    const optim::Evaluation e = problem.Evaluate(x);
    std::printf("%.17g %.17g %.17g %.9f\n", e.f, e.violation, peers::Penalised(e), problem.sim_seconds() - before);
    std::fflush(stdout);
  }
  return 0;
}

int RunInProcess(const peers::TimedProblem& problem, int threads) {
  const tuning::TuningJob& job = problem.inner().job();
  std::unique_ptr<optim::BatchEvaluator> evaluator;
  if (threads > 1) {
    evaluator = std::make_unique<parallel::ThreadPoolEvaluator>(problem, threads);
  } else {
    evaluator = std::make_unique<optim::SerialEvaluator>(problem);
  }
  optim::Optimizer opt(job.optimizer, problem.Lower(), problem.Upper());
  const auto t0 = std::chrono::steady_clock::now();
  const optim::RunResult r = optim::Run(opt, *evaluator, job.termination);
  const double run_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  common::JsonWriter w;
  w.BeginObject();
  w.Field("evaluations", static_cast<unsigned long long>(problem.evaluations()));
  w.Field("infeasible", static_cast<unsigned long long>(problem.infeasible()));
  w.Field("run_evaluations", static_cast<unsigned long long>(r.evaluations));
  w.Field("generations", r.generations).Field("run_s", run_s).Field("sim_s", problem.sim_seconds());
  w.Field("has_best", r.has_best);
  if (r.has_best) {
    w.Field("f", r.best.eval.f).Field("violation", r.best.eval.violation).Field("feasible", r.best.eval.Feasible());
    w.ArrayField("best_x", r.best.x);
  }
  w.EndObject();
  std::cout << w.str() << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"The project's tuning problem for the peer-comparison bench: describe, serve or run it."};
  std::string job_file;
  bool describe = false, serve = false, run = false;
  int threads = 1;
  app.add_option("--job", job_file, "Tuning job file (protobuf text format)")->required();
  auto* d = app.add_flag("--describe", describe, "Print the free vector's names and bounds as JSON");
  auto* s = app.add_flag("--serve", serve, "Score one free vector per stdin line");
  auto* r = app.add_flag("--run", run, "Run the job's optimiser in process and print the outcome as JSON");
  d->excludes(s)->excludes(r);
  s->excludes(r);
  app.add_option("--threads", threads, "Evaluation threads of --run")->capture_default_str()->check(CLI::PositiveNumber);
  CLI11_PARSE(app, argc, argv);
  try {
    auto problem = std::make_shared<const tuning::TuningProblem>(peers::LoadJob(job_file));
    if (describe) return Describe(*problem);
    const peers::TimedProblem timed(problem);
    if (serve) return Serve(timed);
    if (run) return RunInProcess(timed, threads);
    std::fprintf(stderr, "peer_score: give one of --describe, --serve, --run\n");
    return 2;
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "peer_score: %s\n", e.what());
    return 2;
  }
}
