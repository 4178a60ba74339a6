#include "store/job_store.h"

#include <gtest/gtest.h>

#include <chrono>

#include <filesystem>
#include <fstream>

#include <sys/stat.h>
#include <unistd.h>

namespace store {
namespace {

std::string FreshPath(const std::string& name) {
  const auto p = std::filesystem::temp_directory_path() / (name + "-" + std::to_string(::getpid()) + ".sqlite");
  std::filesystem::remove(p);
  std::filesystem::remove(p.string() + "-wal");
  std::filesystem::remove(p.string() + "-shm");
  return p.string();
}

TEST(JobStore, RecordsCheckpointsAndResultsAcrossReopening) {
  const std::string path = FreshPath("store-roundtrip");
  {
    JobStore s(path);
    EXPECT_TRUE(s.Insert("j1", "client", "spec one", tuner::v1::Job::QUEUED, ""));
    EXPECT_FALSE(s.Insert("j1", "other", "spec again", tuner::v1::Job::QUEUED, ""));  // duplicate id
    EXPECT_TRUE(s.Insert("j2", "client", "spec two", tuner::v1::Job::QUEUED, ""));
    s.Checkpoint("j1", 1, std::string("state\0one", 9), {"rec1"}, 0.5);
    s.Checkpoint("j1", 2, "state two", {"rec2"}, 1.0);
    s.SetState("j2", tuner::v1::Job::REJECTED, "rejected: bad");
    s.Finish("j2", tuner::v1::Job::REJECTED, "rejected: bad", "", 0);
  }
  JobStore s(path);
  const auto jobs = s.LoadAll();
  ASSERT_EQ(jobs.size(), 2u);
  EXPECT_EQ(jobs[0].job_id, "j1");
  EXPECT_EQ(jobs[0].spec_text, "spec one");
  EXPECT_EQ(jobs[0].client_id, "client");
  EXPECT_EQ(jobs[0].checkpoint, "state two");
  EXPECT_EQ(jobs[0].checkpoint_generation, 2);
  EXPECT_EQ(jobs[0].generations, (std::vector<std::string>{"rec1", "rec2"}));
  EXPECT_DOUBLE_EQ(jobs[0].elapsed_s, 1.0);
  EXPECT_EQ(jobs[1].state, tuner::v1::Job::REJECTED);
  EXPECT_EQ(jobs[1].message, "rejected: bad");
  // Insertion and last-write times (whole seconds, UTC) survive reopening.
  const int64_t now_ms = std::chrono::duration_cast<std::chrono::milliseconds>(
                             std::chrono::system_clock::now().time_since_epoch()).count();
  for (const auto& j : jobs) {
    EXPECT_GT(j.created_unix_ms, now_ms - 120000) << j.job_id;
    EXPECT_LE(j.created_unix_ms, now_ms) << j.job_id;
    EXPECT_GE(j.updated_unix_ms, j.created_unix_ms) << j.job_id;
  }
}

TEST(JobStore, WriteBehindKeepsOrderAndFlushes) {
  const std::string path = FreshPath("store-writebehind");
  JobStore s(path);
  ASSERT_TRUE(s.Insert("j", "c", "spec", tuner::v1::Job::RUNNING, ""));
  std::vector<std::string> errors;
  {
    WriteBehind w(s, [&](const std::string& e) { errors.push_back(e); });
    for (int g = 1; g <= 50; ++g) {
      w.Post([g](JobStore& st) {
        const std::string n = std::to_string(g);
        st.Checkpoint("j", g, std::string("state ").append(n), {std::string("r").append(n)}, g);
      });
    }
    w.Post([](JobStore& st) { st.Finish("j", tuner::v1::Job::DONE, "generations", "result bytes", 50); });
    w.Flush();
    const auto jobs = s.LoadAll();
    ASSERT_EQ(jobs.size(), 1u);
    EXPECT_EQ(jobs[0].checkpoint, "state 50");
    EXPECT_EQ(jobs[0].generations.size(), 50u);
    EXPECT_EQ(jobs[0].generations.back(), "r50");
    EXPECT_EQ(jobs[0].result, "result bytes");
    EXPECT_EQ(jobs[0].state, tuner::v1::Job::DONE);
    w.Post([](JobStore&) { throw std::runtime_error("disk full"); });
  }  // the destructor drains the queue
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_EQ(errors[0], "disk full");
}

TEST(JobStore, ResumeSeesOnlyGenerationsUpToTheCheckpoint) {
  // A record written after the last checkpoint (not possible through Checkpoint, but a store
  // edited by hand or a future writer) must not be replayed ahead of the optimiser state.
  const std::string path = FreshPath("store-upto");
  JobStore s(path);
  ASSERT_TRUE(s.Insert("j", "c", "spec", tuner::v1::Job::RUNNING, ""));
  s.Checkpoint("j", 1, "s1", {"r1"}, 0.1);
  s.Checkpoint("j", 2, "s2", {"r2"}, 0.2);
  s.Checkpoint("j", 1, "s1 again", {"r1"}, 0.1);
  const auto jobs = s.LoadAll();
  ASSERT_EQ(jobs.size(), 1u);
  EXPECT_EQ(jobs[0].generations, std::vector<std::string>{"r1"});
}

// A checkpoint carries the records of every generation since the one before it.
TEST(JobStore, ACheckpointStoresTheRecordsOfEveryGenerationSinceTheLastOne) {
  const std::string path = FreshPath("store-records");
  JobStore s(path);
  ASSERT_TRUE(s.Insert("j", "c", "spec", tuner::v1::Job::RUNNING, ""));
  s.Checkpoint("j", 1, "s1", {"r1"}, 0.1);
  s.Checkpoint("j", 4, "s4", {"r2", "r3", "r4"}, 0.4);
  const auto jobs = s.LoadAll();
  ASSERT_EQ(jobs.size(), 1u);
  EXPECT_EQ(jobs[0].checkpoint, "s4");
  EXPECT_EQ(jobs[0].checkpoint_generation, 4);
  EXPECT_EQ(jobs[0].generations, (std::vector<std::string>{"r1", "r2", "r3", "r4"}));
  EXPECT_EQ(s.Generations("j", 2), (std::vector<std::string>{"r1", "r2"}));
}

// The store holds every job's text and result: a file that existed with a wider mode is made
// its owner's only when the store opens it.
TEST(JobStore, AnExistingStoreFileIsMadePrivate) {
  const std::string path = FreshPath("wide");
  { std::ofstream(path) << ""; }
  ASSERT_EQ(::chmod(path.c_str(), 0644), 0);
  {
    JobStore s(path);
    s.Insert("j", "c", "spec", tuner::v1::Job::QUEUED, "");
  }
  struct stat st {};
  ASSERT_EQ(::stat(path.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  std::filesystem::remove(path);
}

TEST(JobStore, UnopenablePathIsAClearError) {
  try {
    JobStore s("/nonexistent-dir/x/jobs.sqlite");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent-dir/x/jobs.sqlite"), std::string::npos);
  }
}

}  // namespace
TEST(JobStore, ScansJobsOneAtATimeAndLoadsOneById) {
  const std::string path = FreshPath("store-scan");
  JobStore s(path);
  ASSERT_TRUE(s.Insert("a", "c", "spec a", tuner::v1::Job::QUEUED, ""));
  ASSERT_TRUE(s.Insert("b", "c", "spec b", tuner::v1::Job::QUEUED, ""));
  s.Checkpoint("a", 1, "st1", {"rec1"}, 0.1);
  s.Checkpoint("a", 2, "st2", {"rec2"}, 0.2);
  s.Finish("b", tuner::v1::Job::DONE, "generations", "result bytes", 1.5);
  std::vector<std::string> seen;
  s.ForEach([&](StoredJob& j) {
    seen.push_back(j.job_id);
    EXPECT_TRUE(j.generations.empty());  // records are loaded on demand
  });
  EXPECT_EQ(seen, (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(s.Generations("a", 2), (std::vector<std::string>{"rec1", "rec2"}));
  EXPECT_EQ(s.Generations("a", 1), (std::vector<std::string>{"rec1"}));
  const auto b = s.Load("b");
  ASSERT_TRUE(b.has_value());
  EXPECT_EQ(b->state, tuner::v1::Job::DONE);
  EXPECT_EQ(b->result, "result bytes");
  EXPECT_DOUBLE_EQ(b->elapsed_s, 1.5);
  EXPECT_FALSE(s.Load("nope").has_value());
}

}  // namespace store
