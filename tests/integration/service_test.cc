// The service end to end: real coordinator and worker processes over real DDS on loopback, a real
// SQLite store, each test on a domain of its own, every wait bounded.
#include <google/protobuf/util/message_differencer.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>

#include "common/job_state.h"
#include "harness.h"
#include "optim/registry.h"
#include "service/client.h"
#include "store/job_store.h"
#include "transport/bus.h"
#include "tuning/fingerprint.h"

namespace {

using namespace std::chrono_literals;
using harness::Proc;
using harness::System;
using transport::JobState;

// A distributed result equals the in-process run bit for bit: every generation's best and mean,
// the best parameters and the evaluation count.
void ExpectSameAsReference(const tuner::v1::JobRecord& r, const optim::RunResult& ref) {
  ASSERT_TRUE(r.has_best());
  ASSERT_TRUE(ref.has_best);
  const double best_f = r.best_f();
  EXPECT_EQ(std::memcmp(&best_f, &ref.best.eval.f, sizeof(double)), 0) << best_f << " vs " << ref.best.eval.f;
  EXPECT_EQ(harness::Vec(r.best_x()), ref.best.x);
  EXPECT_EQ(r.evaluations(), ref.evaluations);
  ASSERT_EQ(static_cast<size_t>(r.history().record_size()), ref.history.size());
  for (size_t g = 0; g < ref.history.size(); ++g) {
    const tuner::v1::GenerationRecord& h = r.history().record(static_cast<int>(g));
    EXPECT_EQ(h.best_f(), ref.history[g].stats.best_f) << "generation " << g + 1;
    EXPECT_EQ(h.mean_f(), ref.history[g].stats.mean_f) << "generation " << g + 1;
    EXPECT_EQ(h.std_f(), ref.history[g].stats.std_f) << "generation " << g + 1;
  }
}

bool WaitForGeneration(service::Client& c, const std::string& id, uint32_t generation) {
  return c.WaitUntil(
      [&] {
        auto p = c.Progress(id);
        return p && p->latest().generation() >= generation;
      },
      60s);
}

// Waits (bounded) until a process's log contains `text`.
bool LogShows(Proc& p, const std::string& text, std::chrono::milliseconds timeout = 10s) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (p.Log().find(text) == std::string::npos) {
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::sleep_for(50ms);
  }
  return true;
}

tuner::v1::JobRecord RunToEnd(service::Client& c, const std::string& id, std::chrono::milliseconds limit = 120s) {
  const auto end = c.WaitForEnd(id, limit);
  EXPECT_TRUE(end.has_value());
  if (!end) return {};
  EXPECT_TRUE(common::IsTerminal(end->state())) << common::JobStateName(end->state());
  auto r = c.Result(id);
  EXPECT_TRUE(r.has_value());
  return r ? *r : tuner::v1::JobRecord{};
}

TEST(Service, SubmitWatchAndResult) {
  System sys("submit");
  auto coord = sys.Coordinator();
  auto w0 = sys.Worker("a");
  auto w1 = sys.Worker("b");
  service::Client c(sys.domain());
  ASSERT_TRUE(c.Connect(20s)) << coord->Log();
  ASSERT_TRUE(c.WaitUntil([&] { return c.Workers().size() == 2; }, 20s));
  const std::string spec = harness::QuickJob(12, 6, 20, 3);
  const std::string id = c.Submit(spec);
  uint32_t progress_seen = 0;
  const auto end = c.WaitForEnd(id, 120s, [&] {
    if (auto p = c.Progress(id)) progress_seen = std::max(progress_seen, p->latest().generation());
  });
  ASSERT_TRUE(end.has_value()) << coord->Log();
  EXPECT_EQ(end->state(), tuner::v1::Job::DONE) << end->message();
  EXPECT_EQ(end->generation(), 6u);
  EXPECT_GE(progress_seen, 1u);
  const auto r = c.Result(id);
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->reason(), "generations");
  EXPECT_EQ(r->best_params().size(), 72u);
  EXPECT_EQ(r->free_names().size(), 36u);
  ASSERT_EQ(r->metrics().values_size(), 1);
  EXPECT_TRUE(r->metrics().values(0).struct_value().fields().at("result").struct_value().fields().count("itae"));
  ExpectSameAsReference(*r, harness::Reference(spec));
  // Both workers took part.
  EXPECT_TRUE(c.WaitUntil(
      [&] {
        const auto workers = c.Workers();
        return workers.size() == 2 && workers.begin()->second.evaluated() > 0 && workers.rbegin()->second.evaluated() > 0;
      },
      10s));
}

TEST(Service, IdenticalResultsWithOneTwoAndFourWorkers) {
  const std::string spec = harness::QuickJob(16, 5, 4, 11, "gwo");
  const optim::RunResult ref = harness::Reference(spec);
  for (int n : {1, 2, 4}) {
    System sys("workers" + std::to_string(n));
    auto coord = sys.Coordinator();
    std::vector<std::unique_ptr<Proc>> workers;
    for (int i = 0; i < n; ++i) workers.push_back(sys.Worker(std::string("w").append(std::to_string(i))));
    service::Client c(sys.domain());
    ASSERT_TRUE(c.Connect(20s));
    const std::string id = c.Submit(spec);
    const auto r = RunToEnd(c, id);
    SCOPED_TRACE("workers: " + std::to_string(n));
    ExpectSameAsReference(r, ref);
  }
}

// A job over several scenarios (Case 1 and Case 3, each shortened, with the model feed-forward)
// scores every candidate through the same TuningProblem on the workers as in process: the result
// is the in-process run's, bit for bit, with 1, 2 and 4 workers, after a worker is killed and
// after the coordinator is killed and started again.
TEST(Service, ASeveralScenarioJobEqualsItsInProcessRunWhateverTheWorkersAndFaults) {
  const std::string spec =
      "name: \"two-cases\"\n"
      "scenario { name: \"helical\" trajectory { preset: \"helical\" } t_final_s: 4 }\n"
      "scenario { name: \"square\" trajectory { preset: \"square\" } t_final_s: 12 weight: 0.5 }\n"
      "controller { feedforward: \"model\" }\n"
      "optimizer { algorithm: \"dgwoa\" population: 12 generations: 40 seed: 7 }\n";
  const optim::RunResult ref = harness::Reference(spec);
  for (int n : {1, 2, 4}) {
    SCOPED_TRACE("workers: " + std::to_string(n));
    System sys("cases" + std::to_string(n));
    auto coord = sys.Coordinator();
    std::vector<std::unique_ptr<Proc>> workers;
    for (int i = 0; i < n; ++i) workers.push_back(sys.Worker("w" + std::to_string(i)));
    service::Client c(sys.domain());
    ASSERT_TRUE(c.Connect(20s));
    ExpectSameAsReference(RunToEnd(c, c.Submit(spec)), ref);
  }
  {
    SCOPED_TRACE("a worker killed");
    System sys("cases-kill");
    auto coord = sys.Coordinator();
    auto steady = sys.Worker("steady");
    auto victim = sys.Worker("victim");
    service::Client c(sys.domain());
    ASSERT_TRUE(c.Connect(20s));
    const std::string id = c.Submit(spec);
    ASSERT_TRUE(WaitForGeneration(c, id, 2)) << coord->Log();
    victim->Signal(SIGKILL);
    ASSERT_FALSE(common::IsTerminal(c.Status(id)->state()));  // killed mid-job
    const auto r = RunToEnd(c, id, 180s);
    EXPECT_EQ(r.state(), tuner::v1::Job::DONE);
    ExpectSameAsReference(r, ref);
    // The coordinator saw it go (its status is withdrawn from the worker list).
    EXPECT_TRUE(c.WaitUntil([&] { return c.Workers().count("victim") == 0 && c.Workers().count("steady") == 1; }, 15s));
  }
  {
    SCOPED_TRACE("the coordinator killed and started again");
    System sys("cases-restart");
    auto coord = sys.Coordinator();
    auto w = sys.Worker("w");
    std::string id;
    {
      service::Client c(sys.domain());
      ASSERT_TRUE(c.Connect(20s));
      id = c.Submit(spec);
      ASSERT_TRUE(WaitForGeneration(c, id, 3));
      coord->Signal(SIGKILL);
      coord->Wait(10s);
      ASSERT_LT(c.Progress(id)->latest().generation(), 40u);  // killed mid-job
    }
    auto again = sys.Coordinator();
    service::Client c(sys.domain());
    ASSERT_TRUE(c.Connect(20s));
    const auto r = RunToEnd(c, id, 120s);
    EXPECT_EQ(r.state(), tuner::v1::Job::DONE);
    ExpectSameAsReference(r, ref);
  }
}

