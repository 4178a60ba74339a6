// The cascaded NLPID control law of spec §4 as one pure, lane-generic step: (gains, configuration,
// setpoint, measurement, controller state) -> (thrust, torques). The state (integrators, attitude
// setpoints, the previous outputs that anti-windup looks at) lives in an explicit struct that the
// caller owns, so any number of simulations can run side by side.
//
// The simulation kernel (sim_kernel.h) instantiates this step over four AVX2 lanes, the scalar API
// ControllerStep (controller.h) over one double, and the closed-loop linearisation
// (services/stability) calls that scalar API: every test of the controller tests what the
// simulation runs.
#pragma once

#include "quadsim/controller.h"
#include "quadsim/detmath.h"
#include "quadsim/plant.h"
#include "quadsim/sensing_impl.h"

namespace quadsim::impl {

template <class T>
struct Gains {
  T k1[6][3], k2[6][3], alpha[6][3], mu[6][3];
  bool alpha_one[6][3];  // alpha == 1 in every lane: |beta|^alpha is |beta|, skip log/exp
  bool k2_zero[6][3];    // K_j2 == 0 in every lane: K_j is K_j1, skip exp
};

template <class T>
QS_INLINE void SetLaneValue(T& v, int lane, double x) {
  if constexpr (detmath::Lane<T>::kWidth == 1) {
    (void)lane;
    v = x;
  } else {
    v[lane] = x;
  }
}

// Loads W parameter vectors (W = the lane width of T) into lane-major gains.
template <class T>
QS_INLINE void LoadGains(const std::array<double, kNumParams>* const* params, Gains<T>* g) {
  constexpr int W = detmath::Lane<T>::kWidth;
  for (int c = 0; c < 6; ++c) {
    for (int j = 0; j < 3; ++j) {
      g->alpha_one[c][j] = true;
      g->k2_zero[c][j] = true;
      for (int l = 0; l < W; ++l) {
        const auto& p = *params[l];
        SetLaneValue(g->k1[c][j], l, p[IndexK1(c, j)]);
        SetLaneValue(g->k2[c][j], l, p[IndexK2(c, j)]);
        SetLaneValue(g->alpha[c][j], l, p[IndexAlpha(c, j)]);
        SetLaneValue(g->mu[c][j], l, p[IndexMu(c, j)]);
        if (p[IndexAlpha(c, j)] != 1.0) g->alpha_one[c][j] = false;
        if (p[IndexK2(c, j)] != 0.0) g->k2_zero[c][j] = false;
      }
    }
  }
}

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
      mag[i] = Select(Eq(g.alpha[c][j], 1.0), mag[i], PowAbs(beta[i], g.alpha[c][j]));
    }
  }
#pragma GCC unroll 8
  for (int k = 0; k < N; ++k) {
    u[k] = gain[3 * k] * CopySign(mag[3 * k], beta[3 * k]) +
           gain[3 * k + 1] * CopySign(mag[3 * k + 1], beta[3 * k + 1]) +
           gain[3 * k + 2] * CopySign(mag[3 * k + 2], beta[3 * k + 2]);
  }
}

// What the step needs of the plant and the options, computed once per simulation.
// The vehicle's constants are the ones the controller believes (ControllerOptions::model, by
// default the plant's); gravity is the plant's.
struct CascadeConfig {
  CascadeConfig(const PlantParams& pp, const ControllerOptions& co, double dt_ctrl)
      : CascadeConfig(pp, co, dt_ctrl, BelievedModelOf(pp, co)) {}
  CascadeConfig(const PlantParams& pp, const ControllerOptions& co, double dt_ctrl, const BelievedModel& m)
      : dt_ctrl_s(dt_ctrl),
        tilt_max_rad(co.tilt_max_rad),
        gravity(pp.gravity),
        inv_g(1.0 / pp.gravity),
        mass_kg(m.mass_kg),
        inertia{m.inertia[0], m.inertia[1], m.inertia[2]},
        conditional(co.anti_windup == AntiWindup::kConditional),
        model_ff(co.feedforward == Feedforward::kModel),
        drag_per_mass{m.drag[0] / m.mass_kg, m.drag[1] / m.mass_kg, m.drag[2] / m.mass_kg},
        dterm(dt_ctrl > 0 ? LowPass(co.d_cutoff_hz, dt_ctrl) : LowPass()) {
    for (int c = 0; c < 6; ++c) integral_max[c] = co.integral_max[c];
  }
  double dt_ctrl_s;
  double tilt_max_rad;
  double gravity, inv_g, mass_kg;
  double inertia[3];
  double integral_max[6];
  bool conditional;  // AntiWindup::kConditional
  bool model_ff;     // Feedforward::kModel
  double drag_per_mass[3];  // A / m per axis: the drag the model feed-forward carries
  LowPass dterm;            // the D-term low-pass on each channel's error rate (off by default)
};

