/* qc_eso.h: the second-order linear extended state observer (ESO [36], eq. (43)) of fmu_src/control/eso.py;
 * the estimator follows the C estimator contract of native/README.md. */
#ifndef QC_ESO_H
#define QC_ESO_H

#include "qc_eso_params.h"
#include "qc_model.h"

/* ESOEstimator: x2hat, Dw_hat; Phi, Gam cached for one h. */
typedef struct {
    qc_eso_params p;
    int has_x2hat;
    qc_real x2hat[3], dw_hat[3];
    qc_real h_cached, phi[4], gam[4];
} qc_eso_estimator;

/* discretize(w0, h): (Phi, Gam) row-major, s_{k+1} = Phi s_k + Gam u_k. */
void qc_eso_discretize(qc_real w0, qc_real h, qc_real phi[4], qc_real gam[4]);
void qc_eso_estimator_init(qc_eso_estimator *e, const qc_eso_params *p);
void qc_eso_estimator_retune(qc_eso_estimator *e, const qc_eso_params *p);
int qc_eso_estimator_lumped(qc_eso_estimator *e, const qc_real x2[3], qc_real out[3], qc_msg *err);
void qc_eso_estimator_advance(qc_eso_estimator *e, qc_real h, const qc_real r[3][3], const qc_real x2[3], const qc_real tau[3],
                              const qc_real e_omega[3]);
int qc_eso_estimator_check(const qc_eso_estimator *e, qc_msg *err);

#endif
