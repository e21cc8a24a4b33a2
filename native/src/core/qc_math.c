/* qc_math.c: sin, cos, exp, log, pow, atan and atan2 of IEEE-754 binary64 in portable C, the same bits on every
 * platform.
 *
 * The cores call these instead of the C library's libm, whose results differ between platforms in the
 * last bit (glibc, the Windows runtime, Apple's libm, newlib, and glibc itself with and without FMA).
 * Here every result is a fixed sequence of IEEE-754 double operations (+, -, *, / in round to nearest),
 * integer operations and exact conversions, with no call into libm or libc, so it is the same on any
 * platform whose C compiler evaluates double expressions in double (FLT_EVAL_METHOD 0: x86_64 SSE2,
 * aarch64, arm with a double-precision FPU or software doubles) and does not contract a * b + c into a
 * fused multiply-add (-ffp-contract=off) or reassociate (no -ffast-math). fmu_src/control/portable_math.py
 * performs the same operations in Python and returns the same bits (tested).
 *
 * Origin, each kept as close to it as the determinism allows:
 *   sin, cos (with the argument reduction, Cody-Waite up to 2^20 pi/2, Payne-Hanek beyond):
 *     FreeBSD msun s_sin.c, s_cos.c, k_sin.c, k_cos.c, e_rem_pio2.c, k_rem_pio2.c (fdlibm), as in musl
 *     1.2 (src/math/sin.c, cos.c, __sin.c, __cos.c, __rem_pio2.c, __rem_pio2_large.c); error below 1 ulp.
 *   exp, pow: Arm optimized-routines (math/exp.c, pow.c, exp_data.c, pow_log_data.c, Szabolcs Nagy,
 *     2018; the same algorithm as glibc's since 2.28), as in musl 1.2, the paths without FMA and without
 *     the rounding-to-int intrinsics; error 0.511 ulp (exp) and 0.54 ulp (pow); log is pow's log_inline rounded
 *     once (positive normal arguments only: the logarithm of the sensor noise's uniforms).
 *   atan, atan2: FreeBSD msun s_atan.c and e_atan2.c (fdlibm), as in musl 1.2 (src/math/atan.c, atan2.c); error
 *     below 1 ulp (atan) and 2 ulp (atan2).
 * What changed: the special values do not depend on the hardware's NaN rules (an x86 and an Arm FPU make
 * different NaNs from 0/0 and pick different operands of x + y when both are NaN): a NaN argument is
 * returned quieted (its payload kept; atan2 with two returns y's, where fdlibm returns x + y), an invalid
 * operation (sin(inf), pow(-2, 0.5)) returns the quiet NaN 0x7ff8000000000000, and overflow and underflow
 * return +-inf and +-0 directly; no floating-point exception flags are raised on purpose, errno is never
 * set; scalbn and floor are replaced by exact scalings and an exact floor of a non-negative number;
 * pow(x, 2) is x * x, rounded once (the general path rounds x^2 differently from x * x for about 1 x in
 * 1000); an arithmetic shift of a negative number (implementation-defined in C) is written out.
 *
 * ====================================================
 * Copyright (C) 1993 by Sun Microsystems, Inc. All rights reserved.
 *
 * Developed at SunSoft, a Sun Microsystems, Inc. business.
 * Permission to use, copy, modify, and distribute this
 * software is freely granted, provided that this notice
 * is preserved.
 * ====================================================
 * (e_rem_pio2.c optimized by Bruce D. Evans.)
 *
 * Copyright (c) 2018, Arm Limited.
 * SPDX-License-Identifier: MIT
 *
 * Permission is hereby granted, free of charge, to any person obtaining a copy of this software and
 * associated documentation files (the "Software"), to deal in the Software without restriction,
 * including without limitation the rights to use, copy, modify, merge, publish, distribute, sublicense,
 * and/or sell copies of the Software, and to permit persons to whom the Software is furnished to do so,
 * subject to the following conditions: The above copyright notice and this permission notice shall be
 * included in all copies or substantial portions of the Software. THE SOFTWARE IS PROVIDED "AS IS",
 * WITHOUT WARRANTY OF ANY KIND, EXPRESS OR IMPLIED, INCLUDING BUT NOT LIMITED TO THE WARRANTIES OF
 * MERCHANTABILITY, FITNESS FOR A PARTICULAR PURPOSE AND NONINFRINGEMENT. IN NO EVENT SHALL THE AUTHORS OR
 * COPYRIGHT HOLDERS BE LIABLE FOR ANY CLAIM, DAMAGES OR OTHER LIABILITY, WHETHER IN AN ACTION OF
 * CONTRACT, TORT OR OTHERWISE, ARISING FROM, OUT OF OR IN CONNECTION WITH THE SOFTWARE OR THE USE OR
 * OTHER DEALINGS IN THE SOFTWARE.
 */
#include "qc_math.h"

#include <float.h>
#include <stdint.h>

#if !defined(FLT_EVAL_METHOD) || FLT_EVAL_METHOD != 0 || DBL_MANT_DIG != 53
#error "qc_math.c needs IEEE binary64 doubles evaluated in double (FLT_EVAL_METHOD 0); x87 extended precision rounds twice"
#endif

/* -- bits of a double ------------------------------------------------------------------------------- */

typedef union {
    double f;
    uint64_t i;
} qc_f64;

static inline uint64_t asuint64(double x)
{
    qc_f64 u;
    u.f = x;
    return u.i;
}

static inline double asdouble(uint64_t i)
{
    qc_f64 u;
    u.i = i;
    return u.f;
}

#define QC_QNAN 0x7ff8000000000000ULL
#define QC_INF 0x7ff0000000000000ULL
#define QC_ABS 0x7fffffffffffffffULL
#define QC_SIGN 0x8000000000000000ULL

/* A NaN argument comes back quieted with its sign and payload; no arithmetic on it, so the hardware's
 * NaN rules (which differ between x86 and Arm) never decide the bits. */
static inline double quieted(double x)
{
    return asdouble(asuint64(x) | 0x0008000000000000ULL);
}

/* 2^n, exact, for -1022 <= n <= 1023 (replaces scalbn where the result is normal). */
static inline double pow2i(int n)
{
    return asdouble((uint64_t)(0x3ff + n) << 52);
}

/* floor(x) for 0 <= x (exact: below 2^52 through an integer, above it x is an integer). */
static inline double floor_nonneg(double x)
{
    return x < 0x1p52 ? (double)(int64_t)x : x;
}

/* -- sin and cos (FreeBSD msun / fdlibm) ---------------------------------------------------------- */

/* k_sin.c: sin(x + y) on ~[-pi/4, pi/4], y the tail of x (iy = 0: y is 0). Polynomial of degree 13,
 * |sin(x)/x - (1 + S1 x^2 + ... + S6 x^12)| <= 2^-58 on [0, pi/4]. */
static const double S1 = -1.66666666666666324348e-01, /* 0xBFC55555, 0x55555549 */
    S2 = 8.33333333332248946124e-03,                  /* 0x3F811111, 0x1110F8A6 */
    S3 = -1.98412698298579493134e-04,                 /* 0xBF2A01A0, 0x19C161D5 */
    S4 = 2.75573137070700676789e-06,                  /* 0x3EC71DE3, 0x57B1FE7D */
    S5 = -2.50507602534068634195e-08,                 /* 0xBE5AE5E6, 0x8A2B9CEB */
    S6 = 1.58969099521155010221e-10;                  /* 0x3DE5D93A, 0x5ACFD57C */

static double k_sin(double x, double y, int iy)
{
    double z = x * x;
    double w = z * z;
    double r = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6);
    double v = z * x;
    if (iy == 0)
        return x + v * (S1 + z * r);
    return x - ((z * (0.5 * y - v * r) - y) - v * S1);
}

/* k_cos.c: cos(x + y) on [-pi/4, pi/4]. Polynomial of degree 14, remez error <= 2^-58; w = 1 - x^2/2
 * plus the exact correction ((1 - w) - x^2/2). */
static const double C1 = 4.16666666666666019037e-02, /* 0x3FA55555, 0x5555554C */
    C2 = -1.38888888888741095749e-03,                 /* 0xBF56C16C, 0x16C15177 */
    C3 = 2.48015872894767294178e-05,                  /* 0x3EFA01A0, 0x19CB1590 */
    C4 = -2.75573143513906633035e-07,                 /* 0xBE927E4F, 0x809C52AD */
    C5 = 2.08757232129817482790e-09,                  /* 0x3E21EE9E, 0xBDB4B1C4 */
    C6 = -1.13596475577881948265e-11;                 /* 0xBDA8FAE9, 0xBE8838D4 */

static double k_cos(double x, double y)
{
    double z = x * x;
    double w = z * z;
    double r = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
    double hz = 0.5 * z;
    w = 1.0 - hz;
    return w + (((1.0 - w) - hz) + (z * r - x * y));
}

/* k_rem_pio2.c for double precision (prec 1, jk = 4): the last three bits of N and y[0] + y[1] =
 * x - N pi/2 for x = sum tx[i] 2^(e0 - 24 i) (24-bit pieces, positive). 2/pi in 24-bit pieces:
 * ipio2[i] is bits 24 i .. 24 i + 23 after the binary point (66 pieces suffice for any double). */
