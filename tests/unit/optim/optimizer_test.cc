#include "optim/optimizer.h"
#include "optim/dgwoa.h"
#include "optim/gwo.h"
#include "optim/pso.h"

#include <gtest/gtest.h>

#include <random>

#include "../test_util.h"

#include <cmath>
#include <cstring>

#include "checkpoint/checkpoint.h"
#include "jobspec/jobspec.h"
#include "optim/benchmarks.h"
#include "optim/run.h"
#include "runs.h"

namespace optim {
namespace {

using testing::Constrained;
using testing::History;
using testing::Options;
using testing::RunAndRecord;

const char* const kAll[] = {"gwo", "dgwoa", "pso"};

TEST(Optimizer, SameInitialPopulationForAllAlgorithms) {
  auto f = MakeBenchmark("F1", 5);
  Optimizer g(Options("gwo", 3), f->Lower(), f->Upper());
  Optimizer d(Options("dgwoa", 3), f->Lower(), f->Upper());
  Optimizer p(Options("pso", 3), f->Lower(), f->Upper());
  EXPECT_EQ(g.Ask(), d.Ask());
  EXPECT_EQ(g.Ask(), p.Ask());
}

// Every reading of an algorithm that one of its own options selects, for the determinism and
// restore tests (the contraction rules, which every algorithm shares, are in the contract test).
std::vector<std::pair<std::string, OptimizerOptions>> OptionVariants(const std::string& a, std::uint64_t seed) {
  std::vector<std::pair<std::string, OptimizerOptions>> out;
  if (a == "dgwoa") {
    for (auto sched : {DgwoaOptions::Schedule::kLinear, DgwoaOptions::Schedule::kLogLeaderMu}) {
      OptimizerOptions o = Options(a, seed);
      o.dgwoa.schedule = sched;
      out.emplace_back(std::string("schedule ") + ScheduleName(sched), o);
    }
    OptimizerOptions o = Options(a, seed);
    o.dgwoa.weights = DgwoaOptions::Weights::kFixed;
    out.emplace_back("fixed weights", o);
  }
  if (a == "pso") {
    OptimizerOptions o = Options(a, seed);
    o.pso.velocity_limit = PsoOptions::VelocityLimit::kRangeFraction;
    o.pso.v_max_fraction = 0.2;
    out.emplace_back("range velocity limit", o);
  }
  return out;
}

TEST(Optimizer, EveryOptionVariantIsDeterministic) {
  Constrained c;
  for (const std::string a : kAll) {
    for (const auto& [name, o] : OptionVariants(a, 13)) {
      SerialEvaluator ev(c);
      Optimizer o1(o, c.Lower(), c.Upper()), o2(o, c.Lower(), c.Upper());
      OptimizerOptions other = o;
      other.seed = 14;
      Optimizer o3(other, c.Lower(), c.Upper());
      const History h1 = RunAndRecord(o1, ev), h2 = RunAndRecord(o2, ev), h3 = RunAndRecord(o3, ev);
      EXPECT_TRUE(h1 == h2) << a << " " << name;
      EXPECT_FALSE(h1 == h3) << a << " " << name;
    }
  }
}

TEST(Optimizer, SaveAtGenerationKAndRestoreThroughBytesContinuesIdentically) {
  Constrained c;
  for (const std::string a : kAll) {
    for (const auto& [name, o] : OptionVariants(a, 11)) {
      for (bool mid_generation : {false, true}) {
        SerialEvaluator ev(c);
        Optimizer whole(o, c.Lower(), c.Upper());
        const History full = RunAndRecord(whole, ev);

        Optimizer first(o, c.Lower(), c.Upper());
        History part = RunAndRecord(first, ev, 9);
        if (mid_generation) first.Ask();  // saved between Ask and Tell
        const std::string bytes = checkpoint::EncodeState(first.Save());
        Optimizer resumed(o, c.Lower(), c.Upper());
        resumed.Restore(checkpoint::DecodeState(bytes));
        const History rest = RunAndRecord(resumed, ev);
        part.batches.insert(part.batches.end(), rest.batches.begin(), rest.batches.end());
        part.best.insert(part.best.end(), rest.best.begin(), rest.best.end());
        EXPECT_TRUE(part == full) << a << " " << name << " mid " << mid_generation;
      }
    }
  }
}

// A checkpoint that does not fit the optimiser is refused with a reason, never run: before,
// a PSO state without velocities or personal bests, or a wolves' state with fewer than three
// leaders, was indexed out of bounds by the next Ask, and a leader outside the bounds moved the
// box off them when it contracted (found by tests/fuzz, regressions/optimizer_state/).
TEST(Optimizer, RestoreRefusesAStateOfTheWrongShape) {
  Constrained c;
  for (const std::string a : kAll) {
    const OptimizerOptions o = Options(a, 3, 6, 20);
    SerialEvaluator ev(c);
    Optimizer saved(o, c.Lower(), c.Upper());
    RunAndRecord(saved, ev, 4);
    const OptimizerState good = saved.Save();
    using Edit = void (*)(OptimizerState&);
    // The shapes only one algorithm keeps (the contract test has those every algorithm keeps).
    std::vector<std::pair<const char*, Edit>> edits;
    if (a == "pso") {
      edits.push_back({"velocities", [](OptimizerState& s) { s.velocities.clear(); }});
      edits.push_back({"personal bests", [](OptimizerState& s) { s.pbest.pop_back(); }});
      edits.push_back({"personal bests", [](OptimizerState& s) { s.pbest[2].x.clear(); }});
      edits.push_back({"velocities that are not finite", [](OptimizerState& s) { s.velocities[0][1] = INFINITY; }});
    } else {
      edits.push_back({"leaders", [](OptimizerState& s) { s.leaders.push_back(s.leaders.front()); }});
    }
    for (const auto& [what, edit] : edits) {
      OptimizerState bad = good;
      edit(bad);
      Optimizer target(o, c.Lower(), c.Upper());
      const std::string err = testutil::ErrorOf([&] { target.Restore(bad); });
      EXPECT_NE(err.find(what), std::string::npos) << a << ": " << what << " -> '" << err << "'";
    }
    Optimizer fits(o, c.Lower(), c.Upper());
    fits.Restore(good);
    EXPECT_TRUE(RunAndRecord(fits, ev) == RunAndRecord(saved, ev)) << a;
  }
}

// Feasibility decided by the test between generations: feasible everywhere (f = distance to
// (3, 3)), infeasible everywhere, or failed everywhere.
class Switchable : public Problem {
 public:
  enum Mode { kFeasible, kInfeasible, kFailed };
  explicit Switchable(const Mode* mode) : mode_(mode) {}
  std::string Name() const override { return "switchable"; }
  int Dim() const override { return 2; }
  Vector Lower() const override { return {0, 0}; }
  Vector Upper() const override { return {10, 10}; }
  Evaluation Evaluate(const Vector& x) const override {
    Evaluation e{std::hypot(x[0] - 3, x[1] - 3), 0, EvalStatus::kOk};
    if (*mode_ == kInfeasible) {
      e.violation = 1;
      e.status = EvalStatus::kInfeasible;
    } else if (*mode_ == kFailed) {
      e.status = EvalStatus::kFailed;
    }
    return e;
  }

