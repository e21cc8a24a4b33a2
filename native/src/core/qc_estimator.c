/* qc_estimator.c: the five estimators behind one contract (qc_estimator.h, fmu_src/control/estimator.py),
 * and which parameter groups each has, in its constructor's order (fmu_src/control/controllers.py). */
#include <string.h>

#include "qc_estimator.h"

static const double ZERO3[3] = {0.0, 0.0, 0.0};

int qc_estimator_validate(qc_estimator_kind kind, const qc_estimator_params *p, qc_msg *err)
{
    switch (kind) {
    case QC_EST_ADAPTIVE_USDE:
        return qc_usde_validate(&p->usde, err) != QC_OK ? QC_FAIL : qc_adaptive_validate(&p->adaptive, err);
    case QC_EST_ADAPTIVE:
        return qc_adaptive_validate(&p->adaptive, err);
    case QC_EST_USDE:
        return qc_usde_validate(&p->usde, err);
    case QC_EST_ESO:
        return qc_eso_validate(&p->eso, err);
    case QC_EST_RBFNN:
        return qc_rbf_validate(&p->rbf, err);
    }
    return QC_FAIL;
}

int qc_estimator_init(qc_estimator *e, qc_estimator_kind kind, const qc_estimator_params *p, qc_msg *err)
{
    if (qc_estimator_validate(kind, p, err) != QC_OK)
        return QC_FAIL;
    memset(e, 0, sizeof *e);
    e->kind = kind;
    switch (kind) {
    case QC_EST_ADAPTIVE_USDE:
        qc_usde_filters_init(&e->u.adaptive_usde.filters, &p->usde);
        qc_adaptive_law_init(&e->u.adaptive_usde.law, &p->adaptive);
        break;
    case QC_EST_ADAPTIVE:
        qc_adaptive_law_init(&e->u.adaptive, &p->adaptive);
        break;
    case QC_EST_USDE:
        qc_usde_filters_init(&e->u.usde, &p->usde);
        break;
    case QC_EST_ESO:
        qc_eso_init(&e->u.eso, &p->eso);
        break;
    case QC_EST_RBFNN:
        qc_rbfnn_init(&e->u.rbfnn, &p->rbf);
        break;
    }
    return QC_OK;
}

void qc_estimator_retune(qc_estimator *e, const qc_estimator_params *p)
{
    switch (e->kind) {
    case QC_EST_ADAPTIVE_USDE:
        qc_usde_filters_retune(&e->u.adaptive_usde.filters, &p->usde);
        qc_adaptive_law_retune(&e->u.adaptive_usde.law, &p->adaptive);
        break;
    case QC_EST_ADAPTIVE:
        qc_adaptive_law_retune(&e->u.adaptive, &p->adaptive);
        break;
    case QC_EST_USDE:
        qc_usde_filters_retune(&e->u.usde, &p->usde);
        break;
    case QC_EST_ESO:
        qc_eso_retune(&e->u.eso, &p->eso);
        break;
    case QC_EST_RBFNN:
        qc_rbfnn_retune(&e->u.rbfnn, &p->rbf);
        break;
    }
}

int qc_estimator_uses_theta(const qc_estimator *e)
{
    return e->kind == QC_EST_ADAPTIVE_USDE || e->kind == QC_EST_ADAPTIVE;
}

void qc_estimator_theta_hat(const qc_estimator *e, double th[3])
{
    const double *src = e->kind == QC_EST_ADAPTIVE_USDE ? e->u.adaptive_usde.law.theta_hat
                        : e->kind == QC_EST_ADAPTIVE    ? e->u.adaptive.theta_hat
                                                        : ZERO3;
    memcpy(th, src, 3 * sizeof(double));
}

int qc_estimator_lumped(qc_estimator *e, const double x2[3], double out[3], qc_msg *err)
{
    switch (e->kind) {
    case QC_EST_ADAPTIVE_USDE:
        qc_usde_filters_estimate(&e->u.adaptive_usde.filters, x2, out);
        return QC_OK;
    case QC_EST_ADAPTIVE:
        memcpy(out, ZERO3, sizeof ZERO3);
        return QC_OK;
    case QC_EST_USDE:
        qc_usde_filters_estimate(&e->u.usde, x2, out);
        return QC_OK;
    case QC_EST_ESO:
        qc_eso_lumped(&e->u.eso, x2, out);
        return QC_OK;
    case QC_EST_RBFNN:
        return qc_rbfnn_lumped(&e->u.rbfnn, x2, out, err);
    }
    return QC_FAIL;
}

void qc_estimator_advance(qc_estimator *e, double h, const double r[3][3], const double x2[3], const double tau[3],
                          const double e_omega[3])
{
    switch (e->kind) {
    case QC_EST_ADAPTIVE_USDE:
        qc_adaptive_usde_advance(&e->u.adaptive_usde.filters, &e->u.adaptive_usde.law, h, r, x2, tau, e_omega);
        break;
    case QC_EST_ADAPTIVE:
        qc_adaptive_law_advance(&e->u.adaptive, h, r, tau, e_omega);
        break;
    case QC_EST_USDE:
        qc_usde_filters_advance(&e->u.usde, h, x2, tau, NULL);
        break;
    case QC_EST_ESO:
        qc_eso_advance(&e->u.eso, h, x2, tau);
        break;
    case QC_EST_RBFNN:
        qc_rbfnn_advance(&e->u.rbfnn, h, tau, e_omega);
        break;
    }
}
