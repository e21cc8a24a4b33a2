/* qc_adaptive.h: the adaptive law with projection for theta = 1/J - 1 and the adaptive-only estimator [35]
 * (fmu_src/control/adaptive.py); the estimator follows the C estimator contract of native/README.md. */
#ifndef QC_ADAPTIVE_H
#define QC_ADAPTIVE_H

#include "qc_adaptive_params.h"
#include "qc_model.h"

/* AdaptiveLaw: theta_hat with the projection-bounded gradient law. */
typedef struct {
    qc_adaptive_params p;
    qc_real theta_hat[3];
} qc_adaptive_law;

void qc_adaptive_law_init(qc_adaptive_law *law, const qc_adaptive_params *p);
void qc_adaptive_law_retune(qc_adaptive_law *law, const qc_adaptive_params *p);
void qc_adaptive_law_advance(qc_adaptive_law *law, qc_real h, const qc_real r[3][3], const qc_real tau[3], const qc_real e_omega[3]);
/* A restored law: its parameters valid, theta_hat finite and inside [theta_min, theta_max]. */
int qc_adaptive_law_check(const qc_adaptive_law *law, qc_msg *err);

typedef struct {
    qc_adaptive_law law;
} qc_adaptive_only_estimator;

void qc_adaptive_only_estimator_init(qc_adaptive_only_estimator *e, const qc_adaptive_params *a);
void qc_adaptive_only_estimator_retune(qc_adaptive_only_estimator *e, const qc_adaptive_params *a);
int qc_adaptive_only_estimator_lumped(qc_adaptive_only_estimator *e, const qc_real x2[3], qc_real out[3], qc_msg *err);
void qc_adaptive_only_estimator_theta_hat(const qc_adaptive_only_estimator *e, qc_real th[3]);
void qc_adaptive_only_estimator_advance(qc_adaptive_only_estimator *e, qc_real h, const qc_real r[3][3], const qc_real x2[3],
                                        const qc_real tau[3], const qc_real e_omega[3]);
int qc_adaptive_only_estimator_check(const qc_adaptive_only_estimator *e, qc_msg *err);

#endif