static const int32_t ipio2[] = {
    0xA2F983, 0x6E4E44, 0x1529FC, 0x2757D1, 0xF534DD, 0xC0DB62,
    0x95993C, 0x439041, 0xFE5163, 0xABDEBB, 0xC561B7, 0x246E3A,
    0x424DD2, 0xE00649, 0x2EEA09, 0xD1921C, 0xFE1DEB, 0x1CB129,
    0xA73EE8, 0x8235F5, 0x2EBB44, 0x84E99C, 0x7026B4, 0x5F7E41,
    0x3991D6, 0x398353, 0x39F49C, 0x845F8B, 0xBDF928, 0x3B1FF8,
    0x97FFDE, 0x05980F, 0xEF2F11, 0x8B5A0A, 0x6D1F6D, 0x367ECF,
    0x27CB09, 0xB74F46, 0x3F669E, 0x5FEA2D, 0x7527BA, 0xC7EBE5,
    0xF17B3D, 0x0739F7, 0x8A5292, 0xEA6BFB, 0x5FB11F, 0x8D5D08,
    0x560330, 0x46FC7B, 0x6BABF0, 0xCFBC20, 0x9AF436, 0x1DA9E3,
    0x91615E, 0xE61B08, 0x659985, 0x5F14A0, 0x68408D, 0xFFD880,
    0x4D7327, 0x310606, 0x1556CA, 0x73A8C9, 0x60E27B, 0xC08C6B,
    
};

/* pi/2 in 24-bit pieces. */
static const double PIo2[] = {
    1.57079625129699707031e+00, /* 0x3FF921FB, 0x40000000 */
    7.54978941586159635335e-08, /* 0x3E74442D, 0x00000000 */
    5.39030252995776476554e-15, /* 0x3CF84698, 0x80000000 */
    3.28200341580791294123e-22, /* 0x3B78CC51, 0x60000000 */
    1.27065575308067607349e-29, /* 0x39F01B83, 0x80000000 */
    1.22933308981111328932e-36, /* 0x387A2520, 0x40000000 */
    2.73370053816464559624e-44, /* 0x36E38222, 0x80000000 */
    2.16741683877804819444e-51, /* 0x3569F31D, 0x00000000 */
};

static int rem_pio2_large(const double *x, double *y, int e0, int nx)
{
    const int jk = 4, jp = 4;
    int32_t jz, jx, jv, carry, n, iq[20] = {0}, i, j, k, m, q0, ih, more;
    /* (iq, f, fq: every element read is written first; the analysers cannot see it, gcc for fq[0], cppcheck for f
     * and iq) */
    double z, fw, f[20] = {0}, fq[20] = {0}, q[20];

    /* jx, jv, q0 (q0 < 3) */
    jx = nx - 1;
    jv = (e0 - 3) / 24; /* C division truncates; a negative quotient is clamped to 0 */
    if (jv < 0)
        jv = 0;
    q0 = e0 - 24 * (jv + 1);

    /* f[0] .. f[jx + jk], f[jx + jk] = ipio2[jv + jk] */
    j = jv - jx;
    m = jx + jk;
    for (i = 0; i <= m; i++, j++)
        f[i] = j < 0 ? 0.0 : (double)ipio2[j];

    /* q[0] .. q[jk] */
    for (i = 0; i <= jk; i++) {
        for (j = 0, fw = 0.0; j <= jx; j++)
            fw += x[j] * f[jx + i - j];
        q[i] = fw;
    }

    jz = jk;
    do { /* (fdlibm: the label recompute) */
        /* distill q[] into iq[] reversingly */
        for (i = 0, j = jz, z = q[jz]; j > 0; i++, j--) {
            fw = (double)(int32_t)(0x1p-24 * z);
            iq[i] = (int32_t)(z - 0x1p24 * fw);
            z = q[j - 1] + fw;
        }

        /* n */
        z = z * pow2i(q0);                  /* scalbn(z, q0): exact */
        z -= 8.0 * floor_nonneg(z * 0.125); /* trim off integer >= 8 */
        n = (int32_t)z;
        z -= (double)n;
        ih = 0;
        if (q0 > 0) { /* iq[jz-1] is needed to determine n */
            i = iq[jz - 1] >> (24 - q0);
            n += i;
            iq[jz - 1] -= i << (24 - q0);
            ih = iq[jz - 1] >> (23 - q0);
        } else if (q0 == 0)
            ih = iq[jz - 1] >> 23;
        else if (z >= 0.5)
            ih = 2;

        if (ih > 0) { /* q > 0.5 */
            n += 1;
            carry = 0;
            for (i = 0; i < jz; i++) { /* 1 - q */
                j = iq[i];
                if (carry == 0) {
                    if (j != 0) {
                        carry = 1;
                        iq[i] = 0x1000000 - j;
                    }
                } else
                    iq[i] = 0xffffff - j;
            }
            if (q0 > 0) { /* rare case: chance is 1 in 12 */
                switch (q0) {
                case 1:
                    iq[jz - 1] &= 0x7fffff;
                    break;
                case 2:
                    iq[jz - 1] &= 0x3fffff;
                    break;
                }
            }
            if (ih == 2) {
                z = 1.0 - z;
                if (carry != 0)
                    z -= pow2i(q0);
            }
        }

        /* recompute with more terms if the fraction cancelled */
        more = 0;
        if (z == 0.0) {
            j = 0;
            for (i = jz - 1; i >= jk; i--)
                j |= iq[i];
            if (j == 0) {
                for (k = 1; iq[jk - k] == 0; k++)
                    ; /* k = number of terms needed */
                for (i = jz + 1; i <= jz + k; i++) {
                    f[jx + i] = (double)ipio2[jv + i];
                    for (j = 0, fw = 0.0; j <= jx; j++)
                        fw += x[j] * f[jx + i - j];
                    q[i] = fw;
                }
                jz += k;
                more = 1;
            }
        }
    } while (more);

    /* chop off zero terms */
    if (z == 0.0) {
        jz -= 1;
        q0 -= 24;
        while (iq[jz] == 0) {
            jz--;
            q0 -= 24;
        }
    } else { /* break z into 24-bit pieces if necessary */
        z = z * pow2i(-q0);
        if (z >= 0x1p24) {
            fw = (double)(int32_t)(0x1p-24 * z);
            iq[jz] = (int32_t)(z - 0x1p24 * fw);
            jz += 1;
            q0 += 24;
            iq[jz] = (int32_t)fw;
        } else
            iq[jz] = (int32_t)z;
    }

    /* the integer pieces as floating-point values */
    fw = pow2i(q0);
    for (i = jz; i >= 0; i--) {
        q[i] = fw * (double)iq[i];
        fw *= 0x1p-24;
    }

    /* PIo2[0 .. jp] * q[jz .. 0] */
    for (i = jz; i >= 0; i--) {
        for (fw = 0.0, k = 0; k <= jp && k <= jz - i; k++)
            fw += PIo2[k] * q[i + k];
        fq[jz - i] = fw;
    }

    /* compress fq[] into y[] */
    fw = 0.0;
    for (i = jz; i >= 0; i--)
        fw += fq[i];
    y[0] = ih == 0 ? fw : -fw;
    fw = fq[0] - fw;
    for (i = 1; i <= jz; i++)
        fw += fq[i];
    y[1] = ih == 0 ? fw : -fw;
    return n & 7;
}

/* e_rem_pio2.c: n and y[0] + y[1] = x - n pi/2, |y| <~ pi/4, for |x| >~ pi/4. Cody-Waite with pi/2 in
 * 33-bit pieces up to |x| ~< 2^20 pi/2 (special-cased for multiples of pi/2 up to 9 pi/4), Payne-Hanek
 * (rem_pio2_large) beyond. */
static const double toint = 0x1.8p52, /* 1.5 / DBL_EPSILON */
    pio4 = 0x1.921fb54442d18p-1,
    invpio2 = 6.36619772367581382433e-01, /* 0x3FE45F30, 0x6DC9C883: 53 bits of 2/pi */
    pio2_1 = 1.57079632673412561417e+00,  /* 0x3FF921FB, 0x54400000: first 33 bits of pi/2 */
    pio2_1t = 6.07710050650619224932e-11, /* 0x3DD0B461, 0x1A626331: pi/2 - pio2_1 */
    pio2_2 = 6.07710050630396597660e-11,  /* 0x3DD0B461, 0x1A600000: second 33 bits of pi/2 */
    pio2_2t = 2.02226624879595063154e-21, /* 0x3BA3198A, 0x2E037073: pi/2 - (pio2_1 + pio2_2) */
    pio2_3 = 2.02226624871116645580e-21,  /* 0x3BA3198A, 0x2E000000: third 33 bits of pi/2 */
    pio2_3t = 8.47842766036889956997e-32; /* 0x397B839A, 0x252049C1: pi/2 - (pio2_1 + pio2_2 + pio2_3) */

