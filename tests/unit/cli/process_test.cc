#include "cli/process.h"

#include <gtest/gtest.h>
#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>

#include "../test_util.h"

namespace cli {
namespace {

using namespace std::chrono_literals;

std::string TempLog(const char* name) {
  const auto p = std::filesystem::temp_directory_path() / (std::string(name) + "-" + std::to_string(getpid()) + ".log");
  std::filesystem::remove(p);
  return p.string();
}

using testutil::Slurp;

TEST(Child, OutputGoesToTheLogAndTheExitCodeComesBack) {
  const std::string log = TempLog("child-log");
  SpawnOptions o;
  o.log = log;
  Child c({"/bin/sh", "-c", "echo out; echo err >&2; echo \"parent=$TUNER_PARENT_PID\"; exit 3"}, o);
  EXPECT_EQ(c.Wait(10s), 3);
  EXPECT_FALSE(c.Running());
  const std::string text = Slurp(log);
  EXPECT_NE(text.find("out\n"), std::string::npos) << text;
  EXPECT_NE(text.find("err\n"), std::string::npos) << text;
  // The child knows which process it must not outlive.
  EXPECT_NE(text.find("parent=" + std::to_string(getpid())), std::string::npos) << text;
  std::filesystem::remove(log);
}

TEST(Child, AProgramThatCannotStartIsNamed) {
  try {
    Child c({"/no/such/program"});
    FAIL() << "started a program that does not exist";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/no/such/program"), std::string::npos) << e.what();
  }
}

// The child starts with nothing blocked even when the spawning thread blocks SIGTERM (as a
// service's threads do, for the one that sigwaits): Stop's SIGTERM ends it within the grace.
TEST(Child, StopsWithSigtermThoughTheParentBlocksIt) {
  sigset_t term, old;
  sigemptyset(&term);
  sigaddset(&term, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &term, &old);
  Child c({"/bin/sleep", "30"});
  pthread_sigmask(SIG_SETMASK, &old, nullptr);
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(c.Stop(5s), -1);  // ended by the signal, not by exiting
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 4s);
  EXPECT_FALSE(c.Running());
}

TEST(Child, TheOwnerStopsItsChild) {
  pid_t pid;
  {
    Child c({"/bin/sleep", "30"});
    pid = c.pid();
    ASSERT_TRUE(c.Running());
  }
  // Killed and reaped: no such process any more.
  EXPECT_EQ(kill(pid, 0), -1);
  EXPECT_EQ(errno, ESRCH);
  // A moved child is owned once: the moved-from object stops nothing.
  Child a({"/bin/sleep", "30"});
  const pid_t moved = a.pid();
  Child b(std::move(a));
  EXPECT_EQ(a.pid(), -1);
  EXPECT_EQ(b.pid(), moved);
  EXPECT_TRUE(b.Running());
}

}  // namespace
}  // namespace cli