TEST(Service, WorkerKilledMidJobLosesNoEvaluation) {
  System sys("sigkill");
  auto coord = sys.Coordinator();
  auto steady = sys.Worker("steady");
  auto victim = sys.Worker("victim");
  service::Client c(sys.domain());
  ASSERT_TRUE(c.Connect(20s));
  const std::string spec = harness::QuickJob(16, 12, 30, 5, "pso");
  const std::string id = c.Submit(spec);
  ASSERT_TRUE(WaitForGeneration(c, id, 2)) << coord->Log();
  victim->Signal(SIGKILL);
  const auto r = RunToEnd(c, id, 180s);
  EXPECT_EQ(r.state(), tuner::v1::Job::DONE);
  ExpectSameAsReference(r, harness::Reference(spec));
  EXPECT_TRUE(LogShows(*coord, "worker victim left (lost, lease expired)")) << coord->Log();
}

TEST(Service, WorkerRestartedUnderTheSameIdIsANewParticipant) {
  // A second process announces worker w's id while the first still runs (as a restart does
  // before the old lease has run out): the newcomer is a new participant, the old one's requests
  // are reassigned to it, and from then on only its results count. Then the old one is killed;
  // the end of its presence removes nothing.
  System sys("reborn");
  auto coord = sys.Coordinator();
  auto w = sys.Worker("w");
  service::Client c(sys.domain());
  ASSERT_TRUE(c.Connect(20s));
  const std::string spec = harness::QuickJob(16, 60, 30, 9);  // long enough to span the switch
  const std::string id = c.Submit(spec);
  ASSERT_TRUE(WaitForGeneration(c, id, 2)) << coord->Log();
  auto again = sys.Worker("w");
  ASSERT_TRUE(LogShows(*coord, "worker w restarted (new participant", 20s)) << coord->Log();
  w->Signal(SIGKILL);
  const auto r = RunToEnd(c, id, 180s);
  EXPECT_EQ(r.state(), tuner::v1::Job::DONE);
  ExpectSameAsReference(r, harness::Reference(spec));
  EXPECT_EQ(coord->Log().find("worker w left"), std::string::npos) << coord->Log();
}

TEST(Service, WorkerStoppedWithSigtermHandsBackAndExitsCleanly) {
  System sys("sigterm");
  auto coord = sys.Coordinator();
  auto steady = sys.Worker("steady");
  auto leaving = sys.Worker("leaving");
  service::Client c(sys.domain());
  ASSERT_TRUE(c.Connect(20s));
  const std::string spec = harness::QuickJob(16, 10, 30, 8);
  const std::string id = c.Submit(spec);
  ASSERT_TRUE(WaitForGeneration(c, id, 2));
  leaving->Signal(SIGTERM);
  EXPECT_EQ(leaving->Wait(30s), 0) << leaving->Log();
  const auto r = RunToEnd(c, id, 180s);
  ExpectSameAsReference(r, harness::Reference(spec));
  EXPECT_TRUE(LogShows(*coord, "worker leaving left (clean exit)")) << coord->Log();
}

TEST(Service, InvalidJobIsRejectedWhileAValidOneCompletes) {
  System sys("reject");
  auto coord = sys.Coordinator();
  auto w = sys.Worker("w");
  service::Client c(sys.domain());
  ASSERT_TRUE(c.Connect(20s));
  const std::string good = harness::QuickJob(8, 4, 3, 2);
  const std::string good_id = c.Submit(good);
  const std::string bad_id = c.Submit("scenario { trajectory { preset: \"helical\" } dt_s: -0.001 }");
  const std::string typo_id = c.Submit("scenario { trajectory { preset: \"helical\" } }\noptimiser { }");
  const auto bad = c.WaitForEnd(bad_id, 30s);
  ASSERT_TRUE(bad.has_value());
  EXPECT_EQ(bad->state(), tuner::v1::Job::REJECTED);
  EXPECT_NE(bad->message().find("scenario[0].dt_s"), std::string::npos) << bad->message();
  EXPECT_NE(bad->message().find("-0.001"), std::string::npos) << bad->message();
  // A rejected job has no result: FetchResult says so at once rather than asking for ten minutes.
  EXPECT_FALSE(c.FetchResult(bad_id, 10min).has_value());
  const auto typo = c.WaitForEnd(typo_id, 30s);
  ASSERT_TRUE(typo.has_value());
  EXPECT_EQ(typo->state(), tuner::v1::Job::REJECTED);
  EXPECT_NE(typo->message().find("optimiser"), std::string::npos) << typo->message();
  const auto r = RunToEnd(c, good_id);
  EXPECT_EQ(r.state(), tuner::v1::Job::DONE);
  ExpectSameAsReference(r, harness::Reference(good));
}

TEST(Service, TwoClientsThreeConcurrentJobsNoCrossTalk) {
  System sys("concurrent");
  auto coord = sys.Coordinator();
  auto w0 = sys.Worker("w0");
  auto w1 = sys.Worker("w1");
  service::Client a(sys.domain(), "client-a");
  service::Client b(sys.domain(), "client-b");
  ASSERT_TRUE(a.Connect(20s));
  ASSERT_TRUE(b.Connect(20s));
  // Long enough (about a second each) that all three are surely running at once even when one
  // client's submission is discovered later than the other's.
  const std::string s1 = harness::QuickJob(12, 15, 40, 21, "dgwoa");
  const std::string s2 = harness::QuickJob(12, 15, 40, 22, "gwo");
  const std::string s3 = harness::QuickJob(8, 20, 40, 23, "pso");
  const std::string id1 = a.Submit(s1), id2 = a.Submit(s2), id3 = b.Submit(s3);
  // All three run at once: each gets generations before any finishes.
  bool overlapped = false;
  const auto r3 = b.WaitForEnd(id3, 120s, [&] {
    auto p1 = a.Progress(id1), p2 = a.Progress(id2), p3 = b.Progress(id3);
    a.Poll(0ms);
    if (p1 && p2 && p3 && p1->latest().generation() < 15 && p2->latest().generation() < 15 && p3->latest().generation() < 20) overlapped = true;
  });
  EXPECT_TRUE(overlapped);
  ExpectSameAsReference(RunToEnd(a, id1), harness::Reference(s1));
  ExpectSameAsReference(RunToEnd(a, id2), harness::Reference(s2));
  ExpectSameAsReference(RunToEnd(b, id3), harness::Reference(s3));
}

TEST(Service, CancelStopsAJob) {
  System sys("cancel");
  auto coord = sys.Coordinator();
  auto w = sys.Worker("w");
  service::Client c(sys.domain());
  ASSERT_TRUE(c.Connect(20s));
  const std::string id = c.Submit(harness::QuickJob(8, 500, 10, 4));
  ASSERT_TRUE(WaitForGeneration(c, id, 1));
  // Nor has a running one, and FetchResult returns while it runs (waiting, it would get the result
  // of a job that then ended done).
  EXPECT_FALSE(c.FetchResult(id, 10min).has_value());
  c.Cancel(id);
  const auto r = RunToEnd(c, id, 30s);
  EXPECT_EQ(r.state(), tuner::v1::Job::CANCELLED);
  EXPECT_EQ(r.reason(), "cancelled");
  EXPECT_LT(r.history().record_size(), 500);
  EXPECT_TRUE(r.has_best());
}