/* |x| - k pi/2 for |x| ~<= 9 pi/4 away from the multiples of pi/2 the medium case handles (k = 1..4). */
static int small_multiple(double x, int k, int negative, double *y)
{
    double z;
    if (!negative) {
        z = x - k * pio2_1; /* one round good to 85 bits */
        y[0] = z - k * pio2_1t;
        y[1] = (z - y[0]) - k * pio2_1t;
        return k;
    }
    z = x + k * pio2_1;
    y[0] = z + k * pio2_1t;
    y[1] = (z - y[0]) + k * pio2_1t;
    return -k;
}

/* The medium case of rem_pio2: Cody-Waite reduction with pi/2 in three 33-bit pieces, for |x| ~< 2^20 pi/2 and the
 * multiples of pi/2 where the small cases cancel (fdlibm jumps here with goto medium). */
static int rem_pio2_medium(double x, uint32_t ix, double *y)
{
    double w, t, r, fn;
    int n, ex, ey;

    fn = x * invpio2 + toint - toint; /* rint(x / (pi/2)) */
    n = (int32_t)fn;
    r = x - fn * pio2_1;
    w = fn * pio2_1t; /* 1st round, good to 85 bits */
    if (r - w < -pio4) { /* (matters only with directed rounding) */
        n--;
        fn--;
        r = x - fn * pio2_1;
        w = fn * pio2_1t;
    } else if (r - w > pio4) {
        n++;
        fn++;
        r = x - fn * pio2_1;
        w = fn * pio2_1t;
    }
    y[0] = r - w;
    ey = (int)(asuint64(y[0]) >> 52 & 0x7ff);
    ex = (int)(ix >> 20);
    if (ex - ey > 16) { /* 2nd round, good to 118 bits */
        t = r;
        w = fn * pio2_2;
        r = t - w;
        w = fn * pio2_2t - ((t - r) - w);
        y[0] = r - w;
        ey = (int)(asuint64(y[0]) >> 52 & 0x7ff);
        if (ex - ey > 49) { /* 3rd round, good to 151 bits, covers all cases */
            t = r;
            w = fn * pio2_3;
            r = t - w;
            w = fn * pio2_3t - ((t - r) - w);
            y[0] = r - w;
        }
    }
    y[1] = (r - y[0]) - w;
    return n;
}

static int rem_pio2(double x, double *y)
{
    uint64_t bits = asuint64(x);
    double z, tx[3], ty[2];
    uint32_t ix = (uint32_t)(bits >> 32) & 0x7fffffff;
    int negative = (int)(bits >> 63), n, i;

    if (ix <= 0x400f6a7a) {             /* |x| ~<= 5 pi/4 */
        if ((ix & 0xfffff) == 0x921fb) /* |x| ~= pi/2 or 2 pi/2: cancellation, use the medium case */
            return rem_pio2_medium(x, ix, y);
        return small_multiple(x, ix <= 0x4002d97c ? 1 : 2, negative, y); /* 3 pi/4 */
    }
    if (ix <= 0x401c463b) {     /* |x| ~<= 9 pi/4 */
        if (ix <= 0x4015fdbc) { /* |x| ~<= 7 pi/4 */
            if (ix == 0x4012d97c) /* |x| ~= 3 pi/2 */
                return rem_pio2_medium(x, ix, y);
            return small_multiple(x, 3, negative, y);
        }
        if (ix == 0x401921fb) /* |x| ~= 4 pi/2 */
            return rem_pio2_medium(x, ix, y);
        return small_multiple(x, 4, negative, y);
    }
    if (ix < 0x413921fb) /* |x| ~< 2^20 (pi/2), medium size */
        return rem_pio2_medium(x, ix, y);
    /* large arguments (the caller has handled Inf and NaN): z = |x| scaled into [2^23, 2^24), in three
     * 24-bit pieces */
    z = asdouble((bits & ((uint64_t)-1 >> 12)) | (uint64_t)(0x3ff + 23) << 52);
    for (i = 0; i < 2; i++) {
        tx[i] = (double)(int32_t)z;
        z = (z - tx[i]) * 0x1p24;
    }
    tx[i] = z;
    while (tx[i] == 0.0) /* skip zero terms; the first is non-zero */
        i--;
    n = rem_pio2_large(tx, ty, (int)(ix >> 20) - (0x3ff + 23), i + 1);
    if (negative) {
        y[0] = -ty[0];
        y[1] = -ty[1];
        return -n;
    }
    y[0] = ty[0];
    y[1] = ty[1];
    return n;
}

/* sin or cos of Inf or NaN: a NaN comes back quieted, Inf is invalid (the quiet NaN). */
static inline double trig_special(double x)
{
    return (asuint64(x) & QC_ABS) > QC_INF ? quieted(x) : asdouble(QC_QNAN);
}

double qc_sin(double x)
{
    double y[2];
    uint32_t ix = (uint32_t)(asuint64(x) >> 32) & 0x7fffffff;

    if (ix <= 0x3fe921fb) {   /* |x| ~< pi/4 */
        if (ix < 0x3e500000) /* |x| < 2^-26: sin(x) rounds to x (+-0 and subnormals included) */
            return x;
        return k_sin(x, 0.0, 0);
    }
    if (ix >= 0x7ff00000)
        return trig_special(x);
    switch ((unsigned)rem_pio2(x, y) & 3) {
    case 0:
        return k_sin(y[0], y[1], 1);
    case 1:
        return k_cos(y[0], y[1]);
    case 2:
        return -k_sin(y[0], y[1], 1);
    default:
        return -k_cos(y[0], y[1]);
    }
}

double qc_cos(double x)
{
    double y[2];
    uint32_t ix = (uint32_t)(asuint64(x) >> 32) & 0x7fffffff;

    if (ix <= 0x3fe921fb) {   /* |x| ~< pi/4 */
        if (ix < 0x3e46a09e) /* |x| < 2^-27 sqrt(2): cos(x) rounds to 1 */
            return 1.0;
        return k_cos(x, 0.0);
    }
    if (ix >= 0x7ff00000)
        return trig_special(x);
    switch ((unsigned)rem_pio2(x, y) & 3) {
    case 0:
        return k_cos(y[0], y[1]);
    case 1:
        return -k_sin(y[0], y[1], 1);
    case 2:
        return -k_cos(y[0], y[1]);
    default:
        return k_sin(y[0], y[1], 1);
    }
}

/* -- exp and pow (Arm optimized-routines) ----------------------------------------------------------- */

#define EXP_TABLE_BITS 7
#define EXP_N (1 << EXP_TABLE_BITS)
#define POW_LOG_TABLE_BITS 7
#define POW_N (1 << POW_LOG_TABLE_BITS)

static const double InvLn2N = 0x1.71547652b82fep0 * EXP_N, /* N/ln2 */
    NegLn2hiN = -0x1.62e42fefa0000p-8,                   /* -ln2/N */
    NegLn2loN = -0x1.cf79abc9e3b3ap-47,
    Shift = 0x1.8p52, /* rounding to an integer without the intrinsics */
    /* exp(r) - 1 - r on |r| < ln2/256 + eps: abs error 1.555 2^-66, ulp error 0.511 without fma */
    EC2 = 0x1.ffffffffffdbdp-2, EC3 = 0x1.555555555543cp-3, EC4 = 0x1.55555cf172b91p-5,
    EC5 = 0x1.1111167a4d017p-7;

/* 2^(k/N) ~= H[k] (1 + T[k]) for integer k in [0, N): exp_tab[2k] = asuint64(T[k]),
 * exp_tab[2k + 1] = asuint64(H[k]) - (k << 52)/N. */
