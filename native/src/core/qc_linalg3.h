/* qc_linalg3.h: the 3x3 helpers of fmu_src/control/linalg3.py that the C cores use: R(Theta) of
 * eq. (2) and the exact solve of (I + R diag(d)) x = b. Vectors are double[3], matrices double[3][3]
 * (rows). */
#ifndef QC_LINALG3_H
#define QC_LINALG3_H

#include <stddef.h>

/* R(Theta) of eq. (2): maps body rates Omega to Euler-angle rates dTheta/dt. */
void qc_euler_rate_matrix(double roll, double pitch, double r[3][3]);

/* Solve (I + R diag(d)) x = b exactly (Cramer's rule on the adjugate): 0, or -1 with the text of the
 * Python SingularMatrixError in why (size n) when the determinant is zero or non-finite or the 1-norm
 * condition number exceeds cond_max. */
int qc_solve_i_plus_r_diag(const double r[3][3], const double d[3], const double b[3], double cond_max, double x[3],
                           char *why, size_t n);

#endif