// Job ownership by the partition a client writes in (without DDS Security the name is claimed;
// tests/integration/secure_test.sh shows the same with certificates): another client neither sees
// a job nor cancels it nor reads its result; a monitor sees every job and its owner; an admin
// cancels any job.
TEST(Service, AJobIsItsClientsAndAnAdminsAndMonitorsSeeEveryJob) {
  using transport::Role;
  System sys("owners");
  auto coord = sys.Coordinator();
  auto w = sys.Worker("w");
  service::Client alice(sys.domain(), "alice"), bob(sys.domain(), "bob");
  service::Client monitor(sys.domain(), transport::Tenant{Role::kMonitor, "m"});
  service::Client admin(sys.domain(), transport::Tenant{Role::kAdmin, "ops"});
  for (service::Client* c : {&alice, &bob, &monitor, &admin}) ASSERT_TRUE(c->Connect(20s));
  const std::string quick_spec = harness::QuickJob(8, 3, 2, 5);
  const std::string quick = alice.Submit(quick_spec);
  const std::string slow = alice.Submit(harness::QuickJob(8, 500, 2, 6) + "bench_sleep_ms: 10\n");
  const tuner::v1::JobRecord r = RunToEnd(alice, quick);
  EXPECT_EQ(r.state(), tuner::v1::Job::DONE);
  EXPECT_EQ(r.owner(), "client.alice");
  ExpectSameAsReference(r, harness::Reference(quick_spec));
  ASSERT_TRUE(WaitForGeneration(alice, slow, 1));

  // Bob: nothing of alice's jobs, and his cancel and his request for her result are refused.
  bob.Cancel(slow);
  bob.RequestResult(quick);
  EXPECT_TRUE(LogShows(*coord, "client.bob may not cancel job " + slow)) << coord->Log();
  EXPECT_TRUE(LogShows(*coord, "client.bob asked for the result of job " + quick)) << coord->Log();
  bob.Poll(500ms);
  EXPECT_TRUE(bob.statuses().empty());
  EXPECT_FALSE(bob.Result(quick).has_value());
  EXPECT_FALSE(bob.Progress(slow).has_value());
  alice.Poll(200ms);
  ASSERT_TRUE(alice.Status(slow).has_value());
  EXPECT_FALSE(common::IsTerminal(alice.Status(slow)->state()));

  // The monitor sees both jobs, and whose they are; the admin cancels alice's running job.
  ASSERT_TRUE(monitor.WaitUntil([&] { return monitor.Status(quick) && monitor.Status(slow); }, 10s));
  EXPECT_EQ(monitor.Status(slow)->owner(), "client.alice");
  EXPECT_TRUE(monitor.FetchResult(quick, 10s).has_value());
  EXPECT_THROW(monitor.Cancel(slow), std::invalid_argument);
  ASSERT_TRUE(admin.WaitUntil([&] { return admin.Status(slow).has_value(); }, 10s));
  admin.Cancel(slow);
  const tuner::v1::JobRecord cancelled = RunToEnd(alice, slow, 30s);
  EXPECT_EQ(cancelled.state(), tuner::v1::Job::CANCELLED);
  EXPECT_TRUE(LogShows(*coord, "job " + slow + " of client.alice cancelled by admin.ops")) << coord->Log();
  bob.Poll(200ms);
  EXPECT_TRUE(bob.statuses().empty());

  // The store keeps the owner with the job.
  coord->Signal(SIGTERM);
  ASSERT_EQ(coord->Wait(20s), 0);
  store::JobStore st(sys.store());
  EXPECT_EQ(st.Load(slow)->client_id, "client.alice");
}

TEST(Service, JobWaitsForAWorkerThatStartsLater) {
  System sys("late");
  auto coord = sys.Coordinator();
  service::Client c(sys.domain());
  ASSERT_TRUE(c.Connect(20s));
  const std::string spec = harness::QuickJob(8, 4, 3, 9);
  const std::string id = c.Submit(spec);
  ASSERT_TRUE(c.WaitUntil(
      [&] {
        auto s = c.Status(id);
        return s && s->state() == tuner::v1::Job::WAITING_FOR_WORKERS;
      },
      20s));
  EXPECT_NE(c.Status(id)->message().find("waiting"), std::string::npos);
  std::this_thread::sleep_for(500ms);
  auto w = sys.Worker("late");  // learns the spec that was published before it started
  const auto r = RunToEnd(c, id);
  EXPECT_EQ(r.state(), tuner::v1::Job::DONE);
  ExpectSameAsReference(r, harness::Reference(spec));
}

TEST(Service, RestartedCoordinatorResumesFromItsStore) {
  System sys("restart");
  auto coord = sys.Coordinator();
  auto w = sys.Worker("w");
  const std::string spec = harness::QuickJob(12, 14, 20, 6);
  std::string id;
  int64_t submitted_ms = 0;
  {
    service::Client c(sys.domain());
    ASSERT_TRUE(c.Connect(20s));
    id = c.Submit(spec);
    ASSERT_TRUE(WaitForGeneration(c, id, 3));
    submitted_ms = c.Status(id)->submitted_unix_ms();
    coord->Signal(SIGKILL);
    coord->Wait(10s);
  }
  auto again = sys.Coordinator();
  service::Client c(sys.domain());
  ASSERT_TRUE(c.Connect(20s));
  const auto r = RunToEnd(c, id, 120s);
  EXPECT_EQ(r.state(), tuner::v1::Job::DONE);
  ExpectSameAsReference(r, harness::Reference(spec));
  EXPECT_NE(again->Log().find("resumed at generation"), std::string::npos) << again->Log();
  // Only the coordinator's user may read the store (it holds every job's text and result).
  const auto perms = std::filesystem::status(sys.store()).permissions();
  EXPECT_EQ(perms & (std::filesystem::perms::group_all | std::filesystem::perms::others_all),
            std::filesystem::perms::none);
  // The submission time comes from the store, not from the restart (the store keeps seconds).
  const auto st = c.Status(id);
  ASSERT_TRUE(st.has_value());
  EXPECT_GT(submitted_ms, 0);
  EXPECT_LE(std::llabs(st->submitted_unix_ms() - submitted_ms), 1500) << st->submitted_unix_ms() << " vs " << submitted_ms;
  EXPECT_GE(st->finished_unix_ms(), st->submitted_unix_ms());
}

// Every registered algorithm runs distributed as it runs in process: two workers, a checkpoint
// after every generation, the coordinator killed once the job is a few generations in and started
// again on its store, so that the job resumes from that algorithm's own checkpoint (CMA-ES's
// distribution among them); the result is the in-process run's, bit for bit.
TEST(Service, EveryRegisteredAlgorithmResumesFromItsCheckpointAndEqualsItsInProcessRun) {
  for (const optim::AlgorithmInfo& a : optim::Algorithms()) {
    SCOPED_TRACE(a.name);
    System sys("alg-" + a.name);
    const std::vector<std::string> every_generation = {"--checkpoint-interval-ms", "0"};
    auto coord = sys.Coordinator(every_generation);
    auto w0 = sys.Worker("w0");
    auto w1 = sys.Worker("w1");
    const std::string spec = harness::QuickJob(8, 40, 10, 5, a.name.c_str());
    std::string id;
    {
      service::Client c(sys.domain());
      ASSERT_TRUE(c.Connect(20s));
      id = c.Submit(spec);
      // Checkpoints go to the store on its own thread: by generation 8 several are there.
      ASSERT_TRUE(WaitForGeneration(c, id, 8));
      coord->Signal(SIGKILL);
      coord->Wait(10s);
    }
    auto again = sys.Coordinator(every_generation);
    service::Client c(sys.domain());
    ASSERT_TRUE(c.Connect(20s));
    const auto r = RunToEnd(c, id, 120s);
    EXPECT_EQ(r.state(), tuner::v1::Job::DONE);
    ExpectSameAsReference(r, harness::Reference(spec));
    EXPECT_NE(again->Log().find("resumed at generation"), std::string::npos) << again->Log();
    EXPECT_EQ(again->Log().find("resumed at generation 0"), std::string::npos) << again->Log();  // from a checkpoint
  }
}

TEST(Service, FinishedJobsLeaveMemoryAndTheirResultsAreServedFromTheStore) {
  System sys("served");
  // Results stay published for 300 ms, and only the two most recent finished jobs stay listed.
  auto coord = sys.Coordinator({"--result-linger-ms", "300", "--max-listed-finished", "2"});
  auto w = sys.Worker("w");
  std::vector<std::string> ids;
  std::vector<tuner::v1::JobRecord> first;
  {
    service::Client c(sys.domain());
    ASSERT_TRUE(c.Connect(20s));
    for (int seed : {21, 22, 23}) {
      ids.push_back(c.Submit(harness::QuickJob(8, 3, 4, seed)));
      first.push_back(RunToEnd(c, ids.back()));
      ASSERT_TRUE(first.back().has_best());
    }
  }
  std::this_thread::sleep_for(1s);  // well past the linger
  auto same = [](const tuner::v1::JobRecord& a, const tuner::v1::JobRecord& b) {
    const double fa = a.best_f(), fb = b.best_f();
    EXPECT_EQ(std::memcmp(&fa, &fb, sizeof(double)), 0);
    EXPECT_EQ(harness::Vec(a.best_x()), harness::Vec(b.best_x()));
    EXPECT_EQ(a.history().record_size(), b.history().record_size());
    EXPECT_TRUE(google::protobuf::util::MessageDifferencer::Equals(a.metrics(), b.metrics()));
    EXPECT_EQ(a.state(), b.state());
  };
  {
    service::Client c(sys.domain());
    ASSERT_TRUE(c.Connect(20s));
    c.Poll(500ms);
    // Nothing of the finished jobs' results is held on the topic any more, and the oldest job is
    // no longer listed; all three are still in the store.
    for (const auto& id : ids) EXPECT_FALSE(c.Result(id).has_value()) << id;
    EXPECT_FALSE(c.Status(ids[0]).has_value());
    EXPECT_TRUE(c.Status(ids[1]).has_value());
    EXPECT_TRUE(c.Status(ids[2]).has_value());
    for (size_t k = 0; k < ids.size(); ++k) {
      auto r = c.FetchResult(ids[k], 20s);
      ASSERT_TRUE(r.has_value()) << ids[k] << "\n" << coord->Log();
      same(*r, first[k]);
    }
    EXPECT_FALSE(c.FetchResult("no-such-job", 3s).has_value());
  }
  // A restarted coordinator publishes no result at all until asked, and serves them as before.
  coord->Signal(SIGTERM);
  EXPECT_EQ(coord->Wait(20s), 0);
  auto again = sys.Coordinator({"--result-linger-ms", "300", "--max-listed-finished", "2"});
  service::Client c(sys.domain());
  ASSERT_TRUE(c.Connect(20s));
  c.Poll(500ms);
  for (const auto& id : ids) EXPECT_FALSE(c.Result(id).has_value()) << id;
  auto r = c.FetchResult(ids[0], 20s);
  ASSERT_TRUE(r.has_value()) << again->Log();
  same(*r, first[0]);
}

