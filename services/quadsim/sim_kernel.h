// The closed-loop simulation kernel: cascaded NLPID (spec §4) + mixer + RK4 plant (spec §2) +
// objective and metrics (spec §6), for W candidates in lockstep (W = 1 or 4).
//
// Lanes never interact: every arithmetic operation is applied lane by lane, and the decisions
// that skip work for a whole chunk (alpha = 1, K_j2 = 0) pick a path whose result equals the
// general path's bit for bit. That is what makes a batch result equal to a lone evaluation.
#pragma once

#include <cstdint>
#include <vector>

#include "quadsim/detmath.h"
#include "quadsim/evaluate.h"
#include "quadsim/plant_impl.h"

namespace quadsim::impl {

template <class T>
QS_INLINE void SetLane(T& v, int lane, double x) {
  if constexpr (detmath::Lane<T>::kWidth == 1) {
    (void)lane;
    v = x;
  } else {
    v[lane] = x;
  }
}

template <class T>
QS_INLINE double GetLane(const T& v, int lane) {
  if constexpr (detmath::Lane<T>::kWidth == 1) {
    (void)lane;
    return v;
  } else {
    return v[lane];
  }
}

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

template <class T>
struct Gains {
  T k1[6][3], k2[6][3], alpha[6][3], mu[6][3];
  bool alpha_one[6][3];  // alpha == 1 in every lane: |beta|^alpha is |beta|, skip log/exp
  bool k2_zero[6][3];    // K_j2 == 0 in every lane: K_j is K_j1, skip exp
};

// The NLPID outputs of channels c0 .. c0 + N - 1 (eq. 27): U_c = F_1(e) + F_2(e-dot) + F_3(int e),
// F_j(beta) = (K_j1 + K_j2 / (1 + exp(mu_j beta^2))) |beta|^alpha_j sign(beta). `beta` holds
// (e, e-dot, int e) per channel. The 3N exponentials are evaluated together (see ExpN). A term
// whose K_j2 is 0 in every lane gets K_j1 + 0 / (1 + exp(..)) = K_j1 either way, and
// |beta|^alpha is defined as |beta| when alpha == 1 exactly, so the shortcuts below never change
// a result: they only skip work that a whole chunk does not need.
template <int N, class T>
QS_INLINE void NlpidN(const Gains<T>& g, int c0, const T* beta, T* u) {
  using namespace detmath;
  constexpr int M = 3 * N;
  bool need_exp = false, need_pow = false;
  for (int i = 0; i < M; ++i) {
    need_exp = need_exp || !g.k2_zero[c0 + i / 3][i % 3];
    need_pow = need_pow || !g.alpha_one[c0 + i / 3][i % 3];
  }
  T gain[M], mag[M];
#pragma GCC unroll 32
  for (int i = 0; i < M; ++i) {
    const int c = c0 + i / 3, j = i % 3;
    gain[i] = g.mu[c][j] * beta[i] * beta[i];
    mag[i] = Abs(beta[i]);
  }
  if (need_exp) {
    ExpN<M>(gain);
#pragma GCC unroll 32
    for (int i = 0; i < M; ++i) {
      const int c = c0 + i / 3, j = i % 3;
      gain[i] = g.k1[c][j] + g.k2[c][j] / (1.0 + gain[i]);
    }
  } else {
#pragma GCC unroll 32
    for (int i = 0; i < M; ++i) gain[i] = g.k1[c0 + i / 3][i % 3];
  }
  if (need_pow) {
    for (int i = 0; i < M; ++i) {
      const int c = c0 + i / 3, j = i % 3;
      if (g.alpha_one[c][j]) continue;
      mag[i] = Select(g.alpha[c][j] == 1.0, mag[i], PowAbs(beta[i], g.alpha[c][j]));
    }
  }
#pragma GCC unroll 8
  for (int k = 0; k < N; ++k) {
    u[k] = gain[3 * k] * CopySign(mag[3 * k], beta[3 * k]) +
           gain[3 * k + 1] * CopySign(mag[3 * k + 1], beta[3 * k + 1]) +
           gain[3 * k + 2] * CopySign(mag[3 * k + 2], beta[3 * k + 2]);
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
  for (int c = 0; c < 6; ++c) {
    for (int j = 0; j < 3; ++j) {
      g.alpha_one[c][j] = true;
      g.k2_zero[c][j] = true;
      for (int l = 0; l < W; ++l) {
        const Params& p = *params[l];
        SetLane(g.k1[c][j], l, p[IndexK1(c, j)]);
        SetLane(g.k2[c][j], l, p[IndexK2(c, j)]);
        SetLane(g.alpha[c][j], l, p[IndexAlpha(c, j)]);
        SetLane(g.mu[c][j], l, p[IndexMu(c, j)]);
        if (p[IndexAlpha(c, j)] != 1.0) g.alpha_one[c][j] = false;
        if (p[IndexK2(c, j)] != 0.0) g.k2_zero[c][j] = false;
      }
    }
  }

  const int n = ps.num_steps;
  const double dt = sc.dt_s;
  const int divider = co.control_divider;
  const double dt_ctrl = dt * divider;
  const double g0 = pp.gravity;
  const double inv_g = 1.0 / g0;
  const double hover_sq = pp.mass_kg * pp.gravity / (4.0 * pp.thrust_coeff);
  const double inv_hover_sq = 1.0 / hover_sq;
  const double tilt = co.tilt_max_rad;
  const double kTiltLimit = 80.0 * 3.14159265358979323846 / 180.0;
  static const double kZeroNoise[12] = {0};
  const bool noisy = !ps.noise.empty();

  LaneState<T> x;
  for (int i = 0; i < 12; ++i) x.s[i] = Splat<T>(0.0);
  T integ[6];
  for (int c = 0; c < 6; ++c) integ[c] = Splat<T>(0.0);
  LaneMix<T> mix;
  MixLanes<T>(pp, kc, Splat<T>(0.0), Splat<T>(0.0), Splat<T>(0.0), Splat<T>(0.0), &mix);
  T att_ref[3] = {Splat<T>(0.0), Splat<T>(0.0), Splat<T>(0.0)};

  T itae[6], sq_err[3], max_err[3];
  for (int i = 0; i < 6; ++i) itae[i] = Splat<T>(0.0);
  for (int i = 0; i < 3; ++i) sq_err[i] = max_err[i] = Splat<T>(0.0);
  T energy = Splat<T>(0.0), sat_steps = Splat<T>(0.0);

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
    // sin and cos of the true angles: the first RK4 stage needs them, and without measurement
    // noise the controller measures exactly these angles.
    T sn_x[3], cs_x[3];
    SinCosN<3>(&x.s[kPhi], sn_x, cs_x);

    if (k % divider == 0) {
      const double* nz = noisy ? &ps.noise[static_cast<size_t>(k / divider) * 12] : kZeroNoise;
      T mp[3], mv[3], me[3], mw[3];
      for (int a = 0; a < 3; ++a) {
        mp[a] = x.s[a] + nz[a];
        mv[a] = x.s[3 + a] + nz[3 + a];
        me[a] = x.s[6 + a] + nz[6 + a];
        mw[a] = x.s[9 + a] + nz[9 + a];
      }
      // Outer loop (eq. 31 with the integral term): desired accelerations with feed-forward.
      T beta[9], u[6];
      for (int a = 0; a < 3; ++a) {
        const double imax = co.integral_max[a];
        const T e = r.pos[a] - mp[a];
        integ[a] = Clamp(integ[a] + e * dt_ctrl, Splat<T>(-imax), Splat<T>(imax));
        beta[3 * a] = e;
        beta[3 * a + 1] = r.vel[a] - mv[a];
        beta[3 * a + 2] = integ[a];
      }
      NlpidN<3>(g, kChX, beta, u);
      for (int a = 0; a < 3; ++a) u[a] = r.acc[a] + u[a];
      // Attitude setpoints by small-angle inversion about the measured yaw, and thrust.
      T sn[3], cs[3];
      if (noisy) {
        SinCosN<3>(me, sn, cs);
      } else {
        for (int a = 0; a < 3; ++a) {
          sn[a] = sn_x[a];
          cs[a] = cs_x[a];
        }
      }
      const T sphi = sn[0], cphi = cs[0], sth = sn[1], cth = cs[1], spsi = sn[2], cpsi = cs[2];
      att_ref[1] = Clamp((u[0] * cpsi + u[1] * spsi) * inv_g, Splat<T>(-tilt), Splat<T>(tilt));
      att_ref[0] = Clamp((u[0] * spsi - u[1] * cpsi) * inv_g, Splat<T>(-tilt), Splat<T>(tilt));
      att_ref[2] = Splat<T>(r.yaw);
      const T thrust = Max(pp.mass_kg * (g0 + u[2]) / (cphi * cth), Splat<T>(0.0));
      // Measured Euler rates eta' = T(eta) w: the derivative acts on measured rates.
      const T inv_cth = 1.0 / cth;
      const T tth = sth * inv_cth;
      const T rate[3] = {mw[0] + sphi * tth * mw[1] + cphi * tth * mw[2], cphi * mw[1] - sphi * mw[2],
                         (sphi * mw[1] + cphi * mw[2]) * inv_cth};
      // Inner loop: NLPID outputs are angular accelerations; torque = I * U.
      for (int a = 0; a < 3; ++a) {
        const int c = 3 + a;
        const double imax = co.integral_max[c];
        const T e = att_ref[a] - me[a];
        integ[c] = Clamp(integ[c] + e * dt_ctrl, Splat<T>(-imax), Splat<T>(imax));
        beta[3 * a] = e;
        beta[3 * a + 1] = 0.0 - rate[a];
        beta[3 * a + 2] = integ[c];
      }
      NlpidN<3>(g, kChPhi, beta, u + 3);
      MixLanes<T>(pp, kc, thrust, pp.ixx * u[3], pp.iyy * u[4], pp.izz * u[5], &mix);
    }

    // Divergence (spec §6) on the true state at t_k.
    T e[3];
    for (int a = 0; a < 3; ++a) e[a] = r.pos[a] - x.s[a];
    // x * 0 is 0 for a finite x and NaN otherwise: one comparison covers the twelve states.
    T zeros = x.s[0] * 0.0;
    for (int i = 1; i < 12; ++i) zeros = zeros + x.s[i] * 0.0;
    const M finite = zeros == 0.0;
    const M upright = (Abs(x.s[kPhi]) <= kTiltLimit) & (Abs(x.s[kTheta]) <= kTiltLimit);
    const M near = (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]) <= 1e4;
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
      for (int c = 0; c < 6; ++c) integ[c] = Select(alive, integ[c], Splat<T>(0.0));
      SinCosN<3>(&x.s[kPhi], sn_x, cs_x);
    }

