#include "dashboard/model.h"
#include "dashboard/server.h"

#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>

namespace {

using transport::JobState;

TEST(DashboardModel, BuildsTheStateFromMessages) {
  dashboard::Model m;
  const uint64_t v0 = m.version();
  tuner::v1::JobStatus s;
  s.set_job_id("j1");
  s.set_name("helical");
  s.set_state(tuner::v1::Job::QUEUED);
  s.set_algorithm("dgwoa");
  s.set_owner("client.alice");
  s.set_generations(3);
  m.OnStatus(s, 1'000'000'000'000);  // first seen queued: the submission time is exact
  EXPECT_GT(m.version(), v0);
  tuner::v1::Progress p;
  p.set_job_id("j1");
  p.mutable_latest()->set_generation(1);
  p.mutable_latest()->set_best_f(10);
  p.mutable_latest()->set_mean_f(20);
  p.mutable_latest()->set_infeasible(2);
  p.mutable_latest()->add_best_x(1);
  p.mutable_latest()->add_best_x(2);
  m.OnProgress(p);
  p.mutable_latest()->set_generation(2);
  p.mutable_latest()->set_best_f(5);
  m.OnProgress(p);
  s.set_state(tuner::v1::Job::DONE);
  s.set_generation(3);
  m.OnStatus(s, 1'000'005'000'000);
  tuner::v1::JobRecord r;
  r.set_job_id("j1");
  r.set_has_best(true);
  r.add_best_x(3);
  r.add_best_x(4);
  r.add_free_names("x.K11");
  r.add_free_names("x.K12");
  (*r.mutable_metrics()->add_values()->mutable_struct_value()->mutable_fields())["scenario"].set_string_value("helical");
  const double history[3][3] = {{1, 10, 20}, {2, 5, 18}, {3, 4, 15}};
  for (const auto& h : history) {
    tuner::v1::GenerationRecord* g = r.mutable_history()->add_record();
    g->set_generation(static_cast<uint32_t>(h[0]));
    g->set_best_f(h[1]);
    g->set_mean_f(h[2]);
    // Generation 1 had only infeasible candidates (its ranking's best is one of them); then a
    // feasible one of f 7 came, and the feasible best goes down from there, never up.
    if (h[0] == 1) {
      g->set_best_infeasible_f(h[1]);
    } else {
      g->set_best_feasible_f(h[0] == 2 ? 7 : 4);
      g->set_best_infeasible_f(3);
    }
  }
  m.OnResult(r);
  tuner::v1::WorkerStatus w;
  w.set_worker_id("w0");
  w.set_capacity(4);
  m.OnWorker(w, true);

  const std::string js = m.StateJson(2'000'000'000'000);
  EXPECT_NE(js.find("\"submitted_ms\":1000000,\"submitted_exact\":true,\"finished_ms\":1000005"), std::string::npos)
      << js;
  // The result's complete history replaces what was seen live; no spec: no population, share null.
  // [generation, best feasible f (null: none yet), mean f, feasible share, best infeasible f]
  EXPECT_NE(js.find("\"history\":[[1,null,20,null,10],[2,7,18,null,3],[3,4,15,null,3]]"), std::string::npos) << js;
  EXPECT_NE(js.find("\"best_x\":[3,4]"), std::string::npos) << js;
  EXPECT_NE(js.find("\"algorithm\":\"dgwoa\",\"owner\":\"client.alice\""), std::string::npos) << js;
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
  tuner::v1::JobStatus s;
  s.set_job_id("j2");
  s.set_state(tuner::v1::Job::RUNNING);
  s.set_elapsed_s(4);
  m.OnStatus(s, 10'000'000'000);  // first seen running, 4 s in: started about 6 s after the epoch
  tuner::v1::Progress p;
  p.set_job_id("j2");
  p.mutable_latest()->set_generation(1);
  p.mutable_latest()->set_infeasible(4);
  m.OnProgress(p);
  s.set_elapsed_s(9);  // a later status does not move the estimate
  m.OnStatus(s, 15'000'000'000);
  const std::string js = m.StateJson(0);
  EXPECT_NE(js.find("\"submitted_ms\":6000,\"submitted_exact\":false"), std::string::npos) << js;
  EXPECT_NE(js.find("\"population\":10"), std::string::npos) << js;
  EXPECT_NE(js.find("[1,0,0,0.59999999999999998,null]"), std::string::npos) << js;
}

}  // namespace

namespace {

TEST(DashboardModel, AsksForTheResultsOfTheMostRecentlyFinishedJobsOnly) {
  dashboard::Model m;
  auto status = [&](const std::string& id, JobState st, int64_t finished_ms) {
    tuner::v1::JobStatus s;
    s.set_job_id(id);
    s.set_state(st);
    s.set_finished_unix_ms(finished_ms);
    m.OnStatus(s, 1);
  };
  status("old", tuner::v1::Job::DONE, 1000);
  status("newer", tuner::v1::Job::FAILED, 3000);
  status("newest", tuner::v1::Job::CANCELLED, 4000);
  status("rejected", tuner::v1::Job::REJECTED, 5000);  // has no result to ask for
  status("running", tuner::v1::Job::RUNNING, 0);
  status("has-result", tuner::v1::Job::DONE, 6000);
  tuner::v1::JobRecord r;
  r.set_job_id("has-result");
  m.OnResult(r);
  EXPECT_EQ(m.RecentWithoutResult(2), (std::vector<std::string>{"newest", "newer"}));
  EXPECT_EQ(m.RecentWithoutResult(10), (std::vector<std::string>{"newest", "newer", "old"}));
}

}  // namespace

namespace {

// A port another dashboard (or any program) listens on is refused, naming it: with the library's
// default SO_REUSEPORT both bound it and the kernel shared requests between them.
TEST(DashboardServer, APortAlreadyListenedOnIsAnErrorNamingIt) {
  // The page's files (their content does not matter here).
  const auto assets = std::filesystem::temp_directory_path() / ("dashboard-assets-" + std::to_string(getpid()));
  std::filesystem::create_directories(assets);
  for (const char* f : {"index.html", "dashboard.js", "uPlot.iife.min.js"}) std::ofstream(assets / f) << "";
  dashboard::ServerOptions o;
  o.port = 0;
  o.assets_dir = assets.string();
  dashboard::Server first(o);
  first.Start();
  ASSERT_GT(first.port(), 0);
  dashboard::ServerOptions same = o;
  same.port = first.port();
  dashboard::Server second(same);
  try {
    second.Start();
    FAIL() << "a second server bound port " << same.port;
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(":" + std::to_string(same.port)), std::string::npos) << e.what();
  }
  first.Stop();
  std::filesystem::remove_all(assets);
}

}  // namespace