TEST(Service, ASecondCoordinatorRefusesToServeTheDomainAndACrashedOneIsSucceeded) {
  System sys("second");
  auto coord = sys.Coordinator();
  auto w = sys.Worker("w");
  service::Client c(sys.domain());
  ASSERT_TRUE(c.Connect(20s));
  const std::string spec1 = harness::QuickJob(12, 10, 20, 61);
  const std::string id1 = c.Submit(spec1);
  ASSERT_TRUE(WaitForGeneration(c, id1, 2));
  // A second coordinator with a store of its own sees the first and refuses, without having
  // opened its store or published anything.
  const std::string other_store = sys.LogPath("other.sqlite");
  Proc second({sys.Bin("coordinator"), "--domain", std::to_string(sys.domain()), "--store", other_store,
               "--standby-ms", "1000"},
              sys.LogPath("coordinator-second.log"));
  EXPECT_EQ(second.Wait(30s), 1) << second.Log();
  EXPECT_NE(second.Log().find("another coordinator serves DDS domain"), std::string::npos) << second.Log();
  EXPECT_FALSE(std::filesystem::exists(other_store));
  const auto r1 = RunToEnd(c, id1);
  ExpectSameAsReference(r1, harness::Reference(spec1));
  // A coordinator that crashed is succeeded by the next one on its store, once its lease ends.
  const std::string spec2 = harness::QuickJob(12, 10, 20, 62);
  const std::string id2 = c.Submit(spec2);
  ASSERT_TRUE(WaitForGeneration(c, id2, 2));
  coord->Signal(SIGKILL);
  coord->Wait(10s);
  auto next = sys.Coordinator();
  const auto r2 = RunToEnd(c, id2);
  ExpectSameAsReference(r2, harness::Reference(spec2));
  // The first job's result, republished from the store, is the same result.
  ASSERT_TRUE(c.WaitUntil([&] { return c.Result(id1).has_value(); }, 10s));
  ExpectSameAsReference(*c.Result(id1), harness::Reference(spec1));
}

TEST(Service, AFullDiskPausesJobsAndTheyGoOnWhenThereIsRoomAgain) {
  // The store lives on a small tmpfs of its own, which the test fills. The coordinator must pause
  // (a clear status), accept no job, publish no result it has not stored, and go on unchanged.
  System sys("fulldisk");
  const std::string disk = sys.LogPath("disk");
  std::filesystem::create_directories(disk);
  if (geteuid() != 0 || std::system(("mount -t tmpfs -o size=4m tmpfs " + disk + " 2>/dev/null").c_str()) != 0) {
    GTEST_SKIP() << "mounting a small tmpfs needs root";
  }
  struct Unmount {
    std::string dir;
    ~Unmount() { (void)std::system(("umount -l " + dir).c_str()); }
  } unmount{disk};
  const std::string store = disk + "/jobs.sqlite";
  auto coord = std::make_unique<Proc>(
      std::vector<std::string>{sys.Bin("coordinator"), "--domain", std::to_string(sys.domain()), "--store", store},
      sys.LogPath("coordinator.log"));
  auto w = sys.Worker("w");
  service::Client c(sys.domain());
  ASSERT_TRUE(c.Connect(20s));
  const std::string spec1 = harness::QuickJob(12, 30, 5, 81), spec2 = harness::QuickJob(8, 4, 5, 82);
  const std::string id1 = c.Submit(spec1);
  ASSERT_TRUE(WaitForGeneration(c, id1, 2));
  {
    std::ofstream filler(disk + "/filler", std::ios::binary);
    const std::string block(1 << 16, 'x');
    while (filler.write(block.data(), static_cast<std::streamsize>(block.size()))) {
    }
  }
  ASSERT_TRUE(c.WaitUntil(
      [&] {
        const auto st = c.Status(id1);
        return st && st->state() == tuner::v1::Job::PAUSED;
      },
      30s))
      << coord->Log();
  EXPECT_NE(c.Status(id1)->message().find("cannot be written"), std::string::npos) << c.Status(id1)->message();
  // Reads go on; a job submitted now is not accepted while nothing can be stored.
  const std::string id2 = c.Submit(spec2);
  EXPECT_FALSE(c.WaitUntil([&] { return c.Status(id2).has_value(); }, 1500ms));
  EXPECT_FALSE(c.Result(id1).has_value());
  std::filesystem::remove(disk + "/filler");
  const auto r1 = RunToEnd(c, id1);
  ExpectSameAsReference(r1, harness::Reference(spec1));
  const auto r2 = RunToEnd(c, id2);
  ExpectSameAsReference(r2, harness::Reference(spec2));
  // Both results are in the store: a restarted coordinator gives them again when asked.
  coord->Signal(SIGTERM);
  ASSERT_EQ(coord->Wait(20s), 0) << coord->Log();
  auto again = std::make_unique<Proc>(
      std::vector<std::string>{sys.Bin("coordinator"), "--domain", std::to_string(sys.domain()), "--store", store},
      sys.LogPath("coordinator-again.log"));
  service::Client c2(sys.domain());
  ASSERT_TRUE(c2.Connect(20s));
  ASSERT_TRUE(c2.FetchResult(id1, 20s).has_value()) << again->Log();
  ASSERT_TRUE(c2.FetchResult(id2, 20s).has_value()) << again->Log();
  ExpectSameAsReference(*c2.Result(id1), harness::Reference(spec1));
  ExpectSameAsReference(*c2.Result(id2), harness::Reference(spec2));
}

TEST(Service, ASubmissionBeyondTheCoordinatorsJobLimitIsRejectedWithTheLimit) {
  System sys("maxjobs");
  auto coord = sys.Coordinator({"--max-jobs", "1"});
  auto w = sys.Worker("w");
  service::Client c(sys.domain());
  ASSERT_TRUE(c.Connect(20s));
  const std::string spec = harness::QuickJob(8, 30, 5, 91);
  const std::string first = c.Submit(spec);
  ASSERT_TRUE(c.WaitUntil([&] { return c.Status(first).has_value(); }, 20s));
  const std::string second = c.Submit(harness::QuickJob(8, 2, 2, 92));
  const auto end2 = c.WaitForEnd(second, 30s);
  ASSERT_TRUE(end2.has_value());
  EXPECT_EQ(end2->state(), tuner::v1::Job::REJECTED);
  EXPECT_NE(end2->message().find("its limit (--max-jobs 1)"), std::string::npos) << end2->message();
  ExpectSameAsReference(RunToEnd(c, first), harness::Reference(spec));
}

