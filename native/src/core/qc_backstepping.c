/* qc_backstepping.c: the backstepping attitude controller of fmu_src/control/backstepping.py (paper
 * eqs. (24)-(29)) over an exchangeable estimator, the same operations in the same order.
 *
 * With x1 = Theta, x2 = R(Theta) Omega:
 *
 *     e_Theta = x1 - x1d                                  (24)
 *     xbar2   = -k_Theta e_Theta + dx1d                    (25)
 *     e_Omega = x2 - xbar2
 *     dxbar2  = -k_Theta (x2 - dx1d) + ddx1d               (measurable: no numerical differentiation)
 *     v       = -k_Omega e_Omega + dxbar2 - e_Theta
 *     tau     = v - G1_hat - R diag(theta_hat) tau        (29), solved exactly:
 *               (I + R diag(theta_hat)) tau = v - G1_hat
 *
 * Order within a communication step t_k -> t_k + h: tau_k from the estimator state at t_k, then the
 * estimator advances to t_k + h with x2_k, tau_k and e_Omega_k.
 */
#include "qc_backstepping.h"

#include <math.h>
#include <string.h>

#include "qc_fmt.h"
#include "qc_linalg3.h"

int qc_gains_validate(const qc_gains *g, qc_msg *err)
{
    char a[QC_REPR_LEN];
    if (!(isfinite(g->k_Theta) && g->k_Theta > 0.0)) {
        qc_repr(g->k_Theta, a);
        return qc_fail(err, "k_Theta = %s 1/s: must be finite and > 0", a);
    }
    if (!(isfinite(g->k_Omega) && g->k_Omega > 0.0)) {
        qc_repr(g->k_Omega, a);
        return qc_fail(err, "k_Omega = %s 1/s: must be finite and > 0", a);
    }
    if (!(isfinite(g->cond_max) && g->cond_max >= 1.0)) {
        qc_repr(g->cond_max, a);
        return qc_fail(err, "cond_max = %s: must be finite and >= 1", a);
    }
    return QC_OK;
}

int qc_backstepping_init(qc_backstepping *c, const qc_gains *g, qc_estimator_kind kind, const qc_estimator_params *p,
                         qc_msg *err)
{
    memset(c, 0, sizeof *c);
    if (qc_estimator_init(&c->est, kind, p, err) != QC_OK || qc_gains_validate(g, err) != QC_OK)
        return QC_FAIL;
    c->g = *g;
    qc_estimator_theta_hat(&c->est, c->theta_used);
    return QC_OK;
}

int qc_backstepping_retune(qc_backstepping *c, const qc_gains *g, const qc_estimator_params *p, qc_msg *err)
{
    if (qc_gains_validate(g, err) != QC_OK || qc_estimator_validate(c->est.kind, p, err) != QC_OK)
        return QC_FAIL;
    c->g = *g;
    qc_estimator_retune(&c->est, p);
    return QC_OK;
}

int qc_backstepping_step(qc_backstepping *c, double t, double h, const double theta[3], const double omega[3],
                         const double ref[3], const double dref[3], const double ddref[3], qc_msg *err)
{
    double kt = c->g.k_Theta, ko = c->g.k_Omega;
    double th0 = theta[0], th1 = theta[1], th2 = theta[2];
    double w0 = omega[0], w1 = omega[1], w2 = omega[2];
    double c0 = ref[0], c1 = ref[1], c2 = ref[2];
    double d0 = dref[0], d1 = dref[1], d2 = dref[2];
    double r[3][3];
    qc_euler_rate_matrix(th0, th1, r);
    double x2[3] = {
        r[0][0] * w0 + r[0][1] * w1 + r[0][2] * w2, /* x2 = R(Theta) Omega */
        r[1][0] * w0 + r[1][1] * w1 + r[1][2] * w2,
        r[2][0] * w0 + r[2][1] * w1 + r[2][2] * w2,
    };
    double e_th[3] = {th0 - c0, th1 - c1, th2 - c2}; /* (24) */
    double e_om[3] = {
        x2[0] + kt * e_th[0] - d0, /* e_Omega = x2 - xbar2, (25) */
        x2[1] + kt * e_th[1] - d1,
        x2[2] + kt * e_th[2] - d2,
    };
    double dd0 = ddref[0], dd1 = ddref[1], dd2 = ddref[2];
    double l[3];
    if (qc_estimator_lumped(&c->est, x2, l, err) != QC_OK)
        return QC_FAIL;
    double rhs[3] = {
        -ko * e_om[0] - kt * (x2[0] - d0) + dd0 - e_th[0] - l[0], /* v - G1_hat, (29) */
        -ko * e_om[1] - kt * (x2[1] - d1) + dd1 - e_th[1] - l[1],
        -ko * e_om[2] - kt * (x2[2] - d2) + dd2 - e_th[2] - l[2],
    };
    double th[3], tau[3];
    char ts[QC_REPR_LEN];
    qc_estimator_theta_hat(&c->est, th);
    if (qc_estimator_uses_theta(&c->est)) {
        char why[160];
        if (qc_solve_i_plus_r_diag((const double(*)[3])r, th, rhs, c->g.cond_max, tau, why, sizeof why) != 0) {
            char a[QC_REPR_LEN], b[QC_REPR_LEN], d[QC_REPR_LEN];
            qc_fmt_g(t, 6, ts);
            qc_fmt_g(th[0], 6, a), qc_fmt_g(th[1], 6, b), qc_fmt_g(th[2], 6, d);
            return qc_fail(err,
                           "t = %s s: algebraic loop (I + R diag(theta_hat)) tau = v - G1_hat cannot be solved: %s; "
                           "theta_hat = (%s, %s, %s). theta_hat <= -1 means a negative or infinite inverse inertia: "
                           "raise theta_min above -1",
                           ts, why, a, b, d);
        }
    } else {
        memcpy(tau, rhs, sizeof tau);
    }
    if (!(isfinite(tau[0]) && isfinite(tau[1]) && isfinite(tau[2]))) {
        char s[3 * QC_REPR_LEN + 4];
        qc_fmt_g(t, 6, ts);
        qc_repr_vec(tau, 3, '(', s);
        return qc_fail(err, "t = %s s: torque became non-finite: %s", ts, s);
    }
    memcpy(c->tau, tau, sizeof tau);
    memcpy(c->e_theta, e_th, sizeof e_th);
    memcpy(c->lumped_hat, l, sizeof l);
    memcpy(c->theta_used, th, sizeof th);
    qc_estimator_advance(&c->est, h, (const double(*)[3])r, x2, tau, e_om);
    return QC_OK;
}
