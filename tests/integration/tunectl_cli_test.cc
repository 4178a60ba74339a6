// tunectl as a user meets it, against real coordinator and worker processes: the progress output
// in a pseudo-terminal and without one, global options after the subcommand, --version, exit
// codes, list/compare/workers --json, exports, and Ctrl-C on `tunectl run` with its resume command.
#include <gtest/gtest.h>
#include <poll.h>
#include <fcntl.h>
#include <sys/ioctl.h>

#include <regex>

#include "harness.h"
#include "service/client.h"

namespace {

using namespace std::chrono_literals;

struct Outcome {
  int code = -1;  // exit code; -1 when killed at the deadline or by a signal
  std::string out;
};

// Runs argv with stdout and stderr into one pipe (no terminal), or into a pseudo-terminal of
// `columns` columns. `on_output` may send a signal once the output says something.
Outcome Exec(const std::vector<std::string>& args, int columns, std::chrono::seconds limit,
         const std::function<bool(const std::string&, pid_t)>& on_output = nullptr) {
  // The reading end stays here; the writing end (a pipe's, or the pseudo-terminal's slave) goes to
  // the child as its stdout and stderr (and stdin, for the terminal).
  int fd = -1, child_end = -1;
  if (columns > 0) {
    fd = posix_openpt(O_RDWR | O_NOCTTY);
    if (fd < 0 || grantpt(fd) != 0 || unlockpt(fd) != 0) return {};
    child_end = open(ptsname(fd), O_RDWR | O_NOCTTY);
    winsize ws{};
    ws.ws_col = static_cast<unsigned short>(columns);
    ws.ws_row = 40;
    ioctl(child_end, TIOCSWINSZ, &ws);
  } else {
    int p[2];
    if (pipe(p) != 0) return {};
    fd = p[0];
    child_end = p[1];
  }
  // Neither end may stay open in what the child starts in turn (tunectl's coordinator and workers),
  // or the reader would not see the end of the output until they exit: the child has its copies on
  // 0, 1 and 2 only.
  fcntl(fd, F_SETFD, FD_CLOEXEC);
  fcntl(child_end, F_SETFD, FD_CLOEXEC);
  cli::SpawnOptions o;
  o.output_fd = child_end;
  o.terminal = columns > 0;
  cli::Child child(args, o);
  close(child_end);
  Outcome r;
  const auto end = std::chrono::steady_clock::now() + limit;
  bool signalled = false;
  for (;;) {
    pollfd p{fd, POLLIN, 0};
    const int n = poll(&p, 1, 100);
    if (n > 0) {
      char buf[4096];
      const ssize_t got = read(fd, buf, sizeof buf);
      if (got <= 0) break;  // EOF (pipe) or EIO (the pty's last writer is gone)
      r.out.append(buf, static_cast<size_t>(got));
      if (on_output && !signalled) signalled = on_output(r.out, child.pid());
    }
    if (std::chrono::steady_clock::now() > end) {
      child.Signal(SIGKILL);
      break;
    }
  }
  close(fd);
  r.code = child.Wait(std::chrono::seconds(30));
  return r;
}

class TunectlCli : public ::testing::Test {
 protected:
  void SetUp() override {
    sys_ = std::make_unique<harness::System>(::testing::UnitTest::GetInstance()->current_test_info()->name());
  }
  std::string Tunectl() const { return sys_->Bin("tunectl"); }
  std::string Domain() const { return std::to_string(sys_->domain()); }
  std::string WriteJob(const std::string& name, const std::string& text) {
    const std::string path = sys_->LogPath(name + ".textproto");
    std::ofstream(path) << text;
    return path;
  }
  std::unique_ptr<harness::System> sys_;
};

TEST_F(TunectlCli, ProgressFitsTheTerminalAndIsPlainWithoutOne) {
  auto coord = sys_->Coordinator();
  auto w = sys_->Worker("w0", 1);
  const std::string job = WriteJob("job", harness::QuickJob(10, 20, 10, 1));
  // In a 60-column terminal: redrawn in place, every drawn line shorter than the terminal.
  const Outcome tty = Exec({Tunectl(), "submit", job, "--wait", "--domain", Domain(), "--timeout", "20"}, 60, 120s);
  ASSERT_EQ(tty.code, 0) << tty.out;
  EXPECT_NE(tty.out.find('\r'), std::string::npos) << tty.out;
  EXPECT_NE(tty.out.find("evals"), std::string::npos);
  EXPECT_NE(tty.out.find("workers"), std::string::npos);
  std::stringstream frames(tty.out);
  int drawn = 0;
  for (std::string frame; std::getline(frames, frame, '\r');) {
    const size_t esc = frame.find("\x1b[K");
    if (esc == std::string::npos) continue;
    ++drawn;
    EXPECT_LT(esc, 60u) << "a progress line wider than the terminal: " << frame;
  }
  EXPECT_GE(drawn, 2);
  // Into a pipe: no control codes, one line per 10 %, elapsed time and evaluations done/total.
  const Outcome plain = Exec({Tunectl(), "submit", job, "--wait", "--domain", Domain()}, 0, 120s);
  ASSERT_EQ(plain.code, 0) << plain.out;
  EXPECT_EQ(plain.out.find('\r'), std::string::npos);
  EXPECT_EQ(plain.out.find('\x1b'), std::string::npos);
  const std::regex progress_line(R"(\n *[0-9.]+% gen [0-9]+/20  evals [0-9]+/200  [0-9]+:[0-9][0-9]  [0-9]+ workers)");
  const auto lines = std::distance(std::sregex_iterator(plain.out.begin(), plain.out.end(), progress_line),
                                   std::sregex_iterator());
  EXPECT_GE(lines, 2) << plain.out;
  // At most one line per 10 % (0 % to 100 %: 11), plus one at each change of state (queued,
  // waiting, running, done: at most 4), however the generations fall between the lines.
  EXPECT_LE(lines, 15) << plain.out;
}

// A job that ended before the watcher came, and whose result has left the topic (its linger is
// over): `tunectl watch` asks for it again and returns, instead of drawing "[done]" for ever.
TEST_F(TunectlCli, WatchingAJobThatEndedLongAgoReturns) {
  auto coord = sys_->Coordinator({"--result-linger-ms", "200"});
  auto w = sys_->Worker("w0", 1);
  const std::string job = WriteJob("old", harness::QuickJob(8, 2, 2, 5, "gwo"));
  const Outcome run = Exec({Tunectl(), "submit", job, "--wait", "--quiet", "--domain", Domain()}, 0, 60s);
  ASSERT_EQ(run.code, 0) << run.out;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(run.out, m, std::regex("job (j[0-9a-f]+) \\(")));
  // A job still running has no result yet, and says where it is.
  const std::string slow = WriteJob("slow", harness::QuickJob(8, 400, 2, 6, "gwo") + "bench_sleep_ms: 10\n");
  const Outcome sub = Exec({Tunectl(), "submit", slow, "--domain", Domain(), "--timeout", "20"}, 0, 60s);
  ASSERT_EQ(sub.code, 0) << sub.out;
  const std::string slow_id = sub.out.substr(0, sub.out.find('\n'));
  const Outcome early = Exec({Tunectl(), "result", slow_id, "--domain", Domain()}, 0, 60s);
  EXPECT_EQ(early.code, 1) << early.out;
  EXPECT_TRUE(std::regex_search(early.out, std::regex("has no result yet \\((queued|running, generation [0-9]+/400)")))
      << early.out;
  EXPECT_EQ(Exec({Tunectl(), "cancel", slow_id, "--domain", Domain()}, 0, 60s).code, 0);
  std::this_thread::sleep_for(1500ms);  // past the linger: the result is served from the store on request
  const auto t0 = std::chrono::steady_clock::now();
  const Outcome watch = Exec({Tunectl(), "watch", m[1], "--quiet", "--domain", Domain()}, 0, 60s);
  EXPECT_EQ(watch.code, 0) << watch.out;
  EXPECT_NE(watch.out.find("done"), std::string::npos) << watch.out;
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 30s);
}

