/* qc_adaptive.c: the adaptive law with projection for theta = 1/J - 1 (paper eqs. (4)-(5)) of
 * fmu_src/control/adaptive.py, and with it the adaptive-only estimator [35] (G1_hat = 0).
 *
 *     theta_hat' = Proj(Gamma sigma),   sigma = phi^T e_Omega,   phi = R diag(tau)
 *
 * (the paper prints sigma = phi e_Omega; its Lyapunov steps (32)-(36) need phi^T). Discrete time:
 * forward Euler over the step, then a componentwise clamp into [theta_min, theta_max] (the discrete
 * projection), written as Python's min(max(n, lo), hi).
 */
#include "qc_adaptive.h"

#include <math.h>
#include <string.h>

#include "qc_fmt.h"

static const char AXES[3] = {'x', 'y', 'z'};

/* The per-axis fields of AdaptiveParams (theta_hat0_x, ...) as arrays indexed by axis. */
typedef struct {
    qc_real theta_hat0[3], theta_min[3], theta_max[3];
} axes;

static axes by_axis(const qc_adaptive_params *p)
{
    axes a = {{p->theta_hat0_x, p->theta_hat0_y, p->theta_hat0_z},
              {p->theta_min_x, p->theta_min_y, p->theta_min_z},
              {p->theta_max_x, p->theta_max_y, p->theta_max_z}};
    return a;
}

int qc_adaptive_params_validate(const qc_adaptive_params *p, qc_msg *err)
{
    const axes ax = by_axis(p);
    char a[QC_REPR_LEN], b[QC_REPR_LEN], c[QC_REPR_LEN];
    if (!(isfinite(p->Gamma) && p->Gamma > 0.0)) { /* check_positive("Gamma", Gamma, "(1)") */
        qc_repr(p->Gamma, a);
        return qc_fail(err, "Gamma = %s (1): must be finite and > 0", a);
    }
    for (int i = 0; i < 3; i++) {
        qc_real lo = ax.theta_min[i], hi = ax.theta_max[i], th0 = ax.theta_hat0[i];
        const qc_real values[3] = {lo, hi, th0};
        static const char *const names[3] = {"theta_min", "theta_max", "theta_hat0"};
        for (int j = 0; j < 3; j++)
            if (!isfinite(values[j])) {
                qc_repr(values[j], a);
                return qc_fail(err, "%s_%c = %s: must be finite", names[j], AXES[i], a);
            }
        if (!(lo < hi)) {
            qc_repr(lo, a);
            qc_repr(hi, b);
            return qc_fail(err, "theta_min_%c = %s must be < theta_max_%c = %s", AXES[i], a, AXES[i], b);
        }
        if (!(lo <= th0 && th0 <= hi)) {
            qc_repr(th0, a);
            qc_repr(lo, b);
            qc_repr(hi, c);
            return qc_fail(err, "theta_hat0_%c = %s must lie in [theta_min_%c, theta_max_%c] = [%s, %s]", AXES[i], a,
                           AXES[i], AXES[i], b, c);
        }
    }
    return QC_OK;
}

/* Python's min(max(n, lo), hi): max keeps n unless lo > n, min keeps that unless hi < it (NaN and
 * signed zeros as Python has them, which fmin/fmax do not). */
static qc_real clamp(qc_real n, qc_real lo, qc_real hi)
{
    qc_real m = lo > n ? lo : n;
    return hi < m ? hi : m;
}

void qc_adaptive_law_init(qc_adaptive_law *law, const qc_adaptive_params *p)
{
    const axes ax = by_axis(p);
    law->p = *p;
    memcpy(law->theta_hat, ax.theta_hat0, sizeof law->theta_hat);
}

void qc_adaptive_law_retune(qc_adaptive_law *law, const qc_adaptive_params *p)
{
    const axes ax = by_axis(p);
    law->p = *p;
    for (int i = 0; i < 3; i++)
        law->theta_hat[i] = clamp(law->theta_hat[i], ax.theta_min[i], ax.theta_max[i]);
}

void qc_adaptive_law_advance(qc_adaptive_law *law, qc_real h, const qc_real r[3][3], const qc_real tau[3],
                             const qc_real e_omega[3])
{
    const qc_adaptive_params *p = &law->p;
    /* sigma = phi^T e_Omega = diag(tau) R^T e_Omega */
    qc_real e0 = e_omega[0], e1 = e_omega[1], e2 = e_omega[2];
    qc_real g = h * p->Gamma;
    const qc_real *th = law->theta_hat;
    qc_real n0 = th[0] + g * tau[0] * (r[0][0] * e0 + r[1][0] * e1 + r[2][0] * e2);
    qc_real n1 = th[1] + g * tau[1] * (r[0][1] * e0 + r[1][1] * e1 + r[2][1] * e2);
    qc_real n2 = th[2] + g * tau[2] * (r[0][2] * e0 + r[1][2] * e1 + r[2][2] * e2);
    law->theta_hat[0] = clamp(n0, p->theta_min_x, p->theta_max_x);
    law->theta_hat[1] = clamp(n1, p->theta_min_y, p->theta_max_y);
    law->theta_hat[2] = clamp(n2, p->theta_min_z, p->theta_max_z);
}

int qc_adaptive_law_check(const qc_adaptive_law *law, qc_msg *err)
{
    if (qc_adaptive_params_validate(&law->p, err) != QC_OK || qc_check_finite(err, "theta_hat", law->theta_hat, 3) != QC_OK)
        return QC_FAIL;
    const axes ax = by_axis(&law->p);
    for (int i = 0; i < 3; i++)
        if (!(ax.theta_min[i] <= law->theta_hat[i] && law->theta_hat[i] <= ax.theta_max[i])) {
            char a[QC_REPR_LEN];
            qc_repr(law->theta_hat[i], a);
            return qc_fail(err, "theta_hat_%c = %s is outside [theta_min_%c, theta_max_%c]", AXES[i], a, AXES[i], AXES[i]);
        }
    return QC_OK;
}

/* ---- AdaptiveOnlyEstimator [35]: the adaptive law, G1_hat = 0 ----------------------------------------- */

void qc_adaptive_only_estimator_init(qc_adaptive_only_estimator *e, const qc_adaptive_params *a)
{
    qc_adaptive_law_init(&e->law, a);
}

void qc_adaptive_only_estimator_retune(qc_adaptive_only_estimator *e, const qc_adaptive_params *a)
{
    qc_adaptive_law_retune(&e->law, a);
}

int qc_adaptive_only_estimator_lumped(qc_adaptive_only_estimator *e, const qc_real x2[3], qc_real out[3], qc_msg *err)
{
    (void)e, (void)x2, (void)err;
    out[0] = 0.0, out[1] = 0.0, out[2] = 0.0;
    return QC_OK;
}

void qc_adaptive_only_estimator_theta_hat(const qc_adaptive_only_estimator *e, qc_real th[3])
{
    memcpy(th, e->law.theta_hat, sizeof e->law.theta_hat);
}

void qc_adaptive_only_estimator_advance(qc_adaptive_only_estimator *e, qc_real h, const qc_real r[3][3], const qc_real x2[3],
                                        const qc_real tau[3], const qc_real e_omega[3])
{
    (void)x2;
    qc_adaptive_law_advance(&e->law, h, r, tau, e_omega);
}

int qc_adaptive_only_estimator_check(const qc_adaptive_only_estimator *e, qc_msg *err)
{
    return qc_adaptive_law_check(&e->law, err);
}
