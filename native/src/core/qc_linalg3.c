/* qc_linalg3.c: R(Theta) of paper eq. (2) and the exact 3x3 solve of the algebraic loop of eq. (29),
 * (I + R diag(theta_hat)) tau = v - G1_hat, as in fmu_src/control/linalg3.py (the same operations in
 * the same order, so the same bits).
 *
 *     R(Theta) = [[1, sin(phi) tan(theta), cos(phi) tan(theta)],
 *                 [0, cos(phi),            -sin(phi)           ],
 *                 [0, sin(phi)/cos(theta), cos(phi)/cos(theta) ]]
 */
#include "qc_linalg3.h"

#include <math.h>

#include "qc_fmt.h"
#include "qc_math.h"

void qc_euler_rate_matrix(qc_real roll, qc_real pitch, qc_real r[3][3])
{
    qc_real sph = qc_rsin(roll), cph = qc_rcos(roll);
    qc_real cth = qc_rcos(pitch);
    qc_real tth = qc_rsin(pitch) / cth;
    qc_real sec = 1.0 / cth;
    r[0][0] = 1.0, r[0][1] = sph * tth, r[0][2] = cph * tth;
    r[1][0] = 0.0, r[1][1] = cph, r[1][2] = -sph;
    r[2][0] = 0.0, r[2][1] = sph * sec, r[2][2] = cph * sec;
}

/* Python's max(a, b, c): the first of the largest (a NaN first stays). */
static qc_real py_max3(qc_real a, qc_real b, qc_real c)
{
    qc_real m = a;
    if (b > m)
        m = b;
    if (c > m)
        m = c;
    return m;
}

int qc_solve_i_plus_r_diag(const qc_real r[3][3], const qc_real d[3], const qc_real b[3], qc_real cond_max, qc_real x[3],
                           char *why, size_t n)
{
    qc_real d0 = d[0], d1 = d[1], d2 = d[2];
    qc_real a00 = 1.0 + r[0][0] * d0, a01 = r[0][1] * d1, a02 = r[0][2] * d2;
    qc_real a10 = r[1][0] * d0, a11 = 1.0 + r[1][1] * d1, a12 = r[1][2] * d2;
    qc_real a20 = r[2][0] * d0, a21 = r[2][1] * d1, a22 = 1.0 + r[2][2] * d2;
    qc_real c00 = a11 * a22 - a12 * a21;
    qc_real c01 = a12 * a20 - a10 * a22;
    qc_real c02 = a10 * a21 - a11 * a20;
    qc_real det = a00 * c00 + a01 * c01 + a02 * c02;
    if (det == 0.0 || !isfinite(det)) {
        char s[QC_REPR_LEN];
        qc_repr(det, s);
        qc_format(why, n, "det(I + R diag(theta_hat)) = %s", s);
        return -1;
    }
    qc_real inv = 1.0 / det;
    /* Rows of the inverse (adjugate transposed / det). */
    qc_real i00 = c00 * inv, i01 = (a02 * a21 - a01 * a22) * inv, i02 = (a01 * a12 - a02 * a11) * inv;
    qc_real i10 = c01 * inv, i11 = (a00 * a22 - a02 * a20) * inv, i12 = (a02 * a10 - a00 * a12) * inv;
    qc_real i20 = c02 * inv, i21 = (a01 * a20 - a00 * a21) * inv, i22 = (a00 * a11 - a01 * a10) * inv;
    qc_real norm_a = py_max3(qc_rfabs(a00) + qc_rfabs(a10) + qc_rfabs(a20), qc_rfabs(a01) + qc_rfabs(a11) + qc_rfabs(a21),
                            qc_rfabs(a02) + qc_rfabs(a12) + qc_rfabs(a22));
    qc_real norm_i = py_max3(qc_rfabs(i00) + qc_rfabs(i10) + qc_rfabs(i20), qc_rfabs(i01) + qc_rfabs(i11) + qc_rfabs(i21),
                            qc_rfabs(i02) + qc_rfabs(i12) + qc_rfabs(i22));
    qc_real cond = norm_a * norm_i;
    if (!(cond <= cond_max)) {
        char s[QC_REPR_LEN], m[QC_REPR_LEN];
        qc_fmt_g(cond, 3, s);
        qc_fmt_g(cond_max, 3, m);
        qc_format(why, n, "cond(I + R diag(theta_hat)) = %s exceeds %s", s, m);
        return -1;
    }
    qc_real b0 = b[0], b1 = b[1], b2 = b[2];
    x[0] = i00 * b0 + i01 * b1 + i02 * b2;
    x[1] = i10 * b0 + i11 * b1 + i12 * b2;
    x[2] = i20 * b0 + i21 * b1 + i22 * b2;
    return 0;
}
