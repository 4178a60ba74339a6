// Coordination overhead of the service, measured end to end with real processes over DDS on
// loopback:
//   1. null evaluations (a one-step scenario, ~1 us of simulation), population 50: the median
//      time per generation (the coordinator's own clock, between consecutive generations);
//   2. null evaluations, population 2000: evaluations per second through one worker;
//   3. real 100-s helical simulations: throughput with 2 local workers against 1;
// and, for 1 and 2, the bytes per evaluation on the wire. As root the benchmark runs in a network
// namespace of its own (its processes inherit it), so that the loopback interface's transmit
// counter sees only its traffic: the bytes a job sent, less the idle rate (discovery, leases,
// the coordinator's worker list) measured over a second before it, per evaluation. Without root
// that figure is not given.
// Prints a table, and JSON with --json. With --secure, every figure is measured twice in the same
// run: on the loopback profile, then with DDS Security (credentials made by
// deploy/secure/make-credentials.sh in a temporary directory, the secure profile template on
// loopback), side by side.
// Usage: service_bench [--json] [--generations N] [--secure]
#include <sched.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <sstream>
#include <string>
#include <thread>
#include <filesystem>
#include <fstream>

#include "../integration/harness.h"
#include "common/json_writer.h"
#include "service/client.h"

namespace {

using namespace std::chrono_literals;

struct Outcome {
  std::vector<tuner::v1::GenerationRecord> history;
  uint64_t evaluations = 0;
  double elapsed_s = 0;
  double bytes_per_eval = 0;  // 0: not measured
};

bool own_netns = false;  // the loopback counter is this benchmark's alone

// Bytes sent on the loopback interface so far (/proc/net/dev).
uint64_t LoopbackTxBytes() {
  std::ifstream in("/proc/net/dev");
  std::string line;
  while (std::getline(in, line)) {
    const size_t colon = line.find(':');
    if (colon == std::string::npos || line.substr(0, colon).find("lo") == std::string::npos) continue;
    std::istringstream fields(line.substr(colon + 1));
    uint64_t v[9] = {0};
    for (uint64_t& x : v) fields >> x;
    return v[8];  // receive: bytes packets errs drop fifo frame compressed multicast; then transmit bytes
  }
  throw std::runtime_error("no loopback interface in /proc/net/dev");
}

// Each participant's name, for the secure profile (${TUNER_IDENTITY}); children inherit it.
void Identity(const std::string& name) { ::setenv("TUNER_IDENTITY", name.c_str(), 1); }

// Runs the jobs one after another on one system (coordinator and workers started once), each
// submitted as soon as the one before it has ended.
std::vector<Outcome> RunJobs(const std::string& name, const std::vector<std::string>& specs, int workers, int threads) {
  harness::System sys("bench-" + name);
  Identity("coordinator");
  auto coord = sys.Coordinator();
  std::vector<std::unique_ptr<harness::Proc>> ws;
  for (int i = 0; i < workers; ++i) {
    Identity("w" + std::to_string(i));
    ws.push_back(sys.Worker("w" + std::to_string(i), threads));
  }
  Identity("c1");
  service::Client c(sys.domain());
  if (!c.Connect(20s)) throw std::runtime_error("no coordinator");
  if (!c.WaitUntil([&] { return c.Workers().size() == static_cast<size_t>(workers); }, 20s)) {
    throw std::runtime_error("workers did not join");
  }
  using Clock = std::chrono::steady_clock;
  double idle_bytes_per_s = 0;
  if (own_netns) {
    const uint64_t b0 = LoopbackTxBytes();
    const auto t0 = Clock::now();
    std::this_thread::sleep_for(1s);
    idle_bytes_per_s = static_cast<double>(LoopbackTxBytes() - b0) / std::chrono::duration<double>(Clock::now() - t0).count();
  }
  std::vector<Outcome> outcomes;
  for (const std::string& spec : specs) {
    const uint64_t b_start = own_netns ? LoopbackTxBytes() : 0;
    const auto t_start = Clock::now();
    const std::string id = c.Submit(spec);
    const auto end = c.WaitForEnd(id, 1800s);
    auto r = c.Result(id);
    if (!end || !r || end->state() != tuner::v1::Job::DONE) throw std::runtime_error(name + " did not finish");
    Outcome out{{r->history().record().begin(), r->history().record().end()}, r->evaluations(), r->elapsed_s(), 0};
    if (own_netns) {
      const double job_s = std::chrono::duration<double>(Clock::now() - t_start).count();
      const double bytes = static_cast<double>(LoopbackTxBytes() - b_start) - idle_bytes_per_s * job_s;
      out.bytes_per_eval = bytes / static_cast<double>(out.evaluations);
    }
    outcomes.push_back(std::move(out));
  }
  return outcomes;
}

Outcome RunJob(const std::string& name, const std::string& spec, int workers, int threads) {
  return RunJobs(name, {spec}, workers, threads).front();
}

// The paper's objective: the default one adds a hover linearisation per candidate (about 0.1 ms),
// which is scoring, not coordination.
std::string NullJob(int population, int generations) {
  return "name: \"null\"\nscenario { t_final_s: 0.001 }\nobjective { preset: \"paper-itae\" }\n"
         "optimizer { population: " + std::to_string(population) + " generations: " + std::to_string(generations) +
         " seed: 1 }\n";
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

struct Figures {
  double median_ms = 0, p90_ms = 0, first_median_ms = 0, gen_rate = 0, null_rate = 0, rate1 = 0, rate2 = 0;
  double gen_bytes = 0, null_bytes = 0;  // per evaluation on the wire (0: not measured)
};

Figures Measure(int generations) {
  // 1. Per-generation overhead, population 50, in the steady state: a first job of 500
  // generations warms the processes up (the first ~100 ms of work after a start or a pause run
  // at about twice the steady time per generation on this machine), and its median is reported
  // beside the measured job's.
  const std::vector<Outcome> jobs = RunJobs("pergen", {NullJob(50, 500), NullJob(50, generations)}, 1, 1);
  const Outcome& gen = jobs[1];
  auto per_gen = [](const Outcome& o) {
    std::vector<double> ms;
    for (size_t g = 2; g < o.history.size(); ++g) {
      ms.push_back(1e3 * (o.history[g].elapsed_s() - o.history[g - 1].elapsed_s()));
    }
    std::sort(ms.begin(), ms.end());
    return ms;
  };
  const std::vector<double> per_gen_ms = per_gen(gen);
  const double median_ms = Median(per_gen_ms);
  const double first_median_ms = Median(per_gen(jobs[0]));
  const double p90_ms = per_gen_ms.empty() ? 0 : per_gen_ms[per_gen_ms.size() * 9 / 10];
  const double gen_rate = gen.evaluations / gen.elapsed_s;

  // 2. Throughput of null evaluations through one worker.
  const Outcome big = RunJob("throughput", NullJob(2000, 30), 1, 2);
  const double null_rate = big.evaluations / big.elapsed_s;

  // 3. Real simulations: 2 workers against 1 (one thread each) on this machine.
  const std::string real = "name: \"real\"\nscenario { trajectory { preset: \"helical\" } }\n"
                           "optimizer { population: 48 generations: 6 seed: 1 }\n";
  const Outcome one = RunJob("real1", real, 1, 1);
  const Outcome two = RunJob("real2", real, 2, 1);
  const double rate1 = one.evaluations / one.elapsed_s, rate2 = two.evaluations / two.elapsed_s;
  return {median_ms, p90_ms, first_median_ms, gen_rate, null_rate, rate1, rate2, gen.bytes_per_eval, big.bytes_per_eval};
}

void JsonFigures(common::JsonWriter& w, const Figures& f) {
  w.Field("per_generation_median_ms", f.median_ms).Field("per_generation_p90_ms", f.p90_ms);
  w.Field("first_job_per_generation_median_ms", f.first_median_ms);
  w.Field("population50_evals_per_s", f.gen_rate).Field("null_evals_per_s", f.null_rate);
  w.Field("real_evals_per_s_1_worker", f.rate1).Field("real_evals_per_s_2_workers", f.rate2);
  w.Field("real_speedup_2_over_1", f.rate2 / f.rate1);
  if (own_netns) w.Field("population50_bytes_per_eval", f.gen_bytes).Field("population2000_bytes_per_eval", f.null_bytes);
}

// Credentials for the coordinator, two workers and a client, and the secure profile on loopback;
// returns the profile's path.
std::string MakeSecureProfile() {
  const std::string dir = std::filesystem::temp_directory_path() / ("service-bench-secure-" + std::to_string(getpid()));
  std::filesystem::remove_all(dir);
  const std::string cmd = "bash " + std::string(TUNER_SOURCE_DIR) + "/deploy/secure/make-credentials.sh all " + dir +
                          " --workers 'w0 w1' --clients c1 > /dev/null";
  if (std::system(cmd.c_str()) != 0) throw std::runtime_error("making credentials failed: " + cmd);
  std::string xml = jobspec::ReadFile(std::string(TUNER_SOURCE_DIR) + "/deploy/cyclonedds-secure.xml");
  auto replace = [&](const std::string& from, const std::string& to) {
    for (size_t at = xml.find(from); at != std::string::npos; at = xml.find(from, at + to.size())) {
      xml.replace(at, from.size(), to);
    }
  };
  replace("name=\"eth0\"", "name=\"lo\"");
  replace("192.0.2.10", "127.0.0.1");
  replace("<Peer address=\"192.0.2.11\"/>", "");
  replace("<Peer address=\"192.0.2.12\"/>", "");
  replace("${TUNER_SECURE_DIR:-/etc/tuner/secure}", dir);
  const std::string path = dir + "/loopback-secure.xml";
  std::ofstream(path) << xml;
  return path;
}

}  // namespace

int main(int argc, char** argv) {
  bool json = false, secure = false;
  int generations = 2000;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--json") == 0) json = true;
    if (std::strcmp(argv[i], "--secure") == 0) secure = true;
    if (std::strcmp(argv[i], "--generations") == 0 && i + 1 < argc) generations = std::atoi(argv[++i]);
  }
  try {
    // A network namespace of its own, with only the loopback interface, up.
    if (geteuid() == 0 && ::unshare(CLONE_NEWNET) == 0) {
      own_netns = std::system("ip link set lo up") == 0;
      if (!own_netns) throw std::runtime_error("cannot bring up the loopback interface of the benchmark's namespace");
    }
    const Figures plain = Measure(generations);
    Figures sec;
    if (secure) {
      const std::string profile = MakeSecureProfile();
      harness::System::Profile() = "file://" + profile;
      sec = Measure(generations);
      harness::System::Profile().clear();
      std::filesystem::remove_all(std::filesystem::path(profile).parent_path());
    }
    if (json) {
      common::JsonWriter w;
      w.BeginObject();
      JsonFigures(w, plain);
      if (secure) {
        w.Key("secure").BeginObject();
        JsonFigures(w, sec);
        w.EndObject();
      }
      w.EndObject();
      std::cout << w.str() << "\n";
    } else if (!secure) {
      std::printf("null evaluations, population 50, %d generations, 1 worker:\n", generations);
      std::printf("  per-generation time: median %.3f ms, p90 %.3f ms (%.0f evals/s)\n", plain.median_ms, plain.p90_ms,
                  plain.gen_rate);
      std::printf("  (the warm-up job before it, 500 generations on fresh processes: median %.3f ms)\n",
                  plain.first_median_ms);
      if (own_netns) std::printf("  %.0f bytes per evaluation on the wire\n", plain.gen_bytes);
      std::printf("null evaluations, population 2000, 30 generations, 1 worker (2 threads):\n");
      std::printf("  %.0f evaluations/s\n", plain.null_rate);
      if (own_netns) std::printf("  %.0f bytes per evaluation on the wire\n", plain.null_bytes);
      std::printf("100-s helical simulations, population 48, 6 generations, 1-thread workers:\n");
      std::printf("  1 worker: %.1f evals/s, 2 workers: %.1f evals/s, ratio %.2f\n", plain.rate1, plain.rate2,
                  plain.rate2 / plain.rate1);
    } else {
      std::printf("%-62s %12s %12s %8s\n", "figure", "unsecured", "DDS Security", "ratio");
      auto row = [](const char* what, double a, double b) { std::printf("%-62s %12.3f %12.3f %8.2f\n", what, a, b, b / a); };
      std::printf("null evaluations, population 50, %d generations, 1 worker:\n", generations);
      row("  per-generation time, median (ms)", plain.median_ms, sec.median_ms);
      row("  per-generation time, p90 (ms)", plain.p90_ms, sec.p90_ms);
      row("  warm-up job on fresh processes, median (ms)", plain.first_median_ms, sec.first_median_ms);
      row("  evaluations/s", plain.gen_rate, sec.gen_rate);
      if (own_netns) row("  bytes per evaluation on the wire", plain.gen_bytes, sec.gen_bytes);
      std::printf("null evaluations, population 2000, 30 generations, 1 worker (2 threads):\n");
      row("  evaluations/s", plain.null_rate, sec.null_rate);
      if (own_netns) row("  bytes per evaluation on the wire", plain.null_bytes, sec.null_bytes);
      std::printf("100-s helical simulations, population 48, 6 generations, 1-thread workers:\n");
      row("  1 worker, evaluations/s", plain.rate1, sec.rate1);
      row("  2 workers, evaluations/s", plain.rate2, sec.rate2);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "service_bench: %s\n", e.what());
    return 1;
  }
  return 0;
}