 private:
  const Mode* mode_;
};

double Width(const Optimizer& o, int d) { return o.box().upper[d] - o.box().lower[d]; }

TEST(Optimizer, GuardedContractionSkipsTheInitialBatchAndFailuresAndReExpands) {
  Switchable::Mode mode = Switchable::kInfeasible;
  Switchable p(&mode);
  SerialEvaluator ev(p);
  OptimizerOptions guarded = Options("dgwoa", 1, 10, 50);
  guarded.contraction.rule = ContractionOptions::Rule::kGuarded;
  guarded.contraction.warmup = 0;  // the warm-up has its own test
  {
    // An all-infeasible initial batch does not contract, nor does a generation around an
    // infeasible alpha.
    Optimizer o(guarded, p.Lower(), p.Upper());
    EXPECT_FALSE(o.Tell(ev.Evaluate(o.Ask())).box_contracted);
    EXPECT_FALSE(o.Tell(ev.Evaluate(o.Ask())).box_contracted);
    EXPECT_EQ(Width(o, 0), 10.0);
    OptimizerOptions literal = guarded;
    literal.contraction.rule = ContractionOptions::Rule::kLiteral;
    Optimizer l(literal, p.Lower(), p.Upper());
    EXPECT_TRUE(l.Tell(ev.Evaluate(l.Ask())).box_contracted);  // the paper's rule fires at once
  }
  // A feasible start, then two infeasible generations: contract twice around the feasible alpha.
  mode = Switchable::kFeasible;
  Optimizer o(guarded, p.Lower(), p.Upper());
  o.Tell(ev.Evaluate(o.Ask()));
  mode = Switchable::kInfeasible;
  EXPECT_TRUE(o.Tell(ev.Evaluate(o.Ask())).box_contracted);
  EXPECT_TRUE(o.Tell(ev.Evaluate(o.Ask())).box_contracted);
  EXPECT_NEAR(Width(o, 0), 6.4, 1e-12);
  // Failed evaluations are not counted: nothing changes.
  mode = Switchable::kFailed;
  const GenerationStats failed = o.Tell(ev.Evaluate(o.Ask()));
  EXPECT_FALSE(failed.box_contracted);
  EXPECT_NEAR(Width(o, 0), 6.4, 1e-12);
  // Feasible generations grow the box by 1 / 0.8 each, up to the original bounds.
  mode = Switchable::kFeasible;
  EXPECT_TRUE(o.Tell(ev.Evaluate(o.Ask())).box_expanded);
  EXPECT_NEAR(Width(o, 0), 8.0, 1e-12);
  o.Tell(ev.Evaluate(o.Ask()));
  EXPECT_NEAR(Width(o, 0), 10.0, 1e-12);
  EXPECT_EQ(o.box().lower, p.Lower());
  EXPECT_EQ(o.box().upper, p.Upper());
  EXPECT_FALSE(o.Tell(ev.Evaluate(o.Ask())).box_expanded);  // nothing left to grow
}

TEST(Optimizer, GuardedContractionReCentresADimensionWhereAlphaSitsOnAContractedEdge) {
  Switchable::Mode mode = Switchable::kFeasible;
  Switchable p(&mode);
  OptimizerOptions o = Options("gwo", 1, 4, 50);
  o.contraction.expand_below = 0;  // isolate the edge rule from the expansion rule
  o.contraction.warmup = 0;
  Optimizer opt(o, p.Lower(), p.Upper());
  OptimizerState s = opt.Save();
  s.generation = 5;
  s.evaluations = 20;
  s.box = Box{{2, 2}, {6, 6}};
  s.leaders = {{{2, 4}, {1, 0, EvalStatus::kOk}}, {{3, 4}, {2, 0, EvalStatus::kOk}}, {{4, 4}, {3, 0, EvalStatus::kOk}}};
  s.positions = {{3, 3}, {4, 4}, {5, 5}, {5, 4}};
  s.awaiting_results = true;
  opt.Restore(s);
  // Worse than every leader, one of four infeasible (above expand_below = 0): only the edge rule.
  std::vector<Evaluation> evals(4, Evaluation{9, 0, EvalStatus::kOk});
  evals[3] = Evaluation{9, 1, EvalStatus::kInfeasible};
  const GenerationStats st = opt.Tell(evals);
  EXPECT_FALSE(st.box_contracted);
  EXPECT_TRUE(st.box_expanded);
  EXPECT_DOUBLE_EQ(opt.box().lower[0], 0.0);  // [2 - 2, 2 + 2], alpha at its centre
  EXPECT_DOUBLE_EQ(opt.box().upper[0], 4.0);
  EXPECT_DOUBLE_EQ(opt.box().lower[1], 2.0);  // alpha inside: untouched
  EXPECT_DOUBLE_EQ(opt.box().upper[1], 6.0);
}

TEST(Optimizer, GuardedContractionDoesNotCountTheWarmUp) {
  Switchable::Mode mode = Switchable::kFeasible;
  Switchable p(&mode);
  SerialEvaluator ev(p);
  OptimizerOptions o = Options("gwo", 1, 10, 12);
  o.contraction.warmup = 0.5;  // batch g counts once (g - 1) / 10 >= 0.5, i.e. from g = 6
  Optimizer opt(o, p.Lower(), p.Upper());
  opt.Tell(ev.Evaluate(opt.Ask()));
  mode = Switchable::kInfeasible;
  for (int g = 1; g < 12; ++g) {
    EXPECT_EQ(opt.Tell(ev.Evaluate(opt.Ask())).box_contracted, g >= 6) << "batch " << g;
  }
  o.contraction.warmup = 1.5;
  EXPECT_NE(testutil::ErrorOf([&] { o.Validate(); }).find("contraction_warmup must lie in [0, 1], got 1.5"),
            std::string::npos);
}

TEST(Optimizer, ContractionOffKeepsTheBounds) {
  Switchable::Mode mode = Switchable::kFeasible;
  Switchable p(&mode);
  SerialEvaluator ev(p);
  OptimizerOptions o = Options("pso", 1, 10, 20);
  o.contraction.rule = ContractionOptions::Rule::kOff;
  Optimizer opt(o, p.Lower(), p.Upper());
  opt.Tell(ev.Evaluate(opt.Ask()));
  mode = Switchable::kInfeasible;
  for (int g = 0; g < 5; ++g) EXPECT_FALSE(opt.Tell(ev.Evaluate(opt.Ask())).box_contracted);
  EXPECT_EQ(opt.box().lower, p.Lower());
}

TEST(Optimizer, LeaderMuScheduleGivesOneFactorPerLeader) {
  auto f = MakeBenchmark("F10", 6);
  SerialEvaluator ev(*f);
  OptimizerOptions o = Options("dgwoa", 2, 10, 12);
  o.dgwoa.schedule = DgwoaOptions::Schedule::kLogLeaderMu;
  Dgwoa opt(o, f->Lower(), f->Upper());
  for (int g = 1; g < 12; ++g) {
    opt.Tell(ev.Evaluate(opt.Ask()));
    const auto mu = opt.LeaderMu();
    const auto a = opt.LeaderConvergenceFactors(g);
    const double p = (g - 1) / 10.0;  // T / T_max with T_max = 12 - 2
    for (int l = 0; l < 3; ++l) {
      EXPECT_GE(mu[l], 0.0);
      EXPECT_LT(mu[l], 1.0);
      EXPECT_DOUBLE_EQ(a[l], 2.0 * (1.0 - std::log(1.0 + mu[l] * p))) << "g " << g << " leader " << l;
      EXPECT_GT(a[l], 2.0 * (1.0 - std::log(2.0)) - 1e-12);  // mu < 1: never below 0.61
    }
  }
  // The other schedules give three equal factors.
  Dgwoa log(Options("dgwoa", 2, 10, 12), f->Lower(), f->Upper());
  log.Tell(ev.Evaluate(log.Ask()));
  const auto a = log.LeaderConvergenceFactors(5);
  EXPECT_EQ(a[0], log.ConvergenceFactor(5));
  EXPECT_EQ(a[1], a[0]);
  EXPECT_EQ(a[2], a[0]);
}

TEST(Optimizer, PsoRangeVelocityLimitIsAFractionOfEachDimensionsWidth) {
  class Wide : public Problem {
   public:
    std::string Name() const override { return "wide"; }
    int Dim() const override { return 2; }
    Vector Lower() const override { return {0, -100}; }
    Vector Upper() const override { return {1, 100}; }
    Evaluation Evaluate(const Vector& x) const override { return {std::abs(x[0] - 0.9) + std::abs(x[1] + 90), 0}; }
  } w;
  SerialEvaluator ev(w);
  OptimizerOptions o = Options("pso", 3, 10, 30);
  o.pso.velocity_limit = PsoOptions::VelocityLimit::kRangeFraction;
  o.pso.v_max_fraction = 0.1;
  Pso opt(o, w.Lower(), w.Upper());
  EXPECT_DOUBLE_EQ(opt.VelocityLimit(0), 0.1);
  EXPECT_DOUBLE_EQ(opt.VelocityLimit(1), 20.0);
  double max_v1 = 0;
  while (!opt.Finished()) {
    opt.Tell(ev.Evaluate(opt.Ask()));
    for (const Vector& v : opt.Save().velocities) {
      ASSERT_LE(std::abs(v[0]), 0.1);
      ASSERT_LE(std::abs(v[1]), 20.0);
      max_v1 = std::max(max_v1, std::abs(v[1]));
    }
  }
  EXPECT_GT(max_v1, 6.0);  // the wide dimension moves faster than Table 6's absolute limit allows
  OptimizerOptions abs_opt = Options("pso");
  Pso a(abs_opt, w.Lower(), w.Upper());
  EXPECT_DOUBLE_EQ(a.VelocityLimit(0), 6.0);
  EXPECT_DOUBLE_EQ(a.VelocityLimit(1), 6.0);
}

TEST(Optimizer, NewOptionsRefuseUnsuitableValues) {
  OptimizerOptions o = Options("pso");
  o.pso.v_max_fraction = 0;
  EXPECT_NE(testutil::ErrorOf([&] { o.Validate(); }).find("pso_v_max_fraction must lie in (0, 1], got 0"),
            std::string::npos);
  o.pso.v_max_fraction = 1.5;
  EXPECT_NE(testutil::ErrorOf([&] { o.Validate(); }).find("1.5"), std::string::npos);
  o = Options("dgwoa");
  o.contraction.expand_below = 0.5;
  EXPECT_NE(testutil::ErrorOf([&] { o.Validate(); }).find("contraction_expand_below"), std::string::npos);
  o.contraction.expand_below = NAN;
  EXPECT_NE(testutil::ErrorOf([&] { o.Validate(); }).find("nan"), std::string::npos);
}

using testutil::ErrorOf;

TEST(Optimizer, InvalidConfigurationIsRejectedNamingTheValue) {
  const Vector lo = {0, 0}, hi = {1, 1};
  EXPECT_NE(ErrorOf([&] { Optimizer(Options("gwo", 1, 3), lo, hi); }).find("3"), std::string::npos);
  EXPECT_NE(ErrorOf([&] { Optimizer(Options("dgwoa", 1, 2), lo, hi); }).find("population"),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] { Optimizer(Options("pso"), {0, 2}, {1, 1}); }).find("lower bound 2"),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] { Optimizer(Options("pso"), {0, NAN}, {1, 1}); }).find("nan"),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] { Optimizer(Options("gwo"), {}, {}); }).find("no dimensions"),
            std::string::npos);
  Termination t;
  t.max_evaluations = 0;
  EXPECT_NE(ErrorOf([&] { t.Validate(); }).find("max_evaluations"), std::string::npos);
  OptimizerOptions o = Options("pso");
  o.pso.v_max = -1;
  EXPECT_NE(ErrorOf([&] { o.Validate(); }).find("-1"), std::string::npos);
  EXPECT_NE(ErrorOf([&] { ParseAlgorithm("abc"); }).find("abc"), std::string::npos);
}

