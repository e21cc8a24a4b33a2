/* qc_fmt.c: Python's repr and format of floats for the cores' messages (see qc_fmt.h).
 *
 * repr: CPython's float_repr is `PyOS_double_to_string(x, 'r', 0, Py_DTSF_ADD_DOT_0)`: David Gay's
 * shortest round-trip digits (dtoa mode 0: the fewest digits that read back as x; among those, the
 * nearest to x), laid out in fixed notation when -4 <= exponent < 16, else as d.ddde+XX. Here the digits
 * come from the C library: the correctly rounded %.*e with 1, 2, ..., 17 significant digits, the first
 * that reads back (strtod) as x; where the nearest p-digit decimal misses x's rounding interval but its
 * neighbour on the other side of x falls inside (possible only at a power of two, where the interval
 * is lopsided), the neighbour is taken, as dtoa does.
 */
#include "qc_fmt.h"

#include <math.h>

#ifndef QC_NO_MESSAGES
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The decimal digits of d into buf (NUL-terminated); their number. Written out rather than printf's %llu, which
 * small C libraries (newlib-nano, on the embedded targets) do not have. */
static size_t u64_decimal(unsigned long long d, char *buf)
{
    char rev[24];
    size_t n = 0;
    do {
        rev[n++] = (char)('0' + (int)(d % 10u));
        d /= 10u;
    } while (d != 0);
    for (size_t i = 0; i < n; i++)
        buf[i] = rev[n - 1 - i];
    buf[n] = '\0';
    return n;
}

/* Significant digits of |x| (no trailing zeros) and the decimal exponent e: |x| = d.ddd x 10^e. */
static void shortest_digits(double ax, char *digits, int *exponent)
{
    char tmp[40], alt[40];
    for (int p = 1; p <= 17; p++) {
        snprintf(tmp, sizeof tmp, "%.*e", p - 1, ax); /* the nearest p-digit decimal */
        char *e = strchr(tmp, 'e');
        int exp10 = atoi(e + 1);
        unsigned long long d = 0; /* its mantissa as an integer: nearest = d x 10^(exp10 - p + 1) */
        for (const char *c = tmp; c < e; c++)
            if (*c != '.')
                d = 10 * d + (unsigned long long)(*c - '0');
        double nearest = strtod(tmp, NULL);
        if (nearest != ax) { /* the p-digit neighbour on the other side of x */
            d = nearest < ax ? d + 1 : d - 1;
            size_t nd = u64_decimal(d, alt);
            snprintf(alt + nd, sizeof alt - nd, "e%d", exp10 - (p - 1));
            if (d == 0 || strtod(alt, NULL) != ax)
                continue;
        }
        int nd = (int)u64_decimal(d, alt); /* p, or p +- 1 when the neighbour crossed a power of ten */
        *exponent = exp10 - (p - 1) + (nd - 1);
        while (nd > 1 && alt[nd - 1] == '0')
            alt[--nd] = '\0';
        memcpy(digits, alt, (size_t)nd + 1);
        return;
    }
    strcpy(digits, "0"); /* not reached: 17 digits always read back */
    *exponent = 0;
}

void qc_repr(double x, char *buf)
{
    if (isnan(x)) {
        strcpy(buf, "nan");
        return;
    }
    if (isinf(x)) {
        strcpy(buf, x > 0 ? "inf" : "-inf");
        return;
    }
    char *out = buf;
    if (signbit(x))
        *out++ = '-';
    if (x == 0.0) {
        strcpy(out, "0.0");
        return;
    }
    char digits[20];
    int e;
    shortest_digits(fabs(x), digits, &e);
    int nd = (int)strlen(digits);
    if (e < -4 || e >= 16) { /* d.ddde+XX */
        *out++ = digits[0];
        if (nd > 1) {
            *out++ = '.';
            memcpy(out, digits + 1, (size_t)nd - 1);
            out += nd - 1;
        }
        sprintf(out, "e%c%02d", e < 0 ? '-' : '+', e < 0 ? -e : e);
        return;
    }
    int decpt = e + 1; /* digits before the decimal point */
    if (decpt <= 0) {
        *out++ = '0';
        *out++ = '.';
        for (int i = 0; i < -decpt; i++)
            *out++ = '0';
        strcpy(out, digits);
    } else if (decpt < nd) {
        memcpy(out, digits, (size_t)decpt);
        out += decpt;
        *out++ = '.';
        strcpy(out, digits + decpt);
    } else {
        memcpy(out, digits, (size_t)nd);
        out += nd;
        for (int i = nd; i < decpt; i++)
            *out++ = '0';
        strcpy(out, ".0");
    }
}