static const uint64_t exp_tab[2 * EXP_N] = {
    0x0ULL, 0x3ff0000000000000ULL,
    0x3c9b3b4f1a88bf6eULL, 0x3feff63da9fb3335ULL,
    0xbc7160139cd8dc5dULL, 0x3fefec9a3e778061ULL,
    0xbc905e7a108766d1ULL, 0x3fefe315e86e7f85ULL,
    0x3c8cd2523567f613ULL, 0x3fefd9b0d3158574ULL,
    0xbc8bce8023f98efaULL, 0x3fefd06b29ddf6deULL,
    0x3c60f74e61e6c861ULL, 0x3fefc74518759bc8ULL,
    0x3c90a3e45b33d399ULL, 0x3fefbe3ecac6f383ULL,
    0x3c979aa65d837b6dULL, 0x3fefb5586cf9890fULL,
    0x3c8eb51a92fdeffcULL, 0x3fefac922b7247f7ULL,
    0x3c3ebe3d702f9cd1ULL, 0x3fefa3ec32d3d1a2ULL,
    0xbc6a033489906e0bULL, 0x3fef9b66affed31bULL,
    0xbc9556522a2fbd0eULL, 0x3fef9301d0125b51ULL,
    0xbc5080ef8c4eea55ULL, 0x3fef8abdc06c31ccULL,
    0xbc91c923b9d5f416ULL, 0x3fef829aaea92de0ULL,
    0x3c80d3e3e95c55afULL, 0x3fef7a98c8a58e51ULL,
    0xbc801b15eaa59348ULL, 0x3fef72b83c7d517bULL,
    0xbc8f1ff055de323dULL, 0x3fef6af9388c8deaULL,
    0x3c8b898c3f1353bfULL, 0x3fef635beb6fcb75ULL,
    0xbc96d99c7611eb26ULL, 0x3fef5be084045cd4ULL,
    0x3c9aecf73e3a2f60ULL, 0x3fef54873168b9aaULL,
    0xbc8fe782cb86389dULL, 0x3fef4d5022fcd91dULL,
    0x3c8a6f4144a6c38dULL, 0x3fef463b88628cd6ULL,
    0x3c807a05b0e4047dULL, 0x3fef3f49917ddc96ULL,
    0x3c968efde3a8a894ULL, 0x3fef387a6e756238ULL,
    0x3c875e18f274487dULL, 0x3fef31ce4fb2a63fULL,
    0x3c80472b981fe7f2ULL, 0x3fef2b4565e27cddULL,
    0xbc96b87b3f71085eULL, 0x3fef24dfe1f56381ULL,
    0x3c82f7e16d09ab31ULL, 0x3fef1e9df51fdee1ULL,
    0xbc3d219b1a6fbffaULL, 0x3fef187fd0dad990ULL,
    0x3c8b3782720c0ab4ULL, 0x3fef1285a6e4030bULL,
    0x3c6e149289cecb8fULL, 0x3fef0cafa93e2f56ULL,
    0x3c834d754db0abb6ULL, 0x3fef06fe0a31b715ULL,
    0x3c864201e2ac744cULL, 0x3fef0170fc4cd831ULL,
    0x3c8fdd395dd3f84aULL, 0x3feefc08b26416ffULL,
    0xbc86a3803b8e5b04ULL, 0x3feef6c55f929ff1ULL,
    0xbc924aedcc4b5068ULL, 0x3feef1a7373aa9cbULL,
    0xbc9907f81b512d8eULL, 0x3feeecae6d05d866ULL,
    0xbc71d1e83e9436d2ULL, 0x3feee7db34e59ff7ULL,
    0xbc991919b3ce1b15ULL, 0x3feee32dc313a8e5ULL,
    0x3c859f48a72a4c6dULL, 0x3feedea64c123422ULL,
    0xbc9312607a28698aULL, 0x3feeda4504ac801cULL,
    0xbc58a78f4817895bULL, 0x3feed60a21f72e2aULL,
    0xbc7c2c9b67499a1bULL, 0x3feed1f5d950a897ULL,
    0x3c4363ed60c2ac11ULL, 0x3feece086061892dULL,
    0x3c9666093b0664efULL, 0x3feeca41ed1d0057ULL,
    0x3c6ecce1daa10379ULL, 0x3feec6a2b5c13cd0ULL,
    0x3c93ff8e3f0f1230ULL, 0x3feec32af0d7d3deULL,
    0x3c7690cebb7aafb0ULL, 0x3feebfdad5362a27ULL,
    0x3c931dbdeb54e077ULL, 0x3feebcb299fddd0dULL,
    0xbc8f94340071a38eULL, 0x3feeb9b2769d2ca7ULL,
    0xbc87deccdc93a349ULL, 0x3feeb6daa2cf6642ULL,
    0xbc78dec6bd0f385fULL, 0x3feeb42b569d4f82ULL,
    0xbc861246ec7b5cf6ULL, 0x3feeb1a4ca5d920fULL,
    0x3c93350518fdd78eULL, 0x3feeaf4736b527daULL,
    0x3c7b98b72f8a9b05ULL, 0x3feead12d497c7fdULL,
    0x3c9063e1e21c5409ULL, 0x3feeab07dd485429ULL,
    0x3c34c7855019c6eaULL, 0x3feea9268a5946b7ULL,
    0x3c9432e62b64c035ULL, 0x3feea76f15ad2148ULL,
    0xbc8ce44a6199769fULL, 0x3feea5e1b976dc09ULL,
    0xbc8c33c53bef4da8ULL, 0x3feea47eb03a5585ULL,
    0xbc845378892be9aeULL, 0x3feea34634ccc320ULL,
    0xbc93cedd78565858ULL, 0x3feea23882552225ULL,
    0x3c5710aa807e1964ULL, 0x3feea155d44ca973ULL,
    0xbc93b3efbf5e2228ULL, 0x3feea09e667f3bcdULL,
    0xbc6a12ad8734b982ULL, 0x3feea012750bdabfULL,
    0xbc6367efb86da9eeULL, 0x3fee9fb23c651a2fULL,
    0xbc80dc3d54e08851ULL, 0x3fee9f7df9519484ULL,
    0xbc781f647e5a3ecfULL, 0x3fee9f75e8ec5f74ULL,
    0xbc86ee4ac08b7db0ULL, 0x3fee9f9a48a58174ULL,
    0xbc8619321e55e68aULL, 0x3fee9feb564267c9ULL,
    0x3c909ccb5e09d4d3ULL, 0x3feea0694fde5d3fULL,
    0xbc7b32dcb94da51dULL, 0x3feea11473eb0187ULL,
    0x3c94ecfd5467c06bULL, 0x3feea1ed0130c132ULL,
    0x3c65ebe1abd66c55ULL, 0x3feea2f336cf4e62ULL,
    0xbc88a1c52fb3cf42ULL, 0x3feea427543e1a12ULL,
    0xbc9369b6f13b3734ULL, 0x3feea589994cce13ULL,
    0xbc805e843a19ff1eULL, 0x3feea71a4623c7adULL,
    0xbc94d450d872576eULL, 0x3feea8d99b4492edULL,
    0x3c90ad675b0e8a00ULL, 0x3feeaac7d98a6699ULL,
    0x3c8db72fc1f0eab4ULL, 0x3feeace5422aa0dbULL,
    0xbc65b6609cc5e7ffULL, 0x3feeaf3216b5448cULL,
    0x3c7bf68359f35f44ULL, 0x3feeb1ae99157736ULL,
    0xbc93091fa71e3d83ULL, 0x3feeb45b0b91ffc6ULL,
    0xbc5da9b88b6c1e29ULL, 0x3feeb737b0cdc5e5ULL,
    0xbc6c23f97c90b959ULL, 0x3feeba44cbc8520fULL,
    0xbc92434322f4f9aaULL, 0x3feebd829fde4e50ULL,
    0xbc85ca6cd7668e4bULL, 0x3feec0f170ca07baULL,
    0x3c71affc2b91ce27ULL, 0x3feec49182a3f090ULL,
    0x3c6dd235e10a73bbULL, 0x3feec86319e32323ULL,
    0xbc87c50422622263ULL, 0x3feecc667b5de565ULL,
    0x3c8b1c86e3e231d5ULL, 0x3feed09bec4a2d33ULL,
    0xbc91bbd1d3bcbb15ULL, 0x3feed503b23e255dULL,
    0x3c90cc319cee31d2ULL, 0x3feed99e1330b358ULL,
    0x3c8469846e735ab3ULL, 0x3feede6b5579fdbfULL,
    0xbc82dfcd978e9db4ULL, 0x3feee36bbfd3f37aULL,
    0x3c8c1a7792cb3387ULL, 0x3feee89f995ad3adULL,
    0xbc907b8f4ad1d9faULL, 0x3feeee07298db666ULL,
    0xbc55c3d956dcaebaULL, 0x3feef3a2b84f15fbULL,
    0xbc90a40e3da6f640ULL, 0x3feef9728de5593aULL,
    0xbc68d6f438ad9334ULL, 0x3feeff76f2fb5e47ULL,
    0xbc91eee26b588a35ULL, 0x3fef05b030a1064aULL,
    0x3c74ffd70a5fddcdULL, 0x3fef0c1e904bc1d2ULL,
    0xbc91bdfbfa9298acULL, 0x3fef12c25bd71e09ULL,
    0x3c736eae30af0cb3ULL, 0x3fef199bdd85529cULL,
    0x3c8ee3325c9ffd94ULL, 0x3fef20ab5fffd07aULL,
    0x3c84e08fd10959acULL, 0x3fef27f12e57d14bULL,
    0x3c63cdaf384e1a67ULL, 0x3fef2f6d9406e7b5ULL,
    0x3c676b2c6c921968ULL, 0x3fef3720dcef9069ULL,
    0xbc808a1883ccb5d2ULL, 0x3fef3f0b555dc3faULL,
    0xbc8fad5d3ffffa6fULL, 0x3fef472d4a07897cULL,
    0xbc900dae3875a949ULL, 0x3fef4f87080d89f2ULL,
    0x3c74a385a63d07a7ULL, 0x3fef5818dcfba487ULL,
    0xbc82919e2040220fULL, 0x3fef60e316c98398ULL,
    0x3c8e5a50d5c192acULL, 0x3fef69e603db3285ULL,
    0x3c843a59ac016b4bULL, 0x3fef7321f301b460ULL,
    0xbc82d52107b43e1fULL, 0x3fef7c97337b9b5fULL,
    0xbc892ab93b470dc9ULL, 0x3fef864614f5a129ULL,
    0x3c74b604603a88d3ULL, 0x3fef902ee78b3ff6ULL,
    0x3c83c5ec519d7271ULL, 0x3fef9a51fbc74c83ULL,
    0xbc8ff7128fd391f0ULL, 0x3fefa4afa2a490daULL,
    0xbc8dae98e223747dULL, 0x3fefaf482d8e67f1ULL,
    0x3c8ec3bc41aa2008ULL, 0x3fefba1bee615a27ULL,
    0x3c842b94c3a9eb32ULL, 0x3fefc52b376bba97ULL,
    0x3c8a64a931d185eeULL, 0x3fefd0765b6e4540ULL,
    0xbc8e37bae43be3edULL, 0x3fefdbfdad9cbe14ULL,
    0x3c77893b4d91cd9dULL, 0x3fefe7c1819e90d8ULL,
    0x3c5305c14160cc89ULL, 0x3feff3c22b8f71f1ULL,
};

