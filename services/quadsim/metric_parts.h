// The metrics of a flight (spec §6) as parts the simulation kernel feeds: each is built for a
// scenario (its start), accumulates one integration step at a time for W candidates in lockstep,
// and finishes into each lane's Metrics. Every operation is lane by lane and a dead lane (one that
// has diverged) is never accumulated, so a lane's metrics equal its lone evaluation bit for bit.
//
// Adding a metric is a part here, a field of Metrics (evaluate.h), and three lines in SimulateLanes
// (sim_kernel.h) that build, feed and finish it: nothing else in the loop changes.
#pragma once

#include <vector>

#include "quadsim/cascade.h"
#include "quadsim/detmath.h"
#include "quadsim/evaluate.h"
#include "quadsim/plant_impl.h"

namespace quadsim::impl {

template <class T>
QS_INLINE double GetLane(const T& v, int lane) {
  if constexpr (detmath::Lane<T>::kWidth == 1) {
    (void)lane;
    return v;
  } else {
    return v[lane];
  }
}

// What a part sees of step k (at t = k dt), before the plant integrates it: the reference, the
// true state, the position error e = reference - position, the cascade's demand and the attitude
// reference it commanded, the wrench and rotor speeds the mixer applies, and which lanes are
// still flying.
template <class T>
struct StepView {
  int k;
  double t, dt;
  const PreparedScenario::RefRow& ref;
  const LaneState<T>& x;
  const T* e;        // [3]
  const CascadeCommand<T>& demand;
  const T* att_ref;  // [3]
  const LaneMix<T>& mix;
  typename detmath::Lane<T>::Mask alive;
};

// How a lane's flight ended: at t_end_s after steps_done steps (the horizon, unless it diverged).
struct LaneEnd {
  double t_end_s;
  int steps_done;
};

// eq. 29's ITAE per axis (x, y, z, then phi, theta, psi against the commanded attitude), the RMS
// and the largest position error; rectangle rule on the true state.
template <class T>
struct TrackingIntegrals {
  T itae[6], sq_err[3], max_err[3];
  explicit TrackingIntegrals(const PreparedScenario&) {
    for (T& v : itae) v = detmath::Splat<T>(0.0);
    for (int a = 0; a < 3; ++a) sq_err[a] = max_err[a] = detmath::Splat<T>(0.0);
  }
  QS_INLINE void Accumulate(const StepView<T>& v) {
    using namespace detmath;
    const T zero = Splat<T>(0.0);
    const double t_dt = v.t * v.dt;
    for (int a = 0; a < 3; ++a) {
      const T ae = Abs(v.e[a]);
      itae[a] = itae[a] + Select(v.alive, t_dt * ae, zero);
      sq_err[a] = sq_err[a] + Select(v.alive, v.e[a] * v.e[a] * v.dt, zero);
      max_err[a] = Select(v.alive, Max(max_err[a], ae), max_err[a]);
      const T ae_att = Abs(v.att_ref[a] - v.x.s[6 + a]);
      itae[3 + a] = itae[3 + a] + Select(v.alive, t_dt * ae_att, zero);
    }
  }
  QS_INLINE void Finish(int l, const LaneEnd& end, Metrics& m) const {
    for (int i = 0; i < 6; ++i) m.itae[i] = GetLane(itae[i], l);
    for (int a = 0; a < 3; ++a) {
      m.rms_error[a] = end.t_end_s > 0 ? __builtin_sqrt(GetLane(sq_err[a], l) / end.t_end_s) : 0.0;
      m.max_error[a] = GetLane(max_err[a], l);
    }
  }
};

// Spec §6's control effort: the integral of sum_i (Omega_i^2 / Omega_hover^2 - 1)^2.
// Omega_hover,i is each rotor's hover speed (all the same for spec §2's "+").
template <class T>
struct ControlEnergy {
  T energy = detmath::Splat<T>(0.0);
  int num_rotors = 4;
  double inv_hover_sq[kMaxRotors];
  explicit ControlEnergy(const PreparedScenario& ps) {
    const PlantParams& pp = ps.scenario.plant;
    if (pp.SpecMixer()) {
      for (int i = 0; i < 4; ++i) inv_hover_sq[i] = 1.0 / (pp.mass_kg * pp.gravity / (4.0 * pp.thrust_coeff));
      return;
    }
    const std::array<double, kMaxRotors> w = pp.HoverRotorSpeeds();
    num_rotors = pp.NumRotors();
    for (int i = 0; i < num_rotors; ++i) inv_hover_sq[i] = 1.0 / (w[i] * w[i]);
  }
  QS_INLINE void Accumulate(const StepView<T>& v) {
    using namespace detmath;
    T dev = Splat<T>(0.0);
    for (int i = 0; i < num_rotors; ++i) {
      const T q = v.mix.w[i] * v.mix.w[i] * inv_hover_sq[i] - 1.0;
      dev = dev + q * q;
    }
    energy = energy + Select(v.alive, dev * v.dt, Splat<T>(0.0));
  }
  QS_INLINE void Finish(int l, const LaneEnd&, Metrics& m) const { m.energy = GetLane(energy, l); }
};

// The largest tilt, max over time of max(|phi|, |theta|).
template <class T>
struct PeakTilt {
  T peak = detmath::Splat<T>(0.0);
  explicit PeakTilt(const PreparedScenario&) {}
  QS_INLINE void Accumulate(const StepView<T>& v) {
    using namespace detmath;
    peak = Select(v.alive, Max(peak, Max(Abs(v.x.s[kPhi]), Abs(v.x.s[kTheta]))), peak);
  }
  QS_INLINE void Finish(int l, const LaneEnd&, Metrics& m) const { m.peak_tilt_rad = GetLane(peak, l); }
};

// The fraction of the flown steps in which the mixer clamped a rotor.
template <class T>
struct SaturatedSteps {
  T steps = detmath::Splat<T>(0.0);
  explicit SaturatedSteps(const PreparedScenario&) {}
  QS_INLINE void Accumulate(const StepView<T>& v) {
    using namespace detmath;
    steps = steps + Select(v.alive & v.mix.saturated, Splat<T>(1.0), Splat<T>(0.0));
  }
  QS_INLINE void Finish(int l, const LaneEnd& end, Metrics& m) const {
    m.saturation_fraction = end.steps_done > 0 ? GetLane(steps, l) / end.steps_done : 0.0;
  }
};

// The transient quality of the step segments (the Table 3 segments of StepMetrics, tracked on the
// fly): the worst overshoot and the worst settling time into the 2 % band over all segments.
template <class T>
struct StepSegments {
  const PreparedScenario& ps;
  // Set at each segment's start before they are read (zero here only to say so to the compiler).
  T peak_over[3] = {}, last_out[3] = {};
  T max_over = detmath::Splat<T>(0.0), max_settle = detmath::Splat<T>(0.0);
  size_t seg_i[3] = {0, 0, 0};
  bool in_seg[3] = {false, false, false};
  explicit StepSegments(const PreparedScenario& p) : ps(p) {}
  QS_INLINE void Accumulate(const StepView<T>& v) {
    using namespace detmath;
    using M = typename Lane<T>::Mask;
    const T zero = Splat<T>(0.0);
    for (int a = 0; a < 3; ++a) {
      const auto& segs = ps.segments[a];
      if (!in_seg[a]) {
        if (seg_i[a] >= segs.size() || v.k != segs[seg_i[a]].k0) continue;
        in_seg[a] = true;
        peak_over[a] = Splat<T>(-1e300);
        last_out[a] = Splat<T>(-1.0);
      }
      const PreparedScenario::StepSegment& sg = segs[seg_i[a]];
      const T dev_to = v.x.s[a] - sg.to;
      const double band = 0.02 * (sg.delta < 0 ? -sg.delta : sg.delta);
      peak_over[a] = Select(v.alive, Max(peak_over[a], dev_to * (1.0 / sg.delta)), peak_over[a]);
      const M outside = Gt(Abs(dev_to), band);
      last_out[a] = Select(v.alive & outside, Splat<T>(v.t), last_out[a]);
      if (v.k == sg.k1 - 1) {
        const T over_pct = Max(peak_over[a], zero) * 100.0;
        max_over = Select(v.alive, Max(max_over, over_pct), max_over);
        const T settled_at = Select(Ge(last_out[a], 0.0), last_out[a] + v.dt - sg.t0_s, zero);
        const T settle = Select(outside, Splat<T>(sg.t1_s - sg.t0_s), settled_at);
        max_settle = Select(v.alive, Max(max_settle, settle), max_settle);
        in_seg[a] = false;
        ++seg_i[a];
      }
    }
  }
  QS_INLINE void Finish(int l, const LaneEnd&, Metrics& m) const {
    m.max_overshoot_pct = GetLane(max_over, l);
    m.max_settling_s = GetLane(max_settle, l);
  }
};

// Lane 0's time series, when asked for (quadsim's plots and exports).
template <class T>
struct Trace {
  std::vector<TraceRow>* rows;
  int num_rotors;
  Trace(const PreparedScenario& ps, std::vector<TraceRow>* out) : rows(out), num_rotors(ps.scenario.plant.NumRotors()) {}
  QS_INLINE void Accumulate(const StepView<T>& v) {
    if (rows == nullptr) return;
    TraceRow row;
    row.t = v.t;
    for (int a = 0; a < 3; ++a) row.ref[a] = v.ref.pos[a];
    row.ref[3] = v.ref.yaw;
    for (int i = 0; i < 12; ++i) row.state[i] = GetLane(v.x.s[i], 0);
    row.cmd[0] = GetLane(v.mix.thrust, 0);
    row.cmd[1] = GetLane(v.mix.tau_x, 0);
    row.cmd[2] = GetLane(v.mix.tau_y, 0);
    row.cmd[3] = GetLane(v.mix.tau_z, 0);
    for (int i = 0; i < kMaxRotors; ++i) row.rotor[i] = i < num_rotors ? GetLane(v.mix.w[i], 0) : 0.0;
    row.demand[0] = GetLane(v.demand.thrust, 0);
    for (int a = 0; a < 3; ++a) row.demand[1 + a] = GetLane(v.demand.torque[a], 0);
    for (int a = 0; a < 3; ++a) row.att_ref[a] = GetLane(v.att_ref[a], 0);
    rows->push_back(row);
  }
  QS_INLINE void Finish(int, const LaneEnd&, Metrics&) const {}
};

}  // namespace quadsim::impl
