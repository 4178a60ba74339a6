#include "cli/local_system.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include "../test_util.h"

namespace cli {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

using testutil::Slurp;

// Stand-ins for the service's programs: each writes its arguments and discovery tag to its log
// (the child's stdout), then waits to be stopped; it ends by itself within 60 s, or when this test
// process is gone, so that a test that dies leaves nothing running.
fs::path FakeBinDir() {
  const fs::path dir = fs::temp_directory_path() / ("local-system-bin-" + std::to_string(getpid()));
  fs::create_directories(dir);
  for (const char* name : {"coordinator", "worker", "dashboard"}) {
    const fs::path p = dir / name;
    std::ofstream(p) << "#!/bin/sh\ntrap 'echo stopped; exit 0' TERM\n"
                     << "echo \"" << name << " $* tag=$TUNER_DISCOVERY_TAG\"\n"
                     << "n=0\nwhile [ $n -lt 1200 ] && kill -0 " << getpid() << " 2>/dev/null; do\n"
                     << "  sleep 0.05\n  n=$((n + 1))\ndone\n";
    fs::permissions(p, fs::perms::owner_all);
  }
  return dir;
}

// Waits for a line in a child's log (the children write as soon as they start).
bool LogHas(const fs::path& log, const std::string& text) {
  for (int i = 0; i < 200; ++i) {
    if (Slurp(log).find(text) != std::string::npos) return true;
    std::this_thread::sleep_for(25ms);
  }
  return false;
}

TEST(LocalSystem, StartsEveryProcessInAPrivateWorldAndStopsThemTogether) {
  ::unsetenv("TUNER_DISCOVERY_TAG");
  LocalSystemOptions o;
  o.bin_dir = FakeBinDir().string();
  o.domain = 17;
  o.workers = 2;
  o.threads = 3;
  o.profile = "/etc/some-profile.xml";
  o.dashboard = true;
  o.dashboard_port = 9123;
  std::string dir, tag;
  {
    LocalSystem sys(o);
    dir = sys.log_dir();
    tag = sys.discovery_tag();
    EXPECT_EQ(sys.store_path(), dir + "/jobs.sqlite");
    EXPECT_EQ(tag.rfind("run-", 0), 0u) << tag;
    EXPECT_EQ(std::string(std::getenv("TUNER_DISCOVERY_TAG")), tag);
    struct stat st {};
    ASSERT_EQ(stat(dir.c_str(), &st), 0);
    EXPECT_EQ(st.st_mode & 0777, 0700u);  // the run's directory is its user's alone
    ASSERT_EQ(stat((dir + "/coordinator.log").c_str(), &st), 0);
    EXPECT_EQ(st.st_mode & 0777, 0600u);  // and so are its files (the umask: logs are opened 0644)
    EXPECT_TRUE(LogHas(fs::path(dir) / "coordinator.log",
                       "coordinator --domain 17 --store " + dir + "/jobs.sqlite --profile /etc/some-profile.xml tag=" + tag));
    EXPECT_TRUE(LogHas(fs::path(dir) / "worker-0.log", "worker --domain 17 --id local-0 --threads 3 --profile"));
    EXPECT_TRUE(LogHas(fs::path(dir) / "worker-1.log", "worker --domain 17 --id local-1 --threads 3 --profile"));
    EXPECT_TRUE(LogHas(fs::path(dir) / "dashboard.log", "dashboard --domain 17 --port 9123"));
    EXPECT_FALSE(fs::exists(fs::path(dir) / "worker-2.log"));
  }  // the destructor stops them all, with SIGTERM
  for (const char* log : {"coordinator.log", "worker-0.log", "worker-1.log", "dashboard.log"}) {
    EXPECT_NE(Slurp(fs::path(dir) / log).find("stopped"), std::string::npos) << log;
  }
  fs::remove_all(dir);
  fs::remove_all(o.bin_dir);
}

TEST(LocalSystem, KeepsAGivenStoreAndTagAndMakesTheStorePathAbsolute) {
  ::setenv("TUNER_DISCOVERY_TAG", "inherited-tag", 1);
  const fs::path logs = fs::temp_directory_path() / ("local-system-logs-" + std::to_string(getpid()));
  LocalSystemOptions o;
  o.bin_dir = FakeBinDir().string();
  o.workers = 0;
  o.log_dir = logs.string();
  o.store_path = "relative.sqlite";
  LocalSystem sys(o);
  EXPECT_EQ(sys.discovery_tag(), "inherited-tag");
  EXPECT_EQ(sys.store_path(), (fs::current_path() / "relative.sqlite").string());
  EXPECT_TRUE(LogHas(logs / "coordinator.log", "--store " + sys.store_path() + " tag=inherited-tag"));
  EXPECT_FALSE(sys.Tidy(true));  // the logs' directory was given: it stays
  EXPECT_TRUE(fs::exists(logs / "coordinator.log"));
  ::unsetenv("TUNER_DISCOVERY_TAG");
  fs::remove_all(logs);
  fs::remove_all(o.bin_dir);
}

TEST(LocalSystem, ADoneJobsLogsGoAndAGivenStoreStays) {
  const fs::path store = fs::temp_directory_path() / ("local-system-store-" + std::to_string(getpid()) + ".sqlite");
  LocalSystemOptions o;
  o.bin_dir = FakeBinDir().string();
  o.workers = 1;
  o.store_path = store.string();
  LocalSystem sys(o);
  { std::ofstream(sys.store_path()) << "stored"; }  // what the coordinator would have written
  EXPECT_TRUE(LogHas(fs::path(sys.log_dir()) / "worker-0.log", "worker"));
  EXPECT_FALSE(sys.Tidy(false));  // a job that did not end well keeps its logs
  EXPECT_TRUE(fs::exists(fs::path(sys.log_dir()) / "coordinator.log"));
  EXPECT_TRUE(sys.Tidy(true));
  EXPECT_FALSE(fs::exists(sys.log_dir()));
  EXPECT_EQ(Slurp(store), "stored");
  fs::remove(store);
  fs::remove_all(o.bin_dir);
}

}  // namespace
}  // namespace cli
