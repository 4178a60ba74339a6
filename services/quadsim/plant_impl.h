// Lane-generic plant kernels shared by the scalar API and the lockstep batch kernel.
#pragma once

#include "quadsim/detmath.h"
#include "quadsim/plant.h"

namespace quadsim::impl {

template <class T>
struct LaneState {
  T s[12];
};

// Reciprocals and products of the plant parameters, computed once per simulation so that the
// per-step arithmetic multiplies instead of divides. Every path uses them, so results agree.
//
// A layout other than spec §2's "+" is mixed through its allocation: the effectiveness matrix B
// (rows thrust, tau_x, tau_y, tau_z; column i is rotor i's b_i, y_i b_i, -x_i b_i, sign_i d_i) maps
// squared speeds to the wrench, and its pseudo-inverse A = B^T (B B^T)^-1 (B^-1 for four rotors)
// gives the squared speeds that produce a wrench with the least sum of squares.
struct PlantConsts {
  explicit PlantConsts(const PlantParams& pp)
      : inv_m(1.0 / pp.mass_kg),
        inv_ixx(1.0 / pp.ixx),
        inv_iyy(1.0 / pp.iyy),
        inv_izz(1.0 / pp.izz),
        iyy_izz(pp.iyy - pp.izz),
        izz_ixx(pp.izz - pp.ixx),
        ixx_iyy(pp.ixx - pp.iyy),
        inv_b(1.0 / pp.thrust_coeff),
        inv_lb(1.0 / (pp.arm_m * pp.thrust_coeff)),
        inv_d(1.0 / pp.drag_coeff),
        spec_mixer(pp.SpecMixer()) {
    if (spec_mixer) {
      num_rotors = 4;
      return;
    }
    Rotor r[kMaxRotors];
    num_rotors = pp.Layout(r);
    for (int i = 0; i < num_rotors; ++i) {
      effect[0][i] = r[i].thrust_coeff;
      effect[1][i] = r[i].y_m * r[i].thrust_coeff;
      effect[2][i] = -r[i].x_m * r[i].thrust_coeff;
      effect[3][i] = r[i].sign * r[i].torque_coeff;
      sign[i] = r[i].sign;
    }
    allocation_ok = PseudoInverse();
  }
  double inv_m, inv_ixx, inv_iyy, inv_izz, iyy_izz, izz_ixx, ixx_iyy, inv_b, inv_lb, inv_d;
  bool spec_mixer;     // eq. 8's closed form ("+", no custom rotors)
  int num_rotors = 4;
  double effect[4][kMaxRotors] = {};  // B
  double alloc[kMaxRotors][4] = {};   // A
  double sign[kMaxRotors] = {};
  bool allocation_ok = true;  // B B^T is invertible: the rotors can produce any wrench

