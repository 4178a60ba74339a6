// The contract every registered algorithm keeps (optim/registry.h), run for each of them: an
// algorithm added to the registry is held to it without a line of test of its own. What only one
// algorithm does (DGWOA's schedules and weights, PSO's velocities) is tested in optimizer_test.cc.
#include <gtest/gtest.h>

#include <cmath>

#include "../test_util.h"
#include "checkpoint/checkpoint.h"
#include "optim/benchmarks.h"
#include "optim/registry.h"
#include "optim/run.h"
#include "parallel/thread_pool_evaluator.h"
#include "runs.h"

namespace optim {
namespace {

using testing::Constrained;
using testing::History;
using testing::Options;
using testing::RunAndRecord;
using testutil::ErrorOf;

std::vector<std::string> RegisteredNames() {
  std::vector<std::string> names;
  for (const AlgorithmInfo& a : Algorithms()) names.push_back(a.name);
  return names;
}

class AlgorithmContract : public ::testing::TestWithParam<std::string> {
 protected:
  OptimizerOptions Opts(std::uint64_t seed = 1, int pop = 20, int gens = 30) const {
    return Options(GetParam(), seed, std::max(pop, FindAlgorithm(GetParam()).min_population), gens);
  }
};

TEST_P(AlgorithmContract, TheSameSeedGivesTheSameRunAndAnotherSeedAnother) {
  auto f = MakeBenchmark("F10", 10);
  SerialEvaluator ev(*f);
  Optimizer o1(Opts(7), f->Lower(), f->Upper()), o2(Opts(7), f->Lower(), f->Upper()), o3(Opts(8), f->Lower(), f->Upper());
  const History h1 = RunAndRecord(o1, ev), h2 = RunAndRecord(o2, ev), h3 = RunAndRecord(o3, ev);
  EXPECT_TRUE(h1 == h2);
  EXPECT_FALSE(h1 == h3);
}

TEST_P(AlgorithmContract, SerialAndThreadedEvaluationGiveTheSameRun) {
  auto f = MakeBenchmark("F9", 12);
  SerialEvaluator serial(*f);
  parallel::ThreadPoolEvaluator threaded(*f, 3);
  Optimizer o1(Opts(5), f->Lower(), f->Upper()), o2(Opts(5), f->Lower(), f->Upper());
  EXPECT_TRUE(RunAndRecord(o1, serial) == RunAndRecord(o2, threaded));
}

TEST_P(AlgorithmContract, AskBeforeTellGivesTheSameBatchAndOutOfTurnCallsAreRefused) {
  Constrained c;
  SerialEvaluator ev(c);
  Optimizer o(Opts(2, 6, 3), c.Lower(), c.Upper());
  EXPECT_NE(ErrorOf([&] { o.Tell({}); }).find("without a pending Ask"), std::string::npos);
  const std::vector<Vector> first = o.Ask();
  EXPECT_EQ(o.Ask(), first);
  EXPECT_NE(ErrorOf([&] { o.Tell(std::vector<Evaluation>(first.size() + 1)); }).find("evaluations for a batch of"),
            std::string::npos);
  while (!o.Finished()) o.Tell(ev.Evaluate(o.Ask()));
  EXPECT_EQ(o.generation(), 3);
  EXPECT_EQ(o.evaluations(), 3u * first.size());
  EXPECT_NE(ErrorOf([&] { o.Ask(); }).find("has finished its 3 generations"), std::string::npos);
}

// Under every contraction rule: the candidates stay in the box the generation was proposed in, and
// a run saved after 9 generations (between Ask and Tell, or after Tell), written to bytes and
// restored into a new optimiser continues bit for bit.
TEST_P(AlgorithmContract, EveryContractionRuleKeepsTheBoxAndResumesBitForBit) {
  Constrained c;
  for (auto rule : {ContractionOptions::Rule::kGuarded, ContractionOptions::Rule::kLiteral, ContractionOptions::Rule::kOff}) {
    OptimizerOptions o = Opts(11);
    o.contraction.rule = rule;
    SerialEvaluator ev(c);
    Optimizer whole(o, c.Lower(), c.Upper());
    History full;
    while (!whole.Finished()) {
      const Box box = whole.box();
      const std::vector<Vector> batch = whole.Ask();
      for (const Vector& x : batch) {
        for (int d = 0; d < c.Dim(); ++d) {
          ASSERT_GE(x[d], box.lower[d]) << ContractionName(rule);
          ASSERT_LE(x[d], box.upper[d]) << ContractionName(rule);
        }
      }
      full.batches.push_back(batch);
      whole.Tell(ev.Evaluate(batch));
      full.best.push_back(whole.Best()->eval.f);
    }
    EXPECT_TRUE(whole.Best()->eval.Feasible()) << ContractionName(rule);
    for (bool mid_generation : {false, true}) {
      Optimizer first(o, c.Lower(), c.Upper());
      History part = RunAndRecord(first, ev, 9);
      if (mid_generation) first.Ask();
      const std::string bytes = checkpoint::EncodeState(first.Save());
      Optimizer resumed(o, c.Lower(), c.Upper());
      resumed.Restore(checkpoint::DecodeState(bytes));
      const History rest = RunAndRecord(resumed, ev);
      part.batches.insert(part.batches.end(), rest.batches.begin(), rest.batches.end());
      part.best.insert(part.best.end(), rest.best.begin(), rest.best.end());
      EXPECT_TRUE(part == full) << ContractionName(rule) << " mid " << mid_generation;
    }
  }
}

// A checkpoint that does not fit is refused with a reason, never run out of bounds; the one that
// fits continues the run.
TEST_P(AlgorithmContract, RestoreRefusesAStateThatDoesNotFit) {
  Constrained c;
  SerialEvaluator ev(c);
  const OptimizerOptions o = Opts(3, 6, 20);
  Optimizer saved(o, c.Lower(), c.Upper());
  RunAndRecord(saved, ev, 4);
  const OptimizerState good = saved.Save();
  using Edit = void (*)(OptimizerState&);
  const std::pair<const char*, Edit> edits[] = {
      {"leaders", [](OptimizerState& s) { s.leaders.pop_back(); }},
      {"leaders", [](OptimizerState& s) { s.leaders.front().x.pop_back(); }},
      {"positions", [](OptimizerState& s) { s.positions.back().push_back(0); }},
      {"positions", [](OptimizerState& s) { s.positions.pop_back(); }},
      {"box", [](OptimizerState& s) { s.box.upper[1] = 6; }},
      {"box", [](OptimizerState& s) { std::swap(s.box.lower[0], s.box.upper[0]); }},
      {"generation", [](OptimizerState& s) { s.generation = -2; }},
      {"last improvement", [](OptimizerState& s) { s.last_improvement_generation = s.generation + 1; }},
      {"leaders outside the bounds", [](OptimizerState& s) { s.leaders[0].x[2] = 5.5; }},
      {"positions outside the bounds", [](OptimizerState& s) { s.positions[1][0] = NAN; }},
      {"unreadable generator state", [](OptimizerState& s) { s.rng = "12 34"; }},
  };
  for (const auto& [what, edit] : edits) {
    OptimizerState bad = good;
    edit(bad);
    Optimizer target(o, c.Lower(), c.Upper());
    const std::string err = ErrorOf([&] { target.Restore(bad); });
    EXPECT_NE(err.find(what), std::string::npos) << what << " -> '" << err << "'";
  }
  Optimizer fits(o, c.Lower(), c.Upper());
  fits.Restore(good);
  EXPECT_TRUE(RunAndRecord(fits, ev) == RunAndRecord(saved, ev));
}

TEST_P(AlgorithmContract, ZeroGenerationsIsACleanNoOp) {
  auto f = MakeBenchmark("F1", 4);
  Optimizer o(Opts(1, 10, 0), f->Lower(), f->Upper());
  SerialEvaluator ev(*f);
  const RunResult r = optim::Run(o, ev, Termination{});
  EXPECT_EQ(r.reason, StopReason::kGenerations);
  EXPECT_EQ(r.evaluations, 0u);
  EXPECT_FALSE(r.has_best);
  EXPECT_TRUE(r.history.empty());
}

TEST_P(AlgorithmContract, UnsuitableInputIsRefusedNamingTheValue) {
  const int min_pop = FindAlgorithm(GetParam()).min_population;
  const std::string small = ErrorOf([&] { Optimizer(Options(GetParam(), 1, min_pop - 1), {0, 0}, {1, 1}); });
  EXPECT_NE(small.find("optimizer.population must be at least " + std::to_string(min_pop) + " for " + GetParam()),
            std::string::npos)
      << small;
  EXPECT_NE(small.find("got " + std::to_string(min_pop - 1)), std::string::npos) << small;
  EXPECT_NE(ErrorOf([&] { Optimizer(Opts(), {0, 2}, {1, 1}); }).find("lower bound 2"), std::string::npos);
  EXPECT_NE(ErrorOf([&] { Optimizer(Opts(), {0, NAN}, {1, 1}); }).find("nan"), std::string::npos);
  EXPECT_NE(ErrorOf([&] { Optimizer(Opts(), {0}, {1, 1}); }).find("1 entries, upper bounds 2"), std::string::npos);
  EXPECT_NE(ErrorOf([&] { Optimizer(Opts(), {}, {}); }).find("no dimensions"), std::string::npos);
  OptimizerOptions negative = Opts();
  negative.generations = -1;
  EXPECT_NE(ErrorOf([&] { Optimizer(negative, {0}, {1}); }).find("generations must be >= 0, got -1"), std::string::npos);
}

// Mirjalili et al. 2014's protocol (30 agents, 500 iterations), the benchmark default budget.
TEST_P(AlgorithmContract, SolvesTheThirtyDimensionalSphere) {
  auto f = MakeBenchmark("F1");
  SerialEvaluator ev(*f);
  Optimizer o(Opts(1, 30, 500), f->Lower(), f->Upper());
  EXPECT_LT(optim::Run(o, ev, Termination{}).best.eval.f, 1e-3);
}

// The epsilon level lets early generations rank small violations as feasible; the run still ends
// under the plain rules, on a feasible best.
TEST_P(AlgorithmContract, AnEpsilonRunOfAConstrainedProblemEndsFeasible) {
  Constrained c;
  SerialEvaluator se(c);
  OptimizerOptions o = Opts(5);
  o.epsilon.start = 0.5;
  Optimizer opt(o, c.Lower(), c.Upper());
  RunAndRecord(opt, se);
  EXPECT_TRUE(opt.Best()->eval.Feasible());
}

// A warm start: generation 0 is the start itself and members spread around it by at most the
// stated fraction of each width, inside the bounds; a start of the wrong size or out of range is
// refused naming it; the run is as deterministic as a cold one, and finds at least the start.
TEST_P(AlgorithmContract, AWarmStartSeedsGenerationZeroAroundTheStart) {
  Constrained c;
  SerialEvaluator ev(c);
  OptimizerOptions o = Opts(9);
  o.start = {-4.9, 0.2, 3.0};
  o.start_spread = 0.05;
  Optimizer warm(o, c.Lower(), c.Upper());
  const std::vector<Vector> first = warm.Ask();
  EXPECT_EQ(first[0], o.start);
  for (const Vector& x : first) {
    for (int d = 0; d < c.Dim(); ++d) {
      EXPECT_LE(std::abs(x[d] - o.start[d]), 0.05 * 10 + 1e-12) << d;
      EXPECT_GE(x[d], c.Lower()[d]);
    }
  }
  warm.Tell(ev.Evaluate(first));
  Optimizer again(o, c.Lower(), c.Upper());
  const History a = RunAndRecord(warm, ev), b = (again.Ask(), again.Tell(ev.Evaluate(again.Ask())), RunAndRecord(again, ev));
  EXPECT_TRUE(a == b);
  EXPECT_TRUE(Better(warm.Best()->eval, c.Evaluate(o.start)) || warm.Best()->eval.f == c.Evaluate(o.start).f);
  OptimizerOptions wrong = o;
  wrong.start = {0, 0};
  EXPECT_NE(ErrorOf([&] { Optimizer(wrong, c.Lower(), c.Upper()); }).find("optimizer.start has 2 values for 3"),
            std::string::npos);
  wrong.start = {0, 7, 0};
  EXPECT_NE(ErrorOf([&] { Optimizer(wrong, c.Lower(), c.Upper()); }).find("optimizer.start[1] = 7 lies outside"),
            std::string::npos);
  wrong = o;
  wrong.start_spread = 0;
  EXPECT_NE(ErrorOf([&] { wrong.Validate(); }).find("optimizer.start_spread must lie in (0, 1]"), std::string::npos);
}

INSTANTIATE_TEST_SUITE_P(Registered, AlgorithmContract, ::testing::ValuesIn(RegisteredNames()),
                         [](const ::testing::TestParamInfo<std::string>& p) { return p.param; });

TEST(Registry, ListsTheAlgorithmsWithTheDefaultFirstAndRefusesUnknownNames) {
  ASSERT_FALSE(Algorithms().empty());
  EXPECT_EQ(Algorithms().front().name, OptimizerOptions{}.algorithm);
  EXPECT_EQ(RegisteredNames(), (std::vector<std::string>{"dgwoa", "gwo", "pso", "cmaes"}));
  for (const AlgorithmInfo& a : Algorithms()) {
    EXPECT_EQ(MakeAlgorithm(Options(a.name, 1, a.min_population), {0}, {1})->options().algorithm, a.name);
    EXPECT_FALSE(a.summary.empty()) << a.name;
  }
  EXPECT_EQ(ErrorOf([] { FindAlgorithm("abc"); }),
            "optimizer.algorithm 'abc' is unknown; expected dgwoa, gwo, pso or cmaes");
}

}  // namespace
}  // namespace optim
