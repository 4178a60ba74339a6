// The coordinator's dispatch rules with virtual time: no DDS, no processes, no sleeping. The
// clock is a time point the test moves; workers and answers are calls.
#include "service/dispatcher.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>

namespace service {
namespace {

using std::chrono::milliseconds;
using Kind = Dispatcher::Outcome::Kind;

// Scores for every candidate of a request (their values do not matter to the dispatch rules).
std::vector<optim::Evaluation> Blank(const Dispatcher::Request& r) {
  return std::vector<optim::Evaluation>(r.index.size());
}

// Limits that credit workers with what they announce from the start, for the tests of the sizing
// rules (the credit is learnt otherwise: WorkersEarnTheThreadsTheyAreCreditedWith).
DispatchLimits Trusting() {
  DispatchLimits l;
  l.initial_worker_threads = l.max_worker_threads;
  return l;
}

struct Fixture {
  DispatchLimits limits = Trusting();
  Dispatcher::Time now{};  // virtual time
  Dispatcher d{limits, 1};

  Fixture() = default;
  explicit Fixture(DispatchLimits l) : limits(l), d(l, 1) {}
  void Join(const std::string& id, uint32_t threads = 1, uint32_t capacity = 2, const std::string& participant = "") {
    d.Announced(id, participant.empty() ? id + "-p1" : participant, threads, capacity, true);
    d.Matched(id);
  }
  // Job "j" with its cost learnt: a first generation of `first` candidates scored at
  // `seconds_per_candidate` each, then generation 1 of `next` candidates opened.
  void LearnCostThenOpen(size_t first, double seconds_per_candidate, size_t next) {
    d.AddJob("j", 0);
    d.OpenGeneration("j", 0, first);
    ScoreAll(d.Next(now), seconds_per_candidate);
    ASSERT_TRUE(d.Complete("j"));
    d.CloseGeneration("j");
    d.OpenGeneration("j", 1, next);
  }
  // Answers every request with scores; returns how many candidates were accepted.
  size_t ScoreAll(const std::vector<Dispatcher::Request>& rs, double seconds_per_candidate = 0.001) {
    size_t n = 0;
    for (const auto& r : rs) {
      const auto& w = d.workers().at(r.worker);
      n += d.Answered(r.id, r.worker, w.participant, false, "", seconds_per_candidate * r.index.size(), Blank(r)).accepted.size();
    }
    return n;
  }
};

size_t Candidates(const std::vector<Dispatcher::Request>& rs) {
  size_t n = 0;
  for (const auto& r : rs) n += r.index.size();
  return n;
}

TEST(Dispatcher, AGenerationIsCompleteOnceEveryCandidateIsScored) {
  Fixture f;
  f.Join("w1", 2, 4);
  f.d.AddJob("j", 0);
  f.d.OpenGeneration("j", 0, 10);
  const auto rs = f.d.Next(f.now);
  EXPECT_EQ(Candidates(rs), 10u);
  EXPECT_FALSE(f.d.Complete("j"));
  EXPECT_TRUE(f.d.Next(f.now).empty());  // nothing pending
  EXPECT_EQ(f.ScoreAll(rs), 10u);
  EXPECT_TRUE(f.d.Complete("j"));
  // A duplicate answer finds no request.
  EXPECT_EQ(f.d.Answered(rs[0].id, rs[0].worker, "w1-p1", false, "", 0, Blank(rs[0])).kind, Kind::kIgnored);
}

// A request past its deadline goes to another worker; its worker is out of the rotation until it
// answers; the loss is counted but does not fail the job; the late answer is ignored.
TEST(Dispatcher, ALateRequestIsReassignedAndItsWorkerSetAside) {
  DispatchLimits l;
  l.request_timeout = milliseconds(1000);
  Fixture f(l);
  f.Join("slow", 1, 1);
  f.d.AddJob("j", 4);
  f.d.OpenGeneration("j", 0, 4);
  const auto first = f.d.Next(f.now);
  ASSERT_EQ(first.size(), 1u);
  EXPECT_EQ(first[0].worker, "slow");
  f.Join("fast", 1, 1);
  f.now += milliseconds(999);
  EXPECT_TRUE(f.d.Expire(f.now).empty());
  EXPECT_TRUE(f.d.Next(f.now).empty());  // not late yet: still out
  f.now += milliseconds(2);
  EXPECT_EQ(f.d.Expire(f.now), std::vector<std::string>{"slow"});
  EXPECT_TRUE(f.d.workers().at("slow").hung);
  const auto again = f.d.Next(f.now);
  ASSERT_EQ(again.size(), 1u);
  EXPECT_EQ(again[0].worker, "fast");
  EXPECT_EQ(again[0].index, first[0].index);
  EXPECT_EQ(again[0].attempt, 1u);  // the candidates have been out once before
  EXPECT_EQ(f.d.WorkOf("j").lost_requests, 1u);
  EXPECT_TRUE(f.d.WorkOf("j").fail_reason.empty());
  EXPECT_EQ(f.d.Answered(first[0].id, "slow", "slow-p1", false, "", 0, Blank(first[0])).kind, Kind::kIgnored);
  EXPECT_EQ(f.ScoreAll(again), 4u);
  EXPECT_TRUE(f.d.Complete("j"));
}

TEST(Dispatcher, AHungWorkerThatAnswersGetsWorkAgain) {
  DispatchLimits l;
  l.request_timeout = milliseconds(10);
  Fixture f(l);
  f.Join("w", 1, 2);
  f.d.AddJob("a", 1);
  f.d.OpenGeneration("a", 0, 1);
  const auto ra = f.d.Next(f.now);
  ASSERT_EQ(ra.size(), 1u);
  f.now += milliseconds(5);
  f.d.AddJob("b", 1);
  f.d.OpenGeneration("b", 0, 1);
  const auto rb = f.d.Next(f.now);
  ASSERT_EQ(rb.size(), 1u);
  f.now += milliseconds(6);  // a's request is late, b's is not
  EXPECT_EQ(f.d.Expire(f.now), std::vector<std::string>{"w"});
  EXPECT_TRUE(f.d.Next(f.now).empty());  // its only worker is set aside
  EXPECT_EQ(f.d.ReachOf("a").eligible, 1);  // of this build and able: set aside only for now
  const auto o = f.d.Answered(rb[0].id, "w", "w-p1", false, "", 0.001, Blank(rb[0]));
  EXPECT_TRUE(o.answered_again);
  EXPECT_EQ(o.accepted.size(), 1u);
  const auto again = f.d.Next(f.now);
  ASSERT_EQ(again.size(), 1u);
  EXPECT_EQ(again[0].job, "a");
}

// Failures that workers report count against the candidate: at max_attempts the job cannot go on,
// and the reason names the candidate and the last error. Each failing worker is set aside for the job.
TEST(Dispatcher, ReportedFailuresFailTheJobAtMaxAttempts) {
  DispatchLimits l;
  l.max_attempts = 3;
  Fixture f(l);
  for (const char* w : {"a", "b", "c", "d"}) f.Join(w, 1, 1);
  f.d.AddJob("j", 1);
  f.d.OpenGeneration("j", 0, 1);
  std::set<std::string> tried;
  for (int attempt = 0; attempt < 3; ++attempt) {
    const auto rs = f.d.Next(f.now);
    ASSERT_EQ(rs.size(), 1u);
    EXPECT_EQ(rs[0].attempt, static_cast<uint32_t>(attempt));
    EXPECT_TRUE(tried.insert(rs[0].worker).second) << "a worker that could not do the job got it again";
    const auto o = f.d.Answered(rs[0].id, rs[0].worker, rs[0].worker + "-p1", false, "spec unusable", 0, {});
    EXPECT_EQ(o.kind, Kind::kFailed);
  }
  const auto& w = f.d.WorkOf("j");
  EXPECT_EQ(w.fail_reason, "candidate 0 of generation 1 could not be evaluated on 3 attempts; last: spec unusable");
  EXPECT_EQ(w.failed_requests, 3u);
  EXPECT_EQ(w.failure_reasons.at("spec unusable"), 3u);
  EXPECT_EQ(w.unable.size(), 3u);
  EXPECT_TRUE(f.d.Next(f.now).empty());  // a job that cannot go on gets no more requests
}

TEST(Dispatcher, LossesFailTheJobAtMaxLosses) {
  DispatchLimits l;
  l.max_losses = 2;
  l.request_timeout = milliseconds(5);
  Fixture f(l);
  f.d.AddJob("j", 1);
  f.d.OpenGeneration("j", 0, 1);
  for (int k = 0; k < 2; ++k) {
    f.Join("w" + std::to_string(k), 1, 1);
    const auto rs = f.d.Next(f.now);
    ASSERT_EQ(rs.size(), 1u);
    f.now += milliseconds(6);
    f.d.Expire(f.now);
  }
  EXPECT_EQ(f.d.WorkOf("j").fail_reason,
            "candidate 0 of generation 1 was lost 2 times with the workers evaluating it (they died, hung or left)");
}

// A worker shutting down hands its request back: the candidates go to another worker, and nothing
// is counted against them or the job.
TEST(Dispatcher, AHandBackCountsAsNothing) {
  Fixture f;
  f.Join("leaving", 1, 1);
  f.d.AddJob("j", 3);
  f.d.OpenGeneration("j", 0, 3);
  const auto rs = f.d.Next(f.now);
  ASSERT_EQ(rs.size(), 1u);
  const auto a = f.d.Announced("leaving", "leaving-p1", 1, 0, true);
  EXPECT_TRUE(a.now_leaving);
  EXPECT_EQ(f.d.Answered(rs[0].id, "leaving", "leaving-p1", true, "", 0, {}).kind, Kind::kHandedBack);
  EXPECT_TRUE(f.d.Next(f.now).empty());  // a leaving worker gets nothing
  f.Join("other", 1, 1);
  const auto again = f.d.Next(f.now);
  ASSERT_EQ(again.size(), 1u);
  EXPECT_EQ(again[0].worker, "other");
  EXPECT_EQ(again[0].attempt, 0u);
  EXPECT_EQ(f.d.WorkOf("j").lost_requests + f.d.WorkOf("j").failed_requests, 0u);
  // Its presence then ends cleanly: nothing is counted either.
  size_t lost = 99;
  EXPECT_TRUE(f.d.Left("leaving", "leaving-p1", false, &lost));
  EXPECT_EQ(lost, 0u);
}

// Jobs take turns: with one worker thread free at a time, requests alternate between two jobs.
TEST(Dispatcher, JobsShareWorkersRoundRobin) {
  Fixture f;
  f.Join("w", 1, 1);
  f.d.AddJob("a", 2);
  f.d.AddJob("b", 2);
  f.d.OpenGeneration("a", 0, 8);
  f.d.OpenGeneration("b", 0, 8);
  std::vector<std::string> order;
  for (int k = 0; k < 8; ++k) {
    const auto rs = f.d.Next(f.now);
    ASSERT_EQ(rs.size(), 1u);  // capacity 1: one request out at a time
    order.push_back(rs[0].job);
    f.ScoreAll(rs);
  }
  EXPECT_EQ(order, (std::vector<std::string>{"a", "b", "a", "b", "a", "b", "a", "b"}));
  EXPECT_TRUE(f.d.Complete("a"));
  EXPECT_TRUE(f.d.Complete("b"));
}

// Request sizing: the generation spread over the free threads, at most about 50 ms of work per
// request once the cost is known, rounded up to a multiple of eight (the kernel's lockstep chunks)
// unless that would leave a free thread without a request; long requests (>= 5 ms) wait at the
// coordinator, short ones queue up to the worker's capacity; a job's batch_size overrides it all.
TEST(Dispatcher, RequestsAreSizedByCostAndFreeThreads) {
  Fixture f;
  f.Join("w", 4, 8);
  f.d.AddJob("j", 0);
  f.d.OpenGeneration("j", 0, 64);
  // No cost known: 64 over 4 threads is 16, at most 4 before the cost is measured, rounded up to 8
  // (eight requests of 8 still give every thread one); short until known, so up to capacity.
  auto rs = f.d.Next(f.now);
  ASSERT_EQ(rs.size(), 8u);
  for (const auto& r : rs) EXPECT_EQ(r.index.size(), 8u);
  f.ScoreAll(rs, 0.010);  // 10 ms a candidate
  EXPECT_NEAR(f.d.WorkOf("j").cost_per_candidate_s, 0.010, 1e-12);
  EXPECT_TRUE(f.d.Complete("j"));
  f.d.CloseGeneration("j");
  f.d.OpenGeneration("j", 1, 64);
  // Known cost: 16 capped at 5 (50 ms), rounded up to 8; 80 ms requests are long: one per thread.
  rs = f.d.Next(f.now);
  ASSERT_EQ(rs.size(), 4u);
  for (const auto& r : rs) EXPECT_EQ(r.index.size(), 8u);
  f.ScoreAll(rs, 0.010);
  EXPECT_EQ(f.d.Next(f.now).size(), 4u);  // one per thread again, once they are free
  // Cheap candidates (0.1 ms): the first request takes 64 / 4 = 16; the short requests then queue
  // up to the capacity of 8, each sized for the threads still free.
  Fixture g;
  g.Join("w", 4, 8);
  g.d.AddJob("cheap", 0);
  g.d.OpenGeneration("cheap", 0, 4);
  g.ScoreAll(g.d.Next(g.now), 0.0001);
  g.d.CloseGeneration("cheap");
  g.d.OpenGeneration("cheap", 1, 64);
  rs = g.d.Next(g.now);
  ASSERT_EQ(rs.size(), 8u);
  EXPECT_EQ(rs[0].index.size(), 16u);
  EXPECT_EQ(Candidates(rs), 64u);
  // batch_size wins: requests of 3, the last one what is left.
  Fixture h;
  h.Join("w", 4, 8);
  h.d.AddJob("fixed", 3);
  h.d.OpenGeneration("fixed", 0, 10);
  rs = h.d.Next(h.now);
  ASSERT_EQ(rs.size(), 4u);
  EXPECT_EQ(rs[0].index.size(), 3u);
  EXPECT_EQ(rs[3].index.size(), 1u);
}

// Long requests are shared over the idle threads, not over every thread with room in its
// worker's capacity: 64 one-thread workers (capacity 2) and 256 candidates of 10 ms get one
// request of 4 each, the whole generation at once. Sized over the threads with room, the shares
// shrank as the generation went out (4, then 3, 2, 1) and a quarter of it waited for a second
// round.
TEST(Dispatcher, LongRequestsShareAGenerationEvenlyOverTheIdleThreads) {
  Fixture f;
  for (int i = 0; i < 64; ++i) f.Join("w" + std::to_string(100 + i));
  f.LearnCostThenOpen(64, 0.010, 256);
  const auto rs = f.d.Next(f.now);
  ASSERT_EQ(rs.size(), 64u);
  std::set<std::string> workers;
  for (const auto& r : rs) {
    EXPECT_EQ(r.index.size(), 4u);
    workers.insert(r.worker);
  }
  EXPECT_EQ(workers.size(), 64u);
  EXPECT_EQ(Candidates(rs), 256u);
}

// At a generation's end the share counts the threads still busy with the job: of two one-thread
// workers with 8 candidates of 10 ms each, the first to answer takes half of the 8 left, not all
// of them while the other is about to be free (the generation takes the ideal 120 ms).
TEST(Dispatcher, AtAGenerationsEndTheFirstWorkerFreeTakesItsShareNotTheRest) {
  Fixture f;
  f.Join("a");
  f.Join("b");
  f.LearnCostThenOpen(8, 0.010, 24);
  const auto first = f.d.Next(f.now);
  ASSERT_EQ(first.size(), 2u);
  EXPECT_EQ(first[0].index.size(), 8u);
  EXPECT_EQ(first[1].index.size(), 8u);
  f.ScoreAll({first[0]}, 0.010);
  const auto second = f.d.Next(f.now);
  ASSERT_EQ(second.size(), 1u);
  EXPECT_EQ(second[0].worker, first[0].worker);
  EXPECT_EQ(second[0].index.size(), 4u);
  f.ScoreAll({first[1]}, 0.010);
  const auto third = f.d.Next(f.now);
  ASSERT_EQ(third.size(), 1u);
  EXPECT_EQ(third[0].index.size(), 2u);
}

// A worker restarted under the same id (a new participant) lost what it had: the requests of its
// previous incarnation go back at once, without waiting for their deadline, and the old
// incarnation's answers and the end of its presence are not taken for the new one's.
TEST(Dispatcher, AWorkerRestartedUnderTheSameIdLosesItsRequestsAtOnce) {
  Fixture f;
  f.Join("w", 1, 1, "first");
  f.d.AddJob("j", 5);
  f.d.OpenGeneration("j", 0, 5);
  const auto rs = f.d.Next(f.now);
  ASSERT_EQ(rs.size(), 1u);
  const auto a = f.d.Announced("w", "second", 1, 1, true);
  EXPECT_EQ(a.kind, Dispatcher::Announcement::Kind::kRestarted);
  EXPECT_EQ(a.lost, 1u);
  EXPECT_EQ(f.d.WorkOf("j").lost_requests, 1u);
  // A loss is the worker's: it waits the first backoff (250 ms) before it gets work again.
  EXPECT_TRUE(f.d.Next(f.now).empty());
  f.now += milliseconds(250);
  const auto again = f.d.Next(f.now);
  ASSERT_EQ(again.size(), 1u);
  EXPECT_EQ(again[0].index, rs[0].index);
  // The old incarnation's answer to its request: the request is gone.
  EXPECT_EQ(f.d.Answered(rs[0].id, "w", "first", false, "", 0, Blank(rs[0])).kind, Kind::kIgnored);
  // Its answer to the new request, written by the old participant: refused.
  EXPECT_EQ(f.d.Answered(again[0].id, "w", "first", false, "", 0, Blank(again[0])).kind, Kind::kWrongParticipant);
  // The old incarnation's lease ends: not the new one's.
  EXPECT_FALSE(f.d.Left("w", "first", false));
  EXPECT_EQ(f.d.workers().count("w"), 1u);
  EXPECT_EQ(f.d.Answered(again[0].id, "w", "second", false, "", 0, Blank(again[0])).accepted.size(), 5u);
}

// A worker whose lease ends loses its requests (counted); jobs forget that it could not do them.
TEST(Dispatcher, AWorkerLostWithItsLeaseLosesItsRequestsCounted) {
  Fixture f;
  f.Join("w", 1, 2);
  f.Join("other", 1, 2);
  f.d.AddJob("j", 1);
  f.d.OpenGeneration("j", 0, 4);
  const auto rs = f.d.Next(f.now);
  ASSERT_EQ(rs.size(), 4u);
  const auto mine = std::count_if(rs.begin(), rs.end(), [](const auto& r) { return r.worker == "w"; });
  size_t lost = 0;
  EXPECT_TRUE(f.d.Left("w", "w-p1", false, &lost));
  EXPECT_EQ(lost, static_cast<size_t>(mine));
  EXPECT_EQ(f.d.WorkOf("j").lost_requests, static_cast<uint64_t>(mine));
  EXPECT_EQ(f.d.workers().count("w"), 0u);
}

TEST(Dispatcher, AnswersForAGenerationThatIsOverAreNotTakenAndARemovedJobDropsItsRequests) {
  Fixture f;
  f.Join("w", 1, 4);
  f.d.AddJob("j", 2);
  f.d.OpenGeneration("j", 0, 4);
  const auto rs = f.d.Next(f.now);
  ASSERT_EQ(rs.size(), 2u);
  f.d.CloseGeneration("j");
  f.d.OpenGeneration("j", 1, 4);
  const auto o = f.d.Answered(rs[0].id, "w", "w-p1", false, "", 0.01, Blank(rs[0]));
  EXPECT_EQ(o.kind, Kind::kScored);
  EXPECT_TRUE(o.accepted.empty());  // generation 0 is over
  EXPECT_EQ(f.d.workers().at("w").in_flight, 1);
  f.d.RemoveJob("j");
  EXPECT_EQ(f.d.workers().at("w").in_flight, 0);
  EXPECT_EQ(f.d.FindRequest(rs[1].id), nullptr);
  EXPECT_TRUE(f.d.jobs().empty());
}

// A worker of another build gets no work, and the reach says why the job waits.
TEST(Dispatcher, AWorkerOfAnotherBuildGetsNothing) {
  Fixture f;
  f.d.Announced("old", "old-p1", 4, 8, false);
  f.d.Matched("old");
  f.d.AddJob("j", 0);
  f.d.OpenGeneration("j", 0, 8);
  EXPECT_TRUE(f.d.Next(f.now).empty());
  const auto r = f.d.ReachOf("j");
  EXPECT_EQ(r.reachable, 1);
  EXPECT_EQ(r.other_build, 1);
  EXPECT_EQ(r.eligible, 0);
  // A request that could not be sent goes back to pending.
  f.Join("new", 1, 1);
  const auto rs = f.d.Next(f.now);
  ASSERT_EQ(rs.size(), 1u);
  f.d.Unsent(rs[0]);
  EXPECT_EQ(f.d.workers().at("new").in_flight, 0);
  EXPECT_EQ(Candidates(f.d.Next(f.now)), rs[0].index.size());
}

// The open generation's scores live in its slots: each answer's scores land at their candidates'
// indices whatever the order the answers come in, and a later answer for a slot already scored
// (a reassigned request's first worker speaking late) changes nothing.
TEST(Dispatcher, TheGenerationKeepsEachScoreAtItsCandidatesIndex) {
  Fixture f;
  f.Join("a", 1, 2);
  f.Join("b", 1, 2);
  f.d.AddJob("j", 2);
  f.d.OpenGeneration("j", 0, 6);
  // Each candidate i is scored 10 + i; the answers come back last request first.
  auto answer = [&](std::vector<Dispatcher::Request> rs) {
    std::reverse(rs.begin(), rs.end());
    for (const auto& r : rs) {
      std::vector<optim::Evaluation> scores;
      for (uint32_t i : r.index) scores.push_back(optim::Evaluation{10.0 + i, 0, optim::EvalStatus::kOk});
      f.d.Answered(r.id, r.worker, r.worker + "-p1", false, "", 0.001, scores);
    }
  };
  std::vector<Dispatcher::Request> rs = f.d.Next(f.now);
  ASSERT_FALSE(rs.empty());
  answer(rs);
  while (!f.d.Complete("j")) {
    const auto more = f.d.Next(f.now);
    ASSERT_FALSE(more.empty());
    answer(more);
  }
  const std::vector<optim::Evaluation> got = f.d.Scores("j");
  ASSERT_EQ(got.size(), 6u);
  for (size_t i = 0; i < got.size(); ++i) EXPECT_EQ(got[i].f, 10.0 + static_cast<double>(i)) << i;
}

// A worker is credited with the threads it shows, not those it claims: one to start, one more
// each time it answers with every credited thread busy, up to its claim; a timeout halves it.
TEST(Dispatcher, WorkersEarnTheThreadsTheyAreCreditedWith) {
  DispatchLimits l;  // the defaults: credit learnt from one thread
  l.request_timeout = milliseconds(1000);
  Fixture f(l);
  f.Join("big", 64, 128);
  EXPECT_EQ(f.d.workers().at("big").threads, 1u);
  EXPECT_EQ(f.d.workers().at("big").capacity, 2u);
  f.d.AddJob("j", 1);
  f.d.OpenGeneration("j", 0, 10000);
  // At first two requests (one credited thread and one queued behind it), then more each round
  // as its answers show it keeps up: every answer with all credited threads busy earns one.
  auto rs = f.d.Next(f.now);
  EXPECT_EQ(rs.size(), 2u);
  uint32_t before = 1;
  for (int round = 0; round < 12 && before < 64; ++round) {
    f.ScoreAll(rs);
    const uint32_t now_credited = f.d.workers().at("big").threads;
    EXPECT_GT(now_credited, before) << round;
    EXPECT_LE(now_credited, 64u);
    before = now_credited;
    rs = f.d.Next(f.now);
    EXPECT_EQ(rs.size(), std::min<size_t>(2 * now_credited, 128));
  }
  EXPECT_EQ(before, 64u);  // shown, the claim is honoured
  const uint32_t earned = f.d.workers().at("big").threads;
  EXPECT_LE(earned, 64u);
  // A request it lets time out halves the credit.
  ASSERT_FALSE(rs.empty());  // the last round's requests are still out
  f.now += milliseconds(1001);
  f.d.Expire(f.now);
  EXPECT_EQ(f.d.workers().at("big").threads, std::max(1u, earned / 2));
  // Never beyond the claim, nor beyond max_worker_threads.
  DispatchLimits small;
  small.initial_worker_threads = 1000;
  small.max_worker_threads = 8;
  Fixture g(small);
  g.Join("liar", 64, 128);
  EXPECT_EQ(g.d.workers().at("liar").threads, 8u);
  g.Join("modest", 2, 4);
  EXPECT_EQ(g.d.workers().at("modest").threads, 2u);
}

// A NaN, an infinite f or a negative violation is the worker's failure, never a score.
TEST(Dispatcher, AnInvalidScoreIsAFailureOfItsWorker) {
  Fixture f;
  f.Join("a", 1, 1);
  f.d.AddJob("j", 2);
  f.d.OpenGeneration("j", 0, 2);
  const auto rs = f.d.Next(f.now);
  ASSERT_EQ(rs.size(), 1u);
  const auto o = f.d.Answered(rs[0].id, "a", "a-p1", false, "", 0.001,
                              {optim::Evaluation{1, 0, optim::EvalStatus::kOk}, optim::Evaluation{std::nan(""), 0, optim::EvalStatus::kOk}});
  EXPECT_EQ(o.kind, Kind::kFailed);
  EXPECT_FALSE(f.d.Complete("j"));
  EXPECT_EQ(f.d.WorkOf("j").unable.at("a"), "invalid score for candidate 1: f is nan");
  EXPECT_EQ(ScoreProblem(optim::Evaluation{1, -1, optim::EvalStatus::kOk}), "violation is -1.000000");
  EXPECT_EQ(ScoreProblem(optim::Evaluation{-HUGE_VAL, 0, optim::EvalStatus::kOk}), "f is -inf");
  EXPECT_EQ(ScoreProblem(optim::Evaluation{-1e300, 0, optim::EvalStatus::kOk}), "");  // finite: for the audit
}

// An audit goes to a worker other than the scorer, carries its own free vector, and its answer
// either confirms the score (the same bits) or reports the two scores; with no other worker it is
// waived, counted.
TEST(Dispatcher, AnAuditGoesToAnotherWorkerAndReportsADisagreement) {
  Fixture f;
  f.Join("a", 1, 2);
  f.d.AddJob("j", 0);
  const optim::Evaluation first{2.5, 0, optim::EvalStatus::kOk};
  f.d.AddAudit("j", {.generation = 0, .index = 3, .x = {1, 2}, .score = first, .scorer = "a"});
  f.d.AddAudit("j", {.generation = 0, .index = 5, .x = {3, 4}, .score = first, .scorer = "a"});
  EXPECT_TRUE(f.d.Next(f.now).empty());  // only the scorer: waived
  EXPECT_EQ(f.d.WorkOf("j").waived, 2u);
  EXPECT_TRUE(f.d.WorkOf("j").audits.empty());
  f.Join("b", 1, 2);
  f.d.AddAudit("j", {.generation = 1, .index = 3, .x = {1, 2}, .score = first, .scorer = "a"});
  f.d.AddAudit("j", {.generation = 1, .index = 5, .x = {3, 4}, .score = first, .scorer = "a"});
  // Between generations (nothing open: the job is confirming its result) they go out at once,
  // together: one request.
  const auto rs = f.d.Next(f.now);
  ASSERT_EQ(rs.size(), 1u);
  EXPECT_TRUE(rs[0].audit);
  EXPECT_EQ(rs[0].worker, "b");
  EXPECT_EQ(rs[0].index, (std::vector<uint32_t>{3, 5}));
  EXPECT_EQ(rs[0].x, (std::vector<optim::Vector>{{1, 2}, {3, 4}}));
  const optim::Evaluation other{2.5000000000000004, 0, optim::EvalStatus::kOk};
  const auto o = f.d.Answered(rs[0].id, "b", "b-p1", false, "", 0.001, {first, other});
  EXPECT_EQ(o.kind, Kind::kScored);
  EXPECT_EQ(f.d.WorkOf("j").audited, 1u);
  ASSERT_EQ(o.mismatches.size(), 1u);
  EXPECT_EQ(o.mismatches[0].audit.index, 5u);
  EXPECT_EQ(o.mismatches[0].audit.scorer, "a");
  EXPECT_TRUE(SameScore(o.mismatches[0].second, other));
  EXPECT_TRUE(f.d.WorkOf("j").audits.empty());
}

// While a generation is open, audits wait until eight are due (one candidate alone costs a worker
// about as long as a lockstep chunk of eight), and then fill what the generation leaves free.
TEST(Dispatcher, AuditsWaitForALaneBatchWhileAGenerationIsOpen) {
  Fixture f;
  f.Join("a", 1, 2);
  f.Join("b", 1, 2);
  f.d.AddJob("j", 0);
  f.d.OpenGeneration("j", 1, 2);
  auto rs = f.d.Next(f.now);
  f.ScoreAll(rs);  // the open generation is all scored: nothing of it is pending
  for (uint32_t i = 0; i < 7; ++i) f.d.AddAudit("j", {.generation = 0, .index = i, .x = {0}, .score = {}, .scorer = "a"});
  EXPECT_TRUE(f.d.Next(f.now).empty());
  f.d.AddAudit("j", {.generation = 0, .index = 7, .x = {0}, .score = {}, .scorer = "a"});
  rs = f.d.Next(f.now);
  ASSERT_EQ(rs.size(), 1u);
  EXPECT_EQ(rs[0].index.size(), 8u);
  EXPECT_EQ(rs[0].worker, "b");
}

// A quarantined worker gets nothing for the service's life, even back under a new participant;
// what it had out is dropped uncounted, and the open generation's scores it gave are pending.
TEST(Dispatcher, AQuarantinedWorkerGetsNothingAndItsOpenScoresArePendingAgain) {
  Fixture f;
  f.Join("a", 1, 1);
  f.Join("liar", 1, 1);
  f.d.AddJob("j", 1);
  f.d.OpenGeneration("j", 0, 4);
  auto rs = f.d.Next(f.now);
  ASSERT_EQ(rs.size(), 2u);
  f.ScoreAll(rs);
  rs = f.d.Next(f.now);
  ASSERT_EQ(rs.size(), 2u);
  const auto liars = std::count_if(rs.begin(), rs.end(), [](const auto& r) { return r.worker == "liar"; });
  ASSERT_EQ(liars, 1);
  for (const auto& r : rs) {
    if (r.worker == "a") f.ScoreAll({r});
  }
  EXPECT_EQ(f.d.WorkOf("j").done, 3u);
  EXPECT_TRUE(f.d.Quarantine("liar", "its scores were wrong"));
  EXPECT_FALSE(f.d.Quarantine("liar", "again"));
  EXPECT_EQ(f.d.WorkOf("j").done, 2u);  // its scored one is pending again, its request dropped
  EXPECT_EQ(f.d.WorkOf("j").lost_requests, 0u);
  f.Join("liar", 1, 1, "liar-p2");  // back as a new participant: still quarantined
  EXPECT_EQ(f.d.workers().at("liar").quarantined, "its scores were wrong");
  while (!f.d.Complete("j")) {
    rs = f.d.Next(f.now);
    ASSERT_FALSE(rs.empty());
    for (const auto& r : rs) EXPECT_EQ(r.worker, "a");
    f.ScoreAll(rs);
  }
  EXPECT_EQ(f.d.ReachOf("j").reachable, 1);
}

// A worker that loses request after request (here: it restarts with each one out) pays for it:
// only the first loss of its streak counts against the candidates, it waits longer after each
// (250 ms, 500 ms, ...), and at five in a row it is set aside for good. The job does not fail,
// even with a loss limit of three per candidate.
TEST(Dispatcher, AWorkerThatKeepsLosingRequestsPaysForItNotTheCandidates) {
  DispatchLimits l = Trusting();
  l.max_losses = 3;
  Fixture f(l);
  f.Join("good", 1, 1);
  f.Join("flaky", 1, 1, "flaky-0");
  f.d.AddJob("j", 1);
  f.d.OpenGeneration("j", 0, 100);
  milliseconds wait(250);
  for (int k = 1; k <= 5; ++k) {
    const auto rs = f.d.Next(f.now);
    const auto mine = std::find_if(rs.begin(), rs.end(), [](const auto& r) { return r.worker == "flaky"; });
    ASSERT_NE(mine, rs.end()) << k;
    for (const auto& r : rs) {
      if (r.worker == "good") f.ScoreAll({r});
    }
    f.d.Announced("flaky", "flaky-" + std::to_string(k), 1, 1, true);  // back as a new participant
    int charged = 0;
    for (const auto& c : f.d.WorkOf("j").candidates) charged += c.losses;
    EXPECT_EQ(charged, 1) << k;  // the first loss only
    if (k == 5) break;
    // It waits out its backoff, doubled each time; the good worker does not.
    f.now += wait - milliseconds(1);
    for (const auto& r : f.d.Next(f.now)) {
      EXPECT_EQ(r.worker, "good");
      f.ScoreAll({r});
    }
    f.now += milliseconds(1);
    wait *= 2;
  }
  const auto set_aside = f.d.TakeSetAside();
  ASSERT_EQ(set_aside.size(), 1u);
  EXPECT_EQ(set_aside[0].first, "flaky");
  EXPECT_NE(set_aside[0].second.find("lost 5 requests in a row"), std::string::npos);
  EXPECT_EQ(f.d.WorkOf("j").fail_reason, "");
  EXPECT_EQ(f.d.WorkOf("j").lost_requests, 5u);
  // Set aside for its losses, it can still be proven wrong by an audit: that quarantine takes
  // effect (its caller rewinds the jobs it scored for), once.
  EXPECT_TRUE(f.d.Quarantine("flaky", "scored candidate 3 wrong"));
  EXPECT_FALSE(f.d.Quarantine("flaky", "again"));
  EXPECT_EQ(f.d.workers().at("flaky").quarantined, "scored candidate 3 wrong");
  // A worker that answers ends its streak.
  Fixture g(l);
  g.Join("w", 1, 1);
  g.d.AddJob("j", 1);
  g.d.OpenGeneration("j", 0, 4);
  g.d.Announced("w", "w-p2", 1, 1, true);
  auto rs = g.d.Next(g.now);
  ASSERT_EQ(rs.size(), 1u);
  g.d.Announced("w", "w-p3", 1, 1, true);  // lost: its first
  g.now += milliseconds(250);
  rs = g.d.Next(g.now);
  ASSERT_EQ(rs.size(), 1u);
  g.d.Answered(rs[0].id, "w", "w-p3", false, "", 0.001, Blank(rs[0]));
  rs = g.d.Next(g.now);
  ASSERT_EQ(rs.size(), 1u);
  g.d.Announced("w", "w-p4", 1, 1, true);  // a first loss again: charged
  EXPECT_EQ(g.d.WorkOf("j").candidates[rs[0].index[0]].losses, 1);
}

// Once a candidate's cost is known, a request's deadline is ten times its expected work, at least
// two seconds and at most the request timeout (60 s).
TEST(Dispatcher, DeadlinesComeFromTheMeasuredCost) {
  Fixture f;
  f.Join("w", 1, 2);
  f.d.AddJob("j", 5);
  f.d.OpenGeneration("j", 0, 5);
  auto rs = f.d.Next(f.now);
  ASSERT_EQ(rs.size(), 1u);
  EXPECT_EQ(rs[0].deadline - f.now, milliseconds(60000));  // no cost known yet
  f.ScoreAll(rs, 0.010);
  f.d.CloseGeneration("j");
  f.d.OpenGeneration("j", 1, 5);
  rs = f.d.Next(f.now);
  ASSERT_EQ(rs.size(), 1u);
  EXPECT_EQ(rs[0].deadline - f.now, milliseconds(2000));  // 10 x 5 x 10 ms = 0.5 s: the floor
  f.ScoreAll(rs, 0.2);  // now 0.8 x 10 + 0.2 x 200 ms = 48 ms a candidate
  f.d.CloseGeneration("j");
  f.d.OpenGeneration("j", 2, 5);
  rs = f.d.Next(f.now);
  ASSERT_EQ(rs.size(), 1u);
  EXPECT_EQ(std::chrono::duration_cast<milliseconds>(rs[0].deadline - f.now), milliseconds(2400));
}

// A request out three times its expected work while another worker is idle, with nothing else of
// its job to send, is copied to that worker; whichever answer comes first counts, and the other
// changes nothing.
TEST(Dispatcher, AStragglerIsCopiedToAnIdleWorkerAndTheFirstAnswerCounts) {
  Fixture f;
  f.Join("slow", 1, 1);
  f.Join("fast", 1, 1);
  f.LearnCostThenOpen(2, 0.010, 8);  // 10 ms a candidate; generation 1 of 8 candidates
  auto rs = f.d.Next(f.now);
  ASSERT_EQ(rs.size(), 2u);
  const auto slow = *std::find_if(rs.begin(), rs.end(), [](const auto& r) { return r.worker == "slow"; });
  const auto fast = *std::find_if(rs.begin(), rs.end(), [](const auto& r) { return r.worker == "fast"; });
  f.ScoreAll({fast});
  EXPECT_TRUE(f.d.Next(f.now).empty());  // not late yet
  f.now += milliseconds(static_cast<int>(3 * 10 * slow.index.size()));
  rs = f.d.Next(f.now);
  ASSERT_EQ(rs.size(), 1u);
  EXPECT_EQ(rs[0].worker, "fast");
  EXPECT_EQ(rs[0].index, slow.index);
  EXPECT_TRUE(f.d.Next(f.now).empty());  // one copy only
  EXPECT_EQ(f.ScoreAll(rs), slow.index.size());
  EXPECT_TRUE(f.d.Complete("j"));
  EXPECT_TRUE(f.ScoreAll({slow}) == 0);  // the original, late: nothing more
  EXPECT_EQ(f.d.WorkOf("j").lost_requests, 0u);
}

// Workers are shared between clients before jobs: a client with three jobs and one with a single
// job take turns, the first client's jobs in rotation among themselves.
TEST(Dispatcher, WorkersAreSharedBetweenClientsFirst) {
  Fixture f;
  f.Join("w", 1, 1);
  for (const char* id : {"a1", "a2", "a3"}) {
    f.d.AddJob(id, 2, "alice");
    f.d.OpenGeneration(id, 0, 8);
  }
  f.d.AddJob("b1", 2, "bob");
  f.d.OpenGeneration("b1", 0, 8);
  std::vector<std::string> order;
  for (int k = 0; k < 8; ++k) {
    const auto rs = f.d.Next(f.now);
    ASSERT_EQ(rs.size(), 1u);
    order.push_back(rs[0].job);
    f.ScoreAll(rs);
  }
  // Each turn goes to the client with nothing out, the rotation's next first: bob has one job,
  // alice's three take her turns in order.
  EXPECT_EQ(order, (std::vector<std::string>{"a1", "b1", "a2", "b1", "a3", "b1", "a1", "b1"}));
}

// A hung worker's late answer to a request that expired says it is alive: it gets work again (a
// lone worker that paused past a deadline would otherwise never be sent anything more). A time
// it reports that is not a number, or negative, leaves the job's cost as it was.
TEST(Dispatcher, AHungWorkersLateAnswerBringsItBackAndABadTimeIsIgnored) {
  DispatchLimits l;
  l.request_timeout = milliseconds(1000);
  Fixture f(l);
  f.Join("w", 1, 1);
  f.d.AddJob("j", 2);
  f.d.OpenGeneration("j", 0, 4);
  auto rs = f.d.Next(f.now);
  ASSERT_EQ(rs.size(), 1u);
  f.ScoreAll(rs, 0.01);
  const double cost = f.d.WorkOf("j").cost_per_candidate_s;
  rs = f.d.Next(f.now);
  ASSERT_EQ(rs.size(), 1u);
  f.now += milliseconds(2001);
  EXPECT_EQ(f.d.Expire(f.now), std::vector<std::string>{"w"});
  EXPECT_TRUE(f.d.Next(f.now).empty());  // hung: nothing for it
  const auto late = f.d.Answered(rs[0].id, "w", "w-p1", false, "", 0.02, Blank(rs[0]));
  EXPECT_EQ(late.kind, Kind::kIgnored);
  EXPECT_TRUE(late.answered_again);
  EXPECT_FALSE(f.d.workers().at("w").hung);
  f.now += milliseconds(500);  // past the backoff of its loss
  rs = f.d.Next(f.now);
  ASSERT_EQ(rs.size(), 1u);
  f.d.Answered(rs[0].id, "w", "w-p1", false, "", std::nan(""), Blank(rs[0]));
  EXPECT_EQ(f.d.WorkOf("j").cost_per_candidate_s, cost);
}

}  // namespace
}  // namespace service
