/* qc_rbfnn.c: the RBF neural-network estimator (RBFNN [37], paper eqs. (44)-(45)) of
 * fmu_src/control/rbfnn.py, of the lumped term Dw, per axis:
 *
 *     Dw_hat_i = w_i^T zeta(Phi_i),  Phi_i = [tau_i, x2_i]  (tau of the previous step: the loop is implicit)
 *     zeta_j = exp(-||Phi_i - c_j||^2 / (2 b^2)),  j = 1..L, L = 9
 *     w_i' = Gamma_w (zeta e_Omega_i - sigma_w w_i)   (sigma-modification; the paper gives no weight law)
 *
 * The weight law is integrated with forward Euler over the step. As in Python: (ti - ct)^2 is
 * pow(ti - ct, 2) of the portable math (qc_py_square: x * x, and OverflowError on overflow), and the sum
 * sum(map(mul, w, zeta)) runs left to right from 0 (CPython 3.11's sum of floats; 3.12 and later
 * compensate the sum, see the module's tests).
 */
#include "qc_rbfnn.h"

#include <math.h>
#include <string.h>

#include "qc_fmt.h"
#include "qc_pymath.h"

int qc_rbf_params_validate(const qc_rbf_params *p, qc_msg *err)
{
    char a[QC_REPR_LEN];
    if (!(isfinite(p->Gamma_w) && p->Gamma_w > 0.0)) {
        qc_repr(p->Gamma_w, a);
        return qc_fail(err, "Gamma_w = %s 1/(N.m.s): must be finite and > 0", a);
    }
    if (!(isfinite(p->sigma_w) && p->sigma_w >= 0.0)) {
        qc_repr(p->sigma_w, a);
        return qc_fail(err, "sigma_w = %s 1/s: must be finite and >= 0", a);
    }
    if (!(isfinite(p->b_rbf) && p->b_rbf > 0.0)) {
        qc_repr(p->b_rbf, a);
        return qc_fail(err, "b_rbf = %s (1): must be finite and > 0", a);
    }
    for (int j = 0; j < QC_RBF_NODES; j++) {
        if (!isfinite(p->c_tau[j])) {
            qc_repr(p->c_tau[j], a);
            return qc_fail(err, "c_tau_%d = %s: must be finite", j + 1, a);
        }
        if (!isfinite(p->c_x2[j])) {
            qc_repr(p->c_x2[j], a);
            return qc_fail(err, "c_x2_%d = %s: must be finite", j + 1, a);
        }
    }
    return QC_OK;
}

/* first[j]: the first node whose centre has the same bits as node j's (its zeta is the same number). */
static void share_centres(qc_rbfnn_estimator *n)
{
    const qc_rbf_params *p = &n->p;
    for (int j = 0; j < QC_RBF_NODES; j++) {
        n->first[j] = j;
        for (int i = 0; i < j; i++)
            if (memcmp(&p->c_tau[i], &p->c_tau[j], sizeof(qc_real)) == 0
                && memcmp(&p->c_x2[i], &p->c_x2[j], sizeof(qc_real)) == 0) {
                n->first[j] = i;
                break;
            }
    }
}

void qc_rbfnn_estimator_init(qc_rbfnn_estimator *n, const qc_rbf_params *p)
{
    memset(n, 0, sizeof *n);
    n->p = *p;
    share_centres(n);
}

void qc_rbfnn_estimator_retune(qc_rbfnn_estimator *n, const qc_rbf_params *p)
{
    n->p = *p;
    share_centres(n);
}

int qc_rbfnn_estimator_lumped(qc_rbfnn_estimator *n, const qc_real x2[3], qc_real out[3], qc_msg *err)
{
    const qc_rbf_params *p = &n->p;
    qc_real inv = 1.0 / (2.0 * p->b_rbf * p->b_rbf);
    int pyerr = QC_PY_OK;
    qc_real zeta[3][QC_RBF_NODES], acc[3];
    for (int i = 0; i < 3; i++) {
        qc_real ti = n->tau_prev[i], xi = x2[i];
        for (int j = 0; j < QC_RBF_NODES; j++) {
            if (n->first[j] != j) {
                zeta[i][j] = zeta[i][n->first[j]];
                continue;
            }
            qc_real dt = qc_py_square(ti - p->c_tau[j], &pyerr);
            qc_real dx = qc_py_square(xi - p->c_x2[j], &pyerr);
            zeta[i][j] = qc_py_exp(-(dt + dx) * inv, &pyerr);
        }
        if (pyerr != QC_PY_OK) { /* Python raises at the first: nothing kept */
            char text[96];
            qc_pyerr_text(pyerr, text, sizeof text);
            return qc_fail(err, "%s", text);
        }
        memcpy(n->zeta[i], zeta[i], sizeof zeta[i]); /* rows of earlier axes are kept, as in Python */
        acc[i] = 0.0;
        for (int j = 0; j < QC_RBF_NODES; j++)
            acc[i] += n->w[i][j] * zeta[i][j];
    }
    memcpy(out, acc, sizeof acc);
    return QC_OK;
}

void qc_rbfnn_estimator_advance(qc_rbfnn_estimator *n, qc_real h, const qc_real r[3][3], const qc_real x2[3],
                                const qc_real tau[3], const qc_real e_omega[3])
{
    (void)r, (void)x2;
    const qc_rbf_params *p = &n->p;
    qc_real g = h * p->Gamma_w;
    qc_real s = p->sigma_w;
    for (int i = 0; i < 3; i++) {
        qc_real ei = e_omega[i];
        for (int j = 0; j < QC_RBF_NODES; j++) {
            qc_real w = n->w[i][j];
            n->w[i][j] = w + g * (n->zeta[i][j] * ei - s * w);
        }
    }
    memcpy(n->tau_prev, tau, sizeof n->tau_prev);
}

int qc_rbfnn_estimator_check(const qc_rbfnn_estimator *n, qc_msg *err)
{
    if (qc_rbf_params_validate(&n->p, err) != QC_OK)
        return QC_FAIL;
    qc_rbfnn_estimator shared = *n;
    share_centres(&shared); /* the table is a function of the centres: it must be the one they give */
    if (memcmp(shared.first, n->first, sizeof n->first) != 0)
        return qc_fail(err, "the RBF network's table of shared centres does not match its centres");
    if (qc_check_finite(err, "the RBF weights", &n->w[0][0], 3 * QC_RBF_NODES) != QC_OK
        || qc_check_finite(err, "the previous torque", n->tau_prev, 3) != QC_OK
        || qc_check_finite(err, "the RBF basis values", &n->zeta[0][0], 3 * QC_RBF_NODES) != QC_OK)
        return QC_FAIL;
    return QC_OK;
}