/* The top 12 bits of a double (sign and exponent). */
static inline uint32_t top12(double x)
{
    return (uint32_t)(asuint64(x) >> 52);
}

/* The result scale (1 + tmp) where it may overflow or underflow (512 <= |x| < 1024), without an
 * intermediate rounding; sbits is the bit pattern of scale (with the result's sign) with an exponent that
 * may have overflowed, ki the k of the reduction (its low 32 bits as int32_t: positive may overflow,
 * negative underflow). */
static double specialcase(double tmp, uint64_t sbits, uint64_t ki)
{
    double scale, y;

    if ((ki & 0x80000000) == 0) { /* k > 0: the exponent of scale may have overflowed by <= 460 */
        sbits -= 1009ULL << 52;
        scale = asdouble(sbits);
        y = 0x1p1009 * (scale + scale * tmp);
        return y;
    }
    sbits += 1022ULL << 52; /* k < 0: care in the subnormal range */
    scale = asdouble(sbits);
    y = scale + scale * tmp;
    if (y < 1.0 && y > -1.0) { /* |y| < 1 (fabs is libm) */
        /* round y to double before scaling it into the subnormal range (no double rounding) */
        double hi, lo, one = y < 0.0 ? -1.0 : 1.0;
        lo = scale - y + scale * tmp;
        hi = one + y;
        lo = one - hi + y + lo;
        y = (hi + lo) - one;
        if (y == 0.0) /* the sign of a zero is the result's */
            y = asdouble(sbits & QC_SIGN);
    }
    return 0x1p-1022 * y;
}

#define SIGN_BIAS (0x800 << EXP_TABLE_BITS)

/* sign exp(x + xtail) for a non-NaN x, |xtail| < 2^-8/N and |xtail| <= |x| (exp: xtail = 0); sign_bias
 * SIGN_BIAS makes the sign -1 (pow of a negative x to an odd power). exp_inline of pow.c, whose arithmetic
 * exp.c repeats for xtail = 0. */
static double exp_core(double x, double xtail, uint32_t sign_bias)
{
    uint32_t abstop;
    uint64_t ki, idx, top, sbits;
    double kd, z, r, r2, scale, tail, tmp;

    abstop = top12(x) & 0x7ff;
    if (abstop - top12(0x1p-54) >= top12(512.0) - top12(0x1p-54)) {
        if (abstop - top12(0x1p-54) >= 0x80000000) { /* |x| < 2^-54 (0 included): 1 + x rounds to 1 */
            double one = 1.0 + x;
            return sign_bias ? -one : one;
        }
        if (abstop >= top12(1024.0)) { /* underflow (-Inf included), overflow (+Inf included) */
            double inf_or_zero = asuint64(x) >> 63 ? 0.0 : asdouble(QC_INF);
            return sign_bias ? -inf_or_zero : inf_or_zero;
        }
        abstop = 0; /* large |x|: specialcase below */
    }

    /* exp(x) = 2^(k/N) exp(r), x = k ln2/N + r, integer k, r in [-ln2/2N, ln2/2N] */
    z = InvLn2N * x;
    kd = z + Shift;
    ki = asuint64(kd);
    kd -= Shift;
    r = x + kd * NegLn2hiN + kd * NegLn2loN;
    r += xtail; /* (exact for xtail = 0: r + 0 differs from r only in the sign of a zero, which tmp loses) */
    /* 2^(k/N) ~= scale (1 + tail) */
    idx = 2 * (ki % EXP_N);
    top = (ki + sign_bias) << (52 - EXP_TABLE_BITS);
    tail = asdouble(exp_tab[idx]);
    sbits = exp_tab[idx + 1] + top; /* a valid scale only for -1023 N < k < 1024 N */
    /* exp(x) ~= scale + scale (tail + exp(r) - 1) */
    r2 = r * r;
    tmp = tail + r + r2 * (EC2 + r * EC3) + r2 * r2 * (EC4 + r * EC5);
    if (abstop == 0)
        return specialcase(tmp, sbits, ki);
    scale = asdouble(sbits);
    return scale + scale * tmp;
}

double qc_exp(double x)
{
    if ((asuint64(x) & QC_ABS) > QC_INF)
        return quieted(x);
    return exp_core(x, 0.0, 0);
}

/* log(x) for pow, with 1/c, log(c) rounded to a multiple of 2^-43 and its tail at 128 points c, the
 * subintervals of z in [0x1.69555p-1, 0x1.69555p0] (x = 2^k z); 1/c has few bits, so z/c - 1 is exact. */
static const double Ln2hi = 0x1.62e42fefa3800p-1, Ln2lo = 0x1.ef35793c76730p-45,
                    /* log1p(r) - r on |r| < 0x1.6bp-8: relative error 0x1.11922ap-70; scaled as evaluated */
    A0 = -0x1p-1, A1 = 0x1.555555555556p-2 * -2, A2 = -0x1.0000000000006p-2 * -2, A3 = 0x1.999999959554ep-3 * 4,
                    A4 = -0x1.555555529a47ap-3 * 4, A5 = 0x1.2495b9b4845e9p-3 * -8, A6 = -0x1.0002b8b263fc3p-3 * -8;

#define POW_OFF 0x3fe6955500000000ULL