TEST(Optimizer, DgwoaWeightsSumToOneAndFallBack) {
  auto f = MakeBenchmark("F10", 6);
  SerialEvaluator ev(*f);
  Dgwoa o(Options("dgwoa", 2), f->Lower(), f->Upper());
  EXPECT_EQ(o.DgwoaWeights(), (std::array<double, 3>{0.5, 0.4, 0.1}));  // no leaders yet
  for (int g = 0; g < 5; ++g) {
    o.Tell(ev.Evaluate(o.Ask()));
    const auto w = o.DgwoaWeights();
    EXPECT_NEAR(w[0] + w[1] + w[2], 1.0, 1e-15);
    for (double x : w) EXPECT_GE(x, 0.0);
  }
  // A collapsed population: every distance is 0, so mu = 0 and the weights fall back.
  class Flat : public Problem {
   public:
    std::string Name() const override { return "flat"; }
    int Dim() const override { return 2; }
    Vector Lower() const override { return {1, 1}; }
    Vector Upper() const override { return {1, 1}; }
    Evaluation Evaluate(const Vector&) const override { return {}; }
  } flat;
  SerialEvaluator fev(flat);
  Dgwoa c(Options("dgwoa", 2), flat.Lower(), flat.Upper());
  c.Tell(fev.Evaluate(c.Ask()));
  EXPECT_EQ(c.DgwoaWeights(), (std::array<double, 3>{0.5, 0.4, 0.1}));
  OptimizerOptions fixed = Options("dgwoa");
  fixed.dgwoa.weights = DgwoaOptions::Weights::kFixed;
  Dgwoa fx(fixed, f->Lower(), f->Upper());
  fx.Tell(ev.Evaluate(fx.Ask()));
  EXPECT_EQ(fx.DgwoaWeights(), (std::array<double, 3>{0.5, 0.4, 0.1}));
}

