/* qc_usde.c: the unknown system dynamics estimator (USDE, paper eqs. (7), (16), (42)) and the
 * adaptive-USDE estimator of fmu_src/control/usde.py, operation for operation.
 *
 * First-order filters (.)_f = (.)/(k s + 1), discretized exactly over a step h, a = exp(-h/k):
 *
 * - tau and G2hat are held over the step (zero-order hold), so y_f <- a y_f + (1 - a) y is exact for them;
 * - x2 is a sampled continuous state, not a held signal: x2_f uses the first-order-hold (ramp-invariant)
 *   update, exact for x2 linear over the step:
 *   x2_f(t_k) = a x2_f(t_{k-1}) + (1 - a) x2_{k-1} + c (x2_k - x2_{k-1}),  c = 1 - (k/h)(1 - a),
 *   applied when x2_k arrives (the estimate at t_k uses x2_f(t_k)).
 *   x2_hold = 0 selects the zero-order hold for x2 as well (c = 0).
 *
 * Then
 *
 *     G1_hat = (x2 - x2_f)/k - tau_f - G2hat_f            (16), G2hat = R diag(theta_hat) tau
 *     Dw_hat = (x2 - x2_f)/k - tau_f                      (42), lumped USDE [18]
 *
 * x2_f starts at the first measured x2. The coefficients a, c are cached for the last h (a pure
 * function of k and h, so the cache changes no value); a retune drops the cache.
 */
#include <math.h>
#include <string.h>

#include "qc_usde.h"

#include "qc_fmt.h"
#include "qc_math.h"

int qc_usde_params_validate(const qc_usde_params *p, qc_msg *err)
{
    if (!(isfinite(p->k) && p->k > 0.0)) { /* check_positive("k", k, "s") */
        char a[QC_REPR_LEN];
        qc_repr(p->k, a);
        return qc_fail(err, "k = %s s: must be finite and > 0", a);
    }
    if (!(p->x2_hold == 0.0 || p->x2_hold == 1.0)) { /* x2_hold not in (0, 1) */
        char a[QC_REPR_LEN];
        qc_repr_value(p->x2_hold, QC_INTEGER, a);
        return qc_fail(err, "x2_hold = %s: must be 0 (zero-order hold) or 1 (first-order hold)", a);
    }
    return QC_OK;
}

void qc_usde_filters_init(qc_usde_filters *f, const qc_usde_params *p)
{
    memset(f, 0, sizeof *f);
    f->p = *p;
    f->h_prev = 0.0;
    f->h_cached = -1.0;
}

void qc_usde_filters_retune(qc_usde_filters *f, const qc_usde_params *p)
{
    f->p = *p;
    f->h_cached = -1.0;
}

/* USDEFilters._coefficients: a = exp(-h/k), c = 1 - (k/h)(1 - a) (first-order hold) or 0 (zero-order hold). */
static void coefficients(qc_usde_filters *f, qc_real h, qc_real *a, qc_real *c)
{
    if (h != f->h_cached) {
        qc_real k = f->p.k;
        f->h_cached = h;
        f->a_cached = qc_rexp(-h / k); /* -h/k < 0: no math range error */
        f->c_cached = f->p.x2_hold == 1.0 ? 1.0 - (k / h) * (1.0 - f->a_cached) : 0.0;
    }
    *a = f->a_cached;
    *c = f->c_cached;
}

/* USDEFilters.estimate: (x2 - x2_f)/k - tau_f - G2hat_f at t_k; brings x2_f to t_k with the new sample first. */
void qc_usde_filters_estimate(qc_usde_filters *f, const qc_real x2[3], qc_real out[3])
{
    if (!f->has_x2_f) {
        memcpy(f->x2_f, x2, sizeof f->x2_f);
        f->has_x2_f = 1;
    } else if (f->has_x2_prev) {
        qc_real a, c;
        coefficients(f, f->h_prev, &a, &c);
        qc_real b = 1.0 - a;
        const qc_real *xp = f->x2_prev;
        qc_real *xf = f->x2_f;
        qc_real n0 = a * xf[0] + b * xp[0] + c * (x2[0] - xp[0]);
        qc_real n1 = a * xf[1] + b * xp[1] + c * (x2[1] - xp[1]);
        qc_real n2 = a * xf[2] + b * xp[2] + c * (x2[2] - xp[2]);
        xf[0] = n0, xf[1] = n1, xf[2] = n2;
        f->has_x2_prev = 0; /* consumed: a repeated estimate at t_k does not advance x2_f again */
    }
    qc_real inv_k = 1.0 / f->p.k;
    const qc_real *xf = f->x2_f, *tf = f->tau_f, *gf = f->g2_f;
    out[0] = (x2[0] - xf[0]) * inv_k - tf[0] - gf[0];
    out[1] = (x2[1] - xf[1]) * inv_k - tf[1] - gf[1];
    out[2] = (x2[2] - xf[2]) * inv_k - tf[2] - gf[2];
}

/* USDEFilters.advance: remember x2_k for the first-order hold; tau_f and (g2 != NULL) G2hat_f by zero-order hold. */
void qc_usde_filters_advance(qc_usde_filters *f, qc_real h, const qc_real x2[3], const qc_real tau[3], const qc_real *g2)
{
    qc_real a, c;
    coefficients(f, h, &a, &c);
    qc_real b = 1.0 - a;
    memcpy(f->x2_prev, x2, sizeof f->x2_prev);
    f->has_x2_prev = 1;
    f->h_prev = h;
    qc_real *tf = f->tau_f;
    tf[0] = a * tf[0] + b * tau[0], tf[1] = a * tf[1] + b * tau[1], tf[2] = a * tf[2] + b * tau[2];
    if (g2 != NULL) {
        qc_real *gf = f->g2_f;
        gf[0] = a * gf[0] + b * g2[0], gf[1] = a * gf[1] + b * g2[1], gf[2] = a * gf[2] + b * g2[2];
    }
}