static const struct {
    double invc, logc, logctail;
} pow_tab[POW_N] = {
#define A(a, b, c) {a, b, c},
    A(0x1.6a00000000000p+0, -0x1.62c82f2b9c800p-2, 0x1.ab42428375680p-48)
    A(0x1.6800000000000p+0, -0x1.5d1bdbf580800p-2, -0x1.ca508d8e0f720p-46)
    A(0x1.6600000000000p+0, -0x1.5767717455800p-2, -0x1.362a4d5b6506dp-45)
    A(0x1.6400000000000p+0, -0x1.51aad872df800p-2, -0x1.684e49eb067d5p-49)
    A(0x1.6200000000000p+0, -0x1.4be5f95777800p-2, -0x1.41b6993293ee0p-47)
    A(0x1.6000000000000p+0, -0x1.4618bc21c6000p-2, 0x1.3d82f484c84ccp-46)
    A(0x1.5e00000000000p+0, -0x1.404308686a800p-2, 0x1.c42f3ed820b3ap-50)
    A(0x1.5c00000000000p+0, -0x1.3a64c55694800p-2, 0x1.0b1c686519460p-45)
    A(0x1.5a00000000000p+0, -0x1.347dd9a988000p-2, 0x1.5594dd4c58092p-45)
    A(0x1.5800000000000p+0, -0x1.2e8e2bae12000p-2, 0x1.67b1e99b72bd8p-45)
    A(0x1.5600000000000p+0, -0x1.2895a13de8800p-2, 0x1.5ca14b6cfb03fp-46)
    A(0x1.5600000000000p+0, -0x1.2895a13de8800p-2, 0x1.5ca14b6cfb03fp-46)
    A(0x1.5400000000000p+0, -0x1.22941fbcf7800p-2, -0x1.65a242853da76p-46)
    A(0x1.5200000000000p+0, -0x1.1c898c1699800p-2, -0x1.fafbc68e75404p-46)
    A(0x1.5000000000000p+0, -0x1.1675cababa800p-2, 0x1.f1fc63382a8f0p-46)
    A(0x1.4e00000000000p+0, -0x1.1058bf9ae4800p-2, -0x1.6a8c4fd055a66p-45)
    A(0x1.4c00000000000p+0, -0x1.0a324e2739000p-2, -0x1.c6bee7ef4030ep-47)
    A(0x1.4a00000000000p+0, -0x1.0402594b4d000p-2, -0x1.036b89ef42d7fp-48)
    A(0x1.4a00000000000p+0, -0x1.0402594b4d000p-2, -0x1.036b89ef42d7fp-48)
    A(0x1.4800000000000p+0, -0x1.fb9186d5e4000p-3, 0x1.d572aab993c87p-47)
    A(0x1.4600000000000p+0, -0x1.ef0adcbdc6000p-3, 0x1.b26b79c86af24p-45)
    A(0x1.4400000000000p+0, -0x1.e27076e2af000p-3, -0x1.72f4f543fff10p-46)
    A(0x1.4200000000000p+0, -0x1.d5c216b4fc000p-3, 0x1.1ba91bbca681bp-45)
    A(0x1.4000000000000p+0, -0x1.c8ff7c79aa000p-3, 0x1.7794f689f8434p-45)
    A(0x1.4000000000000p+0, -0x1.c8ff7c79aa000p-3, 0x1.7794f689f8434p-45)
    A(0x1.3e00000000000p+0, -0x1.bc286742d9000p-3, 0x1.94eb0318bb78fp-46)
    A(0x1.3c00000000000p+0, -0x1.af3c94e80c000p-3, 0x1.a4e633fcd9066p-52)
    A(0x1.3a00000000000p+0, -0x1.a23bc1fe2b000p-3, -0x1.58c64dc46c1eap-45)
    A(0x1.3a00000000000p+0, -0x1.a23bc1fe2b000p-3, -0x1.58c64dc46c1eap-45)
    A(0x1.3800000000000p+0, -0x1.9525a9cf45000p-3, -0x1.ad1d904c1d4e3p-45)
    A(0x1.3600000000000p+0, -0x1.87fa06520d000p-3, 0x1.bbdbf7fdbfa09p-45)
    A(0x1.3400000000000p+0, -0x1.7ab890210e000p-3, 0x1.bdb9072534a58p-45)
    A(0x1.3400000000000p+0, -0x1.7ab890210e000p-3, 0x1.bdb9072534a58p-45)
    A(0x1.3200000000000p+0, -0x1.6d60fe719d000p-3, -0x1.0e46aa3b2e266p-46)
    A(0x1.3000000000000p+0, -0x1.5ff3070a79000p-3, -0x1.e9e439f105039p-46)
    A(0x1.3000000000000p+0, -0x1.5ff3070a79000p-3, -0x1.e9e439f105039p-46)
    A(0x1.2e00000000000p+0, -0x1.526e5e3a1b000p-3, -0x1.0de8b90075b8fp-45)
    A(0x1.2c00000000000p+0, -0x1.44d2b6ccb8000p-3, 0x1.70cc16135783cp-46)
    A(0x1.2c00000000000p+0, -0x1.44d2b6ccb8000p-3, 0x1.70cc16135783cp-46)
    A(0x1.2a00000000000p+0, -0x1.371fc201e9000p-3, 0x1.178864d27543ap-48)
    A(0x1.2800000000000p+0, -0x1.29552f81ff000p-3, -0x1.48d301771c408p-45)
    A(0x1.2600000000000p+0, -0x1.1b72ad52f6000p-3, -0x1.e80a41811a396p-45)
    A(0x1.2600000000000p+0, -0x1.1b72ad52f6000p-3, -0x1.e80a41811a396p-45)
    A(0x1.2400000000000p+0, -0x1.0d77e7cd09000p-3, 0x1.a699688e85bf4p-47)
    A(0x1.2400000000000p+0, -0x1.0d77e7cd09000p-3, 0x1.a699688e85bf4p-47)
    A(0x1.2200000000000p+0, -0x1.fec9131dbe000p-4, -0x1.575545ca333f2p-45)
    A(0x1.2000000000000p+0, -0x1.e27076e2b0000p-4, 0x1.a342c2af0003cp-45)
    A(0x1.2000000000000p+0, -0x1.e27076e2b0000p-4, 0x1.a342c2af0003cp-45)
    A(0x1.1e00000000000p+0, -0x1.c5e548f5bc000p-4, -0x1.d0c57585fbe06p-46)
    A(0x1.1c00000000000p+0, -0x1.a926d3a4ae000p-4, 0x1.53935e85baac8p-45)
    A(0x1.1c00000000000p+0, -0x1.a926d3a4ae000p-4, 0x1.53935e85baac8p-45)
    A(0x1.1a00000000000p+0, -0x1.8c345d631a000p-4, 0x1.37c294d2f5668p-46)
    A(0x1.1a00000000000p+0, -0x1.8c345d631a000p-4, 0x1.37c294d2f5668p-46)
    A(0x1.1800000000000p+0, -0x1.6f0d28ae56000p-4, -0x1.69737c93373dap-45)
    A(0x1.1600000000000p+0, -0x1.51b073f062000p-4, 0x1.f025b61c65e57p-46)
    A(0x1.1600000000000p+0, -0x1.51b073f062000p-4, 0x1.f025b61c65e57p-46)
    A(0x1.1400000000000p+0, -0x1.341d7961be000p-4, 0x1.c5edaccf913dfp-45)
    A(0x1.1400000000000p+0, -0x1.341d7961be000p-4, 0x1.c5edaccf913dfp-45)
    A(0x1.1200000000000p+0, -0x1.16536eea38000p-4, 0x1.47c5e768fa309p-46)
    A(0x1.1000000000000p+0, -0x1.f0a30c0118000p-5, 0x1.d599e83368e91p-45)
    A(0x1.1000000000000p+0, -0x1.f0a30c0118000p-5, 0x1.d599e83368e91p-45)
    A(0x1.0e00000000000p+0, -0x1.b42dd71198000p-5, 0x1.c827ae5d6704cp-46)
    A(0x1.0e00000000000p+0, -0x1.b42dd71198000p-5, 0x1.c827ae5d6704cp-46)
    A(0x1.0c00000000000p+0, -0x1.77458f632c000p-5, -0x1.cfc4634f2a1eep-45)
    A(0x1.0c00000000000p+0, -0x1.77458f632c000p-5, -0x1.cfc4634f2a1eep-45)
    A(0x1.0a00000000000p+0, -0x1.39e87b9fec000p-5, 0x1.502b7f526feaap-48)
    A(0x1.0a00000000000p+0, -0x1.39e87b9fec000p-5, 0x1.502b7f526feaap-48)
    A(0x1.0800000000000p+0, -0x1.f829b0e780000p-6, -0x1.980267c7e09e4p-45)
    A(0x1.0800000000000p+0, -0x1.f829b0e780000p-6, -0x1.980267c7e09e4p-45)
    A(0x1.0600000000000p+0, -0x1.7b91b07d58000p-6, -0x1.88d5493faa639p-45)
    A(0x1.0400000000000p+0, -0x1.fc0a8b0fc0000p-7, -0x1.f1e7cf6d3a69cp-50)
    A(0x1.0400000000000p+0, -0x1.fc0a8b0fc0000p-7, -0x1.f1e7cf6d3a69cp-50)
    A(0x1.0200000000000p+0, -0x1.fe02a6b100000p-8, -0x1.9e23f0dda40e4p-46)
    A(0x1.0200000000000p+0, -0x1.fe02a6b100000p-8, -0x1.9e23f0dda40e4p-46)
    A(0x1.0000000000000p+0, 0x0.0000000000000p+0, 0x0.0000000000000p+0)
    A(0x1.0000000000000p+0, 0x0.0000000000000p+0, 0x0.0000000000000p+0)
    A(0x1.fc00000000000p-1, 0x1.0101575890000p-7, -0x1.0c76b999d2be8p-46)
    A(0x1.f800000000000p-1, 0x1.0205658938000p-6, -0x1.3dc5b06e2f7d2p-45)
    A(0x1.f400000000000p-1, 0x1.8492528c90000p-6, -0x1.aa0ba325a0c34p-45)
    A(0x1.f000000000000p-1, 0x1.0415d89e74000p-5, 0x1.111c05cf1d753p-47)
    A(0x1.ec00000000000p-1, 0x1.466aed42e0000p-5, -0x1.c167375bdfd28p-45)
    A(0x1.e800000000000p-1, 0x1.894aa149fc000p-5, -0x1.97995d05a267dp-46)
    A(0x1.e400000000000p-1, 0x1.ccb73cdddc000p-5, -0x1.a68f247d82807p-46)
    A(0x1.e200000000000p-1, 0x1.eea31c006c000p-5, -0x1.e113e4fc93b7bp-47)
    A(0x1.de00000000000p-1, 0x1.1973bd1466000p-4, -0x1.5325d560d9e9bp-45)
    A(0x1.da00000000000p-1, 0x1.3bdf5a7d1e000p-4, 0x1.cc85ea5db4ed7p-45)
    A(0x1.d600000000000p-1, 0x1.5e95a4d97a000p-4, -0x1.c69063c5d1d1ep-45)
    A(0x1.d400000000000p-1, 0x1.700d30aeac000p-4, 0x1.c1e8da99ded32p-49)
    A(0x1.d000000000000p-1, 0x1.9335e5d594000p-4, 0x1.3115c3abd47dap-45)
    A(0x1.cc00000000000p-1, 0x1.b6ac88dad6000p-4, -0x1.390802bf768e5p-46)
    A(0x1.ca00000000000p-1, 0x1.c885801bc4000p-4, 0x1.646d1c65aacd3p-45)
    A(0x1.c600000000000p-1, 0x1.ec739830a2000p-4, -0x1.dc068afe645e0p-45)
    A(0x1.c400000000000p-1, 0x1.fe89139dbe000p-4, -0x1.534d64fa10afdp-45)
    A(0x1.c000000000000p-1, 0x1.1178e8227e000p-3, 0x1.1ef78ce2d07f2p-45)
    A(0x1.be00000000000p-1, 0x1.1aa2b7e23f000p-3, 0x1.ca78e44389934p-45)
    A(0x1.ba00000000000p-1, 0x1.2d1610c868000p-3, 0x1.39d6ccb81b4a1p-47)
    A(0x1.b800000000000p-1, 0x1.365fcb0159000p-3, 0x1.62fa8234b7289p-51)
    A(0x1.b400000000000p-1, 0x1.4913d8333b000p-3, 0x1.5837954fdb678p-45)
    A(0x1.b200000000000p-1, 0x1.527e5e4a1b000p-3, 0x1.633e8e5697dc7p-45)
    A(0x1.ae00000000000p-1, 0x1.6574ebe8c1000p-3, 0x1.9cf8b2c3c2e78p-46)
    A(0x1.ac00000000000p-1, 0x1.6f0128b757000p-3, -0x1.5118de59c21e1p-45)
    A(0x1.aa00000000000p-1, 0x1.7898d85445000p-3, -0x1.c661070914305p-46)
    A(0x1.a600000000000p-1, 0x1.8beafeb390000p-3, -0x1.73d54aae92cd1p-47)
    A(0x1.a400000000000p-1, 0x1.95a5adcf70000p-3, 0x1.7f22858a0ff6fp-47)
    A(0x1.a000000000000p-1, 0x1.a93ed3c8ae000p-3, -0x1.8724350562169p-45)
    A(0x1.9e00000000000p-1, 0x1.b31d8575bd000p-3, -0x1.c358d4eace1aap-47)
    A(0x1.9c00000000000p-1, 0x1.bd087383be000p-3, -0x1.d4bc4595412b6p-45)
    A(0x1.9a00000000000p-1, 0x1.c6ffbc6f01000p-3, -0x1.1ec72c5962bd2p-48)
    A(0x1.9600000000000p-1, 0x1.db13db0d49000p-3, -0x1.aff2af715b035p-45)
    A(0x1.9400000000000p-1, 0x1.e530effe71000p-3, 0x1.212276041f430p-51)
    A(0x1.9200000000000p-1, 0x1.ef5ade4dd0000p-3, -0x1.a211565bb8e11p-51)
    A(0x1.9000000000000p-1, 0x1.f991c6cb3b000p-3, 0x1.bcbecca0cdf30p-46)
    A(0x1.8c00000000000p-1, 0x1.07138604d5800p-2, 0x1.89cdb16ed4e91p-48)
    A(0x1.8a00000000000p-1, 0x1.0c42d67616000p-2, 0x1.7188b163ceae9p-45)
    A(0x1.8800000000000p-1, 0x1.1178e8227e800p-2, -0x1.c210e63a5f01cp-45)
    A(0x1.8600000000000p-1, 0x1.16b5ccbacf800p-2, 0x1.b9acdf7a51681p-45)
    A(0x1.8400000000000p-1, 0x1.1bf99635a6800p-2, 0x1.ca6ed5147bdb7p-45)
    A(0x1.8200000000000p-1, 0x1.214456d0eb800p-2, 0x1.a87deba46baeap-47)
    A(0x1.7e00000000000p-1, 0x1.2bef07cdc9000p-2, 0x1.a9cfa4a5004f4p-45)
    A(0x1.7c00000000000p-1, 0x1.314f1e1d36000p-2, -0x1.8e27ad3213cb8p-45)
    A(0x1.7a00000000000p-1, 0x1.36b6776be1000p-2, 0x1.16ecdb0f177c8p-46)
    A(0x1.7800000000000p-1, 0x1.3c25277333000p-2, 0x1.83b54b606bd5cp-46)
    A(0x1.7600000000000p-1, 0x1.419b423d5e800p-2, 0x1.8e436ec90e09dp-47)
    A(0x1.7400000000000p-1, 0x1.4718dc271c800p-2, -0x1.f27ce0967d675p-45)
    A(0x1.7200000000000p-1, 0x1.4c9e09e173000p-2, -0x1.e20891b0ad8a4p-45)
    A(0x1.7000000000000p-1, 0x1.522ae0738a000p-2, 0x1.ebe708164c759p-45)
    A(0x1.6e00000000000p-1, 0x1.57bf753c8d000p-2, 0x1.fadedee5d40efp-46)
    A(0x1.6c00000000000p-1, 0x1.5d5bddf596000p-2, -0x1.a0b2a08a465dcp-47)
#undef A
};