TEST(Optimizer, ConvergenceSchedulesRunFromTwoToZero) {
  const Vector lo = {0}, hi = {1};
  for (auto sched : {DgwoaOptions::Schedule::kLog, DgwoaOptions::Schedule::kLinear}) {
    OptimizerOptions o = Options("dgwoa", 1, 10, 200);
    o.dgwoa.schedule = sched;
    Dgwoa opt(o, lo, hi);
    EXPECT_DOUBLE_EQ(opt.ConvergenceFactor(1), 2.0);
    EXPECT_NEAR(opt.ConvergenceFactor(199), 0.0, 1e-15);
    for (int g = 2; g < 200; ++g) EXPECT_LE(opt.ConvergenceFactor(g), opt.ConvergenceFactor(g - 1));
  }
  Gwo gwo(Options("gwo", 1, 10, 200), lo, hi);
  EXPECT_DOUBLE_EQ(gwo.ConvergenceFactor(1), 2.0);
  EXPECT_DOUBLE_EQ(gwo.ConvergenceFactor(199), 0.0);
  EXPECT_DOUBLE_EQ(gwo.ConvergenceFactor(100), 2.0 - 2.0 * 99 / 198);
  Pso pso(Options("pso", 1, 10, 200), lo, hi);
  EXPECT_DOUBLE_EQ(pso.InertiaWeight(1), 0.9);
  EXPECT_NEAR(pso.InertiaWeight(199), 0.1, 1e-15);
}