 private:
  // A = B^T (B B^T)^-1 by Gauss-Jordan elimination with partial pivoting on the 4 x 4 B B^T: plain
  // IEEE arithmetic in a fixed order, the same bits on every worker.
  bool PseudoInverse() {
    double m[4][8] = {};
    double scale = 0;
    for (int a = 0; a < 4; ++a) {
      for (int b = 0; b < 4; ++b) {
        for (int i = 0; i < num_rotors; ++i) m[a][b] += effect[a][i] * effect[b][i];
      }
      m[a][4 + a] = 1.0;
      for (int b = 0; b < 4; ++b) scale = m[a][b] > scale ? m[a][b] : scale;
    }
    for (int c = 0; c < 4; ++c) {
      int piv = c;
      for (int r = c + 1; r < 4; ++r) {
        if ((m[r][c] < 0 ? -m[r][c] : m[r][c]) > (m[piv][c] < 0 ? -m[piv][c] : m[piv][c])) piv = r;
      }
      const double p = m[piv][c] < 0 ? -m[piv][c] : m[piv][c];
      if (!(p > 1e-12 * scale)) return false;
      for (int k = 0; k < 8; ++k) {
        const double t = m[c][k];
        m[c][k] = m[piv][k];
        m[piv][k] = t;
      }
      const double inv = 1.0 / m[c][c];
      for (int k = 0; k < 8; ++k) m[c][k] *= inv;
      for (int r = 0; r < 4; ++r) {
        if (r == c) continue;
        const double f = m[r][c];
        for (int k = 0; k < 8; ++k) m[r][k] -= f * m[c][k];
      }
    }
    for (int i = 0; i < num_rotors; ++i) {
      for (int b = 0; b < 4; ++b) {
        double v = 0;
        for (int a = 0; a < 4; ++a) v += effect[a][i] * m[a][4 + b];
        alloc[i][b] = v;
      }
    }
    return true;
  }
};

template <class T>
struct LaneInput {
  T thrust, tau_x, tau_y, tau_z, rotor_sum;
  double fw[3];  // wind is the same for every candidate of a scenario
  double tw[3];
};

// Spec §2: m v' = R_WB e3 ft - m g e3 - A v + f_w; eta' = T(eta) w;
// I w' = -w x (I w) - Jr (w x e3) Omega_r + tau + tau_w.
// `sn`, `cs`: sin and cos of (phi, theta, psi); `inv_cth`: 1.0 / cos theta.
template <class T>
QS_INLINE void DerivTrig(const PlantParams& pp, const PlantConsts& k, const LaneState<T>& x,
                         const LaneInput<T>& u, const T* sn, const T* cs, T inv_cth,
                         LaneState<T>* dx) {
  const T sphi = sn[0], cphi = cs[0], sth = sn[1], cth = cs[1], spsi = sn[2], cpsi = cs[2];
  const double inv_m = k.inv_m;
  // R_WB e3, R = Rz(psi) Ry(theta) Rx(phi) (eq. 4 corrected).
  const T r13 = cphi * sth * cpsi + sphi * spsi;
  const T r23 = cphi * sth * spsi - sphi * cpsi;
  const T r33 = cphi * cth;
  dx->s[kX] = x.s[kVx];
  dx->s[kY] = x.s[kVy];
  dx->s[kZ] = x.s[kVz];
  dx->s[kVx] = (r13 * u.thrust - pp.drag_x * x.s[kVx] + u.fw[0]) * inv_m;
  dx->s[kVy] = (r23 * u.thrust - pp.drag_y * x.s[kVy] + u.fw[1]) * inv_m;
  dx->s[kVz] = (r33 * u.thrust - pp.drag_z * x.s[kVz] + u.fw[2]) * inv_m - pp.gravity;
  // ZYX Euler kinematics (eq. 3 corrected, spec §2).
  const T p = x.s[kP], q = x.s[kQ], r = x.s[kR];
  const T tth = sth * inv_cth;
  dx->s[kPhi] = p + sphi * tth * q + cphi * tth * r;
  dx->s[kTheta] = cphi * q - sphi * r;
  dx->s[kPsi] = (sphi * q + cphi * r) * inv_cth;
  // Euler's equations with the gyroscopic rotor term (eq. 7).
  const double jr = pp.rotor_inertia;
  // Multiplying by 1/I rather than dividing: the same on every path, and divisions are slow.
  dx->s[kP] = (k.iyy_izz * q * r - jr * q * u.rotor_sum + u.tau_x + u.tw[0]) * k.inv_ixx;
  dx->s[kQ] = (k.izz_ixx * p * r + jr * p * u.rotor_sum + u.tau_y + u.tw[1]) * k.inv_iyy;
  dx->s[kR] = (k.ixx_iyy * p * q + u.tau_z + u.tw[2]) * k.inv_izz;
}

template <class T>
QS_INLINE void Deriv(const PlantParams& pp, const PlantConsts& k, const LaneState<T>& x,
                     const LaneInput<T>& u, LaneState<T>* dx) {
  T sn[3], cs[3];
  detmath::SinCosN<3>(&x.s[kPhi], sn, cs);
  DerivTrig(pp, k, x, u, sn, cs, 1.0 / cs[1], dx);
}

// Classical RK4 with the input held over the step. `sn0`, `cs0` are sin and cos of the current
// angles (phi, theta, psi) and `inv_cth0` is 1.0 / cs0[1], which the caller has already computed.
template <class T>
QS_INLINE void Rk4Trig(const PlantParams& pp, const PlantConsts& kc, LaneState<T>* x, const LaneInput<T>& u,
                       double dt, const T* sn0, const T* cs0, T inv_cth0) {
  LaneState<T> k1, k2, k3, k4, tmp;
  DerivTrig(pp, kc, *x, u, sn0, cs0, inv_cth0, &k1);
  const double h2 = 0.5 * dt;
  for (int i = 0; i < 12; ++i) tmp.s[i] = x->s[i] + h2 * k1.s[i];
  Deriv(pp, kc, tmp, u, &k2);
  for (int i = 0; i < 12; ++i) tmp.s[i] = x->s[i] + h2 * k2.s[i];
  Deriv(pp, kc, tmp, u, &k3);
  for (int i = 0; i < 12; ++i) tmp.s[i] = x->s[i] + dt * k3.s[i];
  Deriv(pp, kc, tmp, u, &k4);
  const double h6 = dt / 6.0;
  for (int i = 0; i < 12; ++i) {
    x->s[i] = x->s[i] + h6 * (k1.s[i] + 2.0 * k2.s[i] + 2.0 * k3.s[i] + k4.s[i]);
  }
}

template <class T>
QS_INLINE void Rk4(const PlantParams& pp, const PlantConsts& kc, LaneState<T>* x, const LaneInput<T>& u,
                   double dt) {
  T sn[3], cs[3];
  detmath::SinCosN<3>(&x->s[kPhi], sn, cs);
  Rk4Trig(pp, kc, x, u, dt, sn, cs, 1.0 / cs[1]);
}

template <class T>
struct LaneMix {
  T w[kMaxRotors];  // Omega_i [rad/s], the first num_rotors of them
  T thrust, tau_x, tau_y, tau_z, rotor_sum;
  typename detmath::Lane<T>::Mask saturated;
};

// a | b on the lanes' masks; for one lane (bool) the logical or, which is the same value and
// what compilers expect of bools.
template <class M>
QS_INLINE M OrMask(M a, M b) {
  if constexpr (sizeof(M) == 1) {
    return a || b;
  } else {
    return a | b;
  }
}

template <class M>
QS_INLINE M AndMask(M a, M b) {
  if constexpr (sizeof(M) == 1) {
    return a && b;
  } else {
    return a & b;
  }
}

// The wrench that squared rotor speeds sq produce through the allocation's B.
template <class T>
QS_INLINE void AllocatedWrench(const PlantConsts& kc, const T* sq, const T* w, LaneMix<T>* out) {
  using detmath::Splat;
  T f[4] = {Splat<T>(0.0), Splat<T>(0.0), Splat<T>(0.0), Splat<T>(0.0)};
  T sum = Splat<T>(0.0);
  for (int i = 0; i < kc.num_rotors; ++i) {
    for (int a = 0; a < 4; ++a) f[a] = f[a] + kc.effect[a][i] * sq[i];
    sum = sum + kc.sign[i] * w[i];
  }
  out->thrust = f[0];
  out->tau_x = f[1];
  out->tau_y = f[2];
  out->tau_z = f[3];
  out->rotor_sum = sum;
}

// Any other layout: the allocation A gives the squared speeds, each clamped as below, and the
// wrench is what the clamped rotors produce (B sq). No desaturation: a rotor at its limit simply
// stays there, as spec §2's mixer does.
template <class T>
QS_INLINE void MixAllocated(const PlantParams& pp, const PlantConsts& kc, T thrust, T tau_x, T tau_y, T tau_z,
                            LaneMix<T>* out) {
  using detmath::Clamp;
  using detmath::Splat;
  const double sq_max = pp.rotor_speed_max * pp.rotor_speed_max;
  const double sq_min = pp.rotor_speed_min * pp.rotor_speed_min;
  T sq[kMaxRotors];
  auto sat = detmath::Gt(thrust, INFINITY);  // all lanes false
  for (int i = 0; i < kc.num_rotors; ++i) {
    sq[i] = kc.alloc[i][0] * thrust + kc.alloc[i][1] * tau_x + kc.alloc[i][2] * tau_y + kc.alloc[i][3] * tau_z;
    sat = OrMask(sat, OrMask(detmath::Lt(sq[i], sq_min), detmath::Gt(sq[i], sq_max)));
    sq[i] = Clamp(sq[i], Splat<T>(sq_min), Splat<T>(sq_max));
    out->w[i] = detmath::Sqrt(sq[i]);
  }
  out->saturated = sat;
  AllocatedWrench<T>(kc, sq, out->w, out);
}

// Eq. 8 inverted for the squared rotor speeds, each clamped to [0, Omega_max^2]; the returned
// wrench is what the clamped rotors produce, so saturation acts on the plant.
template <class T>
QS_INLINE void MixLanes(const PlantParams& pp, const PlantConsts& kc, T thrust, T tau_x, T tau_y, T tau_z,
                        LaneMix<T>* out) {
  using detmath::Clamp;
  using detmath::Splat;
  if (!kc.spec_mixer) {
    MixAllocated<T>(pp, kc, thrust, tau_x, tau_y, tau_z, out);
    return;
  }
  const double b = pp.thrust_coeff, lb = pp.arm_m * pp.thrust_coeff, d = pp.drag_coeff;
  const T s = thrust * kc.inv_b, xr = tau_x * kc.inv_lb, yr = tau_y * kc.inv_lb, zr = tau_z * kc.inv_d;
  const T s13 = 0.5 * (s - zr), s24 = 0.5 * (s + zr);
  T sq[4] = {0.5 * (s13 - xr), 0.5 * (s24 - yr), 0.5 * (s13 + xr), 0.5 * (s24 + yr)};
  const double sq_max = pp.rotor_speed_max * pp.rotor_speed_max;
  const double sq_min = pp.rotor_speed_min * pp.rotor_speed_min;  // 0 by default: the same bits
  auto sat = OrMask(detmath::Lt(sq[0], sq_min), detmath::Gt(sq[0], sq_max));
  for (int i = 1; i < 4; ++i) sat = OrMask(sat, OrMask(detmath::Lt(sq[i], sq_min), detmath::Gt(sq[i], sq_max)));
  out->saturated = sat;
  for (int i = 0; i < 4; ++i) {
    sq[i] = Clamp(sq[i], Splat<T>(sq_min), Splat<T>(sq_max));
    out->w[i] = detmath::Sqrt(sq[i]);
  }
  out->thrust = b * (sq[0] + sq[1] + sq[2] + sq[3]);
  out->tau_x = lb * (sq[2] - sq[0]);
  out->tau_y = lb * (sq[3] - sq[1]);
  out->tau_z = d * (sq[1] + sq[3] - sq[0] - sq[2]);
  out->rotor_sum = out->w[1] + out->w[3] - out->w[0] - out->w[2];
}

// The rotors' first-order lag (PlantParams::motor_tau_*), one integration step at a time:
// Omega(t + dt) = Omega_cmd + (Omega(t) - Omega_cmd) exp(-dt / tau), the exact solution for a
// command held over the step, with tau_up while the rotor speeds up and tau_down while it slows.
// The plant flies each step on the speeds at the step's start. The decays are computed with the
// deterministic exp, so every worker has the same bits.
struct MotorConsts {
  MotorConsts(const PlantParams& pp, double dt)
      : on(pp.MotorLag()),
        decay_up(pp.motor_tau_up_s > 0 ? detmath::Exp(-dt / pp.motor_tau_up_s) : 0.0),
        decay_down(pp.motor_tau_down_s > 0 ? detmath::Exp(-dt / pp.motor_tau_down_s) : 0.0) {}
  bool on;
  double decay_up, decay_down;  // exp(-dt / tau); 0 for a rotor without lag in that direction
};

template <class T>
QS_INLINE void MotorStep(const MotorConsts& mc, int num_rotors, const T* command, T* w) {
  using detmath::Select;
  using detmath::Splat;
  for (int i = 0; i < num_rotors; ++i) {
    const T decay = Select(detmath::Gt(command[i], w[i]), Splat<T>(mc.decay_up), Splat<T>(mc.decay_down));
    w[i] = command[i] + (w[i] - command[i]) * decay;
  }
}

// Eq. 8 forward: the wrench that rotor speeds w produce (what the lagging rotors give the plant).
// `out->saturated` is left as it is: it is the mixer's verdict on the command.
template <class T>
QS_INLINE void RotorWrench(const PlantParams& pp, const PlantConsts& kc, const T* w, LaneMix<T>* out) {
  T sq[kMaxRotors];
  for (int i = 0; i < kc.num_rotors; ++i) {
    out->w[i] = w[i];
    sq[i] = w[i] * w[i];
  }
  if (!kc.spec_mixer) {
    AllocatedWrench<T>(kc, sq, w, out);
    return;
  }
  const double b = pp.thrust_coeff, lb = pp.arm_m * pp.thrust_coeff, d = pp.drag_coeff;
  out->thrust = b * (sq[0] + sq[1] + sq[2] + sq[3]);
  out->tau_x = lb * (sq[2] - sq[0]);
  out->tau_y = lb * (sq[3] - sq[1]);
  out->tau_z = d * (sq[1] + sq[3] - sq[0] - sq[2]);
  out->rotor_sum = w[1] + w[3] - w[0] - w[2];
}

}  // namespace quadsim::impl
