/* qc_fmt.h: Python's number formatting for the error messages of the cores, so that a native FMU
 * reports what the Python FMU reports.
 *
 * qc_repr(x)     = Python's repr(x) / f"{x!r}": the shortest decimal that reads back as x, in Python's
 *                  layout (exponent when the decimal exponent is < -4 or >= 16: 1e-05, 1e+16; a ".0" on
 *                  integral values: 2.0; inf, -inf, nan; -0.0).
 * qc_fmt_g(x, p) = f"{x:.{p}g}" (C's %.*g, but "nan" for every NaN, as Python prints it).
 * qc_repr_value  = repr of a variable's value: an Integer variable prints as an int (3), a Real as qc_repr.
 * qc_repr_vec    = str of a Python tuple "(a, b, c)" or list "[a, b, ...]" of floats.
 *
 * Compiled with -DQC_NO_MESSAGES (the embedded build, docs/embedded.md) every failure keeps its status (QC_FAIL)
 * and drops its text: err->text is empty, and no formatting code nor message string is linked.
 */
#ifndef QC_FMT_H
#define QC_FMT_H

#include <stddef.h>

#include "qc_model.h"

#ifndef QC_NO_MESSAGES

#define QC_REPR_LEN 32 /* room for any qc_repr / qc_fmt_g (p <= 17) / qc_repr_value, with the NUL */
/* A text only messages use (a parameter table's names and units): the text itself here. */
#define QC_TEXT(s) (s)

void qc_repr(double x, char *buf);
void qc_fmt_g(double x, int precision, char *buf);
void qc_repr_value(double x, qc_type type, char *buf);
/* Python's str of a tuple (open = '(') or list (open = '[') of n floats; buf holds n * QC_REPR_LEN + 4. */
void qc_repr_vec(const double *x, size_t n, char open, char *buf);

/* printf into err (if not NULL) and return QC_FAIL: `return qc_fail(err, "x = %s: ...", repr);` */
int qc_fail(qc_msg *err, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

#include <stdio.h>

/* snprintf, for a part of a message written before the message (qc_linalg3.c). */
#define qc_format snprintf

#else /* QC_NO_MESSAGES: the statuses stay, the texts go (no formatting code, no format strings in the image) */

#define QC_REPR_LEN 1
/* A text only messages use: none, so that no table keeps it in the image. */
#define QC_TEXT(s) NULL

/* Never called: it only makes the dropped arguments count as used (no warning); the `0 ?` keeps them unevaluated,
 * so the compiler emits neither the call nor its format string. */
static inline void qc_unused_message(const char *fmt, ...)
{
    (void)fmt;
}

static inline int qc_fail_status(qc_msg *err)
{
    if (err != NULL)
        err->text[0] = '\0';
    return QC_FAIL;
}

#define qc_repr(x, buf) ((void)(x), (buf)[0] = '\0')
#define qc_fmt_g(x, precision, buf) ((void)(x), (void)(precision), (buf)[0] = '\0')
#define qc_repr_value(x, type, buf) ((void)(x), (void)(type), (buf)[0] = '\0')
#define qc_repr_vec(x, n, open, buf) ((void)(x), (void)(n), (void)(open), (buf)[0] = '\0')
#define qc_fail(err, ...) (0 ? (qc_unused_message(__VA_ARGS__), QC_FAIL) : qc_fail_status(err))
#define qc_format(buf, n, ...) ((void)(0 ? (qc_unused_message(__VA_ARGS__), 0) : ((void)(n), (buf)[0] = '\0')))

#endif

/* A restored state's values: QC_OK when x[0..n) are all finite, else QC_FAIL with
 * "<name>[i] = <repr> is not finite" (the first one that is not). Without messages the name goes too (as an argument
 * of a function it would keep its string in the image). */
#ifndef QC_NO_MESSAGES
int qc_check_finite_named(qc_msg *err, const char *name, const qc_real *x, size_t n);
#define qc_check_finite(err, name, x, n) qc_check_finite_named((err), (name), (x), (n))
#else
int qc_check_finite_status(qc_msg *err, const qc_real *x, size_t n);
#define qc_check_finite(err, name, x, n) (0 ? (qc_unused_message(name), QC_FAIL) : qc_check_finite_status((err), (x), (n)))
#endif

/* fmu_src/control/estimator.py's check_positive and check_nonnegative: QC_OK, or QC_FAIL with their ValueError text
 * "<name> = <repr> <unit>: must be finite and > 0" (">= 0"). estimator.py's check_torque: QC_OK when the torque is
 * finite, else QC_FAIL with "t = <t> s: torque became non-finite: (<tau>)". Without messages the name, the unit and
 * the time go (as qc_check_finite's name does). */
#ifndef QC_NO_MESSAGES
int qc_check_positive(qc_msg *err, const char *name, qc_real value, const char *unit);
int qc_check_nonnegative(qc_msg *err, const char *name, qc_real value, const char *unit);
int qc_check_torque(qc_msg *err, qc_real t, const qc_real tau[3]);
#else
int qc_check_positive_status(qc_msg *err, qc_real value);
int qc_check_nonnegative_status(qc_msg *err, qc_real value);
int qc_check_torque_status(qc_msg *err, const qc_real tau[3]);
#define qc_check_positive(err, name, value, unit) \
    (0 ? (qc_unused_message((name), (unit)), QC_FAIL) : qc_check_positive_status((err), (value)))
#define qc_check_nonnegative(err, name, value, unit) \
    (0 ? (qc_unused_message((name), (unit)), QC_FAIL) : qc_check_nonnegative_status((err), (value)))
#define qc_check_torque(err, t, tau) ((void)(t), qc_check_torque_status((err), (tau)))
#endif

#endif