TEST(Optimizer, CandidatesStayInTheBoxAndPsoVelocitiesRespectVmax) {
  Constrained c;
  for (const std::string a : kAll) {
    SerialEvaluator ev(c);
    OptimizerOptions o = Options(a, 4, 30, 40);
    o.pso.v_max = 0.7;
    Optimizer opt(o, c.Lower(), c.Upper());
    while (!opt.Finished()) {
      const Box box = opt.box();
      const std::vector<Vector> batch = opt.Ask();
      for (const Vector& x : batch) {
        for (int d = 0; d < 3; ++d) {
          ASSERT_GE(x[d], box.lower[d]);
          ASSERT_LE(x[d], box.upper[d]);
        }
      }
      opt.Tell(ev.Evaluate(batch));
      if (a == "pso") {
        for (const Vector& v : opt.Save().velocities) {
          for (double vd : v) ASSERT_LE(std::abs(vd), 0.7);
        }
      }
    }
    const Member* best = opt.Best();
    EXPECT_TRUE(best->eval.Feasible()) << a;
    EXPECT_LE(best->x[0] + best->x[1], 1.0 + 1e-12);
  }
}

TEST(Optimizer, BoxContractsAroundAlphaWhenMostAreInfeasible) {
  class MostlyInfeasible : public Problem {
   public:
    std::string Name() const override { return "mostly-infeasible"; }
    int Dim() const override { return 2; }
    Vector Lower() const override { return {0, 0}; }
    Vector Upper() const override { return {10, 10}; }
    Evaluation Evaluate(const Vector& x) const override {
      const double d = std::hypot(x[0] - 3, x[1] - 3);
      Evaluation e{d, 0, EvalStatus::kOk};
      if (d > 0.5) {
        e.violation = d;
        e.status = EvalStatus::kInfeasible;
      }
      return e;
    }
  } p;
  SerialEvaluator ev(p);
  OptimizerOptions literal = Options("gwo", 1, 10, 50);
  literal.contraction.rule = ContractionOptions::Rule::kLiteral;
  Optimizer opt(literal, p.Lower(), p.Upper());
  const GenerationStats s = opt.Tell(ev.Evaluate(opt.Ask()));
  EXPECT_TRUE(s.box_contracted);
  EXPECT_NEAR(opt.box().upper[0] - opt.box().lower[0], 8.0, 1e-12);
  for (int i = 0; i < 60 && !opt.Finished(); ++i) opt.Tell(ev.Evaluate(opt.Ask()));
  EXPECT_GE(opt.box().upper[0] - opt.box().lower[0], 0.1 - 1e-12);  // never below 1 % of 10
}

