// Figures the documentation publishes, recomputed and compared to the last bit. A change to the
// kernel, the controller, an optimiser or a default that moves one of them changes a published
// number: it must be meant, and the documentation updated with it. (The documented parameter
// set's flight is Evaluate.DocumentedFigureIsUnchangedToTheLastBit, a unit test.)
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "bench/experiment.h"
#include "jobspec/jobspec.h"
#include "optim/benchmarks.h"
#include "optim/run.h"
#include "parallel/thread_pool_evaluator.h"
#include "tuning/tuning_problem.h"

namespace {

std::string Source(const std::string& rel) { return std::string(TUNER_SOURCE_DIR) + "/" + rel; }

// The job's run in process, as `tunectl run` gives it (the distributed path equals it bit for
// bit: the service tests check that).
optim::RunResult RunJob(const std::string& text, int threads) {
  const tuning::TuningJob job = jobspec::ToTuningJob(jobspec::ParseJobText(text, "golden"));
  tuning::TuningProblem problem(job);
  parallel::ThreadPoolEvaluator ev(problem, threads);
  optim::Optimizer opt(job.optimizer, problem.Lower(), problem.Upper());
  optim::Termination term = job.termination;
  term.wall_clock_s = 0;
  return optim::Run(opt, ev, term);
}

// README: `tunectl run deploy/jobs/quick.textproto --workers 2` ends with best f = 25.0499102.
TEST(Golden, TheQuickJobsBestF) {
  const optim::RunResult r = RunJob(jobspec::ReadFile(Source("deploy/jobs/quick.textproto")), 2);
  ASSERT_TRUE(r.has_best);
  std::printf("quick job: best f %.17g after %llu evaluations\n", r.best.eval.f,
              static_cast<unsigned long long>(r.evaluations));
  EXPECT_EQ(r.best.eval.f, 25.049910223909066);
  EXPECT_EQ(r.evaluations, 600u);
}

// README and docs/optimizers.md: Case 1 by DGWOA at Table 6's budget with the paper's objective
// and its literal contraction rule, f = 61.53431952222374.
TEST(Golden, TheTable6HelicalDgwoaJobWithTheLiteralContraction) {
  std::string text = jobspec::ReadFile(Source("tests/bench/jobs/helical-dgwoa-paper.textproto"));
  const std::string opt = "optimizer { algorithm: \"dgwoa\" population: 50 generations: 200 seed: 1 }";
  const size_t at = text.find(opt);
  ASSERT_NE(at, std::string::npos);
  text.replace(at, opt.size(),
               "optimizer { algorithm: \"dgwoa\" population: 50 generations: 200 seed: 1 contraction: \"literal\" }");
  const optim::RunResult r = RunJob(text, 2);
  ASSERT_TRUE(r.has_best);
  std::printf("Table 6 helical DGWOA, literal contraction: best f %.17g\n", r.best.eval.f);
  EXPECT_EQ(r.best.eval.f, 61.53431952222374);
  EXPECT_EQ(r.evaluations, 10000u);
}

// docs/optimizers.md's F1-F23 table (docs/data/benchmarks-f1-f23.json): the best, median and worst
// final f over seeds 1-30 at Mirjalili's protocol (30 agents, 500 iterations), for a unimodal, two
// multimodal and two fixed-dimension functions and every algorithm.
TEST(Golden, TheBenchmarkTablesRows) {
  std::ifstream in(Source("docs/data/benchmarks-f1-f23.json"));
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string json = ss.str();
  ASSERT_FALSE(json.empty());
  // The documented row's field, read from the JSON text (one object per problem and algorithm).
  auto field = [&](const std::string& problem, const std::string& alg, const std::string& key) {
    const std::string head = "{\"problem\":\"" + problem + "\",\"algorithm\":\"" + alg + "\"";
    const size_t row = json.find(head);
    EXPECT_NE(row, std::string::npos) << head;
    const size_t k = json.find("\"" + key + "\":", row);
    return std::strtod(json.c_str() + k + key.size() + 3, nullptr);
  };
  for (const char* problem : {"F1", "F9", "F10", "F15", "F21"}) {
    const auto list = optim::BenchmarkList();
    const auto it = std::find_if(list.begin(), list.end(), [&](const auto& b) { return b.name == problem; });
    ASSERT_NE(it, list.end());
    const auto fn = optim::MakeBenchmark(problem, it->fixed_dim ? 0 : 30);
    optim::SerialEvaluator ev(*fn);
    for (const char* alg : {"dgwoa", "gwo", "pso"}) {
      SCOPED_TRACE(std::string(problem) + " " + alg);
      // As tunebench resolves it: the job file's optimiser defaults, 30 agents, 500 iterations.
      tuner::v1::OptimizerSpec spec;
      spec.set_algorithm(alg);
      spec.set_population(30);
      spec.set_generations(500);
      const bench::Variant v{alg, jobspec::ToOptimizerOptions(spec), ""};
      const auto runs = bench::RunSeeds(*fn, problem, ev, v, optim::Termination{}, 1, 30, -INFINITY);
      std::vector<double> f;
      for (const auto& r : runs) f.push_back(r.f);
      std::sort(f.begin(), f.end());
      EXPECT_EQ(f.front(), field(problem, alg, "best"));
      EXPECT_EQ(0.5 * (f[14] + f[15]), field(problem, alg, "median"));
      EXPECT_EQ(f.back(), field(problem, alg, "worst"));
    }
  }
}

}  // namespace
