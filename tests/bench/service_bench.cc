// Coordination overhead of the service, measured end to end with real processes over DDS on
// loopback:
//   1. null evaluations (a one-step scenario, ~1 us of simulation), population 50: the median
//      time per generation (the coordinator's own clock, between consecutive generations);
//   2. null evaluations, population 2000: evaluations per second through one worker;
//   3. real 100-s helical simulations: throughput with 2 local workers against 1.
// Prints a table, and JSON with --json. Usage: service_bench [--json] [--generations N]
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <string>

#include "../integration/harness.h"
#include "common/json_writer.h"
#include "service/client.h"

namespace {

using namespace std::chrono_literals;

struct Outcome {
  std::vector<transport::GenerationRecordMsg> history;
  uint64_t evaluations = 0;
  double elapsed_s = 0;
};

Outcome RunJob(const std::string& name, const std::string& spec, int workers, int threads) {
  harness::System sys("bench-" + name);
  auto coord = sys.Coordinator();
  std::vector<std::unique_ptr<harness::Proc>> ws;
  for (int i = 0; i < workers; ++i) ws.push_back(sys.Worker("w" + std::to_string(i), threads));
  service::Client c(sys.domain());
  if (!c.Connect(20s)) throw std::runtime_error("no coordinator");
  if (!c.WaitUntil([&] { return c.Workers().size() == static_cast<size_t>(workers); }, 20s)) {
    throw std::runtime_error("workers did not join");
  }
  const std::string id = c.Submit(spec);
  const auto end = c.WaitForEnd(id, 1800s);
  auto r = c.Result(id);
  if (!end || !r || end->state != transport::JobState::kDone) throw std::runtime_error(name + " did not finish");
  return {r->history, r->evaluations, r->elapsed_s};
}

std::string NullJob(int population, int generations) {
  return "name: \"null\"\nscenario { t_final_s: 0.001 }\noptimizer { population: " + std::to_string(population) +
         " generations: " + std::to_string(generations) + " seed: 1 }\n";
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  bool json = false;
  int generations = 400;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--json") == 0) json = true;
    if (std::strcmp(argv[i], "--generations") == 0 && i + 1 < argc) generations = std::atoi(argv[++i]);
  }
  try {
    // 1. Per-generation overhead, population 50.
    const Outcome gen = RunJob("pergen", NullJob(50, generations), 1, 1);
    std::vector<double> per_gen_ms;
    for (size_t g = 2; g < gen.history.size(); ++g) {
      per_gen_ms.push_back(1e3 * (gen.history[g].elapsed_s - gen.history[g - 1].elapsed_s));
    }
    std::sort(per_gen_ms.begin(), per_gen_ms.end());
    const double median_ms = Median(per_gen_ms);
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

    if (json) {
      common::JsonWriter w;
      w.BeginObject();
      w.Field("per_generation_median_ms", median_ms).Field("per_generation_p90_ms", p90_ms);
      w.Field("population50_evals_per_s", gen_rate).Field("null_evals_per_s", null_rate);
      w.Field("real_evals_per_s_1_worker", rate1).Field("real_evals_per_s_2_workers", rate2);
      w.Field("real_speedup_2_over_1", rate2 / rate1);
      w.EndObject();
      std::cout << w.str() << "\n";
    } else {
      std::printf("null evaluations, population 50, %d generations, 1 worker:\n", generations);
      std::printf("  per-generation time: median %.3f ms, p90 %.3f ms (%.0f evals/s)\n", median_ms, p90_ms, gen_rate);
      std::printf("null evaluations, population 2000, 30 generations, 1 worker (2 threads):\n");
      std::printf("  %.0f evaluations/s\n", null_rate);
      std::printf("100-s helical simulations, population 48, 6 generations, 1-thread workers:\n");
      std::printf("  1 worker: %.1f evals/s, 2 workers: %.1f evals/s, ratio %.2f\n", rate1, rate2, rate2 / rate1);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "service_bench: %s\n", e.what());
    return 1;
  }
  return 0;
}