    // Objective integrals (eq. 29 and spec §6), rectangle rule on the true state.
    const T zero = Splat<T>(0.0);
    const double t_dt = t * dt;
    for (int a = 0; a < 3; ++a) {
      const T ae = Abs(e[a]);
      itae[a] = itae[a] + Select(alive, t_dt * ae, zero);
      sq_err[a] = sq_err[a] + Select(alive, e[a] * e[a] * dt, zero);
      max_err[a] = Select(alive, Max(max_err[a], ae), max_err[a]);
      const T ae_att = Abs(att_ref[a] - x.s[6 + a]);
      itae[3 + a] = itae[3 + a] + Select(alive, t_dt * ae_att, zero);
    }
    T dev = Splat<T>(0.0);
    for (int i = 0; i < 4; ++i) {
      const T q = mix.w[i] * mix.w[i] * inv_hover_sq - 1.0;
      dev = dev + q * q;
    }
    energy = energy + Select(alive, dev * dt, zero);
    sat_steps = sat_steps + Select(alive & mix.saturated, Splat<T>(1.0), zero);

    LaneInput<T> in;
    in.thrust = mix.thrust;
    in.tau_x = mix.tau_x;
    in.tau_y = mix.tau_y;
    in.tau_z = mix.tau_z;
    in.rotor_sum = mix.rotor_sum;
    const int wi = ps.wind_index[k];
    for (int i = 0; i < 3; ++i) {
      in.fw[i] = wi >= 0 ? sc.wind[wi].force_W[i] : 0.0;
      in.tw[i] = wi >= 0 ? sc.wind[wi].torque_B[i] : 0.0;
    }

