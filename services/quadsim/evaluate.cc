#include "quadsim/evaluate.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "quadsim/sim_kernel.h"

namespace quadsim {
namespace {

using detmath::V4;
using detmath::V8;

// A build of the lockstep kernel: `width` candidates per pass.
using ChunkFn = void (*)(const PreparedScenario&, const Params* const*, Metrics*);
struct Kernel {
  const char* name;
  size_t width;
  ChunkFn fn;
};
constexpr size_t kMaxWidth = 8;

// Without AVX2, four-lane vectors of doubles split into SSE2 halves whose 64-bit compares and
// blends are emulated; one candidate at a time is faster there. The lanes compute the same bits.
void RunBaseline(const PreparedScenario& ps, const Params* const* p, Metrics* out) {
  impl::SimulateLanes<double>(ps, p, out, nullptr);
}

// The same kernel with AVX2 enabled and FMA not: the operations and their order are identical,
// so the results are too; only the instruction encoding is wider. Four candidates per register.
__attribute__((target("avx2"))) void RunAvx2(const PreparedScenario& ps, const Params* const* p,
                                             Metrics* out) {
  impl::SimulateLanes<V4>(ps, p, out, nullptr);
}

// Eight candidates in one AVX-512 register. The same operations again: AVX-512F has fused
// multiply-adds, but -ffp-contract=off keeps every a * b + c a rounded product and a rounded sum,
// and the comparisons that become mask registers here select the same lanes as AVX2's blends.
// A simulation step is one long dependency chain (exp, sin/cos and divisions in series), so a
// pass costs about as long with eight lanes as with four: twice the candidates per unit of time
// (docs/performance.md). Eight lanes as two AVX2 registers, or sixteen as two AVX-512 ones, were
// about three times slower instead: GCC splits vectors wider than a register poorly.
__attribute__((target("avx512f,avx512dq,avx512vl,avx512bw"))) void RunAvx512(
    const PreparedScenario& ps, const Params* const* p, Metrics* out) {
  impl::SimulateLanes<V8>(ps, p, out, nullptr);
}

constexpr Kernel kBaseline{"baseline", 1, RunBaseline};
constexpr Kernel kAvx2{"avx2", 4, RunAvx2};
constexpr Kernel kAvx512{"avx512", 8, RunAvx512};

bool HasAvx2() {
  static const bool has = __builtin_cpu_supports("avx2");
  return has;
}

// libgcc sets these only when the OS also saves the AVX-512 register state (XCR0).
bool HasAvx512() {
  static const bool has = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
                          __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512bw");
  return has;
}

const Kernel& BestKernel() {
  return HasAvx512() ? kAvx512 : HasAvx2() ? kAvx2 : kBaseline;
}

const Kernel& PickKernel(const char* variant) {
  if (variant == nullptr) return BestKernel();
  if (std::strcmp(variant, "baseline") == 0) return kBaseline;
  if (std::strcmp(variant, "avx2") == 0) {
    if (!HasAvx2()) throw std::invalid_argument("kernel variant 'avx2' needs a CPU with AVX2");
    return kAvx2;
  }
  if (std::strcmp(variant, "avx512") == 0) {
    if (!HasAvx512()) {
      throw std::invalid_argument(
          "kernel variant 'avx512' needs a CPU with AVX-512 F, DQ, VL and BW");
    }
    return kAvx512;
  }
  throw std::invalid_argument(std::string("kernel variant '") + variant +
                              "' is unknown; expected baseline, avx2 or avx512");
}

std::vector<Metrics> RunChunks(const Kernel& k, const PreparedScenario& ps,
                               const std::vector<Params>& params) {
  std::vector<Metrics> out(params.size());
  for (size_t i = 0; i < params.size(); i += k.width) {
    // A short last chunk repeats its last candidate in the spare lanes; lanes are independent.
    const Params* lanes[kMaxWidth];
    for (size_t l = 0; l < k.width; ++l) lanes[l] = &params[std::min(i + l, params.size() - 1)];
    Metrics m[kMaxWidth];
    k.fn(ps, lanes, m);
    for (size_t l = 0; l < k.width && i + l < params.size(); ++l) out[i + l] = m[l];
  }
  return out;
}

}  // namespace

const char* SimStatusName(SimStatus s) { return s == SimStatus::kOk ? "OK" : "DIVERGED"; }

const char* DivergenceCauseName(DivergenceCause c) {
  switch (c) {
    case DivergenceCause::kNone:
      return "none";
    case DivergenceCause::kNonFinite:
      return "non-finite state";
    case DivergenceCause::kTilt:
      return "tilt above 80 deg";
    case DivergenceCause::kPositionError:
      return "position error above 100 m";
  }
  return "?";
}

const char* KernelVariant() { return BestKernel().name; }

std::vector<Metrics> EvaluateBatchWith(const char* variant, const PreparedScenario& ps,
                                       const std::vector<Params>& params) {
  return RunChunks(PickKernel(variant), ps, params);
}

std::vector<Metrics> EvaluateBatch(const PreparedScenario& ps, const std::vector<Params>& params) {
  // A lone candidate would leave the other lanes idle; the scalar path gives the same bits sooner.
  if (params.size() == 1) return {EvaluateScalar(ps, params.front())};
  return RunChunks(BestKernel(), ps, params);
}

Metrics EvaluateOne(const PreparedScenario& ps, const Params& params) {
  return EvaluateBatch(ps, {params}).front();
}

Metrics EvaluateScalar(const PreparedScenario& ps, const Params& params) {
  const Params* lane = &params;
  Metrics m;
  impl::SimulateLanes<double>(ps, &lane, &m, nullptr);
  return m;
}

DetailedResult EvaluateDetailed(const PreparedScenario& ps, const Params& params, bool keep_trace) {
  DetailedResult r;
  const Params* lane = &params;
  std::vector<TraceRow> trace;
  trace.reserve(ps.num_steps);
  impl::SimulateLanes<double>(ps, &lane, &r.metrics, &trace);
  r.certificate = Certify(params);
  r.steps = StepMetrics(ps, trace);
  if (keep_trace) r.trace = std::move(trace);
  return r;
}

std::vector<StepSegmentMetrics> StepMetrics(const PreparedScenario& ps,
                                            const std::vector<TraceRow>& trace) {
  std::vector<StepSegmentMetrics> out;
  if (trace.empty()) return out;
  const Trajectory& tr = ps.scenario.trajectory;
  const double t_last = trace.back().t;
  const double dt = ps.scenario.dt_s;
  for (int axis = 0; axis < 3; ++axis) {
    if (!tr.axis[axis].IsStepSignal()) continue;
    const std::vector<double> times = tr.axis[axis].StepTimes();
    for (size_t s = 0; s < times.size(); ++s) {
      StepSegmentMetrics m;
      m.axis = axis;
      m.t_start_s = times[s];
      m.t_end_s = s + 1 < times.size() ? std::min(times[s + 1], ps.scenario.t_final_s) : ps.scenario.t_final_s;
      if (m.t_start_s > t_last) break;
      const int k0 = StepIndex(m.t_start_s, dt, static_cast<int>(trace.size()));
      const int k1 = StepIndex(m.t_end_s, dt, static_cast<int>(trace.size()));
      if (k0 >= k1) continue;
      double from, v, a;
      tr.axis[axis].Eval(m.t_start_s - 0.5 * dt, &from, &v, &a);
      if (m.t_start_s <= 0) from = 0.0;  // the vehicle starts at rest at the origin
      tr.axis[axis].Eval(m.t_start_s, &m.to, &v, &a);
      m.from = from;
      const double delta = m.to - m.from;
      if (delta == 0) continue;
      double t10 = -1, t90 = -1, last_out = m.t_start_s;
      bool ever_out = false;
      m.max = m.min = trace[k0].state[axis];
      for (int k = k0; k < k1; ++k) {
        const double y = trace[k].state[axis];
        const double frac = (y - m.from) / delta;
        if (t10 < 0 && frac >= 0.1) t10 = trace[k].t;
        if (t90 < 0 && frac >= 0.9) t90 = trace[k].t;
        if (std::abs(y - m.to) > 0.02 * std::abs(delta)) {
          last_out = trace[k].t;
          ever_out = true;
        }
        m.max = std::max(m.max, y);
        m.min = std::min(m.min, y);
      }
      if (t10 >= 0 && t90 >= 0) m.rise_time_s = t90 - t10;
      // Settled when the segment's last sample is inside the band; the time is measured from
      // the step to the last exit from the band.
      const double y_end = trace[k1 - 1].state[axis];
      if (std::abs(y_end - m.to) <= 0.02 * std::abs(delta)) {
        m.settling_time_s = ever_out ? last_out + dt - m.t_start_s : 0.0;
      }
      const double peak = delta > 0 ? m.max : m.min;
      m.overshoot_pct = std::max(0.0, (peak - m.to) / delta) * 100.0;
      out.push_back(m);
    }
  }
  return out;
}

}  // namespace quadsim