TEST(Service, WatchingClientIsToldWhenTheCoordinatorIsLostAndWhenItIsBack) {
  // The same client watches through a coordinator crash and restart: its view of the job turns
  // to "coordinator lost" once the coordinator's lease expires, and back when it returns.
  System sys("lost");
  auto coord = sys.Coordinator();
  auto w = sys.Worker("w");
  const std::string spec = harness::QuickJob(12, 14, 20, 8);
  service::Client c(sys.domain());
  ASSERT_TRUE(c.Connect(20s));
  const std::string id = c.Submit(spec);
  ASSERT_TRUE(WaitForGeneration(c, id, 2));
  EXPECT_FALSE(c.CoordinatorLost());
  coord->Signal(SIGKILL);
  coord->Wait(10s);
  // Bounded by a few lease durations (2 s in the loopback profile).
  ASSERT_TRUE(c.WaitUntil([&] { return c.Status(id)->state() == tuner::v1::Job::COORDINATOR_LOST; }, 10s));
  EXPECT_TRUE(c.CoordinatorLost());
  auto again = sys.Coordinator();
  ASSERT_TRUE(c.WaitUntil([&] { return c.Status(id)->state() != tuner::v1::Job::COORDINATOR_LOST; }, 20s));
  EXPECT_FALSE(c.CoordinatorLost());
  const auto r = RunToEnd(c, id, 120s);
  EXPECT_EQ(r.state(), tuner::v1::Job::DONE);
  ExpectSameAsReference(r, harness::Reference(spec));
}

TEST(Service, EachRequestReachesOnlyItsWorker) {
  // Eavesdroppers in worker partitions: one in w0's, and one in the partition of a worker that
  // does not exist. Directed delivery means w0's listener sees only w0's requests and the other
  // sees none, so the traffic per evaluation does not grow with the number of workers.
  System sys("directed");
  auto coord = sys.Coordinator();
  auto w0 = sys.Worker("w0");
  auto w1 = sys.Worker("w1");
  transport::Domain d(sys.domain());
  transport::Reader<tuner::v1::EvalRequest> in_w0(d, "tuner.worker.w0");
  transport::Reader<tuner::v1::EvalRequest> in_ghost(d, "tuner.worker.ghost");
  service::Client c(sys.domain());
  ASSERT_TRUE(c.Connect(20s));
  ASSERT_TRUE(c.WaitUntil([&] { return c.Workers().size() == 2; }, 20s));
  ASSERT_TRUE(in_w0.WaitForWriters(1, 20s));
  const std::string id = c.Submit(harness::QuickJob(16, 6, 20, 12));
  size_t seen_w0 = 0, seen_ghost = 0, foreign = 0;
  const auto end = c.WaitForEnd(id, 120s, [&] {
    for (const auto& r : in_w0.Take()) {
      if (!r.valid) continue;
      ++seen_w0;
      if (r.data.worker_id() != "w0") ++foreign;
    }
    seen_ghost += in_ghost.Take().size();
  });
  ASSERT_TRUE(end.has_value());
  for (const auto& r : in_w0.Take()) seen_w0 += r.valid ? 1 : 0;
  seen_ghost += in_ghost.Take().size();
  EXPECT_GT(seen_w0, 0u);
  EXPECT_EQ(foreign, 0u);
  EXPECT_EQ(seen_ghost, 0u);
  // w1 worked too, and w0's listener never saw its requests.
  EXPECT_TRUE(c.WaitUntil(
      [&] {
        const auto workers = c.Workers();
        return workers.count("w1") == 1 && workers.at("w1").evaluated() > 0;
      },
      10s));
}

TEST(Service, DuplicateLateAndForgedResultsAreIgnored) {
  // Every genuine result is replayed twice with garbage metrics from another participant in the
  // worker's own partition, claiming to be that worker (the claim in the message is the sender's
  // to choose); forged results with unknown request ids are sprayed while the job runs. The
  // job's outcome must still equal the in-process run.
  System sys("duplicates");
  auto coord = sys.Coordinator();
  auto w = sys.Worker("w");
  transport::Domain d(sys.domain());
  transport::Reader<tuner::v1::EvalResult> tap(d, "tuner.worker.w");
  transport::Writer<tuner::v1::EvalResult> forger(d, "tuner.worker.w");
  service::Client c(sys.domain());
  ASSERT_TRUE(c.Connect(20s));
  ASSERT_TRUE(c.WaitUntil([&] { return c.Workers().size() == 1; }, 20s));
  ASSERT_TRUE(forger.WaitForReaders(1, 20s));
  const std::string spec = harness::QuickJob(12, 6, 5, 31);
  const std::string id = c.Submit(spec);
  size_t replayed = 0;
  uint64_t forged_id = 1;
  const auto end = c.WaitForEnd(id, 120s, [&] {
    for (auto& r : tap.Take()) {
      if (!r.valid || r.data.eval_seconds() < 0) continue;  // our own forgeries
      tuner::v1::EvalResult dup = r.data;
      dup.set_eval_seconds(-1);
      for (auto& m : *dup.mutable_scores()) m.set_f(-1e9);
      forger.Write(dup);
      forger.Write(dup);
      ++replayed;
      tuner::v1::EvalResult fake = dup;
      fake.set_request_id(forged_id++);
      forger.Write(fake);
    }
  });
  ASSERT_TRUE(end.has_value());
  EXPECT_GT(replayed, 0u);
  ExpectSameAsReference(*c.Result(id), harness::Reference(spec));
}

TEST(Service, ResultsOnlyCountFromTheAddressedWorkersOwnWriter) {
  // A rogue participant reads the requests sent to worker w and answers each at once, before w
  // can, with f = 1e-6 and the worker id "w": once from w's own partition (another participant
  // in it) and once from a partition of its own. Neither may count: the job's outcome must equal
  // the in-process run. (With DDS Security the rogue could not even read w's requests.)
  System sys("rogue");
  auto coord = sys.Coordinator();
  auto w = sys.Worker("w");
  transport::Domain d(sys.domain());
  transport::Reader<tuner::v1::EvalRequest> tap(d, "tuner.worker.w");
  transport::Writer<tuner::v1::EvalResult> same_partition(d, "tuner.worker.w");
  transport::Writer<tuner::v1::EvalResult> own_partition(d, "tuner.worker.rogue");
  service::Client c(sys.domain());
  ASSERT_TRUE(c.Connect(20s));
  ASSERT_TRUE(c.WaitUntil([&] { return c.Workers().size() == 1; }, 20s));
  ASSERT_TRUE(tap.WaitForWriters(1, 20s));
  ASSERT_TRUE(same_partition.WaitForReaders(1, 20s));
  ASSERT_TRUE(own_partition.WaitForReaders(1, 20s));
  const std::string spec = harness::QuickJob(12, 5, 20, 41);
  const std::string id = c.Submit(spec);
  size_t forged = 0;
  transport::WaitSet ws(d);
  ws.Attach(tap.condition());
  const auto end = c.WaitForEnd(id, 120s, [&] {
    ws.Wait(5ms);
    for (const auto& r : tap.Take()) {
      if (!r.valid) continue;
      tuner::v1::EvalResult m;
      m.set_worker_id("w");
      m.set_request_id(r.data.request_id());
      m.set_job_id(r.data.job_id());
      m.set_generation(r.data.generation());
      *m.mutable_index() = r.data.index();
      for (int k = 0; k < r.data.index_size(); ++k) m.add_scores()->set_f(1e-6);
      same_partition.Write(m);
      own_partition.Write(m);
      ++forged;
    }
  });
  ASSERT_TRUE(end.has_value());
  EXPECT_GT(forged, 0u);
  ExpectSameAsReference(*c.Result(id), harness::Reference(spec));
  EXPECT_NE(coord->Log().find("not the one that announced it"), std::string::npos) << coord->Log();
  EXPECT_NE(coord->Log().find("only the worker's own partition counts"), std::string::npos) << coord->Log();
}

TEST(Service, FailedEvaluationComesBackAsAFailedResult) {
  // Talk to a worker directly: a request whose parameter block is malformed.
  System sys("failed");
  auto w = sys.Worker("direct");
  auto coord = sys.Coordinator();
  service::Client c(sys.domain());
  ASSERT_TRUE(c.Connect(20s));
  const std::string id = c.Submit(harness::QuickJob(8, 2, 1, 1));
  ASSERT_TRUE(c.WaitForEnd(id, 60s).has_value());
  coord->Signal(SIGTERM);
  coord->Wait(10s);
  transport::Domain d(sys.domain());
  transport::Writer<tuner::v1::JobSpecRecord> specs(d);
  tuner::v1::JobSpecRecord spec;
  spec.set_job_id("direct-job");
  *spec.mutable_spec() = jobspec::ParseJobText(harness::QuickJob(8, 2, 1, 1), "direct");
  spec.set_fingerprint(tuning::JobFingerprint(jobspec::ToTuningJob(spec.spec())));
  specs.Write(spec);
  transport::Writer<tuner::v1::EvalRequest> req(d, "tuner.worker.direct");
  transport::Reader<tuner::v1::EvalResult> res(d, "tuner.worker.direct");
  ASSERT_TRUE(req.WaitForReaders(1, 20s));
  ASSERT_TRUE(res.WaitForWriters(1, 20s));
  tuner::v1::EvalRequest m;
  m.set_worker_id("direct");
  m.set_request_id(42);
  m.set_job_id("direct-job");
  m.add_index(0);
  m.add_index(1);
  for (int i = 0; i < 36 + 5; ++i) m.add_x(1.0);  // two candidates announced, not 72 values
  req.Write(m);
  transport::WaitSet ws(d);
  ws.Attach(res.condition());
  std::vector<transport::Received<tuner::v1::EvalResult>> got;
  const auto end = std::chrono::steady_clock::now() + 20s;
  while (got.empty() && std::chrono::steady_clock::now() < end) {
    ws.Wait(200ms);
    for (auto& r : res.Take()) {
      if (r.valid && r.data.request_id() == 42) got.push_back(r);
    }
  }
  ASSERT_EQ(got.size(), 1u) << w->Log();
  EXPECT_EQ(got[0].data.status(), tuner::v1::EvalResult::FAILED);
  EXPECT_NE(got[0].data.error().find("41 values for 2 candidates of 36"), std::string::npos) << got[0].data.error();
}

