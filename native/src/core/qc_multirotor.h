/* qc_multirotor.h: the multirotor attitude plant of the realistic loop (plant_models/multirotor.py): the rigid body on
 * its attitude stand in quaternions, four rotors with first-order motors, the paper's inertia switch and disturbance. */
#ifndef QC_MULTIROTOR_H
#define QC_MULTIROTOR_H

#include "qc_model.h"
#include "qc_multirotor_params.h" /* MultirotorParams (generated): one member per field */
#include "qc_rotors.h"

#define QC_MULTIROTOR_N_IN 4   /* w_cmd_1 .. 4 */
#define QC_MULTIROTOR_N_OUT 27 /* the outputs of outputs_now() */

/* MultirotorCore: x = (q_w, q_x, q_y, q_z, p, q, r) and the rotor speeds w at time t, the unwrapped yaw, the cached
 * D(t) and motor factors (for the substep e_h: exp(-e_h / (2 tau_m)), exp(-e_h / tau_m)). */
typedef struct {
    qc_multirotor_params p;
    qc_rotors_geometry g;
    double t;
    double x[7];
    double w[4];
    double rp[2], yaw; /* the quaternion's roll and pitch, and its unwrapped yaw (computed once a step) */
    double d_t, d[3]; /* the time of the cached D (NaN: none yet) and its value */
    double e_h, e[2]; /* the substep of the cached motor factors (-1: none yet) */
} qc_multirotor;

/* start(params, t0): MultirotorCore(params) then reset(t0) (validates; QC_FAIL with the ValueError or MultirotorError
 * text). */
int qc_multirotor_init(qc_multirotor *c, const qc_multirotor_params *p, double t0, qc_msg *err);
/* MultirotorCore.advance: t -> t + h with the speed commands in[4] held; the outputs into out[27]. QC_FAIL (core
 * unchanged) with the MultirotorError text. */
int qc_multirotor_step(qc_multirotor *c, double t, double h, const double *in, double *out, qc_msg *err);
/* outputs_now: roll, pitch, yaw, p, q, r, the quaternion, the rotor speeds, (thrust, tau_rotor), J, theta_true, D. */
void qc_multirotor_outputs(qc_multirotor *c, double *out);
/* euler(): roll, pitch and the unwrapped yaw at the core's time. */
void qc_multirotor_euler(const qc_multirotor *c, double e[3]);
/* rotor_output(): (thrust, tau_x, tau_y, tau_z) the rotors apply at the core's time. */
void qc_multirotor_rotor_output(const qc_multirotor *c, double out[4]);
/* inertia_now, theta_true_now, disturbance_now. */
void qc_multirotor_inertia(const qc_multirotor *c, double jj[3]);
void qc_multirotor_theta_true(const qc_multirotor *c, double th[3]);
void qc_multirotor_disturbance_now(qc_multirotor *c, double d[3]);
/* A restored core is one this plant can run: valid parameters, the geometry they give, a finite state. */
int qc_multirotor_check(const qc_multirotor *c, qc_msg *err);

#endif
