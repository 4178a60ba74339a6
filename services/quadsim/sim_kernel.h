// The closed-loop simulation kernel: cascaded NLPID (spec §4) + mixer + RK4 plant (spec §2),
// feeding the metric parts of metric_parts.h and composing the objective (eq. 29, spec §6), for W
// candidates in lockstep (W = 1, 4 or 8).
//
// Lanes never interact: every arithmetic operation is applied lane by lane, and the decisions
// that skip work for a whole chunk (alpha = 1, K_j2 = 0) pick a path whose result equals the
// general path's bit for bit. That is what makes a batch result equal to a lone evaluation.
#pragma once

#include <cstdint>
#include <vector>

#include "quadsim/cascade.h"
#include "quadsim/detmath.h"
#include "quadsim/evaluate.h"
#include "quadsim/metric_parts.h"
#include "quadsim/plant_impl.h"
#include "quadsim/sensing_impl.h"

namespace quadsim::impl {

template <class M>
QS_INLINE bool MaskLane(const M& m, int lane) {
  if constexpr (sizeof(M) == 1) {
    (void)lane;
    return m;
  } else {
    return m[lane] != 0;
  }
}

template <class M>
QS_INLINE M AndNot(M a, M b) {
  if constexpr (sizeof(M) == 1) {
    return a && !b;
  } else {
    return a & ~b;
  }
}

template <class M>
QS_INLINE bool AnyLane(M m) {
  if constexpr (sizeof(M) == 1) {
    return m;
  } else {
    auto any = m[0];
    for (unsigned l = 1; l < sizeof(M) / sizeof(m[0]); ++l) any |= m[l];
    return any != 0;
  }
}

// Simulates `ps` for W parameter vectors. `trace`, when not null, receives lane 0's time series.
template <class T>
QS_INLINE void SimulateLanes(const PreparedScenario& ps, const Params* const* params, Metrics* out,
                             std::vector<TraceRow>* trace) {
  using namespace detmath;
  using M = typename Lane<T>::Mask;
  constexpr int W = Lane<T>::kWidth;
  const Scenario& sc = ps.scenario;
  const PlantParams& pp = sc.plant;
  const ControllerOptions& co = sc.controller;
  const PlantConsts kc(pp);

  Gains<T> g;
  LoadGains<T>(params, &g);

  const int n = ps.num_steps;
  const double dt = sc.dt_s;
  const int divider = co.control_divider;
  const double dt_ctrl = dt * divider;
  const CascadeConfig cfg(pp, co, dt_ctrl);
  const double kTiltLimit = 80.0 * 3.14159265358979323846 / 180.0;
  static const double kZeroNoise[12] = {0};
  const bool noisy = !ps.noise.empty();

  LaneState<T> x;
  for (int i = 0; i < 12; ++i) x.s[i] = Splat<T>(0.0);
  CascadeState<T> cst;
  ResetCascade(&cst);
  const T* const att_ref = cst.att_ref;
  LaneMix<T> mix;
  MixLanes<T>(pp, kc, Splat<T>(0.0), Splat<T>(0.0), Splat<T>(0.0), Splat<T>(0.0), &mix);
  CascadeCommand<T> cmd;
  cmd.thrust = cmd.torque[0] = cmd.torque[1] = cmd.torque[2] = Splat<T>(0.0);
  // The firmware's view (delay, estimator and gyro filters) and the rotors' lag, when asked for.
  // Off, neither touches an operation of the paths below, so the results are today's bits.
  const bool sensing = co.Sensing();
  const double b_ratio = ThrustCoeffRatio(pp, co);
  SensorChain<T> sensors(co, dt_ctrl);
  const MotorConsts motors(pp, dt);
  // Lagging rotors start at the hover speed (the vehicle starts hovering at the origin) and the
  // plant flies on `rotors`, the wrench of their actual speeds.
  LaneMix<T> rotors = mix;
  const int nr = kc.num_rotors;
  T w_rotor[kMaxRotors];
  if (motors.on) {
    const std::array<double, kMaxRotors> hover = pp.HoverRotorSpeeds();
    for (int i = 0; i < nr; ++i) w_rotor[i] = Splat<T>(Clamp(hover[i], pp.rotor_speed_min, pp.rotor_speed_max));
    RotorWrench<T>(pp, kc, w_rotor, &rotors);
  }

  // The metric parts (metric_parts.h), each fed every step while its lane flies. They are called
  // one by one rather than through a tuple and a generic lambda: a lambda is not always inlined,
  // and out of line it runs the AVX-512 lanes through baseline code (and a third slower on one lane).
  TrackingIntegrals<T> tracking(ps);
  ControlEnergy<T> energy(ps);
  PeakTilt<T> tilt(ps);
  StepSegments<T> steps(ps);
  SaturatedSteps<T> saturated(ps);
  Trace<T> recorder(ps, trace);

  M alive = Splat<T>(0.0) == 0.0;  // all lanes true
  double t_end[W];
  int steps_done[W];
  DivergenceCause cause[W];
  for (int l = 0; l < W; ++l) {
    t_end[l] = n * dt;
    steps_done[l] = n;
    cause[l] = DivergenceCause::kNone;
  }

  for (int k = 0; k < n; ++k) {
    const double t = k * dt;
    const PreparedScenario::RefRow& r = ps.ref[k];
    // sin and cos of the true angles and 1 / cos theta: the first RK4 stage needs them, and
    // without measurement noise the controller measures exactly these angles.
    T sn_x[3], cs_x[3];
    SinCosN<3>(&x.s[kPhi], sn_x, cs_x);
    T inv_cth_x = 1.0 / cs_x[1];

    if (k % divider == 0) {
      const double* nz = noisy ? &ps.noise[static_cast<size_t>(k / divider) * 12] : kZeroNoise;
      CascadeMeasurement<T> m;
      if (sensing) {
        T raw[12], seen[12];
        for (int i = 0; i < 12; ++i) raw[i] = x.s[i] + nz[i];
        sensors.Sample(raw, seen);
        for (int a = 0; a < 3; ++a) {
          m.pos[a] = seen[a];
          m.vel[a] = seen[3 + a];
          m.eul[a] = seen[6 + a];
          m.rate_B[a] = seen[9 + a];
        }
      } else {
        for (int a = 0; a < 3; ++a) {
          m.pos[a] = x.s[a] + nz[a];
          m.vel[a] = x.s[3 + a] + nz[3 + a];
          m.eul[a] = x.s[6 + a] + nz[6 + a];
          m.rate_B[a] = x.s[9 + a] + nz[9 + a];
        }
      }
      if (noisy || sensing) {
        SinCosN<3>(m.eul, m.sin_eul, m.cos_eul);
        m.inv_cos_theta = 1.0 / m.cos_eul[1];
      } else {
        for (int a = 0; a < 3; ++a) {
          m.sin_eul[a] = sn_x[a];
          m.cos_eul[a] = cs_x[a];
        }
        m.inv_cos_theta = inv_cth_x;
      }
      CascadeStep<T>(g, cfg, r, m, mix.saturated, &cst, &cmd);
      if (b_ratio == 1.0) {
        MixLanes<T>(pp, kc, cmd.thrust, cmd.torque[0], cmd.torque[1], cmd.torque[2], &mix);
      } else {
        // The controller's mixer inverts with the b it believes: the rotors give b / b_believed of
        // the thrust and the roll and pitch torques it asked for.
        MixLanes<T>(pp, kc, b_ratio * cmd.thrust, b_ratio * cmd.torque[0], b_ratio * cmd.torque[1], cmd.torque[2], &mix);
      }
    }

    // Divergence (spec §6) on the true state at t_k.
    T e[3];
    for (int a = 0; a < 3; ++a) e[a] = r.pos[a] - x.s[a];
    // x * 0 is 0 for a finite x and NaN otherwise: one comparison covers the twelve states.
    T zeros = x.s[0] * 0.0;
    for (int i = 1; i < 12; ++i) zeros = zeros + x.s[i] * 0.0;
    const M finite = Eq(zeros, 0.0);
    const M upright = AndMask(Le(Abs(x.s[kPhi]), kTiltLimit), Le(Abs(x.s[kTheta]), kTiltLimit));
    const M near = Le(e[0] * e[0] + e[1] * e[1] + e[2] * e[2], 1e4);
    const M ok = finite & upright & near;
    const M dying = AndNot(alive, ok);
    if (AnyLane(dying)) {
      for (int l = 0; l < W; ++l) {
        if (!MaskLane(dying, l)) continue;
        t_end[l] = t;
        steps_done[l] = k;
        cause[l] = !MaskLane(finite, l)    ? DivergenceCause::kNonFinite
                   : !MaskLane(upright, l) ? DivergenceCause::kTilt
                                           : DivergenceCause::kPositionError;
      }
      alive = alive & ok;
      if (!AnyLane(alive)) break;
      // Park the dead lanes at rest so their arithmetic stays finite and cheap.
      for (int i = 0; i < 12; ++i) x.s[i] = Select(alive, x.s[i], Splat<T>(0.0));
      for (int c = 0; c < 6; ++c) cst.integ[c] = Select(alive, cst.integ[c], Splat<T>(0.0));
      if (cfg.dterm.on) {
        for (int c = 0; c < 6; ++c) {
          cst.d_in[c] = Select(alive, cst.d_in[c], Splat<T>(0.0));
          cst.d_out[c] = Select(alive, cst.d_out[c], Splat<T>(0.0));
        }
      }
      if (sensing) sensors.Park(alive);
      if (motors.on) {
        for (int i = 0; i < nr; ++i) w_rotor[i] = Select(alive, w_rotor[i], Splat<T>(0.0));
        RotorWrench<T>(pp, kc, w_rotor, &rotors);
      }
      SinCosN<3>(&x.s[kPhi], sn_x, cs_x);
      inv_cth_x = 1.0 / cs_x[1];
    }

    if (motors.on) rotors.saturated = mix.saturated;
    const LaneMix<T>& applied = motors.on ? rotors : mix;
    const StepView<T> view{k, t, dt, r, x, e, cmd, att_ref, applied, alive};
    tracking.Accumulate(view);
    energy.Accumulate(view);
    tilt.Accumulate(view);
    steps.Accumulate(view);
    saturated.Accumulate(view);
    recorder.Accumulate(view);

    LaneInput<T> in;
    in.thrust = applied.thrust;
    in.tau_x = applied.tau_x;
    in.tau_y = applied.tau_y;
    in.tau_z = applied.tau_z;
    in.rotor_sum = applied.rotor_sum;
    const int wi = ps.wind_index[k];
    for (int i = 0; i < 3; ++i) {
      in.fw[i] = wi >= 0 ? sc.wind[wi].force_W[i] : 0.0;
      in.tw[i] = wi >= 0 ? sc.wind[wi].torque_B[i] : 0.0;
    }

    Rk4Trig<T>(pp, kc, &x, in, dt, sn_x, cs_x, inv_cth_x);
    if (motors.on) {
      MotorStep<T>(motors, nr, mix.w, w_rotor);
      RotorWrench<T>(pp, kc, w_rotor, &rotors);
    }
  }

  const double t_f = n * dt;
  for (int l = 0; l < W; ++l) {
    Metrics& m = out[l];
    m.status = cause[l] == DivergenceCause::kNone ? SimStatus::kOk : SimStatus::kDiverged;
    m.cause = cause[l];
    m.t_end_s = t_end[l];
    const LaneEnd end{t_end[l], steps_done[l]};
    tracking.Finish(l, end, m);
    energy.Finish(l, end, m);
    tilt.Finish(l, end, m);
    steps.Finish(l, end, m);
    saturated.Finish(l, end, m);
    recorder.Finish(l, end, m);
    // eq. 29 with the scenario's weights (spec §6); a diverged flight adds 1e6 times the fraction
    // of the horizon it did not fly.
    double opi = 0;
    for (int i = 0; i < 6; ++i) opi += sc.weights.itae[i] * m.itae[i];
    opi += sc.weights.energy * m.energy;
    m.opi = opi;
    m.f = m.status == SimStatus::kOk ? opi : opi + 1e6 * (t_f - t_end[l]) / t_f;
    m.fitness = 1.0 / (1.0 + m.f);
  }
}

}  // namespace quadsim::impl
