#include "transport/bus.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <map>
#include <memory>
#include <thread>

#include "cli/dds_options.h"

namespace transport {
namespace {

using namespace std::chrono_literals;

uint32_t PrivateDomain() {
  cli::ApplyDdsOptions(cli::DdsOptions{});
  return 10 + (static_cast<uint32_t>(getpid()) * 11u) % 200u;
}

template <class M>
std::vector<Received<M>> TakeWithin(Reader<M>& r, std::chrono::milliseconds timeout, size_t want = 1) {
  std::vector<Received<M>> got;
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (got.size() < want && std::chrono::steady_clock::now() < end) {
    for (auto& x : r.Take()) got.push_back(std::move(x));
    std::this_thread::sleep_for(5ms);
  }
  return got;
}

TEST(Transport, MessagesSurviveTheLoanWithStringsAndSequences) {
  const uint32_t domain = PrivateDomain();
  Domain a(domain), b(domain);
  Writer<tuner::v1::EvalResult> w(a);
  Reader<tuner::v1::EvalResult> r(b);
  ASSERT_TRUE(w.WaitForReaders(1, 10s));
  tuner::v1::EvalResult m;
  m.set_worker_id("worker-\xce\xb1");
  m.set_request_id(0xfeedfacecafeULL);
  m.set_job_id(std::string(5000, 'j'));
  m.set_generation(7);
  m.set_status(tuner::v1::EvalResult::FAILED);
  m.set_error("reason");
  for (uint32_t i : {3, 1, 4}) m.add_index(i);
  transport::PutScore({0, 0, optim::EvalStatus::kOk}, m.add_scores());
  transport::PutScore({1.0 / 3.0, 0, optim::EvalStatus::kOk}, m.add_scores());
  transport::PutScore({-0.0, 1e-300, optim::EvalStatus::kFailed}, m.add_scores());
  m.set_eval_seconds(0.125);
  w.Write(m);
  const auto got = TakeWithin(r, 10s);
  ASSERT_EQ(got.size(), 1u);
  const tuner::v1::EvalResult& g = got[0].data;  // copied out: the loan has been returned
  EXPECT_TRUE(got[0].valid);
  EXPECT_EQ(g.worker_id(), m.worker_id());
  EXPECT_EQ(g.request_id(), m.request_id());
  EXPECT_EQ(g.job_id(), m.job_id());
  EXPECT_EQ(g.status(), tuner::v1::EvalResult::FAILED);
  EXPECT_EQ(g.error(), "reason");
  EXPECT_TRUE(std::equal(g.index().begin(), g.index().end(), m.index().begin(), m.index().end()));
  ASSERT_EQ(g.scores_size(), 3);
  // The scores come back bit for bit, the sign of a zero and a subnormal-sized violation included.
  const optim::Evaluation last = transport::ScoreOf(g.scores(2));
  EXPECT_TRUE(std::signbit(last.f));
  EXPECT_EQ(last.violation, 1e-300);
  EXPECT_EQ(last.status, optim::EvalStatus::kFailed);
  EXPECT_EQ(transport::ScoreOf(g.scores(1)).f, 1.0 / 3.0);
  EXPECT_EQ(g.eval_seconds(), 0.125);
}

TEST(Transport, AScoreOfAStatusTheWireDoesNotDefineIsAFailure) {
  tuner::v1::CandidateScore s;
  s.set_f(1);
  s.set_status(static_cast<tuner::v1::CandidateScore::Status>(7));
  EXPECT_EQ(transport::ScoreOf(s).status, optim::EvalStatus::kFailed);
  s.set_status(tuner::v1::CandidateScore::INFEASIBLE);
  EXPECT_EQ(transport::ScoreOf(s).status, optim::EvalStatus::kInfeasible);
}

TEST(Transport, PartitionsDirectDelivery) {
  const uint32_t domain = PrivateDomain() + 1;
  Domain a(domain), b(domain);
  Writer<tuner::v1::EvalRequest> to_x(a, "tuner.worker.x");
  Reader<tuner::v1::EvalRequest> at_x(b, "tuner.worker.x");
  Reader<tuner::v1::EvalRequest> at_y(b, "tuner.worker.y");
  ASSERT_TRUE(to_x.WaitForReaders(1, 10s));
  EXPECT_FALSE(to_x.WaitForReaders(2, 300ms));  // the reader in y's partition never matches
  tuner::v1::EvalRequest m;
  m.set_worker_id("x");
  m.set_request_id(1);
  for (int i = 0; i < 144; ++i) m.add_x(0.5);
  to_x.Write(m);
  EXPECT_EQ(TakeWithin(at_x, 10s).size(), 1u);
  std::this_thread::sleep_for(100ms);
  EXPECT_TRUE(at_y.Take().empty());
}

TEST(Transport, DurableStateReachesLateReadersAndDisposeIsSeen) {
  const uint32_t domain = PrivateDomain() + 2;
  Domain a(domain);
  Writer<tuner::v1::JobStatus> w(a);
  tuner::v1::JobStatus s1, s2;
  s1.set_job_id("one");
  s1.set_state(tuner::v1::Job::RUNNING);
  s2.set_job_id("two");
  s2.set_state(tuner::v1::Job::DONE);
  w.Write(s1);
  s1.set_generation(5);
  w.Write(s1);  // keep-last 1 per instance: a late reader sees generation 5 only
  w.Write(s2);
  Domain b(domain);
  Reader<tuner::v1::JobStatus> late(b);
  ASSERT_TRUE(late.WaitForWriters(1, 10s));
  const auto got = TakeWithin(late, 10s, 2);
  ASSERT_EQ(got.size(), 2u);
  for (const auto& g : got) {
    if (g.data.job_id() == "one") {
      EXPECT_EQ(g.data.generation(), 5u);
    }
  }
  w.Dispose(s2);
  const auto disposed = TakeWithin(late, 10s);
  ASSERT_EQ(disposed.size(), 1u);
  EXPECT_EQ(disposed[0].state, InstanceState::kDisposed);
  EXPECT_EQ(disposed[0].data.job_id(), "two");
  w.Unregister(s1);
}

TEST(Transport, GuardWakesAWaitSetAndWaitsAreBounded) {
  const uint32_t domain = PrivateDomain() + 3;
  Domain d(domain);
  Guard g(d);
  WaitSet ws(d);
  ws.Attach(g.handle());
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(ws.Wait(100ms), 0);  // nothing triggered: returns at the timeout
  EXPECT_GE(std::chrono::steady_clock::now() - t0, 90ms);
  std::thread t([&] {
    std::this_thread::sleep_for(50ms);
    g.Trigger();
  });
  EXPECT_EQ(ws.Wait(10s), 1);
  t.join();
  g.Reset();
  EXPECT_EQ(ws.Wait(10ms), 0);
  Writer<tuner::v1::WorkerInfo> nobody(d);
  EXPECT_FALSE(nobody.WaitForReaders(1, 100ms));
}

TEST(Transport, ErrorsCarryTheCallAndTheReason) {
  try {
    Domain bad(100000);  // beyond the valid domain ids
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("dds_create_participant"), std::string::npos) << e.what();
    EXPECT_LT(e.code(), 0);
  }
}

TEST(Transport, SamplesNameTheirWritersPartitionAndParticipant) {
  // One wildcard reader, three writers: two of participant a in different worker partitions, one
  // of participant b. Each sample tells its writer's partition and participant, also when the
  // writer has gone and only its instance's end is left.
  const uint32_t domain = PrivateDomain() + 5;
  Domain a(domain), b(domain), c(domain);
  Reader<tuner::v1::WorkerInfo> r(c, "tuner.worker.*");
  auto ax = std::make_unique<Writer<tuner::v1::WorkerInfo>>(a, "tuner.worker.x");
  Writer<tuner::v1::WorkerInfo> ay(a, "tuner.worker.y");
  Writer<tuner::v1::WorkerInfo> bx(b, "tuner.worker.x");
  Writer<tuner::v1::WorkerInfo> outside(b, "elsewhere");
  ASSERT_TRUE(r.WaitForWriters(3, 10s));
  EXPECT_FALSE(outside.WaitForReaders(1, 300ms));  // a wildcard matches only its pattern
  auto info = [](const std::string& id) {
    tuner::v1::WorkerInfo m;
    m.set_worker_id(id);
    m.set_host("h");
    return m;
  };
  ax->Write(info("ax"));
  ay.Write(info("ay"));
  bx.Write(info("bx"));
  std::map<std::string, WriterIdentity> by_id;
  for (const auto& s : TakeWithin(r, 10s, 3)) by_id[s.data.worker_id()] = s.writer;
  ASSERT_EQ(by_id.size(), 3u);
  EXPECT_TRUE(by_id["ax"].known);
  EXPECT_EQ(by_id["ax"].partition, "tuner.worker.x");
  EXPECT_EQ(by_id["ay"].partition, "tuner.worker.y");
  EXPECT_EQ(by_id["bx"].partition, "tuner.worker.x");
  EXPECT_EQ(by_id["ax"].participant.size(), 32u);
  EXPECT_EQ(by_id["ax"].participant, by_id["ay"].participant);
  EXPECT_NE(by_id["ax"].participant, by_id["bx"].participant);
  ax.reset();  // the writer goes: its instance has no writers left
  const auto gone = TakeWithin(r, 10s);
  ASSERT_EQ(gone.size(), 1u);
  EXPECT_FALSE(gone[0].valid);
  EXPECT_EQ(gone[0].state, InstanceState::kNoWriters);
  EXPECT_EQ(gone[0].data.worker_id(), "ax");
  EXPECT_EQ(gone[0].writer.partition, "tuner.worker.x");
  EXPECT_EQ(gone[0].writer.participant, by_id["ay"].participant);
  // Discovery, as an outsider's view of the domain would be counted.
  EXPECT_GE(c.RemoteParticipants(), 2);
  EXPECT_GE(c.RemoteWriters(), 3);  // ay, bx and the one outside the pattern
}

TEST(Transport, ControlRecordsAreDurableAndResultRequestsAreNot) {
  // A cancel written before its reader exists still reaches it (durable, keyed by job); a
  // result request does not (volatile: the client asks again).
  const uint32_t domain = PrivateDomain() + 6;
  Domain a(domain), b(domain);
  Writer<tuner::v1::JobControl> controls(a);
  Writer<tuner::v1::ResultRequest> requests(a);
  tuner::v1::JobControl cancel;
  cancel.set_job_id("j1");
  cancel.set_command(tuner::v1::JobControl::CANCEL);
  controls.Write(cancel);
  tuner::v1::ResultRequest ask;
  ask.set_job_id("j1");
  ask.set_client_id("c");
  requests.Write(ask);
  Reader<tuner::v1::JobControl> late_controls(b);
  Reader<tuner::v1::ResultRequest> late_requests(b);
  ASSERT_TRUE(late_controls.WaitForWriters(1, 10s));
  ASSERT_TRUE(late_requests.WaitForWriters(1, 10s));
  const auto got = TakeWithin(late_controls, 10s);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_TRUE(got[0].valid);
  EXPECT_EQ(got[0].data.job_id(), "j1");
  EXPECT_EQ(got[0].data.command(), tuner::v1::JobControl::CANCEL);
  EXPECT_TRUE(TakeWithin(late_requests, 300ms).empty());
  // Once matched, a request arrives with its fields.
  ask.set_job_id("j2");
  requests.Write(ask);
  const auto asked = TakeWithin(late_requests, 10s);
  ASSERT_EQ(asked.size(), 1u);
  EXPECT_EQ(asked[0].data.job_id(), "j2");
  EXPECT_EQ(asked[0].data.client_id(), "c");
}

}  // namespace
}  // namespace transport
