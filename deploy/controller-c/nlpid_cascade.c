/* The cascaded NLPID controller of spec §4 in C99; see nlpid_cascade.h. The order of the
 * operations is that of the simulator's impl::CascadeStep (services/quadsim/cascade.h), so that
 * the two differ only by the rounding of exp, pow, sin and cos.
 *
 * NaN containment. Every clamp below is max-then-min written with comparisons, and a comparison
 * with NaN is false, so a NaN lands on the lower bound: a NaN integrator update becomes
 * -integral_max (an infinite one becomes the bound of its sign), a NaN tilt setpoint becomes
 * -tilt_max (and counts as clamped), a NaN thrust becomes 0. With a finite clamp the integrators
 * therefore never hold NaN or infinity; PX4 instead discards a non-finite integrator update. With
 * integral_max = INFINITY a NaN update gives -INFINITY. The outputs of an update whose errors are
 * NaN are NaN (torques and u), and the caller's failsafe must catch them; this is what the
 * simulator does too, except that for alpha != 1 and a non-finite argument its |beta|^alpha is
 * finite where pow() here gives NaN or infinity. */
#include "nlpid_cascade.h"

#include <math.h>

/* min(max(x, lo), hi) with the simulator's comparisons (NaN -> lo). */
static double clamp(double x, double lo, double hi) {
  const double y = x > lo ? x : lo;
  return y < hi ? y : hi;
}

void nlpid_cascade_reset(nlpid_cascade_state *state) {
  int c;
  for (c = 0; c < NLPID_CASCADE_NUM_CHANNELS; ++c) state->integral[c] = state->u_prev[c] = 0.0;
  for (c = 0; c < 3; ++c) state->attitude_ref_rad[c] = 0.0;
  state->tilt_clamped = 0;
  for (c = 0; c < NLPID_CASCADE_NUM_CHANNELS; ++c) state->d_in[c] = state->d_out[c] = 0.0;
  state->d_primed = 0;
}

/* The D-term low-pass of channel c: y = a (x + x_prev) + b y_prev, a = K / (1 + K),
 * b = (1 - K) / (1 + K), K = tan(pi f_c dt) (the simulator's impl::LowPass). */
static double filter_rate(const nlpid_cascade_config *cfg, int c, double rate, nlpid_cascade_state *state) {
  double k, a, b, y;
  if (!(cfg->d_cutoff_hz > 0.0) || !(cfg->dt_s > 0.0)) return rate;
  if (!state->d_primed) state->d_in[c] = state->d_out[c] = rate;
  k = tan(3.14159265358979323846 * cfg->d_cutoff_hz * cfg->dt_s);
  a = k / (1.0 + k);
  b = (1.0 - k) / (1.0 + k);
  y = a * (rate + state->d_in[c]) + b * state->d_out[c];
  state->d_in[c] = rate;
  state->d_out[c] = y;
  return y;
}

/* Eq. 27 in its smooth form (spec §4): F(beta) = K(beta) |beta|^alpha sign(beta),
 * K(beta) = k1 + k2 / (1 + exp(mu beta^2)). The argument of exp is clamped to [-708, 709] so the
 * gain is finite for any mu; |beta|^alpha is |beta| exactly when alpha == 1 and 0 for
 * |beta| <= 1e-300, as in the simulator. */
double nlpid_term(double beta, double k1, double k2, double alpha, double mu) {
  const double a = fabs(beta);
  double gain = k1, mag;
  if (k2 != 0.0) gain = k1 + k2 / (1.0 + exp(clamp(mu * beta * beta, -708.0, 709.0)));
  if (alpha == 1.0) {
    mag = a;
  } else {
    mag = a <= 1e-300 ? 0.0 : pow(a, alpha);
  }
  return gain * copysign(mag, beta);
}

/* U_c = F_1(e) + F_2(e-dot) + F_3(int e) for channel c (eq. 27). */
static double nlpid_channel(const double *p, int c, double e, double e_dot, double e_int) {
  const double *q = p + NLPID_CASCADE_PARAMS_PER_CHANNEL * c;
  return nlpid_term(e, q[0], q[1], q[6], q[9]) + nlpid_term(e_dot, q[2], q[3], q[7], q[10]) +
         nlpid_term(e_int, q[4], q[5], q[8], q[11]);
}

/* int e += e dt, clamped to +-integral_max (spec §4). Conditional anti-windup holds the
 * integrator while the channel is saturated and e has the sign of the last output. */
static double integrate(const nlpid_cascade_config *cfg, int c, double integral, double e,
                        double u_prev, int saturated) {
  const double imax = cfg->integral_max[c];
  const double next = clamp(integral + e * cfg->dt_s, -imax, imax);
  if (cfg->anti_windup == NLPID_ANTI_WINDUP_CONDITIONAL && saturated && e * u_prev > 0.0) {
    return integral;
  }
  return next;
}