// The measured state, the sine and cosine of the measured Euler angles and 1 / cos theta (the
// caller often has them already: without noise they are those of the true angles, which the
// first RK4 stage needs too).
template <class T>
struct CascadeMeasurement {
  T pos[3], vel[3], eul[3], rate_B[3];
  T sin_eul[3], cos_eul[3];
  T inv_cos_theta;  // 1.0 / cos_eul[1]
};

template <class T>
struct CascadeState {
  T integ[6];    // int e per channel (x, y, z, phi, theta, psi)
  T att_ref[3];  // phi_ref, theta_ref, psi_ref of the last update
  T u_prev[6];   // the channels' NLPID outputs of the last update (anti-windup)
  typename detmath::Lane<T>::Mask tilt_clamped;  // a tilt setpoint was clamped at the last update
  T d_in[6], d_out[6];  // the D-term low-pass's last input and output per channel
  bool d_primed;        // it has seen its first sample (and starts at it)
};

template <class T>
QS_INLINE void ResetCascade(CascadeState<T>* st) {
  using detmath::Splat;
  for (int c = 0; c < 6; ++c) st->integ[c] = st->u_prev[c] = Splat<T>(0.0);
  for (int a = 0; a < 3; ++a) st->att_ref[a] = Splat<T>(0.0);
  st->tilt_clamped = Splat<T>(1.0) == 0.0;  // all lanes false
  for (int c = 0; c < 6; ++c) st->d_in[c] = st->d_out[c] = Splat<T>(0.0);
  st->d_primed = false;
}

// The D input of channel c (its error rate) through the D-term low-pass, when there is one.
template <class T>
QS_INLINE T FilterErrorRate(const CascadeConfig& cfg, int c, T rate, CascadeState<T>* st) {
  if (!cfg.dterm.on) return rate;
  if (!st->d_primed) st->d_in[c] = st->d_out[c] = rate;
  return cfg.dterm.Step(rate, &st->d_in[c], &st->d_out[c]);
}

template <class T>
struct CascadeCommand {
  T thrust;     // ft [N] requested (before the mixer)
  T torque[3];  // tau_B [N m] requested
  T u[6];       // NLPID outputs: desired accelerations (x, y, z) and angular accelerations
  T err[6];     // the errors e the integrators integrate
};

// One integrator update: int e += e dt, clamped to +-i_max (spec §4). With conditional
// integration the update is skipped while the channel's actuator is saturated and the error
// would drive it further into saturation (e and the last output of the same sign).
template <class T, class M>
QS_INLINE T IntegrateChannel(const CascadeConfig& cfg, int c, T integ, T e, T u_prev, M saturated) {
  using namespace detmath;
  const double imax = cfg.integral_max[c];
  const T next = Clamp(integ + e * cfg.dt_ctrl_s, Splat<T>(-imax), Splat<T>(imax));
  if (!cfg.conditional) return next;
  const M winding = saturated & Gt(e * u_prev, 0.0);
  return Select(winding, integ, next);
}