void qc_fmt_g(double x, int precision, char *buf)
{
    if (isnan(x)) {
        strcpy(buf, "nan");
        return;
    }
    snprintf(buf, QC_REPR_LEN, "%.*g", precision, x);
}

void qc_repr_value(double x, qc_type type, char *buf)
{
    if (type == QC_INTEGER && isfinite(x) && x == floor(x) && fabs(x) < 1e18)
        snprintf(buf, QC_REPR_LEN, "%.0f", x);
    else
        qc_repr(x, buf);
}

void qc_repr_vec(const double *x, size_t n, char open, char *buf)
{
    char *out = buf;
    *out++ = open;
    for (size_t i = 0; i < n; i++) {
        if (i) {
            *out++ = ',';
            *out++ = ' ';
        }
        qc_repr(x[i], out);
        out += strlen(out);
    }
    if (open == '(' && n == 1)
        *out++ = ',';
    *out++ = open == '(' ? ')' : ']';
    *out = '\0';
}

int qc_fail(qc_msg *err, const char *fmt, ...)
{
    if (err != NULL) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(err->text, sizeof err->text, fmt, ap);
        va_end(ap);
    }
    return QC_FAIL;
}

int qc_check_finite_named(qc_msg *err, const char *name, const qc_real *x, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (!isfinite(x[i])) {
            char a[QC_REPR_LEN];
            qc_repr(x[i], a);
            return qc_fail(err, "%s[%u] = %s is not finite", name, (unsigned)i, a);
        }
    return QC_OK;
}

int qc_check_positive(qc_msg *err, const char *name, qc_real value, const char *unit)
{
    if (isfinite(value) && value > 0.0)
        return QC_OK;
    char a[QC_REPR_LEN];
    qc_repr(value, a);
    return qc_fail(err, "%s = %s %s: must be finite and > 0", name, a, unit);
}

int qc_check_nonnegative(qc_msg *err, const char *name, qc_real value, const char *unit)
{
    if (isfinite(value) && value >= 0.0)
        return QC_OK;
    char a[QC_REPR_LEN];
    qc_repr(value, a);
    return qc_fail(err, "%s = %s %s: must be finite and >= 0", name, a, unit);
}

int qc_check_torque(qc_msg *err, qc_real t, const qc_real tau[3])
{
    if (isfinite(tau[0]) && isfinite(tau[1]) && isfinite(tau[2]))
        return QC_OK;
    const double torque[3] = {tau[0], tau[1], tau[2]}; /* qc_repr_vec's doubles, whatever qc_real is */
    char ts[QC_REPR_LEN], s[3 * QC_REPR_LEN + 4];
    qc_fmt_g(t, 6, ts);
    qc_repr_vec(torque, 3, '(', s);
    return qc_fail(err, "t = %s s: torque became non-finite: %s", ts, s);
}
#else /* QC_NO_MESSAGES */

int qc_check_finite_status(qc_msg *err, const qc_real *x, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (!isfinite(x[i]))
            return qc_fail_status(err);
    return QC_OK;
}

int qc_check_positive_status(qc_msg *err, qc_real value)
{
    return (isfinite(value) && value > 0.0) ? QC_OK : qc_fail_status(err);
}

int qc_check_nonnegative_status(qc_msg *err, qc_real value)
{
    return (isfinite(value) && value >= 0.0) ? QC_OK : qc_fail_status(err);
}

int qc_check_torque_status(qc_msg *err, const qc_real tau[3])
{
    return (isfinite(tau[0]) && isfinite(tau[1]) && isfinite(tau[2])) ? QC_OK : qc_fail_status(err);
}
#endif