/* y + *tail = log(x), y rounded, *tail about 15 more bits; ix the bits of x, subnormals normalized with
 * the exponent borrowing from the sign bit. */
static double log_inline(uint64_t ix, double *tail)
{
    double z, r, y, invc, logc, logctail, kd, hi, t1, t2, lo, lo1, lo2, p;
    double zhi, zlo, rhi, rlo, ar, ar2, ar3, lo3, lo4, arhi, arhi2;
    uint64_t iz, tmp;
    int k, i;

    /* x = 2^k z, z in [OFF, 2 OFF) exact, in the i-th of N subintervals (c near its centre) */
    tmp = ix - POW_OFF;
    i = (int)((tmp >> (52 - POW_LOG_TABLE_BITS)) % POW_N);
    k = (int)(tmp >> 52); /* the top 12 bits as a signed number (an arithmetic shift, written portably) */
    if (k >= 2048)
        k -= 4096;
    iz = ix - (tmp & 0xfffULL << 52);
    z = asdouble(iz);
    kd = (double)k;

    /* log(x) = k Ln2 + log(c) + log1p(z/c - 1) */
    invc = pow_tab[i].invc;
    logc = pow_tab[i].logc;
    logctail = pow_tab[i].logctail;

    /* without fma: z split so that rhi, rlo and rhi * rhi are exact and |rlo| <= |r| */
    zhi = asdouble((iz + (1ULL << 31)) & (~0ULL << 32));
    zlo = z - zhi;
    rhi = zhi * invc - 1.0;
    rlo = zlo * invc;
    r = rhi + rlo;

    /* k Ln2 + log(c) + r */
    t1 = kd * Ln2hi + logc;
    t2 = t1 + r;
    lo1 = kd * Ln2lo + logctail;
    lo2 = t1 - t2 + r;

    ar = A0 * r; /* A0 = -0.5 */
    ar2 = r * ar;
    ar3 = r * ar2;
    /* k Ln2 + log(c) + r + A0 r r */
    arhi = A0 * rhi;
    arhi2 = rhi * arhi;
    hi = t2 + arhi2;
    lo3 = rlo * (ar + arhi);
    lo4 = t2 - hi + arhi2;
    /* p = log1p(r) - r - A0 r r */
    p = (ar3 * (A1 + r * A2 + ar2 * (A3 + r * A4 + ar2 * (A5 + r * A6))));
    lo = lo1 + lo2 + lo3 + lo4 + p;
    y = hi + lo;
    *tail = hi - y + lo;
    return y;
}

double qc_log(double x)
{
    double tail;
    return log_inline(asuint64(x), &tail);
}

/* 0 if iy (a non-zero finite double) is not an integer, 1 if it is odd, 2 if even. */
static int checkint(uint64_t iy)
{
    int e = (int)(iy >> 52 & 0x7ff);
    if (e < 0x3ff)
        return 0;
    if (e > 0x3ff + 52)
        return 2;
    if (iy & ((1ULL << (0x3ff + 52 - e)) - 1))
        return 0;
    if (iy & (1ULL << (0x3ff + 52 - e)))
        return 1;
    return 2;
}

/* 1 if i is the bit pattern of +-0, +-Inf or a NaN. */
static inline int zeroinfnan(uint64_t i)
{
    return 2 * i - 1 >= 2 * QC_INF - 1;
}