int qc_usde_filters_check(const qc_usde_filters *f, qc_msg *err)
{
    if (qc_usde_params_validate(&f->p, err) != QC_OK)
        return QC_FAIL;
    if (!((f->has_x2_f == 0 || f->has_x2_f == 1) && (f->has_x2_prev == 0 || f->has_x2_prev == 1)))
        return qc_fail(err, "the USDE filters' flags are not 0 or 1");
    if (!(f->h_cached == -1.0 || (isfinite(f->h_cached) && f->h_cached > 0.0)) || !(isfinite(f->h_prev) && f->h_prev >= 0.0))
        return qc_fail(err, "the USDE filters' step sizes are not finite and >= 0");
    if (qc_check_finite(err, "x2_f", f->x2_f, 3) != QC_OK || qc_check_finite(err, "x2_prev", f->x2_prev, 3) != QC_OK
        || qc_check_finite(err, "tau_f", f->tau_f, 3) != QC_OK || qc_check_finite(err, "G2hat_f", f->g2_f, 3) != QC_OK
        || qc_check_finite(err, "the filter coefficient a", &f->a_cached, 1) != QC_OK
        || qc_check_finite(err, "the filter coefficient c", &f->c_cached, 1) != QC_OK)
        return QC_FAIL;
    return QC_OK;
}

/* ---- AdaptiveUSDEEstimator: the USDE (16) for G1 and the adaptive law for theta ---------------------- */

void qc_adaptive_usde_estimator_init(qc_adaptive_usde_estimator *e, const qc_usde_params *u, const qc_adaptive_params *a)
{
    qc_usde_filters_init(&e->filters, u);
    qc_adaptive_law_init(&e->law, a);
}

void qc_adaptive_usde_estimator_retune(qc_adaptive_usde_estimator *e, const qc_usde_params *u, const qc_adaptive_params *a)
{
    qc_usde_filters_retune(&e->filters, u);
    qc_adaptive_law_retune(&e->law, a);
}

int qc_adaptive_usde_estimator_lumped(qc_adaptive_usde_estimator *e, const qc_real x2[3], qc_real out[3], qc_msg *err)
{
    (void)err;
    qc_usde_filters_estimate(&e->filters, x2, out);
    return QC_OK;
}

void qc_adaptive_usde_estimator_theta_hat(const qc_adaptive_usde_estimator *e, qc_real th[3])
{
    memcpy(th, e->law.theta_hat, sizeof e->law.theta_hat);
}

void qc_adaptive_usde_estimator_advance(qc_adaptive_usde_estimator *e, qc_real h, const qc_real r[3][3], const qc_real x2[3],
                                        const qc_real tau[3], const qc_real e_omega[3])
{
    /* G2hat_k = R diag(theta_hat_k) tau_k, with the theta_hat that produced tau_k. */
    const qc_real *th = e->law.theta_hat;
    qc_real d[3] = {th[0] * tau[0], th[1] * tau[1], th[2] * tau[2]};
    qc_real g2[3] = {
        r[0][0] * d[0] + r[0][1] * d[1] + r[0][2] * d[2],
        r[1][0] * d[0] + r[1][1] * d[1] + r[1][2] * d[2],
        r[2][0] * d[0] + r[2][1] * d[1] + r[2][2] * d[2],
    };
    qc_usde_filters_advance(&e->filters, h, x2, tau, g2);
    qc_adaptive_law_advance(&e->law, h, r, tau, e_omega);
}

int qc_adaptive_usde_estimator_check(const qc_adaptive_usde_estimator *e, qc_msg *err)
{
    return qc_usde_filters_check(&e->filters, err) != QC_OK ? QC_FAIL : qc_adaptive_law_check(&e->law, err);
}

/* ---- LumpedUSDEEstimator [18]: one lumped estimate of G1 + G2, eq. (42) ----------------------------- */

void qc_lumped_usde_estimator_init(qc_lumped_usde_estimator *e, const qc_usde_params *u)
{
    qc_usde_filters_init(&e->filters, u);
}

void qc_lumped_usde_estimator_retune(qc_lumped_usde_estimator *e, const qc_usde_params *u)
{
    qc_usde_filters_retune(&e->filters, u);
}

int qc_lumped_usde_estimator_lumped(qc_lumped_usde_estimator *e, const qc_real x2[3], qc_real out[3], qc_msg *err)
{
    (void)err;
    qc_usde_filters_estimate(&e->filters, x2, out);
    return QC_OK;
}

void qc_lumped_usde_estimator_advance(qc_lumped_usde_estimator *e, qc_real h, const qc_real r[3][3], const qc_real x2[3],
                                      const qc_real tau[3], const qc_real e_omega[3])
{
    (void)r, (void)e_omega;
    qc_usde_filters_advance(&e->filters, h, x2, tau, NULL);
}

int qc_lumped_usde_estimator_check(const qc_lumped_usde_estimator *e, qc_msg *err)
{
    return qc_usde_filters_check(&e->filters, err);
}
