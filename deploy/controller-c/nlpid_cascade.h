/* A reference implementation in C99 of the cascaded NLPID controller of spec §4 (the paper's
 * eq. 27 per channel, eq. 31 for the outer loop), written to be ported to a flight controller.
 *
 * One call of nlpid_cascade_step is one control update: (parameters, configuration, setpoint,
 * measured state, controller state) -> (thrust, torques). It uses <math.h> only, keeps no global
 * or static state and allocates nothing; everything that persists between updates lives in the
 * caller's nlpid_cascade_state. Its arithmetic follows the simulator's controller
 * (quadsim::ControllerStep in services/quadsim/controller.h) operation for operation, so on the
 * same inputs the two agree to rounding (the simulator has its own exp, sin and cos; this file
 * uses the C library's). tests/unit/controller_c checks that on recorded simulations.
 *
 * Units: SI, z up. Measured state (spec §1): position p_W [m] (0-2), velocity v_W [m/s] (3-5),
 * Euler angles phi, theta, psi [rad] (6-8), body rates w_B [rad/s] (9-11). */
#ifndef NLPID_CASCADE_H_
#define NLPID_CASCADE_H_

#ifdef __cplusplus
extern "C" {
#endif

#define NLPID_CASCADE_NUM_CHANNELS 6 /* x, y, z, phi, theta, psi */
#define NLPID_CASCADE_PARAMS_PER_CHANNEL 12
#define NLPID_CASCADE_NUM_PARAMS 72

/* The parameter vector is channel-major (spec §8): channel c occupies p[12 c .. 12 c + 11] as
 * K11 K12 K21 K22 K31 K32 alpha1 alpha2 alpha3 mu1 mu2 mu3, term 1 acting on the error e, term 2
 * on its rate, term 3 on its integral. (An exported header's nlpid_channel_params array has the
 * same order.) */
enum {
  NLPID_CASCADE_CH_X = 0,
  NLPID_CASCADE_CH_Y = 1,
  NLPID_CASCADE_CH_Z = 2,
  NLPID_CASCADE_CH_PHI = 3,
  NLPID_CASCADE_CH_THETA = 4,
  NLPID_CASCADE_CH_PSI = 5
};

typedef enum {
  /* |int e| <= integral_max, always integrating (spec §4). */
  NLPID_ANTI_WINDUP_CLAMP = 0,
  /* Also hold a channel's integrator while its actuator is saturated and the error has the sign
   * of the channel's last output: the tilt clamp for x and y, the rotors for z, phi, theta, psi. */
  NLPID_ANTI_WINDUP_CONDITIONAL = 1
} nlpid_anti_windup;

typedef enum {
  /* U = r'' + NLPID (eq. 31 as spec §4 reads it); the inner loop's rate reference is 0. */
  NLPID_FEEDFORWARD_REFERENCE = 0,
  /* Also the drag at the reference's speed (U gets drag_per_mass v_ref), and as the inner loop's
   * references the rate and acceleration of the tilt that this feed-forward asks for (from the
   * reference's jerk and snap) and of the yaw reference. */
  NLPID_FEEDFORWARD_MODEL = 1
} nlpid_feedforward;

typedef struct {
  double mass_kg;
  double gravity_m_s2;
  double inertia_kg_m2[3]; /* Ixx, Iyy, Izz: torques are I times the inner loop's output */
  double tilt_max_rad;     /* clamp on phi_ref and theta_ref (default 0.5) */
  /* Per channel; 0 disables the integral, INFINITY disables the clamp (default 10). */
  double integral_max[NLPID_CASCADE_NUM_CHANNELS];
  double dt_s; /* control period: the integrators' step (0 leaves them unchanged) */
  nlpid_anti_windup anti_windup;
  nlpid_feedforward feedforward;
  double drag_per_mass[3]; /* A / m per axis [1/s]: read by NLPID_FEEDFORWARD_MODEL only */
  /* -3 dB cut-off [Hz] of the first-order low-pass on every channel's error rate (the D term's
   * input), bilinear with the cut-off pre-warped to the control period dt_s; 0: no filter. */
  double d_cutoff_hz;
} nlpid_cascade_config;

typedef struct {
  double pos_m[3];
  double vel_m_s[3];
  double acc_m_s2[3]; /* feed-forward; zero for a step */
  double yaw_rad;
  /* Read by NLPID_FEEDFORWARD_MODEL only (zero for steps, ramps and waypoints). */
  double jerk_m_s3[3];
  double snap_m_s4[3];
  double yaw_rate_rad_s;
  double yaw_acc_rad_s2;
} nlpid_setpoint;

/* What persists between updates. nlpid_cascade_reset gives the state at rest. */
typedef struct {
  double integral[NLPID_CASCADE_NUM_CHANNELS]; /* int e per channel */
  double attitude_ref_rad[3];                  /* phi_ref, theta_ref, psi_ref of the last update */
  double u_prev[NLPID_CASCADE_NUM_CHANNELS];   /* the last NLPID outputs (conditional anti-windup) */
  int tilt_clamped; /* a tilt setpoint was clamped at the last update (conditional anti-windup) */
  double d_in[NLPID_CASCADE_NUM_CHANNELS], d_out[NLPID_CASCADE_NUM_CHANNELS]; /* D-term low-pass */
  int d_primed; /* the D-term low-pass has had its first sample (it starts at it) */
} nlpid_cascade_state;

typedef struct {
  double thrust_N;    /* requested collective thrust, before the mixer; never negative */
  double torque_Nm[3]; /* requested body torques */
  /* NLPID outputs: desired accelerations [m/s^2] (x, y, z, without the feed-forward) and angular
   * accelerations [rad/s^2] (phi, theta, psi). */
  double u[NLPID_CASCADE_NUM_CHANNELS];
  double error[NLPID_CASCADE_NUM_CHANNELS]; /* e per channel, as integrated */
} nlpid_command;

void nlpid_cascade_reset(nlpid_cascade_state *state);

/* One NLPID term of eq. 27: (k1 + k2 / (1 + exp(mu beta^2))) |beta|^alpha sign(beta). */
double nlpid_term(double beta, double k1, double k2, double alpha, double mu);

/* One control update (spec §4). `rotor_saturated` is the mixer's flag for the command of the
 * previous update (any rotor speed clamped); only conditional anti-windup reads it. */
void nlpid_cascade_step(const double params[NLPID_CASCADE_NUM_PARAMS],
                        const nlpid_cascade_config *config, const nlpid_setpoint *setpoint,
                        const double measured[12], int rotor_saturated, nlpid_cascade_state *state,
                        nlpid_command *out);

#ifdef __cplusplus
}
#endif

#endif /* NLPID_CASCADE_H_ */
