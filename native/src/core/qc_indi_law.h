/* qc_indi_law.h: the incremental nonlinear dynamic inversion controller of fmu_src/control/indi_law.py (Smeur, Chu and
 * de Croon 2016), a control law of its own (no estimator). */
#ifndef QC_INDI_LAW_H
#define QC_INDI_LAW_H

#include "qc_actuator_feedback.h"
#include "qc_attitude.h"
#include "qc_butterworth.h"
#include "qc_indi_gains.h"
#include "qc_model.h"
#include "qc_nominal_inertia.h"

/* INDIController: the gains, the two filters (rate, torque) and the last step's outputs; the filters' coefficients
 * cached for one step size (h_cached = -1: none). */
typedef struct {
    qc_indi_gains g;
    qc_nominal_inertia j;
    int applied; /* tau_source = 1 */
    qc_lowpass3 rate_lpf, tau_lpf;
    qc_real tau[3], e_theta[3], alpha_f[3], nu[3];
    qc_real h_cached, c[5];
} qc_indi_law;

/* The groups are validated by the caller. */
void qc_indi_law_init(qc_indi_law *c, const qc_indi_gains *g, const qc_nominal_inertia *j, const qc_actuator_feedback *f);
void qc_indi_law_retune(qc_indi_law *c, const qc_indi_gains *g, const qc_nominal_inertia *j);
/* out[QC_LAW_N_OUT]: tau, e_Theta, theta_hat = 0, the lumped estimate = 0, alpha_f and nu. */
void qc_indi_law_outputs(const qc_indi_law *c, double *out);
/* One step at t_k over the inputs in (QC_LAW_*: the 15 standard, then the law's own, the applied torque, read with
 * tau_source = 1): c->tau and the
 * diagnostics; QC_FAIL with the ControllerError text. */
int qc_indi_law_step(qc_indi_law *c, double t_k, double h_k, const double *in, qc_msg *err);
/* Nothing waits for the next step's own inputs: the applied torque of the last step is read at the step that needs it. */
void qc_indi_law_catch_up(qc_indi_law *c, const double *extra);
int qc_indi_law_check(const qc_indi_law *c, qc_msg *err);

#endif
