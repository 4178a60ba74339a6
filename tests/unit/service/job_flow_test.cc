// The coordinator's logic (CoordinatorCore) driven as the DDS shell drives it, with no DDS and no
// clock: a job is submitted as text, three in-process "workers" of different sizes score the
// requests it sends through tuning::TuningProblem (what a worker process runs), answers come back
// in a scrambled order, and a virtual clock moves 40 ms per generation. Every termination rule
// (generations, evaluations, target, stall, wall clock, cancel) must end the job where optim::Run
// ends the same job in process, with the same record of every generation; so must a job whose
// requests time out, are handed back or fail, whose worker restarts, or whose coordinator
// restarts from a checkpoint.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <random>
#include <set>
#include <variant>

#include "common/job_state.h"
#include "jobspec/jobspec.h"
#include "optim/run.h"
#include "report/job_metrics.h"
#include "service/core.h"
#include "transport/messages.h"
#include "tuning/tuning_problem.h"

namespace service {
namespace {

using std::chrono::milliseconds;
using Core = CoordinatorCore;

// A job of the benchmark kind (bench_sleep_ms: 0): candidates are scored by the sphere function of
// the free vector, at once, so that the tests run in milliseconds; the spec is still parsed,
// resolved and validated as any other.
std::string BenchJob(const std::string& termination = "", int generations = 30) {
  return "name: \"flow\"\n"
         "scenario { trajectory { preset: \"helical\" } t_final_s: 2 }\n"
         "tuning { preset: \"nlpid-gains\" }\n"
         "optimizer { algorithm: \"dgwoa\" population: 12 generations: " +
         std::to_string(generations) +
         " seed: 7 }\n"
         "bench_sleep_ms: 0\n" +
         (termination.empty() ? "" : "termination { " + termination + " }\n");
}

tuning::TuningJob Resolve(const std::string& spec) {
  return jobspec::ToTuningJob(jobspec::ParseJobText(spec, "test job"), jobspec::JobLimits{});
}

// What went out of the core for a job, in order.
struct Flow {
  std::vector<tuner::v1::GenerationRecord> checkpoints;  // every record the store was given, in order
  std::vector<Core::SaveCheckpoint> saved;
  std::vector<tuner::v1::Progress> progress;
  std::vector<tuner::v1::JobStatus> statuses;
  std::optional<tuner::v1::JobRecord> result;
  size_t requests = 0;
};

// Faults the "workers" inject, each once, at a given generation (0: never).
struct Faults {
  int drop_at = 0;      // one request is never answered: it must time out and go elsewhere
  int hand_back_at = 0; // one request comes back unevaluated (its worker is shutting down)
  int fail_at = 0;      // one request is reported as failed (an attempt against its candidates)
  int fail_from = 0;    // from this generation on, every request fails
  int restart_at = 0;   // a worker comes back as a new participant with a request outstanding
  int cancel_at = 0;    // the client cancels once this many generations are done, the next one out
};

class Harness {
 public:
  explicit Harness(CoreOptions options = Options()) : core_(options, 1) {}

  // A checkpoint after every generation, unless a test says otherwise.
  static CoreOptions Options() {
    CoreOptions o;
    o.dispatch.request_timeout = milliseconds(500);
    o.checkpoint_interval = milliseconds(0);
    return o;
  }

  Core& core() { return core_; }
  Now& now() { return now_; }

  void Workers(bool compatible = true) {
    for (auto [id, threads] : {std::pair<const char*, uint32_t>{"w1", 1}, {"w2", 2}, {"w3", 4}}) {
      participant_[id] = std::string(id) + "-p";
      core_.dispatch().Announced(id, participant_[id], threads, 2 * threads, compatible);
      core_.dispatch().Matched(id);
    }
  }

  // Runs every job submitted until each has its result, or for `max_ticks`; what went out
  // accumulates over calls.
  std::map<std::string, Flow>& Run(const Faults& faults = {}, int max_ticks = 100000) {
    std::map<std::string, Flow>& flows = flows_;
    Faults pending = faults;
    for (int tick = 0; tick < max_ticks; ++tick) {
      core_.Tick(now_);
      Core::Actions a = core_.TakeActions();
      Record(a, flows);
      bool open = false;
      for (const auto& [id, f] : flows) open = open || !f.result;
      if (!open && !flows.empty()) break;
      std::shuffle(a.requests.begin(), a.requests.end(), order_);
      // The client cancels while the next generation is out; its answers do not come back before
      // the coordinator looks again.
      bool cancelled = false;
      for (auto& [id, f] : flows) {
        if (pending.cancel_at > 0 && static_cast<int>(core_.Status(id, now_).generation()) == pending.cancel_at) {
          EXPECT_TRUE(core_.Cancel(id));
          pending.cancel_at = 0;
          cancelled = true;
        }
      }
      if (cancelled) continue;
      for (const Dispatcher::Request& r : a.requests) {
        ++flows[r.job].requests;
        const int generation = static_cast<int>(r.generation) + 1;
        if (pending.restart_at == generation) {
          pending.restart_at = 0;
          restarted_ = r.worker;
          participant_[r.worker] += "-again";
          const Dispatcher::Worker& w = core_.dispatch().workers().at(r.worker);
          const auto ann = core_.dispatch().Announced(r.worker, participant_[r.worker], w.threads, w.capacity, true);
          EXPECT_EQ(ann.kind, Dispatcher::Announcement::Kind::kRestarted);
          EXPECT_GE(ann.lost, 1u);
          core_.dispatch().Matched(r.worker);
          continue;  // the request died with the old incarnation
        }
        if (pending.drop_at == generation) {
          pending.drop_at = 0;
          dropped_.push_back(r);
          continue;
        }
        if (pending.hand_back_at == generation) {
          pending.hand_back_at = 0;
          Answer(r, true, "");
          continue;
        }
        if (pending.fail_from > 0 && generation >= pending.fail_from) {
          Answer(r, false, "injected failure");
          continue;
        }
        if (pending.fail_at == generation) {
          pending.fail_at = 0;
          Answer(r, false, "injected failure");
          continue;
        }
        Answer(r, false, "");
      }
      // The generation's answers are in: the clock moves on.
      bool complete = true;
      for (const std::string& j : core_.dispatch().jobs()) complete = complete && core_.dispatch().Complete(j);
      if (complete || a.requests.empty()) now_.steady += milliseconds(40);
    }
    return flows;
  }

