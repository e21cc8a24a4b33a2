/* qc_estimator.h: the estimator contract shared by every controller (fmu_src/control/estimator.py):
 * one lumped estimate, an optional theta_hat, one update. Each controller is the backstepping law
 * (qc_backstepping) plus one of five estimators, held here in one tagged union of plain data:
 *
 * - lumped(x2) is the lumped term the control law subtracts at t_k (G1_hat for the adaptive-USDE
 *   controller, Dw_hat = (G1 + G2)_hat for the lumped comparators, zeros for adaptive-only), from its
 *   state at t_k and the measurement x2_k only;
 * - theta_hat is its estimate of 1/J - 1 (zeros when it does not estimate it) and uses_theta says
 *   whether the control law must solve the algebraic loop with it;
 * - advance(h, R, x2, tau, e_Omega) moves its state from t_k to t_k + h using the values at t_k;
 * - retune takes new (validated) parameters between steps.
 *
 * Parameters: qc_estimator_params holds every group; an estimator reads the groups it has
 * (controllers.py: AdaptiveUSDE = USDE + adaptive, Adaptive = adaptive, USDE = USDE, ESO, RBFNN).
 */
#ifndef QC_ESTIMATOR_H
#define QC_ESTIMATOR_H

#include "qc_model.h"

#define QC_RBF_NODES 9

typedef enum {
    QC_EST_ADAPTIVE_USDE = 0, /* usde.py AdaptiveUSDEEstimator: USDE (16) for G1 + adaptive law (5) */
    QC_EST_ADAPTIVE = 1,      /* adaptive.py AdaptiveOnlyEstimator [35] */
    QC_EST_USDE = 2,          /* usde.py LumpedUSDEEstimator [18], eq. (42) */
    QC_EST_ESO = 3,           /* eso.py ESOEstimator [36], eq. (43) */
    QC_EST_RBFNN = 4,         /* rbfnn.py RBFNNEstimator [37], eqs. (44)-(45) */
} qc_estimator_kind;

typedef struct {
    double k;       /* USDEParams */
    double x2_hold; /* 1 first-order hold of x2 (default), 0 zero-order hold (c = 0) */
} qc_usde_params;

typedef struct { /* AdaptiveParams, per axis x, y, z */
    double Gamma;
    double theta_hat0[3], theta_min[3], theta_max[3];
} qc_adaptive_params;

typedef struct {
    double omega0; /* ESOParams */
} qc_eso_params;

typedef struct { /* RBFParams */
    double Gamma_w, sigma_w, b_rbf;
    double c_tau[QC_RBF_NODES], c_x2[QC_RBF_NODES];
} qc_rbf_params;

typedef struct {
    qc_usde_params usde;
    qc_adaptive_params adaptive;
    qc_eso_params eso;
    qc_rbf_params rbf;
} qc_estimator_params;

/* USDEFilters: x2_f (first-order hold, or zero-order hold with x2_hold = 0), tau_f and G2hat_f (zero-order hold); a, c cached for one h. */
typedef struct {
    qc_usde_params p;
    int has_x2_f, has_x2_prev; /* Python's None */
    double x2_f[3], x2_prev[3], h_prev;
    double tau_f[3], g2_f[3];
    double h_cached, a_cached, c_cached; /* h_cached = -1: none */
} qc_usde_filters;

/* AdaptiveLaw: theta_hat with the projection-bounded gradient law. */
typedef struct {
    qc_adaptive_params p;
    double theta_hat[3];
} qc_adaptive_law;

/* ESOEstimator: x2hat, Dw_hat; Phi, Gam cached for one h. */
typedef struct {
    qc_eso_params p;
    int has_x2hat;
    double x2hat[3], dw_hat[3];
    double h_cached, phi[4], gam[4];
} qc_eso;

/* RBFNNEstimator: the weights, the previous torque and the last basis values. zeta_j is a pure function
 * of the centre j, so nodes with the same centre (all nine in the paper) share one evaluation:
 * first[j] is the first node with centre j's bits. */
