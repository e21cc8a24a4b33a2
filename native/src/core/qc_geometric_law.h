/* qc_geometric_law.h: the geometric tracking controller on SO(3) of fmu_src/control/geometric_law.py (Lee, Leok and
 * McClamroch 2010), a control law of its own (no estimator, no state beyond its outputs). */
#ifndef QC_GEOMETRIC_LAW_H
#define QC_GEOMETRIC_LAW_H

#include "qc_attitude.h"
#include "qc_geometric_gains.h"
#include "qc_model.h"
#include "qc_nominal_inertia.h"

typedef struct {
    qc_geometric_gains g;
    qc_nominal_inertia j;
    qc_real tau[3], e_theta[3], e_R[3], e_Omega[3];
} qc_geometric_law;

/* out[QC_LAW_N_OUT]: tau, e_Theta, theta_hat = 0, the lumped estimate = 0, e_R and e_Omega. */
void qc_geometric_law_outputs(const qc_geometric_law *c, double *out);
/* The groups are validated by the caller (NominalInertia's validate is in qc_indi_law.c). */
void qc_geometric_law_init(qc_geometric_law *c, const qc_geometric_gains *g, const qc_nominal_inertia *j);
void qc_geometric_law_retune(qc_geometric_law *c, const qc_geometric_gains *g, const qc_nominal_inertia *j);
int qc_geometric_law_step(qc_geometric_law *c, double t_k, double h_k, const double *in, qc_msg *err);
int qc_geometric_law_check(const qc_geometric_law *c, qc_msg *err);

#endif