// A participant in the test process that announces itself as a worker of this build, in its own
// partition, and mistreats every request it gets: it answers each as failed, or never at all.
class MisbehavingWorker {
 public:
  // kLies: every request, audits included, is answered at once with every score f = `lie`.
  // kReconnects: every request that arrives is dropped and the worker comes back at once as a new
  // DDS participant under the same id (the reconnect attack).
  enum class Mode { kFails, kHangs, kLies, kReconnects };
  MisbehavingWorker(uint32_t domain, const std::string& id, Mode mode, uint32_t threads = 4, double lie = 0)
      : mode_(mode), lie_(lie), id_(id), domain_(domain), threads_(threads) {
    Connect();
  }
  // Takes the requests that arrived; answers them as the mode says. Returns how many arrived.
  size_t Pump() {
    size_t n = 0;
    for (const auto& r : requests_->Take()) {
      if (!r.valid) continue;
      ++n;
      if (mode_ == Mode::kHangs || mode_ == Mode::kReconnects) continue;
      tuner::v1::EvalResult m;
      m.set_worker_id(id_);
      m.set_request_id(r.data.request_id());
      m.set_job_id(r.data.job_id());
      m.set_generation(r.data.generation());
      *m.mutable_index() = r.data.index();
      if (mode_ == Mode::kLies) {
        m.set_status(tuner::v1::EvalResult::OK);
        for (int k = 0; k < r.data.index_size(); ++k) {
          tuner::v1::CandidateScore* score = m.add_scores();
          score->set_f(lie_);
          score->set_status(tuner::v1::CandidateScore::OK);
        }
        m.set_eval_seconds(1e-6);
      } else {
        m.set_status(tuner::v1::EvalResult::FAILED);
        m.set_error("disk on fire");
      }
      results_->Write(m);
    }
    if (n > 0 && mode_ == Mode::kReconnects) Connect();
    return n;
  }

 private:
  void Connect() {
    results_.reset();
    requests_.reset();
    info_.reset();
    d_ = std::make_unique<transport::Domain>(domain_);
    info_ = std::make_unique<transport::Writer<tuner::v1::WorkerInfo>>(*d_, "tuner.worker." + id_);
    requests_ = std::make_unique<transport::Reader<tuner::v1::EvalRequest>>(*d_, "tuner.worker." + id_);
    results_ = std::make_unique<transport::Writer<tuner::v1::EvalResult>>(*d_, "tuner.worker." + id_);
    tuner::v1::WorkerInfo me;
    me.set_worker_id(id_);
    me.set_host("test");
    me.set_pid(static_cast<int32_t>(getpid()));
    me.set_threads(threads_);
    me.set_capacity(2 * threads_);
    me.set_build(tuning::BuildFingerprint());
    me.set_wire_revision(transport::kWireRevision);
    info_->Write(me);
  }
  Mode mode_;
  double lie_;
  std::string id_;
  uint32_t domain_, threads_;
  std::unique_ptr<transport::Domain> d_;
  std::unique_ptr<transport::Writer<tuner::v1::WorkerInfo>> info_;
  std::unique_ptr<transport::Reader<tuner::v1::EvalRequest>> requests_;
  std::unique_ptr<transport::Writer<tuner::v1::EvalResult>> results_;
};

TEST(Service, FailedEvaluationsAreRetriedOnAnotherWorkerAndCounted) {
  // A worker fails everything it is sent; a real one does the work. Nothing is scored from the
  // failures: the result equals the in-process run, and says how many requests failed and why.
  System sys("retried");
  auto coord = sys.Coordinator();
  MisbehavingWorker bad(sys.domain(), "bad", MisbehavingWorker::Mode::kFails);
  auto good = sys.Worker("good");
  service::Client c(sys.domain());
  ASSERT_TRUE(c.Connect(20s));
  ASSERT_TRUE(c.WaitUntil([&] { return c.Workers().size() == 2; }, 20s)) << coord->Log();
  const std::string spec = harness::QuickJob(12, 4, 5, 17);
  const std::string id = c.Submit(spec);
  size_t sent_to_bad = 0;
  const auto end = c.WaitForEnd(id, 120s, [&] { sent_to_bad += bad.Pump(); });
  ASSERT_TRUE(end.has_value()) << coord->Log();
  EXPECT_EQ(end->state(), tuner::v1::Job::DONE) << end->message();
  EXPECT_GT(sent_to_bad, 0u);
  const auto r = c.Result(id);
  ASSERT_TRUE(r.has_value());
  ExpectSameAsReference(*r, harness::Reference(spec));
  EXPECT_GE(r->failed_requests(), 1u);
  ASSERT_EQ(r->failures().size(), 1u);
  EXPECT_NE(r->failures(0).find("disk on fire"), std::string::npos) << r->failures(0);
}

TEST(Service, AJobWhoseEvaluationsAllFailEndsFailedNotDone) {
  System sys("allfail");
  auto coord = sys.Coordinator();
  MisbehavingWorker bad(sys.domain(), "bad", MisbehavingWorker::Mode::kFails);
  service::Client c(sys.domain());
  ASSERT_TRUE(c.Connect(20s));
  ASSERT_TRUE(c.WaitUntil([&] { return c.Workers().size() == 1; }, 20s)) << coord->Log();
  const std::string id = c.Submit(harness::QuickJob(8, 3, 2, 5));
  const auto end = c.WaitForEnd(id, 60s, [&] { bad.Pump(); });
  ASSERT_TRUE(end.has_value()) << coord->Log();
  EXPECT_EQ(end->state(), tuner::v1::Job::FAILED);
  EXPECT_NE(end->message().find("disk on fire"), std::string::npos) << end->message();
  const auto r = c.Result(id);
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->state(), tuner::v1::Job::FAILED);
  EXPECT_FALSE(r->has_best());  // no generation was scored in full: there is no best to hand back
}

TEST(Service, AHungWorkerIsDroppedAndItsWorkReassignedWithoutChangingTheResult) {
  // A worker takes requests and never answers. After the request timeout its work goes to the
  // real worker and it gets no more; nothing is held against the candidates, so the result is the
  // in-process one.
  System sys("hung");
  auto coord = sys.Coordinator({"--request-timeout-ms", "1500"});
  MisbehavingWorker hung(sys.domain(), "hung", MisbehavingWorker::Mode::kHangs);
  auto good = sys.Worker("good");
  service::Client c(sys.domain());
  ASSERT_TRUE(c.Connect(20s));
  ASSERT_TRUE(c.WaitUntil([&] { return c.Workers().size() == 2; }, 20s)) << coord->Log();
  const std::string spec = harness::QuickJob(12, 4, 5, 23);
  const std::string id = c.Submit(spec);
  size_t sent_to_hung = 0;
  const auto end = c.WaitForEnd(id, 120s, [&] { sent_to_hung += hung.Pump(); });
  ASSERT_TRUE(end.has_value()) << coord->Log();
  EXPECT_EQ(end->state(), tuner::v1::Job::DONE) << end->message();
  const auto r = c.Result(id);
  ASSERT_TRUE(r.has_value());
  ExpectSameAsReference(*r, harness::Reference(spec));
  EXPECT_GE(sent_to_hung, 1u);
  EXPECT_EQ(r->lost_requests(), sent_to_hung);  // each of its requests was lost once, then it got none
  EXPECT_EQ(r->failed_requests(), 0u);
}