// The cascade of spec §4: outer loop (eq. 31 with the integral term) -> attitude setpoints by
// small-angle inversion about the measured yaw, clamped to +-tilt_max -> thrust -> inner loop, whose
// NLPID outputs are angular accelerations, so the torques are I U. `rotor_saturated` is the mixer's
// flag from the last update (used by conditional integration only).
template <class T>
QS_INLINE void CascadeStep(const Gains<T>& g, const CascadeConfig& cfg, const ControlSetpoint& r,
                           const CascadeMeasurement<T>& m, typename detmath::Lane<T>::Mask rotor_saturated,
                           CascadeState<T>* st, CascadeCommand<T>* out) {
  using namespace detmath;
  using Mk = typename Lane<T>::Mask;
  T beta[9], u[6];
  for (int a = 0; a < 3; ++a) {
    const T e = r.pos[a] - m.pos[a];
    const Mk sat = a < 2 ? st->tilt_clamped : rotor_saturated;
    st->integ[a] = IntegrateChannel(cfg, a, st->integ[a], e, st->u_prev[a], sat);
    out->err[a] = e;
    beta[3 * a] = e;
    beta[3 * a + 1] = FilterErrorRate<T>(cfg, a, r.vel[a] - m.vel[a], st);
    beta[3 * a + 2] = st->integ[a];
  }
  NlpidN<3>(g, kChX, beta, u);
  T acc[3];
  // The feed-forward of eq. 31 (model: plus the drag A v_ref / m that the reference meets, and the
  // first two derivatives of that acceleration, which the tilt feed-forward below needs).
  double acc_ff[3], dacc_ff[3] = {0, 0, 0}, ddacc_ff[3] = {0, 0, 0};
  for (int a = 0; a < 3; ++a) acc_ff[a] = r.acc[a];
  if (cfg.model_ff) {
    for (int a = 0; a < 3; ++a) {
      const double d = cfg.drag_per_mass[a];
      acc_ff[a] = r.acc[a] + d * r.vel[a];
      dacc_ff[a] = r.jerk[a] + d * r.acc[a];
      ddacc_ff[a] = r.snap[a] + d * r.jerk[a];
    }
  }
  for (int a = 0; a < 3; ++a) acc[a] = acc_ff[a] + u[a];
  const T sphi = m.sin_eul[0], cphi = m.cos_eul[0], sth = m.sin_eul[1], cth = m.cos_eul[1];
  const T spsi = m.sin_eul[2], cpsi = m.cos_eul[2];
  const double tilt = cfg.tilt_max_rad;
  const T theta_raw = (acc[0] * cpsi + acc[1] * spsi) * cfg.inv_g;
  const T phi_raw = (acc[0] * spsi - acc[1] * cpsi) * cfg.inv_g;
  st->att_ref[1] = Clamp(theta_raw, Splat<T>(-tilt), Splat<T>(tilt));
  st->att_ref[0] = Clamp(phi_raw, Splat<T>(-tilt), Splat<T>(tilt));
  st->att_ref[2] = Splat<T>(r.yaw);
  const Mk theta_clamped = Ne(st->att_ref[1], theta_raw), phi_clamped = Ne(st->att_ref[0], phi_raw);
  st->tilt_clamped = theta_clamped | phi_clamped;
  // The inner loop's rate and angular-acceleration references: 0 (spec §4), or with the model
  // feed-forward those of the tilt the acceleration feed-forward asks for (its small-angle
  // inversion differentiated at the measured yaw; yaw-rate terms are left out, as the inversion
  // itself is a small-angle one) and of the yaw reference. A clamped tilt setpoint does not move.
  T rate_ref[3] = {Splat<T>(0.0), Splat<T>(0.0), Splat<T>(0.0)};
  T att_acc_ff[3] = {Splat<T>(0.0), Splat<T>(0.0), Splat<T>(0.0)};
  if (cfg.model_ff) {
    const T zero = Splat<T>(0.0);
    rate_ref[1] = Select(theta_clamped, zero, (dacc_ff[0] * cpsi + dacc_ff[1] * spsi) * cfg.inv_g);
    rate_ref[0] = Select(phi_clamped, zero, (dacc_ff[0] * spsi - dacc_ff[1] * cpsi) * cfg.inv_g);
    att_acc_ff[1] = Select(theta_clamped, zero, (ddacc_ff[0] * cpsi + ddacc_ff[1] * spsi) * cfg.inv_g);
    att_acc_ff[0] = Select(phi_clamped, zero, (ddacc_ff[0] * spsi - ddacc_ff[1] * cpsi) * cfg.inv_g);
    rate_ref[2] = Splat<T>(r.yaw_rate);
    att_acc_ff[2] = Splat<T>(r.yaw_acc);
  }
  out->thrust = Max(cfg.mass_kg * (cfg.gravity + acc[2]) / (cphi * cth), Splat<T>(0.0));
  // Measured Euler rates eta' = T(eta) w: the derivative acts on measured rates.
  const T inv_cth = m.inv_cos_theta;
  const T tth = sth * inv_cth;
  const T* w = m.rate_B;
  const T rate[3] = {w[0] + sphi * tth * w[1] + cphi * tth * w[2], cphi * w[1] - sphi * w[2],
                     (sphi * w[1] + cphi * w[2]) * inv_cth};
  for (int a = 0; a < 3; ++a) {
    const int c = 3 + a;
    const T e = st->att_ref[a] - m.eul[a];
    st->integ[c] = IntegrateChannel(cfg, c, st->integ[c], e, st->u_prev[c], rotor_saturated);
    out->err[c] = e;
    beta[3 * a] = e;
    beta[3 * a + 1] = FilterErrorRate<T>(cfg, c, cfg.model_ff ? rate_ref[a] - rate[a] : 0.0 - rate[a], st);
    beta[3 * a + 2] = st->integ[c];
  }
  NlpidN<3>(g, kChPhi, beta, u + 3);
  if (cfg.model_ff) {
    for (int a = 0; a < 3; ++a) out->torque[a] = cfg.inertia[a] * (att_acc_ff[a] + u[3 + a]);
  } else {
    for (int a = 0; a < 3; ++a) out->torque[a] = cfg.inertia[a] * u[3 + a];
  }
  for (int c = 0; c < 6; ++c) st->u_prev[c] = out->u[c] = u[c];
  st->d_primed = true;
}

}  // namespace quadsim::impl
