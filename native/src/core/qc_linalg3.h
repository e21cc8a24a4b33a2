/* qc_linalg3.h: the 3x3 helpers of fmu_src/control/linalg3.py that the C cores use: R(Theta) of
 * eq. (2) and the exact solve of (I + R diag(d)) x = b. Vectors are qc_real[3], matrices qc_real[3][3]
 * (rows). */
#ifndef QC_LINALG3_H
#define QC_LINALG3_H

#include <stddef.h>

#include "qc_real.h"

/* R(Theta) of eq. (2): maps body rates Omega to Euler-angle rates dTheta/dt. */
void qc_euler_rate_matrix(qc_real roll, qc_real pitch, qc_real r[3][3]);

/* Solve (I + R diag(d)) x = b exactly (Cramer's rule on the adjugate): 0, or -1 with the text of the
 * Python SingularMatrixError in why (size n) when the determinant is zero or non-finite or the 1-norm
 * condition number exceeds cond_max. */
int qc_solve_i_plus_r_diag(const qc_real r[3][3], const qc_real d[3], const qc_real b[3], qc_real cond_max, qc_real x[3],
                           char *why, size_t n);

#endif