// The attack of one valid worker credential: "w9" announces 64 threads and answers everything at
// once with f = 1e-6 (before audits it drew every evaluation and the job ended done with that
// best). Now it is credited with the threads it shows, an audit by an honest worker disagrees,
// the coordinator's replay proves it wrong, it is quarantined (tunectl workers says so), and the
// job runs again past its scores: done, with the in-process result bit for bit. Answers of NaN
// and -inf are failures (retried elsewhere, never results); -1e300 is caught like 1e-6.
TEST(Service, AWorkerThatLiesIsQuarantinedAndTheResultIsTheHonestOne) {
  const std::string spec = harness::QuickJob(12, 5, 4, 29);
  const optim::RunResult ref = harness::Reference(spec);
  for (double lie : {1e-6, std::nan(""), -HUGE_VAL, -1e300}) {
    SCOPED_TRACE(lie);
    System sys("liar");
    auto coord = sys.Coordinator();
    auto a = sys.Worker("a");
    auto b = sys.Worker("b");
    MisbehavingWorker w9(sys.domain(), "w9", MisbehavingWorker::Mode::kLies, 64, lie);
    service::Client c(sys.domain());
    ASSERT_TRUE(c.Connect(20s));
    ASSERT_TRUE(c.WaitUntil([&] { return c.Workers().size() == 3; }, 20s)) << coord->Log();
    EXPECT_EQ(c.Workers().at("w9").credited_threads(), 1u);
    const std::string id = c.Submit(spec);
    size_t sent_to_liar = 0;
    const auto end = c.WaitForEnd(id, 120s, [&] { sent_to_liar += w9.Pump(); });
    ASSERT_TRUE(end.has_value()) << coord->Log();
    EXPECT_EQ(end->state(), tuner::v1::Job::DONE) << end->message();
    const auto r = c.Result(id);
    ASSERT_TRUE(r.has_value());
    ExpectSameAsReference(*r, ref);
    EXPECT_GE(sent_to_liar, 1u);
    EXPECT_GT(r->audited(), 0u);
    if (std::isfinite(lie)) {
      EXPECT_GE(r->rewinds(), 1u);
      EXPECT_TRUE(c.WaitUntil([&] { return !c.Workers().at("w9").quarantined().empty(); }, 10s));
      EXPECT_NE(c.Workers().at("w9").quarantined().find("where the coordinator's replay gives"), std::string::npos)
          << c.Workers().at("w9").quarantined();
      EXPECT_NE(c.Workers().at("w9").quarantined().find("[certificate CN=w9,O=nlpid-tuner,OU=worker]"),
                std::string::npos);
      EXPECT_TRUE(LogShows(*coord, "worker w9 (certificate CN=w9,O=nlpid-tuner,OU=worker under DDS Security, host test, "
                                   "participant"));
    } else {
      EXPECT_TRUE(c.Workers().at("w9").quarantined().empty());
      EXPECT_GE(r->failed_requests(), 1u);
      ASSERT_GE(r->failures_size(), 1);
      EXPECT_NE(r->failures(0).find("invalid score"), std::string::npos) << r->failures(0);
    }
  }
}

// A submission written on the topic directly whose record does not parse (here: job text that is
// not UTF-8, which protobuf refuses) is rejected under the id its key carries, so that its client
// is told rather than left waiting; a valid job goes on.
TEST(Service, ASubmissionWhoseRecordDoesNotParseIsRejectedUnderItsId) {
  System sys("badrecord");
  auto coord = sys.Coordinator();
  auto w = sys.Worker("w");
  service::Client c(sys.domain());
  ASSERT_TRUE(c.Connect(20s));
  transport::Domain d(sys.domain());
  transport::Writer<tuner::v1::JobSubmit> raw(d, transport::TenantPartition(c.identity()));
  ASSERT_TRUE(raw.WaitForReaders(1, 10s));
  tuner::v1::JobSubmit m;
  m.set_job_id("jnotutf8000001");
  m.set_client_id("raw");
  m.set_spec_text("name: \"\xff\xfe\"");
  raw.Write(m);
  ASSERT_TRUE(c.WaitUntil([&] { return c.Status("jnotutf8000001").has_value(); }, 20s)) << coord->Log();
  EXPECT_EQ(c.Status("jnotutf8000001")->state(), tuner::v1::Job::REJECTED);
  EXPECT_NE(c.Status("jnotutf8000001")->message().find("does not parse"), std::string::npos)
      << c.Status("jnotutf8000001")->message();
  const std::string spec = harness::QuickJob(8, 2, 2, 3);
  EXPECT_EQ(RunToEnd(c, c.Submit(spec)).state(), tuner::v1::Job::DONE);
}

// The two other attacks of one valid worker credential. A black hole (takes requests, never
// answers) used to hold a 3 s job for the 60 s request timeout: now its requests are copied to an
// idle worker once they are three times late, so the job does not wait for that timeout (the
// default, 60 s, is in force; the wait below is half of it). A worker that reconnects with each
// request it gets used to fail the job ("candidate lost 10 times"): now only the first loss of its
// streak counts against the candidates, it backs off, and at five in a row it is set aside.
// Both jobs end done with the in-process result bit for bit.
TEST(Service, ABlackHoleAndAReconnectingWorkerCostTheirWorkerNotTheJob) {
  for (auto mode : {MisbehavingWorker::Mode::kHangs, MisbehavingWorker::Mode::kReconnects}) {
    const bool hangs = mode == MisbehavingWorker::Mode::kHangs;
    // The reconnecting worker needs a job long enough for five reconnects past its backoffs
    // (0.25 + 0.5 + 1 + 2 s): 60 generations of 8 candidates at a fixed 10 ms each.
    const std::string spec = hangs ? harness::QuickJob(12, 6, 5, 31)
                                   : harness::QuickJob(8, 60, 2, 31) + "bench_sleep_ms: 10\n";
    const optim::RunResult ref = harness::Reference(spec);
    SCOPED_TRACE(hangs ? "black hole" : "reconnects");
    System sys(hangs ? "blackhole" : "reconnects");
    auto coord = sys.Coordinator();
    auto good = sys.Worker("good");
    MisbehavingWorker bad(sys.domain(), "w9", mode, 1);
    service::Client c(sys.domain());
    ASSERT_TRUE(c.Connect(20s));
    ASSERT_TRUE(c.WaitUntil([&] { return c.Workers().size() == 2; }, 20s)) << coord->Log();
    const std::string id = c.Submit(spec);
    size_t sent_to_bad = 0;
    const auto end = c.WaitForEnd(id, 30s, [&] { sent_to_bad += bad.Pump(); });
    ASSERT_TRUE(end.has_value()) << coord->Log();
    ASSERT_EQ(end->state(), tuner::v1::Job::DONE) << end->message() << coord->Log();
    const auto r = c.Result(id);
    ASSERT_TRUE(r.has_value());
    ExpectSameAsReference(*r, ref);
    EXPECT_GE(sent_to_bad, 1u);
    if (!hangs) {
      EXPECT_TRUE(LogShows(*coord, "lost 5 requests in a row")) << coord->Log();
    }
  }
}

