/* qc_controller_model.c: the controller slave of fmu_src/controller_slave.py for any of the five
 * estimators: parameters from the variable array into qc_gains / qc_estimator_params, the inputs into
 * qc_backstepping_step, its results into the outputs. */
#include "qc_controller_model.h"

#include <string.h>

/* ControllerKind.split: the gains and every group the layout has (the others stay zero, unused). */
static void read_params(const qc_controller_layout *lay, const double *v, qc_gains *g, qc_estimator_params *p)
{
    memset(p, 0, sizeof *p);
    g->k_Theta = v[lay->gains[0]], g->k_Omega = v[lay->gains[1]], g->cond_max = v[lay->gains[2]];
    if (lay->usde[0] >= 0)
        p->usde.k = v[lay->usde[0]], p->usde.x2_hold = v[lay->usde[1]];
    if (lay->adaptive[0] >= 0) {
        const int *a = lay->adaptive;
        p->adaptive.Gamma = v[a[0]];
        for (int i = 0; i < 3; i++) {
            p->adaptive.theta_hat0[i] = v[a[1 + i]];
            p->adaptive.theta_min[i] = v[a[4 + i]];
            p->adaptive.theta_max[i] = v[a[7 + i]];
        }
    }
    if (lay->eso[0] >= 0)
        p->eso.omega0 = v[lay->eso[0]];
    if (lay->rbf[0] >= 0) {
        const int *b = lay->rbf;
        p->rbf.Gamma_w = v[b[0]], p->rbf.sigma_w = v[b[1]], p->rbf.b_rbf = v[b[2]];
        for (int j = 0; j < QC_RBF_NODES; j++) {
            p->rbf.c_tau[j] = v[b[3 + j]];
            p->rbf.c_x2[j] = v[b[3 + QC_RBF_NODES + j]];
        }
    }
}

int qc_controller_init(const qc_controller_layout *lay, void *core, const double *v, qc_msg *err)
{
    qc_gains g;
    qc_estimator_params p;
    read_params(lay, v, &g, &p);
    return qc_backstepping_init(core, &g, lay->kind, &p, err);
}

int qc_controller_retune(const qc_controller_layout *lay, void *core, const double *v, qc_msg *err)
{
    qc_gains g;
    qc_estimator_params p;
    read_params(lay, v, &g, &p);
    return qc_backstepping_retune(core, &g, &p, err);
}

/* Outputs in declaration order: tau, e_Theta, theta_hat (used), G1_hat. */
void qc_controller_publish(const qc_controller_layout *lay, void *core, double *v)
{
    const qc_backstepping *c = core;
    const int *o = lay->out;
    for (int i = 0; i < 3; i++) {
        v[o[i]] = c->tau[i];
        v[o[3 + i]] = c->e_theta[i];
        v[o[6 + i]] = c->theta_used[i];
        v[o[9 + i]] = c->lumped_hat[i];
    }
}

int qc_controller_step(const qc_controller_layout *lay, void *core, double *v, double t, double h, qc_msg *err)
{
    const int *in = lay->in;
    double u[15];
    for (int i = 0; i < 15; i++)
        u[i] = v[in[i]];
    if (qc_backstepping_step(core, t, h, u, u + 3, u + 6, u + 9, u + 12, err) != QC_OK)
        return QC_FAIL;
    qc_controller_publish(lay, core, v);
    return QC_OK;
}