  // A worker `id` that announces `threads` threads and answers every request it gets, audits
  // included, with `lie` applied to each true score.
  void Liar(const std::string& id, uint32_t threads, std::function<optim::Evaluation(const optim::Evaluation&)> lie,
            bool in_audits = true) {
    participant_[id] = id + "-p";
    lies_[id] = std::move(lie);
    if (!in_audits) honest_auditors_.insert(id);
    core_.dispatch().Announced(id, participant_[id], threads, 2 * threads, true);
    core_.dispatch().Matched(id);
  }
  // Every worker quarantined so far, from the actions the runs took.
  const std::vector<Core::Quarantined>& quarantined() const { return quarantined_; }

  const std::vector<Dispatcher::Request>& dropped() const { return dropped_; }
  const std::string& restarted() const { return restarted_; }

 private:
  void Record(const Core::Actions& a, std::map<std::string, Flow>& flows) {
    quarantined_.insert(quarantined_.end(), a.quarantined.begin(), a.quarantined.end());
    for (const tuner::v1::JobStatus& st : a.statuses) flows[st.job_id()].statuses.push_back(st);
    for (const tuner::v1::Progress& p : a.progress) flows[p.job_id()].progress.push_back(p);
    for (const Core::StoreWrite& w : a.store) {
      if (const auto* c = std::get_if<Core::SaveCheckpoint>(&w)) {
        for (const std::string& bytes : c->records) {
          tuner::v1::GenerationRecord rec;
          EXPECT_TRUE(rec.ParseFromString(bytes));
          flows[c->job_id].checkpoints.push_back(rec);
        }
        flows[c->job_id].saved.push_back(*c);
      } else if (const auto* r = std::get_if<Core::SaveResult>(&w)) {
        EXPECT_FALSE(flows[r->record.job_id()].result) << "one result per job";
        flows[r->record.job_id()].result = r->record;
      }
    }
  }

  void Answer(const Dispatcher::Request& r, bool hand_back, const std::string& failure) {
    std::vector<optim::Evaluation> scores;
    if (!hand_back && failure.empty()) {
      auto& problem = problems_[r.job];
      if (!problem) {
        problem = std::make_unique<tuning::TuningProblem>(jobspec::ToTuningJob(core_.SpecOf(r.job), jobspec::JobLimits{}));
      }
      std::vector<optim::Vector> xs;
      for (const optim::Vector* x : core_.Payload(r)) xs.push_back(*x);
      scores = problem->EvaluateBatch(xs);
      if (const auto lie = lies_.find(r.worker); lie != lies_.end() && !(r.audit && honest_auditors_.count(r.worker))) {
        for (optim::Evaluation& e : scores) e = lie->second(e);
      }
    }
    core_.Answered(r.id, r.worker, participant_[r.worker], hand_back, failure, 0.001 * r.index.size(), scores);
  }