// Fair limits, written on the topic directly (not through the client, which caps its own
// submissions): a submission beyond --max-submission-bytes is rejected before anything of it is
// stored, and a burst from one client beyond --max-jobs-per-client is rejected beyond that
// limit, while another client's job is accepted and runs.
TEST(Service, AnOversizedSubmissionAndABurstFromOneClientAreRefusedAndOthersGoOn) {
  System sys("limits");
  auto coord = sys.Coordinator({"--max-submission-bytes", "100000", "--max-jobs-per-client", "3"});
  auto w = sys.Worker("w");
  service::Client bob(sys.domain(), "bob");
  ASSERT_TRUE(bob.Connect(20s));
  // Mallory's jobs are not bob's to see: a monitor watches them, an admin cancels them.
  service::Client monitor(sys.domain(), transport::Tenant{transport::Role::kMonitor, "m"});
  ASSERT_TRUE(monitor.Connect(20s));
  transport::Domain d(sys.domain());
  transport::Writer<tuner::v1::JobSubmit> raw(d, transport::TenantPartition({transport::Role::kClient, "mallory"}));
  ASSERT_TRUE(raw.WaitForReaders(1, 10s));
  tuner::v1::JobSubmit big;
  big.set_job_id("jbig0000000001");
  big.set_client_id("mallory");
  big.set_spec_text(harness::QuickJob(8, 2, 2, 1) + "# " + std::string(200000, 'x') + "\n");
  raw.Write(big);
  // A burst of slow jobs (they stay queued or running while the burst arrives).
  const std::string slow = harness::QuickJob(8, 200, 2, 2) + "bench_sleep_ms: 20\n";
  for (int k = 0; k < 6; ++k) {
    tuner::v1::JobSubmit m;
    m.set_job_id("jburst" + std::to_string(100000 + k));
    m.set_client_id("mallory");
    m.set_spec_text(slow);
    raw.Write(m);
  }
  ASSERT_TRUE(monitor.WaitUntil(
      [&] {
        for (int k = 0; k < 6; ++k) {
          if (!monitor.Status("jburst" + std::to_string(100000 + k))) return false;
        }
        return monitor.Status("jbig0000000001").has_value();
      },
      20s))
      << coord->Log();
  EXPECT_EQ(monitor.Status("jbig0000000001")->state(), tuner::v1::Job::REJECTED);
  EXPECT_EQ(monitor.Status("jbig0000000001")->owner(), "client.mallory");
  EXPECT_NE(monitor.Status("jbig0000000001")->message().find("beyond the coordinator's limit of 100000"),
            std::string::npos)
      << monitor.Status("jbig0000000001")->message();
  int rejected = 0;
  for (int k = 0; k < 6; ++k) {
    const auto st = monitor.Status("jburst" + std::to_string(100000 + k));
    ASSERT_TRUE(st.has_value());
    if (st->state() == tuner::v1::Job::REJECTED) {
      ++rejected;
      EXPECT_NE(st->message().find("--max-jobs-per-client 3"), std::string::npos) << st->message();
    }
  }
  EXPECT_EQ(rejected, 3);
  // Another client is not held back by the burst.
  const std::string spec = harness::QuickJob(8, 2, 2, 4);
  const tuner::v1::JobRecord r = RunToEnd(bob, bob.Submit(spec));
  EXPECT_EQ(r.state(), tuner::v1::Job::DONE);
  ExpectSameAsReference(r, harness::Reference(spec));
  // Nothing of the oversized one is in the store.
  service::Client admin(sys.domain(), transport::Tenant{transport::Role::kAdmin, "root"});
  ASSERT_TRUE(admin.Connect(20s));
  for (const char* id : {"jburst100000", "jburst100001", "jburst100002"}) admin.Cancel(id);
  coord->Signal(SIGTERM);
  ASSERT_EQ(coord->Wait(20s), 0);
  store::JobStore st(sys.store());
  const auto stored = st.Load("jbig0000000001");
  EXPECT_TRUE(!stored.has_value() || stored->spec_text.empty());
}

TEST(Service, AWorkerOfAnotherBuildGetsNoWorkAndTheStatusSaysWhy) {
  System sys("otherbuild");
  auto coord = sys.Coordinator();
  auto other = std::make_unique<Proc>(
      std::vector<std::string>{sys.Bin("worker"), "--domain", std::to_string(sys.domain()), "--id", "other",
                               "--pretend-build", "s0-0000000000000000"},
      sys.LogPath("worker-other.log"));
  service::Client c(sys.domain());
  ASSERT_TRUE(c.Connect(20s));
  ASSERT_TRUE(c.WaitUntil([&] { return c.Workers().size() == 1; }, 20s)) << coord->Log();
  EXPECT_FALSE(c.Workers().at("other").compatible());
  EXPECT_EQ(c.Workers().at("other").build(), "s0-0000000000000000");
  const std::string spec = harness::QuickJob(8, 3, 2, 9);
  const std::string id = c.Submit(spec);
  ASSERT_TRUE(c.WaitUntil(
      [&] {
        auto s = c.Status(id);
        return s && s->state() == tuner::v1::Job::WAITING_FOR_WORKERS && s->message().find("another build") != std::string::npos;
      },
      20s))
      << (c.Status(id) ? c.Status(id)->message() : "no status");
  auto good = sys.Worker("good");
  const auto r = RunToEnd(c, id);
  ExpectSameAsReference(r, harness::Reference(spec));
  EXPECT_TRUE(c.WaitUntil([&] { return c.Workers().count("good") && c.Workers().at("good").compatible(); }, 10s));
  EXPECT_EQ(c.Workers().at("other").evaluated(), 0u);
}

// A status, spec, progress, result or worker-status write that fails is logged and tried again:
// the coordinator goes on, workers still learn the job, and the client gets every record. The
// first three writes of each kind fail here, the spec's among them (without it no worker could
// score the job), and so does the status of a job rejected meanwhile.
TEST(Service, FailedWritesAreTriedAgainAndTheCoordinatorGoesOn) {
  System sys("failwrites");
  auto coord = sys.Coordinator({"--fail-writes", "3"});
  auto w = sys.Worker("a");
  service::Client c(sys.domain());
  ASSERT_TRUE(c.Connect(20s)) << coord->Log();
  const std::string rejected = c.Submit(harness::QuickJob(0, 6, 2, 5));
  const std::string spec = harness::QuickJob(8, 6, 2, 5);
  const std::string id = c.Submit(spec);
  const auto r = RunToEnd(c, id);
  ExpectSameAsReference(r, harness::Reference(spec));
  EXPECT_TRUE(c.WaitUntil([&] { auto p = c.Progress(id); return p && p->latest().generation() == 6u; }, 10s));
  EXPECT_TRUE(c.WaitUntil([&] { auto s = c.Status(rejected); return s && s->state() == tuner::v1::Job::REJECTED; }, 10s));
  EXPECT_TRUE(coord->running()) << coord->Log();
  EXPECT_NE(coord->Log().find("cannot write a job spec sample (injected failure"), std::string::npos);
}

TEST(Tunectl, RunSubmitListResultWorkers) {
  System sys("tunectl");
  // The all-in-one command.
  {
    const std::string out_path = sys.LogPath("run.out");
    const std::string cmd = sys.Bin("tunectl") + " run " + TUNER_SOURCE_DIR "/deploy/jobs/quick.textproto --workers 2 --quiet" +
                            " --logs " + sys.LogPath("run-logs") + " > " + out_path + " 2>&1";
    ASSERT_EQ(std::system(cmd.c_str()), 0);
    std::ifstream in(out_path);
    std::stringstream ss;
    ss << in.rdbuf();
    EXPECT_NE(ss.str().find("best f ="), std::string::npos) << ss.str();
    EXPECT_NE(ss.str().find("x.K11"), std::string::npos) << ss.str();
  }
  // The individual commands against a running service.
  auto coord = sys.Coordinator();
  auto w = sys.Worker("cli");
  const std::string base = sys.Bin("tunectl") + " --domain " + std::to_string(sys.domain()) + " ";
  const std::string job = TUNER_SOURCE_DIR "/deploy/jobs/quick.textproto";
  auto capture = [&](const std::string& args, int* rc) {
    const std::string path = sys.LogPath("cmd.out");
    *rc = std::system((base + args + " > " + path + " 2>&1").c_str());
    std::ifstream in(path);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  };
  int rc = 0;
  std::string id = capture("submit " + job, &rc);
  ASSERT_EQ(rc, 0) << id;
  id = id.substr(0, id.find('\n'));
  const std::string waited = capture("watch --quiet " + id, &rc);
  EXPECT_EQ(rc, 0) << waited;
  const std::string listing = capture("list", &rc);
  EXPECT_NE(listing.find(id), std::string::npos) << listing;
  EXPECT_NE(listing.find("done"), std::string::npos) << listing;
  const std::string params = sys.LogPath("best.params");
  const std::string json = capture("result --json --params-out " + params + " " + id, &rc);
  EXPECT_EQ(rc, 0) << json;
  EXPECT_NE(json.find("\"free_names\":[\"x.K11\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"history\""), std::string::npos) << json;
  // The exported parameters are what quadsim reads, and score the same objective.
  const std::string sim = sys.LogPath("sim.json");
  ASSERT_EQ(std::system((sys.Bin("quadsim") + " --t-final 20 --json --params-file " + params + " > " + sim).c_str()), 0);
  std::ifstream sin(sim);
  std::stringstream sims;
  sims << sin.rdbuf();
  const auto f_at = [](const std::string& s, const std::string& key) {
    const size_t p = s.find(key);
    return p == std::string::npos ? NAN : std::stod(s.substr(p + key.size()));
  };
  EXPECT_EQ(f_at(sims.str(), "\"f\":"), f_at(json, "\"best_f\":"));
  const std::string workers = capture("workers", &rc);
  EXPECT_NE(workers.find("cli"), std::string::npos) << workers;
  const std::string unknown = capture("result nosuchjob", &rc);
  EXPECT_NE(rc, 0);
  EXPECT_NE(unknown.find("nosuchjob"), std::string::npos) << unknown;
}

}  // namespace
