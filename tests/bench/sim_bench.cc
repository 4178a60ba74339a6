// Cost of one 100-s helical evaluation at dt = 1 ms: the scalar reference path, and the lockstep
// batch entry point per candidate, for the documented parameters (nlpid-gains: exp active,
// alpha = 1), the pid preset (K_j2 = 0: no exp) and alpha != 1 (the general |beta|^alpha path).
#include <benchmark/benchmark.h>

#include <fstream>
#include <stdexcept>
#include <sstream>

#include "quadsim/evaluate.h"

namespace {

using namespace quadsim;

Params Documented() {
  std::ifstream in(TUNER_SOURCE_DIR "/deploy/params/helical-nlpid-gains.txt");
  std::vector<double> v;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ss(line.substr(0, line.find('#')));
    double x;
    while (ss >> x) v.push_back(x);
  }
  return TuningSpace::Preset("nlpid-gains").Expand(v);
}

Params Variant(int kind) {
  Params p = Documented();
  if (kind == 1) {  // pid: K_j2 = 0 everywhere
    for (int c = 0; c < kNumChannels; ++c) {
      for (int j = 0; j < 3; ++j) p[IndexK2(c, j)] = 0;
    }
  } else if (kind == 2) {  // alpha != 1 everywhere
    for (int c = 0; c < kNumChannels; ++c) {
      for (int j = 0; j < 3; ++j) p[IndexAlpha(c, j)] = 0.95;
    }
  }
  return p;
}

const PreparedScenario& Helical() {
  static const auto ps = Prepare(PresetScenario("helical"));
  return *ps;
}

void PerCandidate(benchmark::State& state, int64_t n) {
  state.counters["per_candidate"] =
      benchmark::Counter(static_cast<double>(state.iterations() * n),
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

void BM_Scalar(benchmark::State& state) {
  const Params p = Variant(static_cast<int>(state.range(0)));
  for (auto _ : state) benchmark::DoNotOptimize(EvaluateScalar(Helical(), p));
  PerCandidate(state, 1);
}

void BM_Batch(benchmark::State& state) {
  const std::vector<Params> batch(static_cast<size_t>(state.range(1)), Variant(static_cast<int>(state.range(0))));
  for (auto _ : state) benchmark::DoNotOptimize(EvaluateBatch(Helical(), batch));
  state.SetLabel(KernelVariant());
  PerCandidate(state, state.range(1));
}

void BM_BatchBaselineBuild(benchmark::State& state) {
  const std::vector<Params> batch(static_cast<size_t>(state.range(1)), Variant(static_cast<int>(state.range(0))));
  for (auto _ : state) benchmark::DoNotOptimize(EvaluateBatchWith("baseline", Helical(), batch));
  PerCandidate(state, state.range(1));
}

// Each build of the lockstep kernel on the same batch, in one run so that their ratios are
// measured under the same load: range(2) 0 = baseline, 1 = avx2, 2 = avx512. A build this CPU
// lacks is skipped (reported as an error line).
void BM_BatchBuild(benchmark::State& state) {
  static const char* const kBuilds[] = {"baseline", "avx2", "avx512"};
  const char* build = kBuilds[state.range(2)];
  const std::vector<Params> batch(static_cast<size_t>(state.range(1)), Variant(static_cast<int>(state.range(0))));
  try {
    EvaluateBatchWith(build, Helical(), {batch.front(), batch.front()});
  } catch (const std::invalid_argument& e) {
    state.SkipWithError(e.what());
    return;
  }
  for (auto _ : state) benchmark::DoNotOptimize(EvaluateBatchWith(build, Helical(), batch));
  state.SetLabel(build);
  PerCandidate(state, state.range(1));
}

// range(0): 0 = documented nlpid-gains, 1 = pid (no exp), 2 = alpha != 1.
BENCHMARK(BM_Scalar)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->MinTime(1.0);
BENCHMARK(BM_Batch)->Args({0, 1})->Args({0, 16})->Args({1, 16})->Args({2, 16})->Unit(benchmark::kMillisecond)->MinTime(1.0);
BENCHMARK(BM_BatchBaselineBuild)->Args({0, 16})->Unit(benchmark::kMillisecond)->MinTime(1.0);
BENCHMARK(BM_BatchBuild)
    ->ArgsProduct({{0, 1, 2}, {16}, {0, 1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->MinTime(1.0);

}  // namespace

BENCHMARK_MAIN();
