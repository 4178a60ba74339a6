// Load: many jobs at once through one real coordinator and 16 real worker processes over DDS on
// loopback. 20 concurrent jobs from three clients, 200 more queued behind them, and one job of
// population 2000, all submitted together; every one must complete and equal its solo in-process
// run bit for bit. The coordinator's memory before, at its peak and after is printed (and kept in
// the test's log directory), not asserted: this machine is shared.
#include <gtest/gtest.h>

#include <cstring>
#include <fstream>

#include "../integration/harness.h"
#include "common/job_state.h"
#include "service/client.h"

namespace {

using namespace std::chrono_literals;
using transport::JobState;

// VmRSS and VmHWM of a process, in kB.
std::pair<long, long> Memory(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string key;
  long rss = -1, hwm = -1;
  while (in >> key) {
    if (key == "VmRSS:") in >> rss;
    if (key == "VmHWM:") in >> hwm;
  }
  return {rss, hwm};
}

std::string Job(int population, int generations, double t_final, int seed) {
  return harness::QuickJob(population, generations, t_final, seed);
}

TEST(Load, TwoHundredTwentyOneJobsFromThreeClientsOnSixteenWorkersEqualTheirSoloRuns) {
  harness::System sys("load");
  // Finished jobs leave memory once stored; their results stay published for 5 s here (60 s by
  // default), so the memory after that is what the coordinator keeps for good.
  auto coord = sys.Coordinator({"--result-linger-ms", "5000", "--max-listed-finished", "0"});
  std::vector<std::unique_ptr<harness::Proc>> workers;
  for (int i = 0; i < 16; ++i) workers.push_back(sys.Worker("w" + std::to_string(i)));
  std::vector<std::unique_ptr<service::Client>> clients;
  for (int i = 0; i < 3; ++i) {
    clients.push_back(std::make_unique<service::Client>(sys.domain()));
    ASSERT_TRUE(clients.back()->Connect(30s));
  }
  service::Client& watch = *clients[0];
  ASSERT_TRUE(watch.WaitUntil([&] { return watch.Workers().size() == 16; }, 60s)) << watch.Workers().size();
  const auto before = Memory(coord->pid());

  std::vector<std::pair<std::string, std::string>> jobs;  // id, spec
  std::vector<std::string> specs;
  for (int i = 0; i < 20; ++i) specs.push_back(Job(16, 6, 2, 1000 + i));   // the concurrent ones
  for (int i = 0; i < 200; ++i) specs.push_back(Job(8, 2, 0.5, 2000 + i));  // the queued ones
  specs.push_back(Job(2000, 2, 0.2, 3000));                                 // the wide one
  for (size_t i = 0; i < specs.size(); ++i) jobs.emplace_back(clients[i % 3]->Submit(specs[i]), specs[i]);

  long peak_rss = before.first;
  const auto deadline = std::chrono::steady_clock::now() + 600s;
  size_t ended = 0;
  while (std::chrono::steady_clock::now() < deadline) {
    watch.Poll(200ms);
    peak_rss = std::max(peak_rss, Memory(coord->pid()).first);
    ended = 0;
    for (const auto& [id, spec] : jobs) {
      const auto st = watch.Status(id);
      ended += st && common::IsTerminal(st->state()) ? 1 : 0;
    }
    if (ended == jobs.size()) break;
  }
  ASSERT_EQ(ended, jobs.size()) << coord->Log();
  const auto after = Memory(coord->pid());

  for (const auto& [id, spec] : jobs) {
    ASSERT_TRUE(watch.WaitUntil([&] { return watch.Result(id).has_value(); }, 30s)) << id;
    const tuner::v1::JobRecord r = *watch.Result(id);
    EXPECT_EQ(r.state(), tuner::v1::Job::DONE) << id << ": " << r.reason();
    const optim::RunResult ref = harness::Reference(spec);
    ASSERT_TRUE(r.has_best() && ref.has_best) << id;
    const double best_f = r.best_f();
    EXPECT_EQ(std::memcmp(&best_f, &ref.best.eval.f, sizeof(double)), 0) << id;
    EXPECT_EQ(harness::Vec(r.best_x()), ref.best.x) << id;
    EXPECT_EQ(r.evaluations(), ref.evaluations) << id;
  }
  uint64_t evaluations = 0, evaluated = 0;
  // Each evaluation once, each audit once more (a second worker's score of a told candidate), and
  // at most once more each candidate sent again in a copy of a late request.
  uint64_t speculated = 0;
  for (const auto& [id, spec] : jobs) {
    evaluations += watch.Result(id)->evaluations() + watch.Result(id)->audited();
    speculated += watch.Result(id)->speculated();
  }
  // The workers' counts are republished twice a second: wait for the last of them.
  watch.WaitUntil(
      [&] {
        evaluated = 0;
        for (const auto& [wid, w] : watch.Workers()) evaluated += w.evaluated();
        return evaluated >= evaluations;
      },
      10s);
  EXPECT_GE(evaluated, evaluations);
  EXPECT_LE(evaluated, evaluations + speculated);
  std::printf("evaluations and audits: %llu; sent again to idle workers: %llu; evaluated: %llu\n",
              static_cast<unsigned long long>(evaluations), static_cast<unsigned long long>(speculated),
              static_cast<unsigned long long>(evaluated));
  std::this_thread::sleep_for(7s);  // past the results' linger
  const auto settled = Memory(coord->pid());
  // Two more waves of 221 jobs like the first: what the coordinator keeps must not grow with the
  // number of jobs it has finished.
  std::vector<long> settled_after;
  size_t wave_jobs = 0;
  for (int wave = 2; wave <= 3; ++wave) {
    std::vector<std::string> ids;
    for (size_t i = 0; i < specs.size(); ++i) ids.push_back(clients[i % 3]->Submit(specs[i]));
    wave_jobs = ids.size();
    ASSERT_TRUE(watch.WaitUntil(
        [&] {
          for (const auto& id : ids) {
            const auto st = watch.Status(id);
            if (!st || !common::IsTerminal(st->state())) return false;
          }
          return true;
        },
        600s));
    for (size_t i = 0; i < ids.size(); ++i) {
      ASSERT_TRUE(watch.WaitUntil([&] { return watch.Result(ids[i]).has_value(); }, 30s)) << ids[i];
      EXPECT_EQ(harness::Vec(watch.Result(ids[i])->best_x()), harness::Vec(watch.Result(jobs[i].first)->best_x()))
          << ids[i];
    }
    std::this_thread::sleep_for(7s);
    settled_after.push_back(Memory(coord->pid()).first);
    std::printf("wave %d: %ld kB\n", wave, settled_after.back());
  }
  // Every result is still there for whoever asks, read from the store.
  service::Client late(sys.domain());
  ASSERT_TRUE(late.Connect(30s));
  for (const auto& id : {jobs.front().first, jobs[100].first, jobs.back().first}) {
    auto r = late.FetchResult(id, 20s);
    ASSERT_TRUE(r.has_value()) << id;
    EXPECT_EQ(harness::Vec(r->best_x()), harness::Vec(watch.Result(id)->best_x())) << id;
  }
  char line[400];
  std::snprintf(line, sizeof line,
                "coordinator memory: %ld kB before, %ld kB peak RSS (%ld kB high-water), %ld kB when all %zu jobs "
                "ended, %ld kB once their results left the topic, %ld and %ld kB after a second and a third "
                "wave of %zu; %llu evaluations on 16 workers in the first wave\n",
                before.first, peak_rss, after.second, after.first, jobs.size(), settled.first, settled_after[0],
                settled_after[1], wave_jobs, static_cast<unsigned long long>(evaluated));
  std::printf("%s", line);
  std::ofstream(sys.LogPath("memory.txt")) << line;
}

}  // namespace
