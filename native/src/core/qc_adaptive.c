/* qc_adaptive.c: the adaptive law with projection for theta = 1/J - 1 (paper eqs. (4)-(5)) of
 * fmu_src/control/adaptive.py, and with it the adaptive-only estimator [35] (G1_hat = 0).
 *
 *     theta_hat' = Proj(Gamma sigma),   sigma = phi^T e_Omega,   phi = R diag(tau)
 *
 * (the paper prints sigma = phi e_Omega; its Lyapunov steps (32)-(36) need phi^T). Discrete time:
 * forward Euler over the step, then a componentwise clamp into [theta_min, theta_max] (the discrete
 * projection), written as Python's min(max(n, lo), hi).
 */
#include <math.h>

#include "qc_estimator.h"
#include "qc_fmt.h"

static const char AXES[3] = {'x', 'y', 'z'};

int qc_adaptive_validate(const qc_adaptive_params *p, qc_msg *err)
{
    char a[QC_REPR_LEN], b[QC_REPR_LEN], c[QC_REPR_LEN];
    if (!(isfinite(p->Gamma) && p->Gamma > 0.0)) { /* check_positive("Gamma", Gamma, "(1)") */
        qc_repr(p->Gamma, a);
        return qc_fail(err, "Gamma = %s (1): must be finite and > 0", a);
    }
    for (int i = 0; i < 3; i++) {
        double lo = p->theta_min[i], hi = p->theta_max[i], th0 = p->theta_hat0[i];
        const double values[3] = {lo, hi, th0};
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
static double clamp(double n, double lo, double hi)
{
    double m = lo > n ? lo : n;
    return hi < m ? hi : m;
}

void qc_adaptive_law_init(qc_adaptive_law *law, const qc_adaptive_params *p)
{
    law->p = *p;
    for (int i = 0; i < 3; i++)
        law->theta_hat[i] = p->theta_hat0[i];
}

void qc_adaptive_law_retune(qc_adaptive_law *law, const qc_adaptive_params *p)
{
    law->p = *p;
    for (int i = 0; i < 3; i++)
        law->theta_hat[i] = clamp(law->theta_hat[i], p->theta_min[i], p->theta_max[i]);
}

void qc_adaptive_law_advance(qc_adaptive_law *law, double h, const double r[3][3], const double tau[3],
                             const double e_omega[3])
{
    const qc_adaptive_params *p = &law->p;
    /* sigma = phi^T e_Omega = diag(tau) R^T e_Omega */
    double e0 = e_omega[0], e1 = e_omega[1], e2 = e_omega[2];
    double g = h * p->Gamma;
    const double *th = law->theta_hat;
    double n0 = th[0] + g * tau[0] * (r[0][0] * e0 + r[1][0] * e1 + r[2][0] * e2);
    double n1 = th[1] + g * tau[1] * (r[0][1] * e0 + r[1][1] * e1 + r[2][1] * e2);
    double n2 = th[2] + g * tau[2] * (r[0][2] * e0 + r[1][2] * e1 + r[2][2] * e2);
    law->theta_hat[0] = clamp(n0, p->theta_min[0], p->theta_max[0]);
    law->theta_hat[1] = clamp(n1, p->theta_min[1], p->theta_max[1]);
    law->theta_hat[2] = clamp(n2, p->theta_min[2], p->theta_max[2]);
}