TEST_F(TunectlCli, OptionsListsExportsAndExitCodes) {
  // No coordinator on the domain yet: exit code 3, whichever side of the subcommand --domain is.
  EXPECT_EQ(Exec({Tunectl(), "list", "--domain", Domain(), "--timeout", "1"}, 0, 30s).code, 3);
  EXPECT_EQ(Exec({Tunectl(), "--domain", Domain(), "--timeout", "1", "workers"}, 0, 30s).code, 3);
  for (const char* bin : {"tunectl", "quadsim", "coordinator", "worker", "dashboard"}) {
    const Outcome v = Exec({sys_->Bin(bin), "--version"}, 0, 10s);
    EXPECT_EQ(v.code, 0) << bin;
    EXPECT_NE(v.out.find("nlpid-tuner 0."), std::string::npos) << bin << ": " << v.out;
  }
  EXPECT_EQ(Exec({Tunectl(), "list", "--no-such-option"}, 0, 10s).code, 2);
  // A mistyped subcommand is named, with the ones there are.
  const Outcome typo = Exec({Tunectl(), "lst"}, 0, 10s);
  EXPECT_EQ(typo.code, 2);
  EXPECT_NE(typo.out.find("'lst' is not a subcommand; expected one of submit, watch"), std::string::npos) << typo.out;
  // The coordinator's --help shows no test-only option.
  const Outcome help = Exec({sys_->Bin("coordinator"), "--help"}, 0, 10s);
  EXPECT_EQ(help.code, 0);
  EXPECT_EQ(help.out.find("fail-writes"), std::string::npos) << help.out;
  EXPECT_NE(help.out.find("--audit-fraction"), std::string::npos) << help.out;

  auto coord = sys_->Coordinator();
  auto w = sys_->Worker("w0", 1);
  const std::string a = WriteJob("alpha", harness::QuickJob(8, 4, 5, 1, "gwo"));
  const std::string b = WriteJob("beta", harness::QuickJob(8, 4, 5, 2, "pso"));
  const Outcome ra = Exec({Tunectl(), "submit", a, "--domain", Domain(), "--timeout", "20"}, 0, 60s);
  ASSERT_EQ(ra.code, 0) << ra.out;
  const std::string id_a = ra.out.substr(0, ra.out.find('\n'));
  std::this_thread::sleep_for(1100ms);  // the list is ordered by time; one second apart
  const Outcome rb = Exec({Tunectl(), "submit", b, "--wait", "--quiet", "--domain", Domain()}, 0, 60s);
  ASSERT_EQ(rb.code, 0) << rb.out;
  const Outcome wa = Exec({Tunectl(), "watch", id_a, "--quiet", "--domain", Domain()}, 0, 60s);
  ASSERT_EQ(wa.code, 0) << wa.out;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(rb.out, m, std::regex("job (j[0-9a-f]+) \\(")));
  const std::string id_b = m[1];

  const Outcome list = Exec({Tunectl(), "list", "--domain", Domain()}, 0, 30s);
  ASSERT_EQ(list.code, 0) << list.out;
  EXPECT_LT(list.out.find(id_a), list.out.find(id_b)) << list.out;
  EXPECT_NE(list.out.find("gwo"), std::string::npos);
  EXPECT_TRUE(std::regex_search(list.out, std::regex(R"(20[0-9][0-9]-[0-9][0-9]-[0-9][0-9] [0-9:]{8})"))) << list.out;
  const Outcome only_pso = Exec({Tunectl(), "list", "--name", "pso", "--state", "done", "--domain", Domain()}, 0, 30s);
  EXPECT_EQ(only_pso.out.find(id_a), std::string::npos) << only_pso.out;
  EXPECT_NE(only_pso.out.find(id_b), std::string::npos) << only_pso.out;
  EXPECT_EQ(Exec({Tunectl(), "list", "--state", "bogus", "--domain", Domain()}, 0, 30s).code, 2);

  const Outcome wj = Exec({Tunectl(), "workers", "--json", "--domain", Domain()}, 0, 30s);
  EXPECT_EQ(wj.code, 0);
  EXPECT_NE(wj.out.find("{\"worker_id\":\"w0\""), std::string::npos) << wj.out;

  const Outcome cmp = Exec({Tunectl(), "compare", id_a, id_b, "--domain", Domain()}, 0, 30s);
  EXPECT_EQ(cmp.code, 0) << cmp.out;
  EXPECT_NE(cmp.out.find("best f"), std::string::npos);
  EXPECT_NE(cmp.out.find("[helical] ITAE x"), std::string::npos) << cmp.out;
  EXPECT_NE(cmp.out.find("x.K11"), std::string::npos) << cmp.out;

  const Outcome yaml = Exec({Tunectl(), "result", id_a, "--export", "yaml", "--domain", Domain()}, 0, 30s);
  EXPECT_EQ(yaml.code, 0);
  EXPECT_NE(yaml.out.find("job_id: \"" + id_a + "\""), std::string::npos) << yaml.out;
  const std::string header = sys_->LogPath("gains.h");
  EXPECT_EQ(Exec({Tunectl(), "result", id_a, "--export", "c-header", "--export-out", header, "--domain", Domain()}, 0,
                 30s)
                .code,
            0);
  EXPECT_EQ(std::system(("cc -std=c99 -fsyntax-only -x c " + header).c_str()), 0);
  EXPECT_EQ(Exec({Tunectl(), "result", "jnosuchjob", "--domain", Domain()}, 0, 30s).code, 2);
  const Outcome qs = Exec({sys_->Bin("quadsim"), "--preset", "helical", "--t-final", "2", "--params-file",
                           std::string(TUNER_SOURCE_DIR) + "/deploy/params/helical-nlpid-gains.txt", "--export", "json"},
                          0, 30s);
  EXPECT_EQ(qs.code, 0) << qs.out;
  EXPECT_NE(qs.out.find("\"source\": \"quadsim\""), std::string::npos) << qs.out;
  EXPECT_NE(qs.out.find("\"name\": \"theta.K21\""), std::string::npos) << qs.out;
  EXPECT_EQ(Exec({Tunectl(), "result", id_a, "--export", "xml", "--domain", Domain()}, 0, 30s).code, 2);
}

