#include "quadsim/evaluate.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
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

StepSegmentMetrics MeasureStep(double t_start_s, const std::vector<double>& t, const std::vector<double>& y,
                               double from, double to, double dt) {
  StepSegmentMetrics m;
  m.from = from;
  m.to = to;
  m.t_start_s = t_start_s;
  if (t.empty() || t.size() != y.size()) return m;
  m.t_end_s = t.back() + dt;
  const double delta = to - from;
  if (delta == 0) return m;
  double t10 = -1, t90 = -1, last_out = m.t_start_s;
  bool ever_out = false;
  m.max = m.min = y.front();
  for (size_t k = 0; k < y.size(); ++k) {
    const double frac = (y[k] - from) / delta;
    if (t10 < 0 && frac >= 0.1) t10 = t[k];
    if (t90 < 0 && frac >= 0.9) t90 = t[k];
    if (std::abs(y[k] - to) > 0.02 * std::abs(delta)) {
      last_out = t[k];
      ever_out = true;
    }
    m.max = std::max(m.max, y[k]);
    m.min = std::min(m.min, y[k]);
  }
  if (t10 >= 0 && t90 >= 0) m.rise_time_s = t90 - t10;
  // Settled when the segment's last sample is inside the band; the time is measured from the step
  // to the last exit from the band.
  if (std::abs(y.back() - to) <= 0.02 * std::abs(delta)) {
    m.settling_time_s = ever_out ? last_out + dt - m.t_start_s : 0.0;
  }
  const double peak = delta > 0 ? m.max : m.min;
  m.overshoot_pct = std::max(0.0, (peak - to) / delta) * 100.0;
  return m;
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
      if (m.to == m.from) continue;
      std::vector<double> t, y;
      for (int k = k0; k < k1; ++k) {
        t.push_back(trace[k].t);
        y.push_back(trace[k].state[axis]);
      }
      const StepSegmentMetrics measured = MeasureStep(m.t_start_s, t, y, m.from, m.to, dt);
      m.rise_time_s = measured.rise_time_s;
      m.settling_time_s = measured.settling_time_s;
      m.overshoot_pct = measured.overshoot_pct;
      m.max = measured.max;
      m.min = measured.min;
      out.push_back(m);
    }
  }
  return out;
}

bool FlyScalar(const Params& params, const PlantParams& plant, const ControllerOptions& options, double dt_s,
               int steps, const std::function<ControlSetpoint(double)>& setpoint,
               const std::function<void(double, const State&, const ControllerState&)>& visit,
               const State& initial) {
  State x = initial;
  ControllerState cs;
  MixerOutput mix;
  const int divider = std::max(1, options.control_divider);
  // The kernel's sensor chain and rotor lag (sim_kernel.h), over one lane.
  impl::SensorChain<double> sensors(options, divider * dt_s);
  const impl::MotorConsts motors(plant, dt_s);
  const impl::PlantConsts kc(plant);
  std::array<double, kMaxRotors> w_rotor = plant.HoverRotorSpeeds();
  for (int i = 0; i < kc.num_rotors; ++i) w_rotor[i] = std::clamp(w_rotor[i], plant.rotor_speed_min, plant.rotor_speed_max);
  for (int k = 0; k < steps; ++k) {
    const double t = k * dt_s;
    visit(t, x, cs);
    if (k % divider == 0) {
      State seen = x;
      if (options.Sensing()) sensors.Sample(x.data(), seen.data());
      const ControllerCommand cmd =
          ControllerStep(params, plant, options, divider * dt_s, setpoint(t), seen, mix.saturated, &cs);
      const double r = ThrustCoeffRatio(plant, options);
      mix = r == 1.0 ? Mix(plant, cmd.thrust_N, cmd.torque_B)
                     : Mix(plant, r * cmd.thrust_N, {r * cmd.torque_B[0], r * cmd.torque_B[1], cmd.torque_B[2]});
    }
    PlantInput u;
    if (motors.on) {
      impl::LaneMix<double> rotors;
      impl::RotorWrench<double>(plant, kc, w_rotor.data(), &rotors);
      u.thrust_N = rotors.thrust;
      u.torque_B = {rotors.tau_x, rotors.tau_y, rotors.tau_z};
      u.rotor_speed_sum = rotors.rotor_sum;
    } else {
      u.thrust_N = mix.thrust_N;
      u.torque_B = mix.torque_B;
      u.rotor_speed_sum = mix.rotor_speed_sum;
    }
    x = Rk4Step(plant, x, u, dt_s);
    if (motors.on) impl::MotorStep<double>(motors, kc.num_rotors, mix.rotor_speed.data(), w_rotor.data());
    for (double v : x) {
      if (!std::isfinite(v)) return false;
    }
  }
  return true;
}

StepSegmentMetrics AttitudeStep(const Params& params, const PlantParams& plant, const ControllerOptions& options,
                                int angle, double height_rad, double duration_s, double dt_s) {
  if (angle < 0 || angle > 2) throw std::invalid_argument("AttitudeStep: angle must be 0, 1 or 2, got " + std::to_string(angle));
  if (angle < 2 && !(std::abs(height_rad) <= options.tilt_max_rad)) {
    throw std::invalid_argument("AttitudeStep: a tilt step of " + std::to_string(height_rad) +
                                " rad is beyond tilt_max_rad " + std::to_string(options.tilt_max_rad));
  }
  if (!(dt_s > 0) || !(duration_s > dt_s)) throw std::invalid_argument("AttitudeStep: duration and dt must be positive");
  Params p = params;
  for (int c : {kChX, kChY}) {
    for (int j = 0; j < 3; ++j) p[IndexK1(c, j)] = p[IndexK2(c, j)] = 0.0;
  }
  ControlSetpoint sp{};
  if (angle == 1) sp.acc[0] = plant.gravity * height_rad;   // theta_ref = a_x cos(psi) / g
  if (angle == 0) sp.acc[1] = -plant.gravity * height_rad;  // phi_ref = -a_y cos(psi) / g
  if (angle == 2) sp.yaw = height_rad;
  std::vector<double> t, y;
  const bool ok = FlyScalar(
      p, plant, options, dt_s, static_cast<int>(std::llround(duration_s / dt_s)),
      [&](double) { return sp; },
      [&](double tk, const State& x, const ControllerState&) {
        t.push_back(tk);
        y.push_back(x[kPhi + angle]);
      });
  if (!ok) {
    StepSegmentMetrics diverged = MeasureStep(0.0, {}, {}, 0.0, height_rad, dt_s);
    diverged.overshoot_pct = NAN;
    return diverged;
  }
  return MeasureStep(0.0, t, y, 0.0, height_rad, dt_s);
}

}  // namespace quadsim