typedef struct {
    qc_rbf_params p;
    int first[QC_RBF_NODES];
    double w[3][QC_RBF_NODES];
    double tau_prev[3];
    double zeta[3][QC_RBF_NODES];
} qc_rbfnn;

typedef struct {
    qc_estimator_kind kind;
    union {
        struct {
            qc_usde_filters filters;
            qc_adaptive_law law;
        } adaptive_usde;
        qc_adaptive_law adaptive;
        qc_usde_filters usde;
        qc_eso eso;
        qc_rbfnn rbfnn;
    } u;
} qc_estimator;

/* Validation of each parameter group (the Params.validate() of each): QC_FAIL with the ValueError text. */
int qc_usde_validate(const qc_usde_params *p, qc_msg *err);
int qc_adaptive_validate(const qc_adaptive_params *p, qc_msg *err);
int qc_eso_validate(const qc_eso_params *p, qc_msg *err);
int qc_rbf_validate(const qc_rbf_params *p, qc_msg *err);

/* qc_usde.c */
void qc_usde_filters_init(qc_usde_filters *f, const qc_usde_params *p);
void qc_usde_filters_retune(qc_usde_filters *f, const qc_usde_params *p);
void qc_usde_filters_estimate(qc_usde_filters *f, const double x2[3], double out[3]);
void qc_usde_filters_advance(qc_usde_filters *f, double h, const double x2[3], const double tau[3], const double *g2);
/* AdaptiveUSDEEstimator.advance: the filters with G2hat = R diag(theta_hat) tau, then the adaptive law. */
void qc_adaptive_usde_advance(qc_usde_filters *f, qc_adaptive_law *law, double h, const double r[3][3],
                              const double x2[3], const double tau[3], const double e_omega[3]);
/* qc_adaptive.c */
void qc_adaptive_law_init(qc_adaptive_law *law, const qc_adaptive_params *p);
void qc_adaptive_law_retune(qc_adaptive_law *law, const qc_adaptive_params *p);
void qc_adaptive_law_advance(qc_adaptive_law *law, double h, const double r[3][3], const double tau[3],
                             const double e_omega[3]);
/* qc_eso.c */
void qc_eso_discretize(double w0, double h, double phi[4], double gam[4]);
void qc_eso_init(qc_eso *e, const qc_eso_params *p);
void qc_eso_retune(qc_eso *e, const qc_eso_params *p);
void qc_eso_lumped(qc_eso *e, const double x2[3], double out[3]);
void qc_eso_advance(qc_eso *e, double h, const double x2[3], const double tau[3]);
/* qc_rbfnn.c; lumped: QC_FAIL with Python's OverflowError text when a squared distance overflows */
void qc_rbfnn_init(qc_rbfnn *n, const qc_rbf_params *p);
void qc_rbfnn_retune(qc_rbfnn *n, const qc_rbf_params *p);
int qc_rbfnn_lumped(qc_rbfnn *n, const double x2[3], double out[3], qc_msg *err);
void qc_rbfnn_advance(qc_rbfnn *n, double h, const double tau[3], const double e_omega[3]);

/* The estimator of a kind (qc_estimator.c): validate its groups in constructor order, build, retune
 * (all groups validated first: unchanged on failure), and the four operations of the contract. */
int qc_estimator_validate(qc_estimator_kind kind, const qc_estimator_params *p, qc_msg *err);
int qc_estimator_init(qc_estimator *e, qc_estimator_kind kind, const qc_estimator_params *p, qc_msg *err);
void qc_estimator_retune(qc_estimator *e, const qc_estimator_params *p);
int qc_estimator_uses_theta(const qc_estimator *e);
void qc_estimator_theta_hat(const qc_estimator *e, double th[3]);
int qc_estimator_lumped(qc_estimator *e, const double x2[3], double out[3], qc_msg *err);
void qc_estimator_advance(qc_estimator *e, double h, const double r[3][3], const double x2[3], const double tau[3],
                          const double e_omega[3]);

#endif