TEST(Optimizer, FeasibilityRules) {
  const Evaluation feas{5, 0, EvalStatus::kOk}, better{4, 0, EvalStatus::kOk};
  const Evaluation infeas_small{0, 0.1, EvalStatus::kInfeasible}, infeas_big{0, 2, EvalStatus::kInfeasible};
  const Evaluation failed{0, 0, EvalStatus::kFailed};
  EXPECT_TRUE(Better(better, feas));
  EXPECT_TRUE(Better(feas, infeas_small));
  EXPECT_TRUE(Better(infeas_small, infeas_big));
  EXPECT_TRUE(Better(infeas_big, failed));
  EXPECT_FALSE(Better(failed, infeas_big));
}

TEST(Optimizer, TerminationReasons) {
  auto f = MakeBenchmark("F1", 5);
  SerialEvaluator ev(*f);
  {
    Optimizer o(Options("gwo", 1, 10, 100), f->Lower(), f->Upper());
    Termination t;
    t.max_evaluations = 55;
    const RunResult r = optim::Run(o, ev, t);
    EXPECT_EQ(r.reason, StopReason::kEvaluations);
    EXPECT_EQ(r.evaluations, 50u);
  }
  {
    Optimizer o(Options("gwo", 1, 10, 1000), f->Lower(), f->Upper());
    Termination t;
    t.target_f = 1e-3;
    const RunResult r = optim::Run(o, ev, t);
    EXPECT_EQ(r.reason, StopReason::kTarget);
    EXPECT_LE(r.best.eval.f, 1e-3);
  }
  {
    class Const : public Problem {
     public:
      std::string Name() const override { return "const"; }
      int Dim() const override { return 2; }
      Vector Lower() const override { return {0, 0}; }
      Vector Upper() const override { return {1, 1}; }
      Evaluation Evaluate(const Vector&) const override { return {1.0, 0, EvalStatus::kOk}; }
    } c;
    SerialEvaluator cev(c);
    Optimizer o(Options("pso", 1, 10, 1000), c.Lower(), c.Upper());
    Termination t;
    t.stall_generations = 5;
    const RunResult r = optim::Run(o, cev, t);
    EXPECT_EQ(r.reason, StopReason::kStall);
    EXPECT_EQ(r.generations, 6);
  }
  {
    std::atomic<bool> cancel{false};
    Optimizer o(Options("dgwoa", 1, 10, 1000), f->Lower(), f->Upper());
    Termination t;
    t.cancel = &cancel;
    const RunResult r = optim::Run(o, ev, t, [&](const GenerationReport& rep) {
      if (rep.stats.generation == 3) cancel = true;
      return true;
    });
    EXPECT_EQ(r.reason, StopReason::kCancelled);
    EXPECT_EQ(r.generations, 3);
  }
  {
    Optimizer o(Options("dgwoa", 1, 10, 1000), f->Lower(), f->Upper());
    Termination t;
    t.wall_clock_s = 1e-9;
    const RunResult r = optim::Run(o, ev, t);
    EXPECT_EQ(r.reason, StopReason::kWallClock);
  }
}

