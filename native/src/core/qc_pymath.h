/* qc_pymath.h: the libm calls of the cores with the checks CPython's math module and float pow add.
 *
 * The Python cores call math.sin, math.cos, math.exp and float ** 2; CPython calls the same libm
 * functions (so the values agree bit for bit) but raises where C returns NaN or Inf:
 *
 *   math.sin / math.cos (math_1): a NaN result from a non-NaN argument (sin(inf))  -> ValueError "math domain error"
 *   math.exp (math_1, can overflow): Inf from a finite argument                     -> OverflowError "math range error"
 *   x ** 2.0 (float_pow): special cases first, then pow(|x|, 2.0) with errno;
 *                         ERANGE (overflow)                                         -> OverflowError (34, '<strerror>')
 *
 * Each wrapper returns the libm value and, on such a case, records the first error in *err (a core
 * keeps computing, then refuses the step with qc_pyerr_text(*err) before committing anything: the
 * Python core raises at the first one and commits nothing either). The text is "<class>: <message>"
 * (e.g. "ValueError: math domain error"): a step failure whose text does not start with "t = " is
 * such an exception, which the Python FMU runtime reports with the step's time, size and largest input.
 * At initialization the runtime reports str(exc) alone (qc_pyerr_str), after the function's name.
 */
#ifndef QC_PYMATH_H
#define QC_PYMATH_H

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

enum { QC_PY_OK = 0, QC_PY_DOMAIN = 1, QC_PY_RANGE = 2, QC_PY_ERANGE = 3, QC_PY_EOTHER = 4 };

static inline void qc_pyerr_set(int *err, int code)
{
    if (*err == QC_PY_OK)
        *err = code;
}

static inline double qc_py_sin(double x, int *err)
{
    double r = sin(x);
    if (isnan(r) && !isnan(x))
        qc_pyerr_set(err, QC_PY_DOMAIN);
    return r;
}

static inline double qc_py_cos(double x, int *err)
{
    double r = cos(x);
    if (isnan(r) && !isnan(x))
        qc_pyerr_set(err, QC_PY_DOMAIN);
    return r;
}

static inline double qc_py_exp(double x, int *err)
{
    double r = exp(x);
    if (isnan(r) && !isnan(x))
        qc_pyerr_set(err, QC_PY_DOMAIN);
    else if (isinf(r) && isfinite(x))
        qc_pyerr_set(err, QC_PY_RANGE);
    return r;
}

/* Python's x ** 2 for a float x (CPython float_pow with w = 2.0, an even integer). */
static inline double qc_py_square(double x, int *err)
{
    if (isnan(x))
        return x;
    if (isinf(x))
        return fabs(x);
    if (x == 0.0)
        return 0.0;
    if (x < 0.0)
        x = -x;
    if (x == 1.0)
        return 1.0;
    errno = 0;
    double r = pow(x, 2.0);
    if (errno == 0) { /* _Py_ADJUST_ERANGE1 */
        if (r == HUGE_VAL || r == -HUGE_VAL)
            errno = ERANGE;
    } else if (errno == ERANGE && r == 0.0) {
        errno = 0;
    }
    if (errno != 0)
        qc_pyerr_set(err, errno == ERANGE ? QC_PY_ERANGE : QC_PY_EOTHER);
    return r;
}

/* The class of the Python exception for an error code. */
static inline const char *qc_pyerr_class(int code)
{
    return code == QC_PY_RANGE || code == QC_PY_ERANGE ? "OverflowError" : "ValueError";
}

/* str() of the Python exception for an error code. */
static inline void qc_pyerr_str(int code, char *buf, size_t size)
{
    switch (code) {
    case QC_PY_DOMAIN:
        snprintf(buf, size, "math domain error");
        break;
    case QC_PY_RANGE:
        snprintf(buf, size, "math range error");
        break;
    case QC_PY_ERANGE:
        snprintf(buf, size, "(%d, '%s')", ERANGE, strerror(ERANGE));
        break;
    default:
        snprintf(buf, size, "math error");
        break;
    }
}

/* The Python exception as a failed step reports it: "<class>: <str>" (e.g. "ValueError: math domain error"). */
static inline void qc_pyerr_text(int code, char *buf, size_t size)
{
    char text[80];
    qc_pyerr_str(code, text, sizeof text);
    snprintf(buf, size, "%s: %s", qc_pyerr_class(code), text);
}

#endif