double qc_pow(double x, double y)
{
    uint32_t sign_bias = 0;
    uint64_t ix, iy;
    uint32_t topx, topy;
    double lo, hi, ehi, elo, yhi, ylo, lhi, llo;

    if (y == 2.0) /* x^2 rounded once (the general path can be 0.54 ulp off): the power the cores use */
        return (asuint64(x) & QC_ABS) > QC_INF ? quieted(x) : x * x;
    ix = asuint64(x);
    iy = asuint64(y);
    topx = top12(x);
    topy = top12(y);
    if (topx - 0x001 >= 0x7ff - 0x001 || (topy & 0x7ff) - 0x3be >= 0x43e - 0x3be) {
        /* x < 0x1p-1022 (subnormal, zero), Inf or NaN, or |y| < 0x1p-65, |y| >= 0x1p63 or NaN: if
         * |y| > 1075 ln2 2^53 ~= 0x1.749p62 then pow(x, y) = inf or 0, if |y| < 2^-54 / 1075 ~= 0x1.e7b6p-65
         * then pow(x, y) = +-1 */
        if (zeroinfnan(iy)) {
            if (2 * iy == 0) /* y = +-0: 1, also for a NaN x */
                return 1.0;
            if (ix == asuint64(1.0)) /* x = 1: 1, also for a NaN y */
                return 1.0;
            if (2 * ix > 2 * QC_INF || 2 * iy > 2 * QC_INF) /* a NaN: x's if x is one, else y's */
                return 2 * ix > 2 * QC_INF ? quieted(x) : quieted(y);
            if (2 * ix == 2 * asuint64(1.0)) /* x = -1, y = +-Inf */
                return 1.0;
            if ((2 * ix < 2 * asuint64(1.0)) == !(iy >> 63))
                return 0.0; /* |x| < 1 and y = Inf, or |x| > 1 and y = -Inf */
            return y * y;   /* +Inf */
        }
        if (zeroinfnan(ix)) {
            double x2;
            if (2 * ix > 2 * QC_INF) /* x NaN, y neither 0 nor Inf nor NaN */
                return quieted(x);
            x2 = x * x;
            if (ix >> 63 && checkint(iy) == 1)
                x2 = -x2;
            return iy >> 63 ? 1 / x2 : x2; /* x = +-0 or +-Inf */
        }
        /* x and y are non-zero and finite */
        if (ix >> 63) { /* x < 0 */
            int yint = checkint(iy);
            if (yint == 0) /* a negative number to a non-integer power: invalid */
                return asdouble(QC_QNAN);
            if (yint == 1)
                sign_bias = SIGN_BIAS;
            ix &= QC_ABS;
            topx &= 0x7ff;
        }
        if ((topy & 0x7ff) - 0x3be >= 0x43e - 0x3be) {
            /* sign_bias == 0 here because y is not odd */
            if (ix == asuint64(1.0))
                return 1.0;
            if ((topy & 0x7ff) < 0x3be) /* |y| < 2^-65: x^y ~= 1 + y log(x) */
                return ix > asuint64(1.0) ? 1.0 + y : 1.0 - y;
            return (ix > asuint64(1.0)) == (topy < 0x800) ? asdouble(QC_INF) : 0.0; /* overflow, underflow */
        }
        if (topx == 0) { /* subnormal x: normalized, the exponent becoming negative */
            ix = asuint64(x * 0x1p52);
            ix &= QC_ABS;
            ix -= 52ULL << 52;
        }
    }

    hi = log_inline(ix, &lo);
    /* y (hi + lo) without fma: y and hi split in 26-bit halves */
    yhi = asdouble(iy & ~0ULL << 27);
    ylo = y - yhi;
    lhi = asdouble(asuint64(hi) & ~0ULL << 27);
    llo = hi - lhi + lo;
    ehi = yhi * lhi;
    elo = ylo * lhi + y * llo; /* |elo| < |ehi| 2^-25 */
    return exp_core(ehi, elo, sign_bias);
}

/* -- atan and atan2 (FreeBSD msun / fdlibm) ---------------------------------------------------------- */

static const double atanhi[] = {
    4.63647609000806093515e-01, /* atan(0.5)hi 0x3FDDAC67, 0x0561BB4F */
    7.85398163397448278999e-01, /* atan(1.0)hi 0x3FE921FB, 0x54442D18 */
    9.82793723247329054082e-01, /* atan(1.5)hi 0x3FEF730B, 0xD281F69B */
    1.57079632679489655800e+00, /* atan(inf)hi 0x3FF921FB, 0x54442D18 */
};
static const double atanlo[] = {
    2.26987774529616870924e-17, /* atan(0.5)lo 0x3C7A2B7F, 0x222F65E2 */
    3.06161699786838301793e-17, /* atan(1.0)lo 0x3C81A626, 0x33145C07 */
    1.39033110312309984516e-17, /* atan(1.5)lo 0x3C700788, 0x7AF0CBBD */
    6.12323399573676603587e-17, /* atan(inf)lo 0x3C91A626, 0x33145C07 */
};
static const double aT[] = {
    3.33333333333329318027e-01,  /* 0x3FD55555, 0x5555550D */
    -1.99999999998764832476e-01, /* 0xBFC99999, 0x9998EBC4 */
    1.42857142725034663711e-01,  /* 0x3FC24924, 0x920083FF */
    -1.11111104054623557880e-01, /* 0xBFBC71C6, 0xFE231671 */
    9.09088713343650656196e-02,  /* 0x3FB745CD, 0xC54C206E */
    -7.69187620504482999495e-02, /* 0xBFB3B0F2, 0xAF749A6D */
    6.66107313738753120669e-02,  /* 0x3FB10D66, 0xA0D03D51 */
    -5.83357013379057348645e-02, /* 0xBFADDE2D, 0x52DEFD9A */
    4.97687799461593236017e-02,  /* 0x3FA97B4B, 0x24760DEB */
    -3.65315727442169155270e-02, /* 0xBFA2B444, 0x2C6A6C2F */
    1.62858201153657823623e-02,  /* 0x3F90AD3A, 0xE322DA11 */
};
static const double atan_pi = 3.1415926535897931160E+00, /* 0x400921FB, 0x54442D18 */
    atan_pi_lo = 1.2246467991473531772E-16;              /* 0x3CA1A626, 0x33145C07 */

double qc_atan(double x)
{
    double w, s1, s2, z;
    uint32_t ix = (uint32_t)(asuint64(x) >> 32), sign = ix >> 31;
    int id;

    ix &= 0x7fffffff;
    if (ix >= 0x44100000) { /* |x| >= 2^66, Inf or NaN */
        if ((asuint64(x) & QC_ABS) > QC_INF)
            return quieted(x);
        z = atanhi[3] + 0x1p-120;
        return sign ? -z : z;
    }
    if (ix < 0x3fdc0000) {     /* |x| < 0.4375 */
        if (ix < 0x3e400000) /* |x| < 2^-27: atan(x) rounds to x (+-0 and subnormals included) */
            return x;
        id = -1;
    } else {
        x = asdouble(asuint64(x) & QC_ABS);
        if (ix < 0x3ff30000) {     /* |x| < 1.1875 */
            if (ix < 0x3fe60000) { /* 7/16 <= |x| < 11/16 */
                id = 0;
                x = (2.0 * x - 1.0) / (2.0 + x);
            } else { /* 11/16 <= |x| < 19/16 */
                id = 1;
                x = (x - 1.0) / (x + 1.0);
            }
        } else if (ix < 0x40038000) { /* |x| < 2.4375 */
            id = 2;
            x = (x - 1.5) / (1.0 + 1.5 * x);
        } else { /* 2.4375 <= |x| < 2^66 */
            id = 3;
            x = -1.0 / x;
        }
    }
    z = x * x;
    w = z * z;
    /* the sum of aT[i] z^(i+1), i = 0..10, as an odd and an even polynomial */
    s1 = z * (aT[0] + w * (aT[2] + w * (aT[4] + w * (aT[6] + w * (aT[8] + w * aT[10])))));
    s2 = w * (aT[1] + w * (aT[3] + w * (aT[5] + w * (aT[7] + w * aT[9]))));
    if (id < 0)
        return x - x * (s1 + s2);
    z = atanhi[id] - (x * (s1 + s2) - atanlo[id] - x);
    return sign ? -z : z;
}

double qc_atan2(double y, double x)
{
    double z;
    uint64_t bx = asuint64(x), by = asuint64(y);
    uint32_t ix = (uint32_t)(bx >> 32), lx = (uint32_t)bx, iy = (uint32_t)(by >> 32), ly = (uint32_t)by, m;

    if ((bx & QC_ABS) > QC_INF || (by & QC_ABS) > QC_INF) /* a NaN: y's if y is one, else x's, quieted */
        return (by & QC_ABS) > QC_INF ? quieted(y) : quieted(x);
    if (((ix - 0x3ff00000) | lx) == 0) /* x = 1.0 */
        return qc_atan(y);
    m = ((iy >> 31) & 1) | ((ix >> 30) & 2); /* 2 sign(x) + sign(y) */
    ix &= 0x7fffffff;
    iy &= 0x7fffffff;
    if ((iy | ly) == 0) { /* y = +-0 */
        switch (m) {
        case 0:
        case 1:
            return y; /* atan(+-0, +anything) = +-0 */
        case 2:
            return atan_pi; /* atan(+0, -anything) = pi */
        default:
            return -atan_pi; /* atan(-0, -anything) = -pi */
        }
    }
    if ((ix | lx) == 0) /* x = +-0 */
        return m & 1 ? -atan_pi / 2 : atan_pi / 2;
    if (ix == 0x7ff00000) { /* x = +-Inf */
        if (iy == 0x7ff00000) {
            switch (m) {
            case 0:
                return atan_pi / 4;
            case 1:
                return -atan_pi / 4;
            case 2:
                return 3 * atan_pi / 4;
            default:
                return -3 * atan_pi / 4;
            }
        }
        switch (m) {
        case 0:
            return 0.0;
        case 1:
            return -0.0;
        case 2:
            return atan_pi;
        default:
            return -atan_pi;
        }
    }
    if (ix + (64u << 20) < iy || iy == 0x7ff00000) /* |y/x| > 2^64 */
        return m & 1 ? -atan_pi / 2 : atan_pi / 2;
    if ((m & 2) && iy + (64u << 20) < ix) /* |y/x| < 2^-64, x < 0 */
        z = 0.0;
    else
        z = qc_atan(asdouble(asuint64(y / x) & QC_ABS));
    switch (m) {
    case 0:
        return z; /* atan(+, +) */
    case 1:
        return -z; /* atan(-, +) */
    case 2:
        return atan_pi - (z - atan_pi_lo); /* atan(+, -) */
    default:
        return (z - atan_pi_lo) - atan_pi; /* atan(-, -) */
    }
}