TEST_F(TunectlCli, RunRemovesItsPrivateDirectoryAfterAJobDoneAndKeepsItOtherwise) {
  // The run's private directories go under a temporary directory of this test's own.
  const std::filesystem::path tmp = sys_->LogPath("tmp");
  std::filesystem::create_directories(tmp);
  ::setenv("TMPDIR", tmp.c_str(), 1);
  auto run_dirs = [&] {
    std::vector<std::filesystem::path> v;
    for (const auto& e : std::filesystem::directory_iterator(tmp)) v.push_back(e.path());
    return v;
  };
  const Outcome done = Exec({Tunectl(), "run", WriteJob("quick", harness::QuickJob(6, 2, 2, 5)), "--workers", "1",
                             "--domain", Domain()},
                            0, 120s);
  EXPECT_EQ(done.code, 0) << done.out;
  EXPECT_NE(done.out.find("removed " + tmp.string() + "/tunectl-run-"), std::string::npos) << done.out;
  EXPECT_TRUE(run_dirs().empty());
  // A job that does not end done (here the coordinator rejects a population beyond its limit)
  // keeps the directory, private to its user, with the store and the logs.
  const Outcome rejected = Exec({Tunectl(), "run", WriteJob("big", harness::QuickJob(30000, 2, 2, 5)), "--workers",
                                 "1", "--domain", Domain()},
                                0, 120s);
  EXPECT_NE(rejected.code, 0) << rejected.out;
  EXPECT_NE(rejected.out.find("above the limit"), std::string::npos) << rejected.out;
  const auto kept = run_dirs();
  ASSERT_EQ(kept.size(), 1u) << rejected.out;
  EXPECT_EQ(std::filesystem::status(kept[0]).permissions() & std::filesystem::perms::all,
            std::filesystem::perms::owner_all);
  EXPECT_TRUE(std::filesystem::exists(kept[0] / "jobs.sqlite"));
  EXPECT_TRUE(std::filesystem::exists(kept[0] / "coordinator.log"));
  EXPECT_NE(rejected.out.find("is stored in " + (kept[0] / "jobs.sqlite").string()), std::string::npos) << rejected.out;
  ::unsetenv("TMPDIR");
}

