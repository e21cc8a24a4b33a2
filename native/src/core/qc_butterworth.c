/* qc_butterworth.c: the second-order Butterworth low-pass of fmu_src/control/butterworth.py, the same operations in
 * the same order. With K = tan(pi f_c h) (sin / cos of the portable math) and n = K^2 + sqrt(2) K + 1:
 * b0 = K^2 / n, b1 = 2 b0, b2 = b0, a1 = 2 (K^2 - 1) / n, a2 = (K^2 - sqrt(2) K + 1) / n, and
 * y_k = b0 u_k + b1 u_k-1 + b2 u_k-2 - a1 y_k-1 - a2 y_k-2 (direct form I). */
#include "qc_butterworth.h"

#include <string.h>

#include "qc_fmt.h"

#define QC_SQRT2 1.4142135623730951
#define QC_PI 3.141592653589793

void qc_butterworth_coefficients(qc_real cutoff, qc_real h, qc_real c[5])
{
    if (!(cutoff > 0.0)) {
        c[0] = 1.0, c[1] = 0.0, c[2] = 0.0, c[3] = 0.0, c[4] = 0.0;
        return;
    }
    qc_real x = QC_PI * cutoff * h;
    qc_real k = qc_rsin(x) / qc_rcos(x);
    qc_real kk = k * k;
    qc_real n = kk + QC_SQRT2 * k + 1.0;
    qc_real b0 = kk / n;
    c[0] = b0, c[1] = 2.0 * b0, c[2] = b0;
    c[3] = 2.0 * (kk - 1.0) / n;
    c[4] = (kk - QC_SQRT2 * k + 1.0) / n;
}

#ifndef QC_NO_MESSAGES
int qc_butterworth_nyquist(qc_real t, const char *name, qc_real cutoff, qc_real h, qc_msg *err)
{
    if (!(cutoff > 0.0) || cutoff * h < 0.5)
        return QC_OK;
    char ts[QC_REPR_LEN], a[QC_REPR_LEN], b[QC_REPR_LEN], d[QC_REPR_LEN];
    qc_fmt_g(t, 6, ts), qc_fmt_g(cutoff, 6, a), qc_fmt_g(0.5 / h, 6, b), qc_fmt_g(h, 6, d);
    return qc_fail(err,
                   "t = %s s: %s = %s Hz is not below the Nyquist frequency 1/(2h) = %s Hz of the step h = %s s: lower it "
                   "(0 turns the filter off)",
                   ts, name, a, b, d);
}
#else
int qc_butterworth_nyquist_status(qc_real cutoff, qc_real h, qc_msg *err)
{
    return (!(cutoff > 0.0) || cutoff * h < 0.5) ? QC_OK : qc_fail_status(err);
}
#endif

void qc_lowpass3_init(qc_lowpass3 *f)
{
    memset(f, 0, sizeof *f);
}

void qc_lowpass3_output(const qc_lowpass3 *f, const qc_real c[5], const qc_real u[3], qc_real y[3])
{
    const qc_real *p1 = f->started ? f->u1 : u, *p2 = f->started ? f->u2 : u;
    const qc_real *q1 = f->started ? f->y1 : u, *q2 = f->started ? f->y2 : u;
    for (int i = 0; i < 3; i++)
        y[i] = c[0] * u[i] + c[1] * p1[i] + c[2] * p2[i] - c[3] * q1[i] - c[4] * q2[i];
}

void qc_lowpass3_push(qc_lowpass3 *f, const qc_real u[3], const qc_real y[3])
{
    for (int i = 0; i < 3; i++) {
        qc_real p1 = f->started ? f->u1[i] : u[i], q1 = f->started ? f->y1[i] : u[i];
        f->u2[i] = p1, f->u1[i] = u[i];
        f->y2[i] = q1, f->y1[i] = y[i];
    }
    f->started = 1;
}

#ifndef QC_NO_MESSAGES
int qc_lowpass3_check(const qc_lowpass3 *f, const char *name, qc_msg *err)
{
    if (!(f->started == 0 || f->started == 1))
        return qc_fail(err, "the %s's flag is not 0 or 1", name);
    if (qc_check_finite(err, "a filter history", f->u1, 3) != QC_OK || qc_check_finite(err, "a filter history", f->u2, 3) != QC_OK
        || qc_check_finite(err, "a filter history", f->y1, 3) != QC_OK || qc_check_finite(err, "a filter history", f->y2, 3) != QC_OK)
        return QC_FAIL;
    return QC_OK;
}
#else
int qc_lowpass3_check_status(const qc_lowpass3 *f, qc_msg *err)
{
    if (!(f->started == 0 || f->started == 1))
        return qc_fail_status(err);
    if (qc_check_finite_status(err, f->u1, 3) != QC_OK || qc_check_finite_status(err, f->u2, 3) != QC_OK
        || qc_check_finite_status(err, f->y1, 3) != QC_OK || qc_check_finite_status(err, f->y2, 3) != QC_OK)
        return QC_FAIL;
    return QC_OK;
}
#endif
