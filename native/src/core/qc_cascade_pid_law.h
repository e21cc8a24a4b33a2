/* qc_cascade_pid_law.h: the cascaded attitude P and rate PID controller of fmu_src/control/cascade_pid_law.py (PX4's
 * mc_att_control and mc_rate_control), a control law of its own (no estimator). */
#ifndef QC_CASCADE_PID_LAW_H
#define QC_CASCADE_PID_LAW_H

#include "qc_attitude.h"
#include "qc_butterworth.h"
#include "qc_cascade_attitude_gains.h"
#include "qc_cascade_rate_gains.h"
#include "qc_model.h"
#include "qc_torque_authority.h"

/* CascadePIDController: the gains, the D-term filter, the rate history, the integrator and the last step's outputs;
 * the filter's coefficients cached for one step size (h_cached = -1: none). */
typedef struct {
    qc_cascade_attitude_gains a;
    qc_cascade_rate_gains g;
    qc_torque_authority v;
    qc_lowpass3 rate_lpf;
    int has_prev;
    qc_real omega_prev[3], integral[3], tau[3], e_theta[3], rate_sp[3];
    qc_real h_cached, c[5];
} qc_cascade_pid_law;

/* The gains are validated by the caller. */
void qc_cascade_pid_law_init(qc_cascade_pid_law *c, const qc_cascade_attitude_gains *a, const qc_cascade_rate_gains *g,
                         const qc_torque_authority *v);
void qc_cascade_pid_law_retune(qc_cascade_pid_law *c, const qc_cascade_attitude_gains *a, const qc_cascade_rate_gains *g,
                           const qc_torque_authority *v);
/* One step t_k -> t_k + h over the inputs in (QC_LAW_*): c->tau and the diagnostics; QC_FAIL with the ControllerError
 * text. */
int qc_cascade_pid_law_step(qc_cascade_pid_law *c, double t_k, double h_k, const double *in, qc_msg *err);
/* PX4's attitude error e_q (exposed for the tests). */
void qc_cascade_attitude_error(const qc_real q[4], const qc_real qd[4], const qc_real r[3][3], const qc_real rd[3][3],
                               qc_real yaw_weight, qc_real e[3]);
/* out[QC_LAW_N_OUT]: tau, e_Theta, theta_hat = 0, the lumped estimate = 0, the rate set-point and the integrator. */
void qc_cascade_pid_law_outputs(const qc_cascade_pid_law *c, double *out);
/* A restored core: its gains valid and every value finite (QC_FAIL naming the first that is not). */
int qc_cascade_pid_law_check(const qc_cascade_pid_law *c, qc_msg *err);

#endif
