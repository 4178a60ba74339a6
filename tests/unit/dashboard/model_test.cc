#include "dashboard/model.h"

#include <gtest/gtest.h>

namespace {

using transport::JobState;

TEST(DashboardModel, BuildsTheStateFromMessages) {
  dashboard::Model m;
  const uint64_t v0 = m.version();
  transport::JobStatusMsg s;
  s.job_id = "j1";
  s.name = "helical";
  s.state = JobState::kQueued;
  s.algorithm = "dgwoa";
  s.generations = 3;
  m.OnStatus(s, 1'000'000'000'000);  // first seen queued: the submission time is exact
  EXPECT_GT(m.version(), v0);
  transport::ProgressMsg p;
  p.job_id = "j1";
  p.generation = 1;
  p.best_f = 10;
  p.mean_f = 20;
  p.infeasible = 2;
  p.best_x = {1, 2};
  m.OnProgress(p);
  p.generation = 2;
  p.best_f = 5;
  m.OnProgress(p);
  s.state = JobState::kDone;
  s.generation = 3;
  m.OnStatus(s, 1'000'005'000'000);
  transport::JobResultMsg r;
  r.job_id = "j1";
  r.has_best = true;
  r.best_x = {3, 4};
  r.free_names = {"x.K11", "x.K12"};
  r.metrics_json = "[{\"scenario\":\"helical\"}]";
  r.history = {{1, 10, 20, 0, 8, 0.1, 2}, {2, 5, 18, 0, 16, 0.2, 1}, {3, 4, 15, 0, 24, 0.3, 0}};
  m.OnResult(r);
  transport::WorkerStatusMsg w;
  w.worker_id = "w0";
  w.capacity = 4;
  m.OnWorker(w, true);

  const std::string js = m.StateJson(2'000'000'000'000);
  EXPECT_NE(js.find("\"submitted_ms\":1000000,\"submitted_exact\":true,\"finished_ms\":1000005"), std::string::npos)
      << js;
  // The result's complete history replaces what was seen live; no spec: no population, share null.
  EXPECT_NE(js.find("\"history\":[[1,10,20,null],[2,5,18,null],[3,4,15,null]]"), std::string::npos) << js;
  EXPECT_NE(js.find("\"best_x\":[3,4]"), std::string::npos) << js;
  EXPECT_NE(js.find("\"metrics\":[{\"scenario\":\"helical\"}]"), std::string::npos) << js;
  EXPECT_NE(js.find("\"workers\":[{\"id\":\"w0\""), std::string::npos) << js;
  m.OnWorker(w, false);
  EXPECT_NE(m.StateJson(0).find("\"workers\":[]"), std::string::npos);
}

TEST(DashboardModel, FeasibleShareNeedsThePopulationAndLateJobsGetAnEstimatedStart) {
  dashboard::Model m;
  auto job = std::make_shared<tuning::TuningJob>();
  job->optimizer.population = 10;
  m.OnSpec("j2", job);  // the spec may come first
  transport::JobStatusMsg s;
  s.job_id = "j2";
  s.state = JobState::kRunning;
  s.elapsed_s = 4;
  m.OnStatus(s, 10'000'000'000);  // first seen running, 4 s in: started about 6 s after the epoch
  transport::ProgressMsg p;
  p.job_id = "j2";
  p.generation = 1;
  p.infeasible = 4;
  m.OnProgress(p);
  s.elapsed_s = 9;  // a later status does not move the estimate
  m.OnStatus(s, 15'000'000'000);
  const std::string js = m.StateJson(0);
  EXPECT_NE(js.find("\"submitted_ms\":6000,\"submitted_exact\":false"), std::string::npos) << js;
  EXPECT_NE(js.find("\"population\":10"), std::string::npos) << js;
  EXPECT_NE(js.find("[1,0,0,0.59999999999999998]"), std::string::npos) << js;
}

}  // namespace

namespace {

TEST(DashboardModel, AsksForTheResultsOfTheMostRecentlyFinishedJobsOnly) {
  dashboard::Model m;
  auto status = [&](const std::string& id, JobState st, int64_t finished_ms) {
    transport::JobStatusMsg s;
    s.job_id = id;
    s.state = st;
    s.finished_unix_ms = finished_ms;
    m.OnStatus(s, 1);
  };
  status("old", JobState::kDone, 1000);
  status("newer", JobState::kFailed, 3000);
  status("newest", JobState::kCancelled, 4000);
  status("rejected", JobState::kRejected, 5000);  // has no result to ask for
  status("running", JobState::kRunning, 0);
  status("has-result", JobState::kDone, 6000);
  transport::JobResultMsg r;
  r.job_id = "has-result";
  m.OnResult(r);
  EXPECT_EQ(m.RecentWithoutResult(2), (std::vector<std::string>{"newest", "newer"}));
  EXPECT_EQ(m.RecentWithoutResult(10), (std::vector<std::string>{"newest", "newer", "old"}));
}

}  // namespace
