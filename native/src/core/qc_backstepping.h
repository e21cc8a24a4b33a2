/* qc_backstepping.h: the backstepping attitude controller (paper eqs. (24)-(29)) of
 * fmu_src/control/backstepping.py: the control law shared by every controller.
 *
 * A controller is this law plus one estimator. The law does not know the estimator: a step is split in
 * two around it, and the controller code generated from the registry (qc_ctrl_<key>.c, written by
 * quadcosim/fmus/native/codegen.py) calls, in Python's order,
 *
 *     <estimator>_advance      (tau_source = 1 only) the update of the last step, with the torque applied over it
 *     qc_backstepping_begin    x2 = R(Theta) Omega, e_Theta, e_Omega and v from the inputs
 *     <estimator>_lumped       the lumped estimate at t_k from x2_k
 *     <estimator>_theta_hat    (estimators that identify theta only)
 *     qc_backstepping_finish   tau_k = solution of (29), checked, stored
 *     <estimator>_advance      the estimator to t_k + h with x2_k, tau_k, e_Omega_k (tau_source = 0), or
 *                              qc_backstepping_defer: kept until the applied torque of the step is known
 *
 * tau_source (TorqueFeed): 0, the estimator is fed the commanded tau_k (the paper's assumption); 1, the torque
 * an actuator applied over [t_k-1, t_k] (inputs tau_applied_*), known only at step k, so the update of step k-1
 * runs at the start of step k (or before a retune), with x2_k-1 and e_Omega_k-1 kept from then.
 */
#ifndef QC_BACKSTEPPING_H
#define QC_BACKSTEPPING_H

#include "qc_backstepping_gains.h"
#include "qc_model.h"
#include "qc_torque_feed.h"

/* BacksteppingController without its estimator: the gains and what the last step produced. */
typedef struct {
    qc_backstepping_gains g;
    qc_real tau[3], e_theta[3], lumped_hat[3];
    qc_real theta_used[3]; /* the theta_hat that produced tau (diagnostic) */
    int applied;          /* tau_source = 1 */
    int has_pending;      /* an update of the last step waits for its applied torque (Python's pending) */
    qc_real pending_h, pending_r[3][3], pending_x2[3], pending_e_om[3];
} qc_backstepping;

/* The quantities of one step at t_k that the estimator and the law share. */
typedef struct {
    qc_real r[3][3];  /* R(Theta_k), eq. (2) */
    qc_real x2[3];    /* x2 = R(Theta) Omega */
    qc_real e_th[3];  /* e_Theta, (24) */
    qc_real e_om[3];  /* e_Omega = x2 - xbar2, (25) */
    qc_real v[3];     /* v of (29) before the lumped estimate is subtracted */
} qc_backstepping_point;

/* The inputs of a step, in the controllers' input order: Theta, Omega, Theta_d, dTheta_d, ddTheta_d, and the torque
 * applied over the last step (read only with tau_source = 1). */
enum { QC_BS_THETA = 0, QC_BS_OMEGA = 3, QC_BS_REF = 6, QC_BS_DREF = 9, QC_BS_DDREF = 12, QC_BS_APPLIED = 15, QC_BS_N_IN = 18 };
/* The outputs of a step, in the controllers' output order: tau, e_Theta, theta_hat (used), the lumped estimate. */
enum { QC_BS_TAU = 0, QC_BS_E_THETA = 3, QC_BS_THETA_HAT = 6, QC_BS_LUMPED = 9, QC_BS_N_OUT = 12 };

/* BacksteppingController.__init__ after the estimator is built: the gains and the feed (validated by the caller) and
 * theta_used = the estimator's theta_hat. */
void qc_backstepping_init(qc_backstepping *c, const qc_backstepping_gains *g, const qc_torque_feed *f, const qc_real theta_hat[3]);
/* BacksteppingController.retune: the gains (validated by the caller). */
void qc_backstepping_retune(qc_backstepping *c, const qc_backstepping_gains *g);
/* The first half of BacksteppingController.step: everything the estimate does not enter. */
void qc_backstepping_begin(const qc_backstepping *c, const double in[QC_BS_N_IN], qc_backstepping_point *pt);
/* The second half: tau from v - lumped (solving (I + R diag(theta_hat)) tau = v - lumped when uses_theta),
 * refused when not finite; then stored with e_Theta, the lumped estimate and theta_hat. QC_FAIL with the
 * ControllerError text (the core unchanged). */
int qc_backstepping_finish(qc_backstepping *c, qc_real t, const qc_backstepping_point *pt, const qc_real lumped[3],
                           const qc_real theta_hat[3], int uses_theta, qc_msg *err);
/* After finish: keep the update of this step (h, R, x2, e_Omega) for the next (tau_source = 1). */
void qc_backstepping_defer(qc_backstepping *c, qc_real h, const qc_backstepping_point *pt);
/* A restored core: the gains valid, the stored values finite (QC_FAIL naming the first that is not). */
int qc_backstepping_check(const qc_backstepping *c, qc_msg *err);

#endif
