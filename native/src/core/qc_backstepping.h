/* qc_backstepping.h: the backstepping attitude controller (paper eqs. (24)-(29)) over an estimator
 * (fmu_src/control/backstepping.py): the control law shared by the five controllers. */
#ifndef QC_BACKSTEPPING_H
#define QC_BACKSTEPPING_H

#include "qc_estimator.h"
#include "qc_model.h"

typedef struct { /* BacksteppingGains (paper Table 1) */
    double k_Theta, k_Omega, cond_max;
} qc_gains;

/* BacksteppingController: the gains, the estimator, and what the last step produced. */
typedef struct {
    qc_gains g;
    double tau[3], e_theta[3], lumped_hat[3];
    double theta_used[3]; /* the theta_hat that produced tau (diagnostic) */
    qc_estimator est;
} qc_backstepping;

/* BacksteppingGains.validate(): QC_FAIL with its ValueError text. */
int qc_gains_validate(const qc_gains *g, qc_msg *err);
/* ControllerKind.build: the estimator's groups validated (in constructor order), then the gains. */
int qc_backstepping_init(qc_backstepping *c, const qc_gains *g, qc_estimator_kind kind, const qc_estimator_params *p,
                         qc_msg *err);
/* ControllerKind.retune: the gains, then the groups validated; then taken (the core is unchanged on failure). */
int qc_backstepping_retune(qc_backstepping *c, const qc_gains *g, const qc_estimator_params *p, qc_msg *err);
/* BacksteppingController.step: tau_k from the measurements at t_k, then the estimator advanced to t_k + h.
 * QC_FAIL with the ControllerError (or math error) text; the outputs of the last step stay. */
int qc_backstepping_step(qc_backstepping *c, double t, double h, const double theta[3], const double omega[3],
                         const double ref[3], const double dref[3], const double ddref[3], qc_msg *err);

#endif