// The job default (50 x 200) is enough for both wolf variants on the sphere (the contract test
// holds every algorithm to Mirjalili et al.'s 30 x 500).
TEST(Optimizer, BothWolvesSolveTheThirtyDimensionalSphereAtTheJobDefault) {
  auto f = MakeBenchmark("F1");
  for (const std::string a : {"gwo", "dgwoa"}) {
    SerialEvaluator ev(*f);
    Optimizer o(Options(a, 1, 50, 200), f->Lower(), f->Upper());
    EXPECT_LT(optim::Run(o, ev, Termination{}).best.eval.f, 1e-3) << a;
  }
}

TEST(Benchmarks, KnownMinimaAtKnownOptima) {
  struct Case {
    const char* name;
    Vector x;
    double tol;
  };
  const Case cases[] = {
      {"F1", Vector(30, 0.0), 0},
      {"F5", Vector(30, 1.0), 0},
      {"F8", Vector(30, 420.968746), 1e-6 * 12569.5},
      {"F9", Vector(30, 0.0), 0},
      {"F10", Vector(30, 0.0), 1e-14},
      {"F11", Vector(30, 0.0), 0},
      {"F12", Vector(30, -1.0), 1e-14},
      {"F13", Vector(30, 1.0), 1e-14},
      {"F14", {-31.97833, -31.97833}, 1e-6},
      {"F15", {0.1928, 0.1908, 0.1231, 0.1358}, 1e-6},
      {"F16", {0.08984201, -0.7126564}, 1e-7},
      {"F17", {3.14159265, 2.275}, 1e-6},
      {"F18", {0, -1}, 1e-12},
      {"F19", {0.114614, 0.555649, 0.852547}, 1e-5},
      {"F20", {0.20169, 0.150011, 0.476874, 0.275332, 0.311652, 0.6573}, 1e-5},
      {"F21", {4.00004, 4.00013, 4.00004, 4.00013}, 1e-4},
      {"F22", {4.00057, 4.00069, 3.99949, 3.99961}, 1e-4},
      {"F23", {4.00075, 4.00059, 3.99966, 3.99951}, 1e-4},
  };
  for (const Case& c : cases) {
    auto f = MakeBenchmark(c.name);
    ASSERT_EQ(f->Dim(), static_cast<int>(c.x.size())) << c.name;
    EXPECT_NEAR(f->Evaluate(c.x).f, f->KnownMinimum(), c.tol) << c.name;
  }
  EXPECT_EQ(BenchmarkList().size(), 23u);
  EXPECT_THROW(MakeBenchmark("F14", 5), std::invalid_argument);
  EXPECT_THROW(MakeBenchmark("F99"), std::invalid_argument);
}

}  // namespace
}  // namespace optim