  Core core_;
  Now now_{};
  std::mt19937 order_{11};
  std::map<std::string, Flow> flows_;
  std::map<std::string, std::string> participant_;
  std::map<std::string, std::unique_ptr<tuning::TuningProblem>> problems_;
  std::vector<Dispatcher::Request> dropped_;
  std::string restarted_;
  std::map<std::string, std::function<optim::Evaluation(const optim::Evaluation&)>> lies_;
  std::set<std::string> honest_auditors_;  // liars that answer audits truly
  std::vector<Core::Quarantined> quarantined_;
};

// The same job in process: optim::Run over tuning::TuningProblem with a serial evaluator.
optim::RunResult RunInProcess(const std::string& spec) {
  const tuning::TuningJob job = Resolve(spec);
  tuning::TuningProblem problem(job);
  optim::Optimizer opt(job.optimizer, problem.Lower(), problem.Upper());
  optim::SerialEvaluator ev(problem);
  return optim::Run(opt, ev, job.termination);
}

bool SameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

void ExpectSameRun(const Flow& s, const optim::RunResult& r) {
  ASSERT_TRUE(s.result);
  // The statuses the core asks for: queued first, then never a final one (that goes out only
  // once the result is stored, from the shell).
  ASSERT_FALSE(s.statuses.empty());
  EXPECT_EQ(s.statuses.front().state(), tuner::v1::Job::QUEUED);
  for (const tuner::v1::JobStatus& st : s.statuses) EXPECT_FALSE(common::IsTerminal(st.state())) << st.state();
  EXPECT_EQ(s.result->reason(), optim::StopReasonName(r.reason));
  EXPECT_EQ(s.result->evaluations(), r.evaluations);
  ASSERT_EQ(s.checkpoints.size(), r.history.size());
  ASSERT_EQ(s.result->history().record_size(), static_cast<int>(r.history.size()));
  for (size_t g = 0; g < r.history.size(); ++g) {
    EXPECT_TRUE(SameBits(s.checkpoints[g].best_f(), r.history[g].stats.best_f)) << g;
    EXPECT_TRUE(SameBits(s.checkpoints[g].mean_f(), r.history[g].stats.mean_f)) << g;
    EXPECT_TRUE(SameBits(s.result->history().record(static_cast<int>(g)).best_f(), r.history[g].stats.best_f)) << g;
  }
  ASSERT_EQ(static_cast<size_t>(s.result->best_x_size()), r.best.x.size());
  for (size_t i = 0; i < r.best.x.size(); ++i) EXPECT_TRUE(SameBits(s.result->best_x(static_cast<int>(i)), r.best.x[i]));
  EXPECT_TRUE(SameBits(s.result->best_f(), r.best.eval.f));
}

// What the store holds of job "j" (BenchJob()) after the checkpoints `saved`: the last one's state
// and elapsed time, and every record they carried.
Core::Stored StoredAfter(const std::vector<Core::SaveCheckpoint>& saved) {
  Core::Stored stored;
  stored.job_id = "j";
  stored.client_id = "client";
  stored.spec_text = BenchJob();
  stored.checkpoint = saved.back().state;
  for (const Core::SaveCheckpoint& c : saved) {
    stored.generations.insert(stored.generations.end(), c.records.begin(), c.records.end());
  }
  stored.elapsed_s = saved.back().elapsed_s;
  return stored;
}

Flow RunOne(const std::string& spec, const Faults& faults = {}) {
  Harness h;
  h.Workers();
  EXPECT_EQ(h.core().Submit("j", "client", spec, h.now()), "");
  return h.Run(faults)["j"];
}

TEST(JobFlow, TheGenerationBudgetEndsTheJobWhereTheInProcessRunEnds) {
  const Flow s = RunOne(BenchJob());
  ASSERT_TRUE(s.result);
  EXPECT_EQ(s.result->state(), tuner::v1::Job::DONE);
  EXPECT_EQ(s.checkpoints.size(), 30u);
  ExpectSameRun(s, RunInProcess(BenchJob()));
  // A checkpoint per generation, numbered in order; progress for the first and the last.
  for (size_t g = 0; g < s.saved.size(); ++g) EXPECT_EQ(s.saved[g].generation, static_cast<int>(g + 1));
  ASSERT_FALSE(s.progress.empty());
  EXPECT_EQ(s.progress.front().latest().generation(), 1u);
  EXPECT_EQ(s.progress.back().latest().generation(), 30u);
}

TEST(JobFlow, TheEvaluationBudgetStopsBeforeAGenerationThatWouldExceedIt) {
  // 12 per generation: 8 generations (96); a 9th would make 108.
  const std::string spec = BenchJob("max_evaluations: 100");
  const Flow s = RunOne(spec);
  ASSERT_TRUE(s.result);
  EXPECT_EQ(s.result->evaluations(), 96u);
  EXPECT_EQ(s.result->reason(), optim::StopReasonName(optim::StopReason::kEvaluations));
  ExpectSameRun(s, RunInProcess(spec));
}

TEST(JobFlow, TheTargetEndsTheJobAtTheFirstGenerationThatReachesIt) {
  const optim::RunResult free_run = RunInProcess(BenchJob());
  char target[64];
  std::snprintf(target, sizeof target, "target_f: %.17g", free_run.history[9].stats.best_f);
  const Flow s = RunOne(BenchJob(target));
  ASSERT_TRUE(s.result);
  EXPECT_EQ(s.result->reason(), optim::StopReasonName(optim::StopReason::kTarget));
  EXPECT_LE(s.checkpoints.size(), 10u);
  EXPECT_LE(s.result->best_f(), free_run.history[9].stats.best_f);
  ExpectSameRun(s, RunInProcess(BenchJob(target)));
}

TEST(JobFlow, AStalledSearchEndsAfterTheGivenGenerationsWithoutImprovement) {
  const std::string spec = BenchJob("stall_generations: 1", 200);
  const Flow s = RunOne(spec);
  ASSERT_TRUE(s.result);
  EXPECT_EQ(s.result->reason(), optim::StopReasonName(optim::StopReason::kStall));
  EXPECT_LT(s.checkpoints.size(), 200u);
  ExpectSameRun(s, RunInProcess(spec));
}

TEST(JobFlow, TheWallClockIsTheJobsOwnElapsedTime) {
  // 40 ms per generation on the virtual clock: 5 generations in 0.2 s.
  const Flow s = RunOne(BenchJob("wall_clock_s: 0.2"));
  ASSERT_TRUE(s.result);
  EXPECT_EQ(s.result->reason(), optim::StopReasonName(optim::StopReason::kWallClock));
  ASSERT_EQ(s.checkpoints.size(), 5u);
  EXPECT_DOUBLE_EQ(s.result->elapsed_s(), 0.2);
  // In process the same generations were recorded, up to where the wall clock stopped it.
  const optim::RunResult full = RunInProcess(BenchJob());
  for (size_t g = 0; g < s.checkpoints.size(); ++g) {
    EXPECT_TRUE(SameBits(s.checkpoints[g].best_f(), full.history[g].stats.best_f)) << g;
    EXPECT_DOUBLE_EQ(s.checkpoints[g].elapsed_s(), 0.04 * static_cast<double>(g + 1)) << g;
  }
}

TEST(JobFlow, ACancelEndsTheJobBeforeItsNextGeneration) {
  Faults f;
  f.cancel_at = 4;
  const Flow s = RunOne(BenchJob(), f);
  ASSERT_TRUE(s.result);
  EXPECT_EQ(s.result->state(), tuner::v1::Job::CANCELLED);
  EXPECT_EQ(s.checkpoints.size(), 4u);
  EXPECT_EQ(s.result->evaluations(), 48u);
}

TEST(JobFlow, TimeoutsHandBacksFailuresAndARestartedWorkerDoNotChangeTheResult) {
  Faults f;
  f.drop_at = 2;
  f.hand_back_at = 3;
  f.fail_at = 4;
  f.restart_at = 5;
  Harness h;
  h.Workers();
  ASSERT_EQ(h.core().Submit("j", "client", BenchJob(), h.now()), "");
  auto flows = h.Run(f);
  const Flow& s = flows["j"];
  ExpectSameRun(s, RunInProcess(BenchJob()));
  ASSERT_EQ(h.dropped().size(), 1u);
  ASSERT_TRUE(s.result);
  EXPECT_EQ(s.result->failed_requests(), 1u);   // the injected failure
  EXPECT_GE(s.result->lost_requests(), 2u);     // the timed-out request and the restarted worker's
  // The worker that let its request time out was set aside; the dropped request went elsewhere.
  EXPECT_TRUE(h.core().dispatch().workers().at(h.dropped()[0].worker).hung);
  EXPECT_FALSE(h.restarted().empty());
}

TEST(JobFlow, TwoJobsAtOnceEachGiveTheirInProcessResult) {
  Harness h;
  h.Workers();
  const std::string a = BenchJob(), b = BenchJob("max_evaluations: 150", 20);
  ASSERT_EQ(h.core().Submit("a", "client", a, h.now()), "");
  ASSERT_EQ(h.core().Submit("b", "client", b, h.now()), "");
  auto flows = h.Run();
  ExpectSameRun(flows["a"], RunInProcess(a));
  ExpectSameRun(flows["b"], RunInProcess(b));
}

// A coordinator restarted at generation 6 resumes from its last checkpoint (the optimiser state
// and the generation records the store kept) and ends with the uninterrupted run's result.
TEST(JobFlow, ACoordinatorRestartedFromItsCheckpointEndsWithTheSameResult) {
  Harness first;
  first.Workers();
  ASSERT_EQ(first.core().Submit("j", "client", BenchJob(), first.now()), "");
  // Six generations, then the first coordinator is gone with what it had sent.
  Flow* before = nullptr;
  for (int tick = 0; tick < 1000; ++tick) {
    before = &first.Run({}, 1)["j"];
    if (!before->saved.empty() && before->saved.back().generation == 6) break;
  }
  ASSERT_EQ(before->saved.size(), 6u);
  // What the store holds: the last checkpoint and the generation records up to it.
  const Core::Stored stored = StoredAfter(before->saved);

  Harness second;
  second.Workers();
  ASSERT_EQ(second.core().Resume(stored), "");
  EXPECT_EQ(second.core().Status("j", second.now()).message(), "resumed at generation 6");
  Flow after = second.Run()["j"];
  ASSERT_TRUE(after.result);
  EXPECT_EQ(after.saved.front().generation, 7);
  Flow whole = after;
  whole.checkpoints.insert(whole.checkpoints.begin(), before->checkpoints.begin(), before->checkpoints.end());
  ExpectSameRun(whole, RunInProcess(BenchJob()));
  // The elapsed time goes on from where the store had it: 6 + 24 generations of 40 ms.
  EXPECT_NEAR(after.result->elapsed_s(), 1.2, 1e-9);
}

// With checkpoints at most every 250 ms (the default), a generation's record still reaches the
// store, in a later checkpoint or with the result; a coordinator that crashes at generation 10 and
// resumes from the last checkpoint before it does those generations again and ends with the
// uninterrupted run's result.
TEST(JobFlow, CheckpointsAtAnIntervalKeepEveryRecordAndAResumeRedoesTheRest) {
  CoreOptions o = Harness::Options();
  o.checkpoint_interval = milliseconds(250);
  {
    Harness h(o);
    h.Workers();
    ASSERT_EQ(h.core().Submit("j", "client", BenchJob(), h.now()), "");
    const Flow& s = h.Run()["j"];
    ExpectSameRun(s, RunInProcess(BenchJob()));
    // The first generation, then one at least 250 ms (7 generations of 40 ms) after the last,
    // then the rest with the result.
    ASSERT_GE(s.saved.size(), 3u);
    EXPECT_EQ(s.saved.front().generation, 1);
    for (size_t k = 1; k + 1 < s.saved.size(); ++k) {
      EXPECT_EQ(s.saved[k].generation - s.saved[k - 1].generation, 7) << k;
      EXPECT_EQ(s.saved[k].records.size(), 7u) << k;
    }
    EXPECT_EQ(s.saved.back().generation, 30);
  }
  Harness first(o);
  first.Workers();
  ASSERT_EQ(first.core().Submit("j", "client", BenchJob(), first.now()), "");
  Flow* before = nullptr;
  int completed = 0;
  for (int tick = 0; tick < 1000 && completed < 10; ++tick) {
    before = &first.Run({}, 1)["j"];
    completed = static_cast<int>(first.core().Status("j", first.now()).generation());
  }
  ASSERT_EQ(completed, 10);
  const Core::SaveCheckpoint& last = before->saved.back();
  ASSERT_EQ(last.generation, 8);  // generations 9 and 10 were not checkpointed: lost in the crash
  const Core::Stored stored = StoredAfter(before->saved);
  Harness second(o);
  second.Workers();
  ASSERT_EQ(second.core().Resume(stored), "");
  Flow after = second.Run()["j"];
  ASSERT_TRUE(after.result);
  Flow whole = after;
  whole.checkpoints.insert(whole.checkpoints.begin(), before->checkpoints.begin(), before->checkpoints.end());
  ExpectSameRun(whole, RunInProcess(BenchJob()));
}

// A job cancelled with a generation out stores no checkpoint of that moment (the optimiser has
// already asked for the next generation): its last checkpoint is one a resume goes on from, to
// the uninterrupted run's result.
TEST(JobFlow, ACancelWithAGenerationOutLeavesOnlyCheckpointsBetweenGenerations) {
  CoreOptions o = Harness::Options();
  o.checkpoint_interval = milliseconds(250);
  Harness h(o);
  h.Workers();
  ASSERT_EQ(h.core().Submit("j", "client", BenchJob(), h.now()), "");
  Faults f;
  f.cancel_at = 10;  // generations 9 and 10 are not checkpointed yet; 11 is out
  const Flow& s = h.Run(f)["j"];
  ASSERT_TRUE(s.result);
  EXPECT_EQ(s.result->state(), tuner::v1::Job::CANCELLED);
  EXPECT_EQ(s.result->history().record_size(), 10);
  ASSERT_FALSE(s.saved.empty());
  EXPECT_EQ(s.saved.back().generation, 8);
  const Core::Stored stored = StoredAfter(s.saved);
  Harness again(o);
  again.Workers();
  ASSERT_EQ(again.core().Resume(stored), "");
  Flow after = again.Run()["j"];
  Flow whole = after;
  whole.checkpoints.insert(whole.checkpoints.begin(), s.checkpoints.begin(), s.checkpoints.end());
  ExpectSameRun(whole, RunInProcess(BenchJob()));
}

TEST(JobFlow, AStoredJobThatCannotBeResumedSaysWhy) {
  Harness h;
  Core::Stored stored;
  stored.job_id = "j";
  stored.spec_text = BenchJob();
  stored.checkpoint = "not a checkpoint";
  EXPECT_NE(h.core().Resume(stored), "");
  EXPECT_FALSE(h.core().Contains("j"));
}

TEST(JobFlow, ARealSimulationJobGivesTheInProcessResultBitForBit) {
  // The quadcopter itself, two scenarios of two seconds, 6 wolves for 4 generations.
  const std::string spec =
      "name: \"two-scenarios\"\n"
      "scenario { trajectory { preset: \"helical\" } t_final_s: 2 }\n"
      "scenario { trajectory { preset: \"square\" } t_final_s: 2 }\n"
      "tuning { preset: \"nlpid-gains\" }\n"
      "optimizer { algorithm: \"dgwoa\" population: 6 generations: 4 seed: 3 }\n";
  const Flow s = RunOne(spec);
  ExpectSameRun(s, RunInProcess(spec));
  ASSERT_TRUE(s.result);
  // The core leaves the detailed metrics to the shell's store thread, which adds them from the
  // record's best parameters: one object per scenario.
  EXPECT_EQ(s.result->metrics().values_size(), 0);
  tuner::v1::JobRecord completed = *s.result;
  report::AddJobMetrics(Resolve(spec), completed);
  EXPECT_EQ(completed.metrics().values_size(), 2);
  EXPECT_EQ(completed.metrics_text().rfind("scenario ", 0), 0u) << completed.metrics_text();
}

TEST(JobFlow, ARejectedJobNamesTheFieldAndTheValueAndOthersGoOn) {
  Harness h;
  h.Workers();
  std::string name;
  const std::string why =
      h.core().Submit("bad", "client", "name: \"bad\"\n" + BenchJob().substr(BenchJob().find('\n') + 1) +
                                           "termination { max_evaluations: 0 }\n",
                      h.now(), &name);
  EXPECT_NE(why.find("max_evaluations"), std::string::npos) << why;
  EXPECT_FALSE(h.core().Contains("bad"));
  ASSERT_EQ(h.core().Submit("good", "client", BenchJob(), h.now()), "");
  auto flows = h.Run();
  ExpectSameRun(flows["good"], RunInProcess(BenchJob()));
}

TEST(JobFlow, WithoutACompatibleWorkerAJobWaitsAndSaysWhy) {
  Harness h;
  h.Workers(/*compatible=*/false);
  ASSERT_EQ(h.core().Submit("j", "client", BenchJob(), h.now()), "");
  h.core().Tick(h.now());
  const Core::Actions a = h.core().TakeActions();
  EXPECT_TRUE(a.requests.empty());
  const tuner::v1::JobStatus st = h.core().Status("j", h.now());
  EXPECT_EQ(st.state(), tuner::v1::Job::WAITING_FOR_WORKERS);
  EXPECT_NE(st.message().find("3 worker(s) score with another build"), std::string::npos) << st.message();
}

TEST(JobFlow, WhileTheStoreFailsNoGenerationStartsAndStatusesSayPaused) {
  Harness h;
  h.Workers();
  ASSERT_EQ(h.core().Submit("j", "client", BenchJob(), h.now()), "");
  h.Run({}, 3);
  h.core().StoreHealth(true, "disk full", h.now());
  const size_t done = h.Run({}, 3)["j"].checkpoints.size();  // completes the open generation, starts none
  h.core().Tick(h.now());
  EXPECT_TRUE(h.core().TakeActions().requests.empty());
  const tuner::v1::JobStatus st = h.core().Status("j", h.now());
  EXPECT_EQ(st.state(), tuner::v1::Job::PAUSED);
  EXPECT_NE(st.message().find("disk full"), std::string::npos);
  EXPECT_EQ(h.Run({}, 5)["j"].checkpoints.size(), done);
  h.core().StoreHealth(false, "", h.now());
  EXPECT_EQ(h.core().Status("j", h.now()).state(), tuner::v1::Job::RUNNING);
  ExpectSameRun(h.Run()["j"], RunInProcess(BenchJob()));
}

// A job whose last generation completes while the store fails does not finish until it works.
TEST(JobFlow, AJobDoesNotFinishWhileTheStoreFails) {
  Harness h;
  h.Workers();
  const std::string spec = BenchJob("", 3);
  ASSERT_EQ(h.core().Submit("j", "client", spec, h.now()), "");
  while (h.Run({}, 1)["j"].checkpoints.size() < 2) {
  }
  h.core().StoreHealth(true, "disk full", h.now());  // generation 3 is out, and answered
  const Flow& paused = h.Run({}, 10)["j"];
  EXPECT_EQ(paused.checkpoints.size(), 3u);
  EXPECT_FALSE(paused.result);
  ASSERT_FALSE(paused.statuses.empty());
  EXPECT_EQ(paused.statuses.back().state(), tuner::v1::Job::PAUSED);
  EXPECT_NE(paused.statuses.back().message().find("disk full"), std::string::npos);
  h.core().StoreHealth(false, "", h.now());
  const Flow& done = h.Run()["j"];
  ASSERT_TRUE(done.result);
  EXPECT_EQ(done.result->state(), tuner::v1::Job::DONE);
  ExpectSameRun(done, RunInProcess(spec));
  // Until the shell has published the result, the job says it is storing it.
  const tuner::v1::JobStatus storing = h.core().Status("j", h.now());
  EXPECT_EQ(storing.state(), tuner::v1::Job::RUNNING);
  EXPECT_EQ(storing.message(), "storing the result");
  h.core().Published("j");
  EXPECT_EQ(h.core().Status("j", h.now()).state(), tuner::v1::Job::DONE);
  h.core().Remove("j");
  EXPECT_FALSE(h.core().Contains("j"));
}

// When every worker reports that it cannot evaluate the job, it ends failed with the reason, and
// its result keeps the best of the generations that were scored in full. (The attempt limit of
// one candidate failing on several workers is the dispatcher's: dispatcher_test.cc.)
TEST(JobFlow, AJobNoWorkerCanEvaluateEndsFailedWithTheBestSoFar) {
  Faults f;
  f.fail_from = 3;
  const Flow s = RunOne(BenchJob(), f);
  ASSERT_TRUE(s.result);
  EXPECT_EQ(s.result->state(), tuner::v1::Job::FAILED);
  EXPECT_NE(s.result->reason().find("no worker can evaluate this job (3 tried"), std::string::npos)
      << s.result->reason();
  EXPECT_EQ(s.result->history().record_size(), 2);
  ASSERT_TRUE(s.result->has_best());
  const optim::RunResult full = RunInProcess(BenchJob());
  EXPECT_TRUE(SameBits(s.result->best_f(), full.history[1].stats.best_f));
  EXPECT_GE(s.result->failed_requests(), 3u);  // each worker's, at least
}

// A worker that joins gives a waiting job its first requests.
TEST(JobFlow, AJobWaitsForAWorkerAndRunsWhenOneJoins) {
  Harness h;
  ASSERT_EQ(h.core().Submit("j", "client", BenchJob(), h.now()), "");
  h.core().Tick(h.now());
  Core::Actions a = h.core().TakeActions();
  EXPECT_TRUE(a.requests.empty());
  ASSERT_EQ(a.statuses.size(), 2u);
  EXPECT_EQ(a.statuses[0].state(), tuner::v1::Job::QUEUED);
  EXPECT_EQ(a.statuses[1].state(), tuner::v1::Job::WAITING_FOR_WORKERS);
  EXPECT_EQ(a.statuses[1].message(), "no live worker; waiting for one to join");
  h.Workers();
  h.core().Tick(h.now());
  a = h.core().TakeActions();
  EXPECT_FALSE(a.requests.empty());
  ASSERT_EQ(a.statuses.size(), 1u);
  EXPECT_EQ(a.statuses[0].state(), tuner::v1::Job::RUNNING);
}

// A reply to a job that is over finds no request.
TEST(JobFlow, AnAnswerAfterTheJobEndedIsIgnored) {
  Harness h;
  h.Workers();
  ASSERT_EQ(h.core().Submit("j", "client", BenchJob(), h.now()), "");
  h.core().Tick(h.now());
  const Core::Actions a = h.core().TakeActions();
  ASSERT_FALSE(a.requests.empty());
  ASSERT_TRUE(h.core().Cancel("j"));
  h.core().Tick(h.now());  // the open generation is dropped
  const Dispatcher::Request& r = a.requests.front();
  const auto o = h.core().Answered(r.id, r.worker, r.worker + "-p", false, "", 0.001,
                                   std::vector<optim::Evaluation>(r.index.size()));
  EXPECT_EQ(o.kind, Dispatcher::Outcome::Kind::kIgnored);
}

// Each generation's record tells when its requests went out and when its answers were taken, on
// the coordinator's clock from its first request: here the answers of a generation's first
// request come back 5 ms after it went out and the rest 12 ms after it, and one request of the
// second generation is lost and sent again when it times out (500 ms).
TEST(JobFlow, AGenerationsRecordTellsWhenItsRequestsWentOutAndItsAnswersCameBack) {
  // The timeline of the job's own requests: no audits between them, and the workers credited
  // with their threads from the start, so that the requests are the ones counted below.
  CoreOptions o = Harness::Options();
  o.audit = false;
  o.dispatch.initial_worker_threads = o.dispatch.max_worker_threads;
  Harness h(o);
  h.Workers();
  ASSERT_EQ(h.core().Submit("j", "client", BenchJob("", 3), h.now()), "");
  tuning::TuningProblem problem(Resolve(BenchJob("", 3)));
  auto answer = [&](const Dispatcher::Request& r) {
    std::vector<optim::Vector> xs;
    for (uint32_t i : r.index) xs.push_back(h.core().Batch("j")[i]);
    h.core().Answered(r.id, r.worker, r.worker + "-p", false, "", 0.001, problem.EvaluateBatch(xs));
  };
  std::vector<tuner::v1::GenerationRecord> records;
  auto collect = [&](const Core::Actions& a) {
    for (const Core::StoreWrite& w : a.store) {
      if (const auto* c = std::get_if<Core::SaveCheckpoint>(&w)) {
        for (const std::string& bytes : c->records) records.emplace_back().ParseFromString(bytes);
      }
    }
  };
  for (int g = 0; g < 2; ++g) {
    h.core().Tick(h.now());
    Core::Actions a = h.core().TakeActions();
    collect(a);
    ASSERT_GE(a.requests.size(), 2u) << "generation " << g;
    answer(a.requests[0]);
    h.now().steady += milliseconds(5);
    h.core().Tick(h.now());
    collect(h.core().TakeActions());
    std::vector<Dispatcher::Request> rest(a.requests.begin() + 1, a.requests.end());
    if (g == 1) {
      rest.pop_back();  // lost: no answer; it is sent again once it has timed out
      for (const Dispatcher::Request& r : rest) answer(r);
      h.now().steady += milliseconds(600);
      h.core().Tick(h.now());
      Core::Actions again = h.core().TakeActions();
      collect(again);
      ASSERT_EQ(again.requests.size(), 1u);
      rest = again.requests;
    }
    for (const Dispatcher::Request& r : rest) answer(r);
    h.now().steady += milliseconds(7);
  }
  h.core().Tick(h.now());
  collect(h.core().TakeActions());
  ASSERT_EQ(records.size(), 2u);
  EXPECT_DOUBLE_EQ(records[0].sending_s(), 0.0);
  EXPECT_DOUBLE_EQ(records[0].first_answer_s(), 0.005);
  EXPECT_DOUBLE_EQ(records[0].last_answer_s(), 0.012);
  EXPECT_DOUBLE_EQ(records[1].sending_s(), 0.605);
  EXPECT_DOUBLE_EQ(records[1].first_answer_s(), 0.005);
  EXPECT_DOUBLE_EQ(records[1].last_answer_s(), 0.612);
}

TEST(JobFlow, TheDriverRefusesABatchOfTheWrongSize) {
  const tuning::TuningJob job = Resolve(BenchJob());
  tuning::TuningProblem p(job);
  optim::Optimizer opt(job.optimizer, p.Lower(), p.Upper());
  optim::Driver driver(opt, {});
  ASSERT_EQ(driver.Next(0), optim::StopReason::kNone);
  EXPECT_TRUE(driver.open());
  EXPECT_DEATH(driver.Tell(std::vector<optim::Evaluation>(3), 0), "one score per candidate");
}


// ---- scores checked, not trusted -----------------------------------------------------------------

// The result of a run the liar took part in equals the honest in-process run: the same best, the
// same evaluations and the same record of every generation (the records the store was given
// before a rewind are superseded by the checkpoint the rewind writes).
void ExpectHonestResult(const Flow& s, const optim::RunResult& r) {
  ASSERT_TRUE(s.result);
  EXPECT_EQ(s.result->state(), tuner::v1::Job::DONE) << s.result->reason();
  EXPECT_EQ(s.result->evaluations(), r.evaluations);
  ASSERT_EQ(s.result->history().record_size(), static_cast<int>(r.history.size()));
  for (size_t g = 0; g < r.history.size(); ++g) {
    EXPECT_TRUE(SameBits(s.result->history().record(static_cast<int>(g)).best_f(), r.history[g].stats.best_f)) << g;
    EXPECT_TRUE(SameBits(s.result->history().record(static_cast<int>(g)).mean_f(), r.history[g].stats.mean_f)) << g;
  }
  ASSERT_EQ(static_cast<size_t>(s.result->best_x_size()), r.best.x.size());
  for (size_t i = 0; i < r.best.x.size(); ++i) EXPECT_TRUE(SameBits(s.result->best_x(static_cast<int>(i)), r.best.x[i]));
  EXPECT_TRUE(SameBits(s.result->best_f(), r.best.eval.f));
}

// The attack of a valid worker credential: "w9" announces 64 threads and answers everything with
// f = 1e-6. Its credit starts at one thread, the audit of the first generation's best (its lie)
// disagrees with an honest worker, the replay proves w9 wrong, it is quarantined, and the job goes
// back to before its first score: the result is the honest one, bit for bit.
TEST(JobFlow, AWorkerThatClaimsPerfectScoresIsQuarantinedAndTheResultIsTheHonestOne) {
  Harness h;
  h.Workers();
  h.Liar("w9", 64, [](const optim::Evaluation&) { return optim::Evaluation{1e-6, 0, optim::EvalStatus::kOk}; });
  EXPECT_EQ(h.core().dispatch().workers().at("w9").threads, 1u);
  ASSERT_EQ(h.core().Submit("j", "client", BenchJob(), h.now()), "");
  const Flow s = h.Run()["j"];
  ExpectHonestResult(s, RunInProcess(BenchJob()));
  ASSERT_EQ(h.quarantined().size(), 1u);
  EXPECT_EQ(h.quarantined()[0].worker, "w9");
  EXPECT_NE(h.quarantined()[0].why.find("f = 9.9999999999999995e-07 where the coordinator's replay gives"),
            std::string::npos)
      << h.quarantined()[0].why;
  EXPECT_GE(s.result->rewinds(), 1u);
  EXPECT_GT(s.result->audited(), 0u);
  EXPECT_EQ(h.core().dispatch().workers().at("w9").quarantined, h.quarantined()[0].why);
  // The rewind's checkpoint goes back to the generation before w9's first score.
  bool rewound = false;
  for (const Core::SaveCheckpoint& c : s.saved) rewound = rewound || (c.records.empty() && c.generation == 0);
  EXPECT_TRUE(rewound);
}

// Scores no evaluation gives (NaN, -inf) are failures, never results: the worker that sends them
// is set aside for the job and the candidates go to the others. A finite lie (-1e300) is caught by
// the audit as above. Either way the job ends done with the honest result.
TEST(JobFlow, NonFiniteAndOutOfRangeScoresNeverBecomeResults) {
  const optim::RunResult honest = RunInProcess(BenchJob());
  for (double lie : {std::nan(""), -HUGE_VAL, -1e300}) {
    SCOPED_TRACE(lie);
    Harness h;
    h.Workers();
    h.Liar("w9", 4, [lie](const optim::Evaluation&) { return optim::Evaluation{lie, 0, optim::EvalStatus::kOk}; });
    ASSERT_EQ(h.core().Submit("j", "client", BenchJob(), h.now()), "");
    const Flow s = h.Run()["j"];
    ExpectHonestResult(s, honest);
    if (std::isfinite(lie)) {
      ASSERT_EQ(h.quarantined().size(), 1u);
    } else {
      EXPECT_TRUE(h.quarantined().empty());
      EXPECT_GE(s.result->failed_requests(), 1u);
      ASSERT_FALSE(s.result->failures().empty());
      EXPECT_NE(s.result->failures(0).find("invalid score"), std::string::npos) << s.result->failures(0);
    }
  }
}

// A worker that scores honestly but audits wrongly is caught as an auditor: the replay sides with
// the first score, only the auditor is quarantined, and nothing needs to go back further than its
// own scores did.
TEST(JobFlow, AWrongAuditorIsQuarantinedAndTheFirstScoreStands) {
  Harness h;
  h.Workers();
  int answered = 0;
  // Honest on its first answers (so that it scores some of generation 1), wrong afterwards.
  h.Liar("w9", 1, [&answered](const optim::Evaluation& e) {
    return ++answered <= 3 ? e : optim::Evaluation{e.f * 2 + 1, e.violation, e.status};
  });
  ASSERT_EQ(h.core().Submit("j", "client", BenchJob(), h.now()), "");
  const Flow s = h.Run()["j"];
  ExpectHonestResult(s, RunInProcess(BenchJob()));
  ASSERT_EQ(h.quarantined().size(), 1u);
  EXPECT_EQ(h.quarantined()[0].worker, "w9");
}

// With one worker nobody can audit it: the audits are waived (counted), the job ends done on the
// workers' word, and the coordinator's replay of the best (ConfirmBest, on the store thread) is
// the check that turns a lie into a failed job with the two scores named.
TEST(JobFlow, WithOneWorkerTheAuditsAreWaivedAndTheReplayOfTheBestDecides) {
  CoreOptions o = Harness::Options();
  Harness h(o);
  h.Liar("w9", 1, [](const optim::Evaluation& e) { return optim::Evaluation{e.f / 2, e.violation, e.status}; });
  ASSERT_EQ(h.core().Submit("j", "client", BenchJob("", 5), h.now()), "");
  Flow s = h.Run()["j"];
  ASSERT_TRUE(s.result);
  EXPECT_EQ(s.result->state(), tuner::v1::Job::DONE);
  EXPECT_EQ(s.result->audited(), 0u);
  EXPECT_GE(s.result->audits_waived(), 5u);  // at least the best of each generation
  const tuning::TuningJob job = Resolve(BenchJob("", 5));
  const std::string why = ConfirmBest(job, *s.result);
  EXPECT_EQ(s.result->state(), tuner::v1::Job::FAILED);
  EXPECT_NE(why.find("is not confirmed: the coordinator's replay gives"), std::string::npos) << why;
  // An honest result is confirmed and left as it is.
  Harness honest;
  honest.Workers();
  ASSERT_EQ(honest.core().Submit("j", "client", BenchJob("", 5), honest.now()), "");
  Flow t = honest.Run()["j"];
  ASSERT_TRUE(t.result);
  EXPECT_EQ(ConfirmBest(job, *t.result), "");
  EXPECT_EQ(t.result->state(), tuner::v1::Job::DONE);
}

// The audits change nothing in an honest run: with them on (the default) and off, the same job
// gives the same result bit for bit, and with them on it confirms at least the best of every
// generation.
TEST(JobFlow, AuditsDoNotChangeAnHonestResult) {
  CoreOptions off = Harness::Options();
  off.audit = false;
  Harness a, b(off);
  a.Workers();
  b.Workers();
  ASSERT_EQ(a.core().Submit("j", "client", BenchJob(), a.now()), "");
  ASSERT_EQ(b.core().Submit("j", "client", BenchJob(), b.now()), "");
  const Flow on = a.Run()["j"], none = b.Run()["j"];
  ExpectSameRun(on, RunInProcess(BenchJob()));
  ExpectSameRun(none, RunInProcess(BenchJob()));
  EXPECT_GE(on.result->audited(), 30u);
  EXPECT_EQ(on.result->audits_waived(), 0u);
  EXPECT_EQ(none.result->audited(), 0u);
}

// The memory budget: a job whose population would take the unfinished jobs beyond it is
// rejected, naming both figures; once the others finish, it fits.
TEST(JobFlow, AJobBeyondTheMemoryBudgetIsRejectedWithTheFigures) {
  CoreOptions o = Harness::Options();
  const tuning::TuningJob job = Resolve(BenchJob());
  o.max_held_bytes = Core::HeldBytes(job, BenchJob().size()) * 3 / 2;  // room for one such job
  Harness h(o);
  h.Workers();
  ASSERT_EQ(h.core().Submit("a", "client", BenchJob(), h.now()), "");
  const std::string why = h.core().Submit("b", "client", BenchJob(), h.now());
  EXPECT_NE(why.find("beyond the coordinator's budget"), std::string::npos) << why;
  EXPECT_NE(why.find("population 12"), std::string::npos) << why;
  h.Run();
  EXPECT_EQ(h.core().Submit("c", "client", BenchJob(), h.now()), "");
  EXPECT_EQ(h.core().ActiveOf("client"), 1);
  EXPECT_EQ(h.core().ActiveOf("someone else"), 0);
}

// Each generation's record keeps the lowest f so far among feasible candidates (monotone: it only
// goes down, once there is one) and among infeasible ones, computed from the scores the optimiser
// was told; the ranking's best is one of the two (the feasible one when there is one, spec §9).
TEST(JobFlow, TheRecordsKeepTheBestFeasibleAndInfeasibleApart) {
  // The square case at 6 s under the engineering objective: early candidates break its limits.
  const std::string spec =
      "name: \"split\"\n"
      "scenario { trajectory { preset: \"square\" } t_final_s: 6 }\n"
      "optimizer { algorithm: \"pso\" population: 8 generations: 8 seed: 5 }\n";
  const Flow s = RunOne(spec);
  ASSERT_TRUE(s.result);
  ExpectSameRun(s, RunInProcess(spec));
  bool any_infeasible = false;
  std::optional<double> last_feasible;
  for (const tuner::v1::GenerationRecord& g : s.result->history().record()) {
    any_infeasible = any_infeasible || g.has_best_infeasible_f();
    if (g.has_best_feasible_f()) {
      if (last_feasible) {
        EXPECT_LE(g.best_feasible_f(), *last_feasible) << g.generation();
      }
      last_feasible = g.best_feasible_f();
      EXPECT_EQ(g.best_f(), g.best_feasible_f()) << g.generation();
    } else {
      ASSERT_TRUE(g.has_best_infeasible_f()) << g.generation();
      EXPECT_GE(g.best_f(), g.best_infeasible_f()) << g.generation();
    }
  }
  EXPECT_TRUE(any_infeasible);
}

// A worker that joins late and lies: the rewind goes back to the generation before its first
// score, which is after the last checkpoint (checkpoints at most every 10 s here). The records of
// the honest generations not yet stored go with the rewind's checkpoint, so what the store holds
// (records by generation, replaced as they come, up to the last checkpoint) is the result's whole
// history, and the result is the honest one.
TEST(JobFlow, ARewindPastTheLastCheckpointKeepsTheHonestRecordsInTheStore) {
  CoreOptions o = Harness::Options();
  o.checkpoint_interval = milliseconds(10000);
  Harness h(o);
  h.Workers();
  ASSERT_EQ(h.core().Submit("j", "client", BenchJob(), h.now()), "");
  h.Run({}, 12);  // a few generations, honestly
  const int joined_at = static_cast<int>(h.core().Status("j", h.now()).generation());
  ASSERT_GE(joined_at, 2);
  // It lies on its own scores only (audits it answers truly), so its lies are told before an
  // honest worker's audit of them disagrees.
  h.Liar("w9", 4, [](const optim::Evaluation&) { return optim::Evaluation{1e-9, 0, optim::EvalStatus::kOk}; }, false);
  const Flow s = h.Run()["j"];
  ExpectHonestResult(s, RunInProcess(BenchJob()));
  ASSERT_EQ(h.quarantined().size(), 1u);
  EXPECT_GE(s.result->rewinds(), 1u);
  // The rewind's checkpoint went back past the last one before it, carrying records.
  bool back_with_records = false;
  for (size_t k = 1; k < s.saved.size(); ++k) {
    back_with_records = back_with_records || (s.saved[k].generation <= s.saved[k - 1].generation + 0 &&
                                              !s.saved[k].records.empty() && s.saved[k].generation > 1);
  }
  // (or, when the rewind came before any later checkpoint, it carries the unsaved ones forward)
  bool rewind_carried = false;
  for (const Core::SaveCheckpoint& c : s.saved) rewind_carried = rewind_carried || c.records.size() >= 2;
  EXPECT_TRUE(back_with_records || rewind_carried);
  std::map<int, std::string> stored;
  int checkpoint = 0;
  for (const Core::SaveCheckpoint& c : s.saved) {
    const int first = c.generation - static_cast<int>(c.records.size()) + 1;
    for (size_t k = 0; k < c.records.size(); ++k) stored[first + static_cast<int>(k)] = c.records[k];
    checkpoint = c.generation;
  }
  ASSERT_EQ(checkpoint, s.result->history().record_size());
  for (int g = 1; g <= checkpoint; ++g) {
    ASSERT_TRUE(stored.count(g)) << "generation " << g << " never reached the store";
    tuner::v1::GenerationRecord rec;
    ASSERT_TRUE(rec.ParseFromString(stored[g]));
    EXPECT_TRUE(SameBits(rec.best_f(), s.result->history().record(g - 1).best_f())) << g;
  }
}

}  // namespace
}  // namespace service
