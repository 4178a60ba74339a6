// Cost of one 100-s helical evaluation at dt = 1 ms: the scalar reference path, and the lockstep
// batch entry point per candidate, for the documented parameters (nlpid-gains: exp active,
// alpha = 1), the pid preset (K_j2 = 0: no exp) and alpha != 1 (the general |beta|^alpha path).
#include <benchmark/benchmark.h>

#include <cstring>
#include <memory>
#include <fstream>
#include <string>
#include <stdexcept>
#include <sstream>

#include "quadsim/detmath.h"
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

// What one group of the kernel's elementary functions costs, as the kernel's critical path sees
// it: each group's arguments depend on the previous group's results (a step of the simulation
// is one long dependency chain). The groups are the kernel's: 9 exponentials of a control
// loop's NLPID terms (eq. 27), the 9 divisions K_j2 / (1 + exp) that follow them, and the 3
// sin/cos pairs of the Euler angles of an RK4 stage. kind: 0 = exp, 1 = division, 2 = sin/cos.
template <class T>
QS_INLINE double GroupChain(int kind, int64_t n) {
  using namespace quadsim::detmath;
  T v[9];
  for (int i = 0; i < 9; ++i) v[i] = Splat<T>(0.1 * (i + 1));
  for (int64_t r = 0; r < n; ++r) {
    if (kind == 0) {
      T x[9];
      for (int i = 0; i < 9; ++i) x[i] = v[i] * 0.5;
      ExpN<9>(x);  // results in (1, 2): the next arguments stay in range
      for (int i = 0; i < 9; ++i) v[i] = x[i] - 1.0;
    } else if (kind == 1) {
      for (int i = 0; i < 9; ++i) v[i] = 1.5 / (1.0 + v[i]);
    } else {
      T s[3], c[3];
      SinCosN<3>(v, s, c);
      for (int i = 0; i < 3; ++i) v[i] = s[i] + c[i];
    }
  }
  double sum = 0;
  for (int i = 0; i < 9; ++i) {
    for (int l = 0; l < Lane<T>::kWidth; ++l) {
      if constexpr (Lane<T>::kWidth == 1) {
        sum += v[i];
      } else {
        sum += v[i][l];
      }
    }
  }
  return sum;
}
double GroupChainBaseline(int kind, int64_t n) { return GroupChain<double>(kind, n); }
__attribute__((target("avx2"))) double GroupChainAvx2(int kind, int64_t n) {
  return GroupChain<quadsim::detmath::V4>(kind, n);
}
__attribute__((target("avx512f,avx512dq,avx512vl,avx512bw"))) double GroupChainAvx512(int kind, int64_t n) {
  return GroupChain<quadsim::detmath::V8>(kind, n);
}

// range(0): kind as above; range(1): 0 = baseline (one lane), 1 = avx2 (4), 2 = avx512 (8).
void BM_ElementaryGroup(benchmark::State& state) {
  const int kind = static_cast<int>(state.range(0)), build = static_cast<int>(state.range(1));
  static const char* const kKinds[] = {"9 x exp", "9 x division", "3 x sin/cos"};
  static const int kLanes[] = {1, 4, 8};
  if (build == 2 && std::strcmp(KernelVariant(), "avx512") != 0) {
    state.SkipWithError("this CPU has no AVX-512");
    return;
  }
  if (build == 1 && std::strcmp(KernelVariant(), "baseline") == 0) {
    state.SkipWithError("this CPU has no AVX2");
    return;
  }
  constexpr int64_t kGroups = 10000;
  for (auto _ : state) {
    const double r = build == 0   ? GroupChainBaseline(kind, kGroups)
                     : build == 1 ? GroupChainAvx2(kind, kGroups)
                                  : GroupChainAvx512(kind, kGroups);
    benchmark::DoNotOptimize(r);
  }
  state.SetLabel(std::string(kKinds[kind]) + ", " + std::to_string(kLanes[build]) + " lanes");
  // Time per group (all lanes), and per evaluation of one function for one candidate.
  state.counters["per_group"] = benchmark::Counter(
      static_cast<double>(state.iterations() * kGroups),
      benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  const int per_group = kind == 2 ? 3 : 9;
  state.counters["per_candidate_eval"] = benchmark::Counter(
      static_cast<double>(state.iterations() * kGroups * per_group * kLanes[build]),
      benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

// The rotors' and firmware's dynamics (docs/model.md "Sensors and firmware") against today's
// case, in one run so that their ratio is measured under the same load. range(0): 0 = none (the
// helical case as BM_Batch flies it), 1 = motor lag, 2 = lag, one period of delay and the
// estimator, gyro and D-term low-passes with the controller at 1 kHz (every step: the most they
// can cost), 3 = the same at 250 Hz (control_divider 4).
const PreparedScenario& WithDynamics(int kind) {
  static const auto make = [](int k) {
    Scenario sc = PresetScenario("helical");
    if (k >= 1) {
      sc.plant.motor_tau_up_s = 0.0125;
      sc.plant.motor_tau_down_s = 0.025;
    }
    if (k >= 2) {
      sc.controller.delay_periods = 1;
      sc.controller.estimator_cutoff_hz = 30;
      sc.controller.rate_cutoff_hz = 60;
      sc.controller.d_cutoff_hz = 40;
    }
    if (k == 3) sc.controller.control_divider = 4;
    return Prepare(sc);
  };
  static const std::shared_ptr<const PreparedScenario> all[] = {make(0), make(1), make(2), make(3)};
  return *all[kind];
}

void BM_BatchDynamics(benchmark::State& state) {
  static const char* const kLabels[] = {"none (today)", "motor lag", "lag+delay+filters 1 kHz",
                                        "lag+delay+filters 250 Hz"};
  const PreparedScenario& ps = WithDynamics(static_cast<int>(state.range(0)));
  const std::vector<Params> batch(16, Documented());
  for (auto _ : state) benchmark::DoNotOptimize(EvaluateBatch(ps, batch));
  state.SetLabel(std::string(kLabels[state.range(0)]) + ", " + KernelVariant());
  PerCandidate(state, 16);
}

// range(0): 0 = documented nlpid-gains, 1 = pid (no exp), 2 = alpha != 1.
BENCHMARK(BM_Scalar)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->MinTime(1.0);
BENCHMARK(BM_Batch)->Args({0, 1})->Args({0, 16})->Args({1, 16})->Args({2, 16})->Unit(benchmark::kMillisecond)->MinTime(1.0);
BENCHMARK(BM_BatchDynamics)->DenseRange(0, 3)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_BatchBaselineBuild)->Args({0, 16})->Unit(benchmark::kMillisecond)->MinTime(1.0);
BENCHMARK(BM_ElementaryGroup)->ArgsProduct({{0, 1, 2}, {0, 1, 2}})->MinTime(0.3);
BENCHMARK(BM_BatchBuild)
    ->ArgsProduct({{0, 1, 2}, {16}, {0, 1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->MinTime(1.0);

}  // namespace

BENCHMARK_MAIN();