namespace optim {
namespace {

TEST(Benchmarks, ShiftedAndRotatedFormsKeepTheMinimumAndMoveIt) {
  for (const std::string& name : ShiftedRotatedNames()) {
    SCOPED_TRACE(name);
    auto f = MakeBenchmark(name, 10);
    auto again = MakeBenchmark(name, 10);
    const auto base = MakeBenchmark(name.substr(0, name.size() - 2), 10);
    EXPECT_EQ(f->Name(), name);
    EXPECT_EQ(f->Lower(), base->Lower());
    EXPECT_EQ(f->KnownMinimum(), base->KnownMinimum());
    // The minimum is where the shift puts it, and not at the origin any more: search for it along
    // the coordinates from the origin finds nothing as good.
    std::mt19937_64 rng(7);
    Vector x(10);
    const Vector lo = f->Lower(), hi = f->Upper();
    for (int k = 0; k < 200; ++k) {
      for (int d = 0; d < 10; ++d) x[d] = std::uniform_real_distribution<double>(lo[d], hi[d])(rng);
      EXPECT_EQ(f->Evaluate(x).f, again->Evaluate(x).f);  // the same rotation and shift every time
      if (name != "F7sr") {
        EXPECT_GE(f->Evaluate(x).f, f->KnownMinimum() - 1e-9);
      }
    }
    const double at_origin = f->Evaluate(Vector(10, 0.0)).f;
    EXPECT_GT(at_origin, f->KnownMinimum() + 1e-6);
  }
  EXPECT_THROW(MakeBenchmark("F8sr", 10), std::invalid_argument);
  EXPECT_THROW(MakeBenchmark("F14sr"), std::invalid_argument);
}

TEST(Benchmarks, ShiftedRotatedSphereIsTheDistanceToTheShift) {
  // F1 is sum x^2: after a rotation (an isometry) F1sr(x) = |x - o|^2, so two points at the same
  // distance from the minimiser score the same, and the minimiser scores 0.
  auto f = MakeBenchmark("F1sr", 6);
  // Find o: minimise along each axis in turn (F1sr is a quadratic, so exact after one sweep per
  // axis with the 1-D vertex formula).
  Vector o(6, 0.0);
  for (int sweep = 0; sweep < 40; ++sweep) {
    for (int d = 0; d < 6; ++d) {
      Vector a = o, b = o, c = o;
      a[d] -= 1;
      c[d] += 1;
      const double fa = f->Evaluate(a).f, fb = f->Evaluate(b).f, fc = f->Evaluate(c).f;
      o[d] = b[d] - (fc - fa) / (2 * (fa - 2 * fb + fc));
    }
  }
  EXPECT_NEAR(f->Evaluate(o).f, 0.0, 1e-6);
  Vector p = o, q = o;
  p[0] += 3;
  q[4] -= 3;
  EXPECT_NEAR(f->Evaluate(p).f, 9.0, 1e-6);
  EXPECT_NEAR(f->Evaluate(q).f, 9.0, 1e-6);
}

// The epsilon level: early on, a slightly infeasible candidate with a lower f leads; once the level
// has fallen to 0 the plain feasibility rules rank it below every feasible one again.
TEST(Optimizer, TheEpsilonLevelAdmitsSmallViolationsEarlyAndNoneAtTheEnd) {
  OptimizerOptions o = Options("dgwoa", 3);
  o.population = 4;
  o.generations = 12;
  o.epsilon.start = 0.2;
  o.epsilon.until = 0.5;
  Optimizer opt(o, Vector(3, -5.0), Vector(3, 5.0));
  auto ev = [](double f, double v) {
    return Evaluation{f, v, v > 0 ? EvalStatus::kInfeasible : EvalStatus::kOk};
  };
  opt.Ask();
  opt.Tell({ev(5, 0), ev(1, 0.1), ev(3, 0), ev(0.5, 0.5)});
  EXPECT_EQ(opt.Best()->eval.f, 1);  // violation 0.1 is within the level 0.2; 0.5 is not
  // Generations of nothing better, until the level is 0 (at half of the updates).
  while (!opt.Finished()) {
    opt.Ask();
    opt.Tell(std::vector<Evaluation>(4, ev(100, 0.9)));
  }
  EXPECT_EQ(opt.Best()->eval.f, 3);
  EXPECT_TRUE(opt.Best()->eval.Feasible());

  // The default, 0, is the plain rules bit for bit; and the level's options are checked.
  auto f = MakeBenchmark("F9", 5);
  SerialEvaluator se(*f);
  OptimizerOptions zero = Options("dgwoa", 4);
  Optimizer a(zero, f->Lower(), f->Upper());
  zero.epsilon.until = 0.3;  // no effect while epsilon_start is 0
  Optimizer b(zero, f->Lower(), f->Upper());
  EXPECT_TRUE(RunAndRecord(a, se) == RunAndRecord(b, se));
  OptimizerOptions bad = Options("dgwoa", 1);
  bad.epsilon.start = -1;
  EXPECT_NE(testutil::ErrorOf([&] { bad.Validate(); }).find("optimizer.epsilon_start"), std::string::npos);
  bad.epsilon.start = 0.1;
  bad.epsilon.until = 0;
  EXPECT_NE(testutil::ErrorOf([&] { bad.Validate(); }).find("optimizer.epsilon_until"), std::string::npos);
}

}  // namespace
}  // namespace optim