void nlpid_cascade_step(const double params[NLPID_CASCADE_NUM_PARAMS],
                        const nlpid_cascade_config *config, const nlpid_setpoint *setpoint,
                        const double measured[12], int rotor_saturated, nlpid_cascade_state *state,
                        nlpid_command *out) {
  const double *pos = measured, *vel = measured + 3, *eul = measured + 6, *w = measured + 9;
  const double inv_g = 1.0 / config->gravity_m_s2;
  const double tilt = config->tilt_max_rad;
  const double sphi = sin(eul[0]), cphi = cos(eul[0]);
  const double sth = sin(eul[1]), cth = cos(eul[1]);
  const double spsi = sin(eul[2]), cpsi = cos(eul[2]);
  const int model = config->feedforward == NLPID_FEEDFORWARD_MODEL;
  double acc[3], rate[3], theta_raw, phi_raw, inv_cth, tth;
  double acc_ff[3], dacc_ff[3] = {0, 0, 0}, ddacc_ff[3] = {0, 0, 0};
  double rate_ref[3] = {0, 0, 0}, att_acc_ff[3] = {0, 0, 0};
  int a, theta_clamped, phi_clamped;

  /* The feed-forward: the reference's acceleration, and with the model feed-forward the drag
   * that the reference meets, with the first two derivatives of that acceleration. */
  for (a = 0; a < 3; ++a) {
    acc_ff[a] = setpoint->acc_m_s2[a];
    if (model) {
      const double d = config->drag_per_mass[a];
      acc_ff[a] = setpoint->acc_m_s2[a] + d * setpoint->vel_m_s[a];
      dacc_ff[a] = setpoint->jerk_m_s3[a] + d * setpoint->acc_m_s2[a];
      ddacc_ff[a] = setpoint->snap_m_s4[a] + d * setpoint->jerk_m_s3[a];
    }
  }

  /* Outer loop, eq. 31 with the integral term: U = r'' + NLPID(e, e-dot, int e), a desired
   * acceleration. x and y saturate through the tilt clamp, z through the rotors. */
  for (a = 0; a < 3; ++a) {
    const double e = setpoint->pos_m[a] - pos[a];
    const int saturated = a < 2 ? state->tilt_clamped : rotor_saturated;
    state->integral[a] = integrate(config, a, state->integral[a], e, state->u_prev[a], saturated);
    out->error[a] = e;
    out->u[a] = nlpid_channel(params, a, e, filter_rate(config, a, setpoint->vel_m_s[a] - vel[a], state),
                              state->integral[a]);
    acc[a] = acc_ff[a] + out->u[a];
  }

  /* Attitude setpoints by small-angle inversion about the measured yaw, clamped to +-tilt_max;
   * thrust m (g + U_z) / (cos phi cos theta), never negative (spec §4). */
  theta_raw = (acc[0] * cpsi + acc[1] * spsi) * inv_g;
  phi_raw = (acc[0] * spsi - acc[1] * cpsi) * inv_g;
  state->attitude_ref_rad[1] = clamp(theta_raw, -tilt, tilt);
  state->attitude_ref_rad[0] = clamp(phi_raw, -tilt, tilt);
  state->attitude_ref_rad[2] = setpoint->yaw_rad;
  theta_clamped = state->attitude_ref_rad[1] != theta_raw;
  phi_clamped = state->attitude_ref_rad[0] != phi_raw;
  state->tilt_clamped = theta_clamped || phi_clamped;
  /* Model feed-forward: the tilt feed-forward's rate and acceleration (the inversion above
   * differentiated at the measured yaw, yaw-rate terms left out), none for a clamped tilt; the yaw
   * reference's own. */
  if (model) {
    if (!theta_clamped) {
      rate_ref[1] = (dacc_ff[0] * cpsi + dacc_ff[1] * spsi) * inv_g;
      att_acc_ff[1] = (ddacc_ff[0] * cpsi + ddacc_ff[1] * spsi) * inv_g;
    }
    if (!phi_clamped) {
      rate_ref[0] = (dacc_ff[0] * spsi - dacc_ff[1] * cpsi) * inv_g;
      att_acc_ff[0] = (ddacc_ff[0] * spsi - ddacc_ff[1] * cpsi) * inv_g;
    }
    rate_ref[2] = setpoint->yaw_rate_rad_s;
    att_acc_ff[2] = setpoint->yaw_acc_rad_s2;
  }
  out->thrust_N = config->mass_kg * (config->gravity_m_s2 + acc[2]) / (cphi * cth);
  if (!(out->thrust_N > 0.0)) out->thrust_N = 0.0;

  /* Inner loop: the derivative acts on the measured Euler rates eta-dot = T(eta) w_B; the
   * outputs are angular accelerations, so the torques are I U. */
  inv_cth = 1.0 / cth;
  tth = sth * inv_cth;
  rate[0] = w[0] + sphi * tth * w[1] + cphi * tth * w[2];
  rate[1] = cphi * w[1] - sphi * w[2];
  rate[2] = (sphi * w[1] + cphi * w[2]) * inv_cth;
  for (a = 0; a < 3; ++a) {
    const int c = 3 + a;
    const double e = state->attitude_ref_rad[a] - eul[a];
    state->integral[c] = integrate(config, c, state->integral[c], e, state->u_prev[c], rotor_saturated);
    out->error[c] = e;
    out->u[c] = nlpid_channel(params, c, e, filter_rate(config, c, rate_ref[a] - rate[a], state), state->integral[c]);
    out->torque_Nm[a] = config->inertia_kg_m2[a] * (model ? att_acc_ff[a] + out->u[c] : out->u[c]);
  }
  for (a = 0; a < NLPID_CASCADE_NUM_CHANNELS; ++a) state->u_prev[a] = out->u[a];
  state->d_primed = 1;
}