    if (trace != nullptr) {
      TraceRow row;
      row.t = t;
      for (int a = 0; a < 3; ++a) row.ref[a] = r.pos[a];
      row.ref[3] = r.yaw;
      for (int i = 0; i < 12; ++i) row.state[i] = GetLane(x.s[i], 0);
      row.cmd[0] = GetLane(mix.thrust, 0);
      row.cmd[1] = GetLane(mix.tau_x, 0);
      row.cmd[2] = GetLane(mix.tau_y, 0);
      row.cmd[3] = GetLane(mix.tau_z, 0);
      for (int i = 0; i < 4; ++i) row.rotor[i] = GetLane(mix.w[i], 0);
      trace->push_back(row);
    }

    Rk4Trig<T>(pp, kc, &x, in, dt, sn_x, cs_x);
  }

  const double t_f = n * dt;
  for (int l = 0; l < W; ++l) {
    Metrics& m = out[l];
    m.status = cause[l] == DivergenceCause::kNone ? SimStatus::kOk : SimStatus::kDiverged;
    m.cause = cause[l];
    m.t_end_s = t_end[l];
    double opi = 0;
    for (int i = 0; i < 6; ++i) {
      m.itae[i] = GetLane(itae[i], l);
      opi += sc.weights.itae[i] * m.itae[i];
    }
    m.energy = GetLane(energy, l);
    opi += sc.weights.energy * m.energy;
    m.opi = opi;
    m.f = m.status == SimStatus::kOk ? opi : opi + 1e6 * (t_f - t_end[l]) / t_f;
    m.fitness = 1.0 / (1.0 + m.f);
    for (int a = 0; a < 3; ++a) {
      m.rms_error[a] = t_end[l] > 0 ? __builtin_sqrt(GetLane(sq_err[a], l) / t_end[l]) : 0.0;
      m.max_error[a] = GetLane(max_err[a], l);
    }
    m.saturation_fraction = steps_done[l] > 0 ? GetLane(sat_steps, l) / steps_done[l] : 0.0;
  }
}

}  // namespace quadsim::impl
