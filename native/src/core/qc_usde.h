/* qc_usde.h: the USDE filter bank and the two estimators built on it (fmu_src/control/usde.py):
 * AdaptiveUSDEEstimator (the paper's method: the USDE (16) for G1 plus the adaptive law (5) for theta) and
 * LumpedUSDEEstimator (USDE-based control [18], eq. (42), theta_hat = 0). Each estimator follows the C
 * estimator contract of native/README.md: init, retune, lumped, (theta_hat,) advance, check. */
#ifndef QC_USDE_H
#define QC_USDE_H

#include "qc_adaptive.h"
#include "qc_model.h"
#include "qc_usde_params.h"

/* USDEFilters: x2_f (first-order hold, or zero-order hold with x2_hold = 0), tau_f and G2hat_f (zero-order
 * hold); a, c cached for one h. */
typedef struct {
    qc_usde_params p;
    int has_x2_f, has_x2_prev; /* Python's None */
    qc_real x2_f[3], x2_prev[3], h_prev;
    qc_real tau_f[3], g2_f[3];
    qc_real h_cached, a_cached, c_cached; /* h_cached = -1: none */
} qc_usde_filters;

void qc_usde_filters_init(qc_usde_filters *f, const qc_usde_params *p);
void qc_usde_filters_retune(qc_usde_filters *f, const qc_usde_params *p);
void qc_usde_filters_estimate(qc_usde_filters *f, const qc_real x2[3], qc_real out[3]);
void qc_usde_filters_advance(qc_usde_filters *f, qc_real h, const qc_real x2[3], const qc_real tau[3], const qc_real *g2);
int qc_usde_filters_check(const qc_usde_filters *f, qc_msg *err);

typedef struct {
    qc_usde_filters filters;
    qc_adaptive_law law;
} qc_adaptive_usde_estimator;

void qc_adaptive_usde_estimator_init(qc_adaptive_usde_estimator *e, const qc_usde_params *u, const qc_adaptive_params *a);
void qc_adaptive_usde_estimator_retune(qc_adaptive_usde_estimator *e, const qc_usde_params *u, const qc_adaptive_params *a);
int qc_adaptive_usde_estimator_lumped(qc_adaptive_usde_estimator *e, const qc_real x2[3], qc_real out[3], qc_msg *err);
void qc_adaptive_usde_estimator_theta_hat(const qc_adaptive_usde_estimator *e, qc_real th[3]);
/* The filters with G2hat = R diag(theta_hat) tau, then the adaptive law. */
void qc_adaptive_usde_estimator_advance(qc_adaptive_usde_estimator *e, qc_real h, const qc_real r[3][3], const qc_real x2[3],
                                        const qc_real tau[3], const qc_real e_omega[3]);
int qc_adaptive_usde_estimator_check(const qc_adaptive_usde_estimator *e, qc_msg *err);

typedef struct {
    qc_usde_filters filters;
} qc_lumped_usde_estimator;

void qc_lumped_usde_estimator_init(qc_lumped_usde_estimator *e, const qc_usde_params *u);
void qc_lumped_usde_estimator_retune(qc_lumped_usde_estimator *e, const qc_usde_params *u);
int qc_lumped_usde_estimator_lumped(qc_lumped_usde_estimator *e, const qc_real x2[3], qc_real out[3], qc_msg *err);
void qc_lumped_usde_estimator_advance(qc_lumped_usde_estimator *e, qc_real h, const qc_real r[3][3], const qc_real x2[3],
                                      const qc_real tau[3], const qc_real e_omega[3]);
int qc_lumped_usde_estimator_check(const qc_lumped_usde_estimator *e, qc_msg *err);

#endif
