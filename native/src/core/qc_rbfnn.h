/* qc_rbfnn.h: the RBF neural-network estimator (RBFNN [37], eqs. (44)-(45)) of fmu_src/control/rbfnn.py;
 * it follows the C estimator contract of native/README.md. */
#ifndef QC_RBFNN_H
#define QC_RBFNN_H

#include "qc_model.h"
#include "qc_rbf_params.h"

#define QC_RBF_NODES QC_RBF_PARAMS_C_TAU_N

/* RBFNNEstimator: the weights, the previous torque and the last basis values. zeta_j is a pure function
 * of the centre j, so nodes with the same centre (all nine in the paper) share one evaluation:
 * first[j] is the first node with centre j's bits. */
typedef struct {
    qc_rbf_params p;
    int first[QC_RBF_NODES];
    qc_real w[3][QC_RBF_NODES];
    qc_real tau_prev[3];
    qc_real zeta[3][QC_RBF_NODES];
} qc_rbfnn_estimator;

void qc_rbfnn_estimator_init(qc_rbfnn_estimator *n, const qc_rbf_params *p);
void qc_rbfnn_estimator_retune(qc_rbfnn_estimator *n, const qc_rbf_params *p);
/* QC_FAIL with Python's OverflowError text when a squared distance overflows. */
int qc_rbfnn_estimator_lumped(qc_rbfnn_estimator *n, const qc_real x2[3], qc_real out[3], qc_msg *err);
void qc_rbfnn_estimator_advance(qc_rbfnn_estimator *n, qc_real h, const qc_real r[3][3], const qc_real x2[3],
                                const qc_real tau[3], const qc_real e_omega[3]);
/* A restored state: first[] a table of earlier nodes with the same centre bits, every value finite. */
int qc_rbfnn_estimator_check(const qc_rbfnn_estimator *n, qc_msg *err);

#endif