TEST_F(TunectlCli, CtrlCOnRunSaysHowToResumeAndTheResumeFinishesTheJob) {
  const std::string job = WriteJob("long", harness::QuickJob(10, 200, 20, 4));
  const std::string store = sys_->LogPath("run.sqlite");
  const Outcome interrupted = Exec({Tunectl(), "run", job, "--workers", "1", "--domain", Domain(), "--store", store,
                                "--logs", sys_->LogPath("run-logs")},
                               0, 120s, [](const std::string& out, pid_t pid) {
                                 // Interrupt once a tenth of the job is done (progress lines come a
                                 // few times a second, so any of them from 10 % on).
                                 static const std::regex tenth(R"(\b([1-9][0-9])\.[0-9]% gen )");
                                 if (!std::regex_search(out, tenth)) return false;
                                 kill(pid, SIGINT);
                                 return true;
                               });
  EXPECT_EQ(interrupted.code, 130) << interrupted.out;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(interrupted.out, m,
                                std::regex("resume it with:\n  (\\S+) run --resume (j[0-9a-f]+) --store (\\S+) --workers 1")))
      << interrupted.out;
  EXPECT_EQ(m[3].str(), std::filesystem::absolute(store).string());
  const Outcome resumed = Exec({Tunectl(), "run", "--resume", m[2], "--store", m[3], "--workers", "1", "--domain",
                            Domain(), "--logs", sys_->LogPath("resume-logs")},
                           0, 240s);
  EXPECT_EQ(resumed.code, 0) << resumed.out;
  EXPECT_NE(resumed.out.find("found in the store"), std::string::npos) << resumed.out;
  EXPECT_NE(resumed.out.find("best f ="), std::string::npos) << resumed.out;
  EXPECT_NE(resumed.out.find("200 generations"), std::string::npos) << resumed.out;
}

}  // namespace

