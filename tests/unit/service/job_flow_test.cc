// A job's generation loop as the coordinator runs it, with no DDS and no clock: optim::Driver asks
// for each generation and decides when the job ends, the dispatcher hands its candidates to
// workers, and the workers' answers come back in a scrambled order at virtual times. Every
// termination rule (generations, evaluations, target, stall, wall clock, cancel) must end the job
// where optim::Run ends the same run in process, with the same record of every generation.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cstring>
#include <memory>
#include <random>

#include "optim/benchmarks.h"
#include "optim/run.h"
#include "service/dispatcher.h"

namespace service {
namespace {

using std::chrono::milliseconds;

struct Flow {
  optim::StopReason reason = optim::StopReason::kNone;
  std::vector<optim::GenerationReport> history;
  std::uint64_t evaluations = 0;
  optim::Member best;
};

optim::OptimizerOptions Options() {
  optim::OptimizerOptions o;
  o.population = 12;
  o.generations = 30;
  o.seed = 7;
  return o;
}

// The service's side: three workers of different sizes, answers in a shuffled order, and a virtual
// clock that moves 40 ms per generation. `cancel_at` cancels the job once that many generations
// are done (0: never), from outside, as tunectl cancel does.
Flow RunThroughService(const optim::Problem& p, optim::Termination term, int cancel_at = 0) {
  optim::Optimizer opt(Options(), p.Lower(), p.Upper());
  std::atomic<bool> cancel{false};
  term.cancel = &cancel;
  optim::Driver driver(opt, term);
  Dispatcher d(DispatchLimits{}, 1);
  for (auto [id, threads] : {std::pair<const char*, uint32_t>{"w1", 1}, {"w2", 2}, {"w3", 4}}) {
    d.Announced(id, std::string(id) + "-p", threads, 2 * threads, true);
    d.Matched(id);
  }
  d.AddJob("j", 0);
  std::mt19937 order(11);
  Dispatcher::Time now{};
  Flow out;
  for (;;) {
    const double elapsed_s = std::chrono::duration<double>(now.time_since_epoch()).count();
    out.reason = driver.Next(elapsed_s);
    if (out.reason != optim::StopReason::kNone) break;
    const std::vector<optim::Vector>& batch = driver.batch();
    std::vector<optim::Evaluation> evals(batch.size());
    d.OpenGeneration("j", static_cast<uint32_t>(opt.generation()), batch.size());
    while (!d.Complete("j")) {
      std::vector<Dispatcher::Request> rs = d.Next(now);
      if (rs.empty()) {
        ADD_FAILURE() << "pending candidates but no request";
        return out;
      }
      std::shuffle(rs.begin(), rs.end(), order);
      for (const Dispatcher::Request& r : rs) {
        const auto outcome = d.Answered(r.id, r.worker, r.worker + "-p", false, "", 0.001 * r.index.size());
        for (size_t k : outcome.accepted) evals[r.index[k]] = p.Evaluate(batch[r.index[k]]);
      }
    }
    d.CloseGeneration("j");
    now += milliseconds(40);
    out.history.push_back(driver.Tell(evals, std::chrono::duration<double>(now.time_since_epoch()).count()));
    if (cancel_at > 0 && static_cast<int>(out.history.size()) == cancel_at) cancel = true;
  }
  out.evaluations = opt.evaluations();
  if (const optim::Member* b = opt.Best()) out.best = *b;
  return out;
}

// The same run in process, through optim::Run with a serial evaluator.
optim::RunResult RunInProcess(const optim::Problem& p, const optim::Termination& term) {
  optim::Optimizer opt(Options(), p.Lower(), p.Upper());
  optim::SerialEvaluator ev(p);
  return optim::Run(opt, ev, term);
}

void ExpectSameRun(const Flow& s, const optim::RunResult& r) {
  EXPECT_EQ(s.reason, r.reason);
  EXPECT_EQ(s.evaluations, r.evaluations);
  ASSERT_EQ(s.history.size(), r.history.size());
  for (size_t g = 0; g < r.history.size(); ++g) {
    EXPECT_EQ(std::memcmp(&s.history[g].stats.best_f, &r.history[g].stats.best_f, sizeof(double)), 0) << g;
    EXPECT_EQ(std::memcmp(&s.history[g].stats.mean_f, &r.history[g].stats.mean_f, sizeof(double)), 0) << g;
    EXPECT_EQ(s.history[g].best_x, r.history[g].best_x) << g;
  }
  EXPECT_EQ(s.best.x, r.best.x);
}

TEST(JobFlow, TheGenerationBudgetEndsTheJobWhereTheInProcessRunEnds) {
  const auto p = optim::MakeBenchmark("F1", 5);
  const Flow s = RunThroughService(*p, {});
  EXPECT_EQ(s.reason, optim::StopReason::kGenerations);
  EXPECT_EQ(s.history.size(), 30u);
  ExpectSameRun(s, RunInProcess(*p, {}));
}

TEST(JobFlow, TheEvaluationBudgetStopsBeforeAGenerationThatWouldExceedIt) {
  const auto p = optim::MakeBenchmark("F9", 5);
  optim::Termination t;
  t.max_evaluations = 100;  // 12 per generation: 8 generations (96), a 9th would make 108
  const Flow s = RunThroughService(*p, t);
  EXPECT_EQ(s.reason, optim::StopReason::kEvaluations);
  EXPECT_EQ(s.evaluations, 96u);
  ExpectSameRun(s, RunInProcess(*p, t));
}

TEST(JobFlow, TheTargetEndsTheJobAtTheFirstGenerationThatReachesIt) {
  const auto p = optim::MakeBenchmark("F1", 5);
  const optim::RunResult free_run = RunInProcess(*p, {});
  optim::Termination t;
  t.target_f = free_run.history[9].stats.best_f;  // reached at generation 10 at the latest
  const Flow s = RunThroughService(*p, t);
  EXPECT_EQ(s.reason, optim::StopReason::kTarget);
  EXPECT_LE(s.history.size(), 10u);
  EXPECT_LE(s.history.back().stats.best_f, *t.target_f);
  ExpectSameRun(s, RunInProcess(*p, t));
}

TEST(JobFlow, AStalledSearchEndsAfterTheGivenGenerationsWithoutImprovement) {
  // A step function: the best stops improving early.
  const auto p = optim::MakeBenchmark("F6", 5);
  optim::Termination t;
  t.stall_generations = 3;
  const Flow s = RunThroughService(*p, t);
  EXPECT_EQ(s.reason, optim::StopReason::kStall);
  EXPECT_LT(s.history.size(), 30u);
  ExpectSameRun(s, RunInProcess(*p, t));
}

TEST(JobFlow, TheWallClockIsTheJobsOwnElapsedTime) {
  const auto p = optim::MakeBenchmark("F1", 5);
  optim::Termination t;
  t.wall_clock_s = 0.2;  // 40 ms per generation on the virtual clock: 5 generations
  const Flow s = RunThroughService(*p, t);
  EXPECT_EQ(s.reason, optim::StopReason::kWallClock);
  EXPECT_EQ(s.history.size(), 5u);
  // In process the same generations were recorded, up to where the wall clock stopped it.
  const optim::RunResult full = RunInProcess(*p, {});
  for (size_t g = 0; g < s.history.size(); ++g) {
    EXPECT_EQ(std::memcmp(&s.history[g].stats.best_f, &full.history[g].stats.best_f, sizeof(double)), 0) << g;
  }
}

TEST(JobFlow, ACancelEndsTheJobBeforeItsNextGeneration) {
  const auto p = optim::MakeBenchmark("F1", 5);
  const Flow s = RunThroughService(*p, {}, 4);
  EXPECT_EQ(s.reason, optim::StopReason::kCancelled);
  EXPECT_EQ(s.history.size(), 4u);
  EXPECT_EQ(s.evaluations, 48u);
}

TEST(JobFlow, TheDriverRefusesABatchOfTheWrongSizeAndAnInvalidBudget) {
  const auto p = optim::MakeBenchmark("F1", 5);
  optim::Optimizer opt(Options(), p->Lower(), p->Upper());
  optim::Termination bad;
  bad.max_evaluations = 0;
  EXPECT_THROW(optim::Driver(opt, bad), std::invalid_argument);
  optim::Driver driver(opt, {});
  ASSERT_EQ(driver.Next(0), optim::StopReason::kNone);
  EXPECT_TRUE(driver.open());
  EXPECT_DEATH(driver.Tell(std::vector<optim::Evaluation>(3), 0), "one score per candidate");
}

}  // namespace
}  // namespace service
