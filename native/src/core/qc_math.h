/* qc_math.h: sin, cos, exp, log, pow, atan and atan2 computing the same doubles on every platform (qc_math.c), the math the
 * cores use instead of the C library's libm. sqrt, fabs and floor need no replacement: IEEE-754 defines
 * their results exactly. */
#ifndef QC_MATH_H
#define QC_MATH_H

/* sin(x), error < 1 ulp; +-0 and subnormals give themselves, +-Inf the quiet NaN, a NaN itself (quieted). */
double qc_sin(double x);

/* cos(x), error < 1 ulp; +-Inf gives the quiet NaN, a NaN itself (quieted). */
double qc_cos(double x);

/* e^x, error < 0.52 ulp; overflow gives +Inf (x > 709.78), underflow 0 (x < -745.13), subnormal results
 * rounded once. */
double qc_exp(double x);

/* log(x) of a positive normal double x (2^-1022 <= x < Inf), error < 0.52 ulp: pow's log_inline rounded once,
 * fmu_src/control/portable_math.py's log; not defined for any other x (the sensor's noise never passes one). */
double qc_log(double x);

/* x^y, error < 0.55 ulp, with C99 Annex F's special values; a negative finite x to a non-integer y
 * gives the quiet NaN; x^2 is x * x (rounded once). */
double qc_pow(double x, double y);

/* atan(x), error < 1 ulp; +-0 and subnormals give themselves, +-Inf gives +-pi/2, a NaN itself (quieted). */
double qc_atan(double x);

/* atan2(y, x), the angle of (x, y) in [-pi, pi], error < 2 ulp, with C99 Annex F's special values (signed zeros and
 * infinities); a NaN argument comes back quieted (y's when both are). */
double qc_atan2(double y, double x);

#endif