// On an installed machine tunectl reads the services' environment file for the domain and the
// profile; a subcommand's --help names the global options; a client cannot cancel another's job.
TEST_F(TunectlCli, TheEnvironmentFileTheGlobalOptionsAndAnotherClientsJob) {
  const Outcome help = Exec({Tunectl(), "cancel", "--help"}, 0, 10s);
  EXPECT_EQ(help.code, 0);
  EXPECT_NE(help.out.find("Global options (before or after the subcommand): --domain, --profile, --timeout, --as, --role"),
            std::string::npos)
      << help.out;
  auto coord = sys_->Coordinator();
  auto w = sys_->Worker("w0", 1);
  const std::string env = sys_->LogPath("tuner.env");
  std::ofstream(env) << "# as /etc/tuner/tuner.env\nTUNER_DOMAIN=" << Domain() << "\n";
  setenv("TUNER_ENV_FILE", env.c_str(), 1);
  const Outcome workers = Exec({Tunectl(), "workers", "--timeout", "20"}, 0, 60s);
  unsetenv("TUNER_ENV_FILE");
  EXPECT_EQ(workers.code, 0) << workers.out;
  EXPECT_NE(workers.out.find("w0"), std::string::npos) << workers.out;

  const std::string job = WriteJob("mine", harness::QuickJob(8, 400, 2, 3) + "bench_sleep_ms: 10\n");
  const Outcome sub = Exec({Tunectl(), "--as", "alice", "submit", job, "--domain", Domain(), "--timeout", "20"}, 0, 60s);
  ASSERT_EQ(sub.code, 0) << sub.out;
  const std::string id = sub.out.substr(0, sub.out.find('\n'));
  const Outcome theirs = Exec({Tunectl(), "--as", "mallory", "cancel", id, "--domain", Domain()}, 0, 60s);
  EXPECT_EQ(theirs.code, 2) << theirs.out;
  EXPECT_NE(theirs.out.find("job '" + id + "' is unknown among the jobs of client mallory"), std::string::npos)
      << theirs.out;
  const Outcome listed = Exec({Tunectl(), "--as", "mallory", "list", "--domain", Domain()}, 0, 60s);
  EXPECT_EQ(listed.out.find(id), std::string::npos) << listed.out;
  const Outcome admin = Exec({Tunectl(), "--as", "ops", "--role", "admin", "list", "--domain", Domain()}, 0, 60s);
  EXPECT_NE(admin.out.find("client.alice"), std::string::npos) << admin.out;
  const Outcome mine = Exec({Tunectl(), "--as", "alice", "cancel", id, "--domain", Domain(), "--timeout", "30"}, 0, 60s);
  EXPECT_EQ(mine.code, 0) << mine.out;
  EXPECT_NE(mine.out.find("cancelled"), std::string::npos) << mine.out;
}
