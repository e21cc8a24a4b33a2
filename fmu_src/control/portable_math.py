"""Portable sin, cos, exp, log, pow, atan and atan2: the doubles of native/src/core/qc_math.c, on every platform.

Each function performs, in Python floats and ints, the IEEE-754 double operations of its C twin in the
same order, so the two return the same bits for every argument (tested against the C through ctypes).
Neither calls the platform's libm for a value that could differ between platforms: only `abs`, the
comparisons, `math.frexp` and `math.ldexp` (exact: they read or set the exponent) and `math.floor` of an
integer-valued double. The module imports nothing beyond the standard library (the Python FMUs may not
import numpy).

Origin (see qc_math.c for what changed and why): sin and cos are FreeBSD msun's fdlibm code (s_sin.c,
s_cos.c, k_sin.c, k_cos.c, e_rem_pio2.c, k_rem_pio2.c) as musl carries it; exp and pow are Arm
optimized-routines (math/exp.c, pow.c, exp_data.c, pow_log_data.c) as musl carries it, on their paths
without fused multiply-add; atan and atan2 are FreeBSD msun's fdlibm code (s_atan.c, e_atan2.c) as musl carries it.

    Copyright (C) 1993 by Sun Microsystems, Inc. All rights reserved.
    Developed at SunSoft, a Sun Microsystems, Inc. business.
    Permission to use, copy, modify, and distribute this
    software is freely granted, provided that this notice
    is preserved.

    Copyright (c) 2018, Arm Limited. SPDX-License-Identifier: MIT
    Permission is hereby granted, free of charge, to any person obtaining a copy of this software and
    associated documentation files (the "Software"), to deal in the Software without restriction,
    including without limitation the rights to use, copy, modify, merge, publish, distribute,
    sublicense, and/or sell copies of the Software, and to permit persons to whom the Software is
    furnished to do so, subject to the following conditions: The above copyright notice and this
    permission notice shall be included in all copies or substantial portions of the Software. THE
    SOFTWARE IS PROVIDED "AS IS", WITHOUT WARRANTY OF ANY KIND, EXPRESS OR IMPLIED, INCLUDING BUT NOT
    LIMITED TO THE WARRANTIES OF MERCHANTABILITY, FITNESS FOR A PARTICULAR PURPOSE AND NONINFRINGEMENT.
    IN NO EVENT SHALL THE AUTHORS OR COPYRIGHT HOLDERS BE LIABLE FOR ANY CLAIM, DAMAGES OR OTHER
    LIABILITY, WHETHER IN AN ACTION OF CONTRACT, TORT OR OTHERWISE, ARISING FROM, OUT OF OR IN
    CONNECTION WITH THE SOFTWARE OR THE USE OR OTHER DEALINGS IN THE SOFTWARE.

The four functions are drop-in replacements of math.sin, math.cos, math.exp and math.pow: where the math
module raises, they raise the same exception with the same message (ValueError "math domain error" for
sin(inf), cos(inf), pow(-2, 0.5) and pow(0, -1); OverflowError "math range error" when exp or pow of finite
arguments overflows), and elsewhere they return the double qc_math.c returns (which is the quiet NaN or
+-Inf in the cases the Python functions raise). A NaN argument gives itself, quieted.

Where C tests the bits of a double (its high word against a constant), this module compares |x| with
the double those bits start (exact: positive doubles order as their bit patterns), and where C builds a
power of two in the exponent field it multiplies by the same power of two; the comments name the C test.
"""

from __future__ import annotations

import struct
from math import floor, frexp, ldexp

__all__ = ["sin", "cos", "exp", "log", "pow", "atan", "atan2"]

_D = struct.Struct("<d")
_Q = struct.Struct("<Q")
_MASK64 = (1 << 64) - 1


def _bits(x: float) -> int:
    """The IEEE-754 bit pattern of x (asuint64)."""
    return _Q.unpack(_D.pack(x))[0]


def _double(i: int) -> float:
    """The double of a bit pattern (asdouble)."""
    return _D.unpack(_Q.pack(i & _MASK64))[0]


def _hw(h: int) -> float:
    """The smallest double whose high word is h: |x| < _hw(h + 1) is C's `ix <= h`."""
    return _double(h << 32)


_INF = _double(0x7FF0000000000000)
_QNAN = _double(0x7FF8000000000000)  # the result of an invalid operation, on every platform


def _quieted(x: float) -> float:
    """A NaN argument, quieted, sign and payload kept (no arithmetic: hardware NaN rules differ)."""
    return _double(_bits(x) | 0x0008000000000000)


# -- sin and cos (FreeBSD msun / fdlibm) ----------------------------------------------------------------

# k_sin.c: sin(x + y) on ~[-pi/4, pi/4], degree 13
_S1 = -1.66666666666666324348e-01  # 0xBFC55555, 0x55555549
_S2 = 8.33333333332248946124e-03  # 0x3F811111, 0x1110F8A6
_S3 = -1.98412698298579493134e-04  # 0xBF2A01A0, 0x19C161D5
_S4 = 2.75573137070700676789e-06  # 0x3EC71DE3, 0x57B1FE7D
_S5 = -2.50507602534068634195e-08  # 0xBE5AE5E6, 0x8A2B9CEB
_S6 = 1.58969099521155010221e-10  # 0x3DE5D93A, 0x5ACFD57C
# k_cos.c: cos(x + y) on [-pi/4, pi/4], degree 14
_C1 = 4.16666666666666019037e-02  # 0x3FA55555, 0x5555554C
_C2 = -1.38888888888741095749e-03  # 0xBF56C16C, 0x16C15177
_C3 = 2.48015872894767294178e-05  # 0x3EFA01A0, 0x19CB1590
_C4 = -2.75573143513906633035e-07  # 0xBE927E4F, 0x809C52AD
_C5 = 2.08757232129817482790e-09  # 0x3E21EE9E, 0xBDB4B1C4
_C6 = -1.13596475577881948265e-11  # 0xBDA8FAE9, 0xBE8838D4


# k_rem_pio2.c: 2/pi in 24-bit pieces, and pi/2 in 24-bit pieces
# fmt: off
_IPIO2 = (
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
)
# fmt: on
_PIO2 = (
    1.57079625129699707031e00,  # 0x3FF921FB, 0x40000000
    7.54978941586159635335e-08,  # 0x3E74442D, 0x00000000
    5.39030252995776476554e-15,  # 0x3CF84698, 0x80000000
    3.28200341580791294123e-22,  # 0x3B78CC51, 0x60000000
    1.27065575308067607349e-29,  # 0x39F01B83, 0x80000000
    1.22933308981111328932e-36,  # 0x387A2520, 0x40000000
    2.73370053816464559624e-44,  # 0x36E38222, 0x80000000
    2.16741683877804819444e-51,  # 0x3569F31D, 0x00000000
)
_TWO24 = 16777216.0
_TWOM24 = 1.0 / _TWO24


def _rem_pio2_large(x: list[float], e0: int) -> tuple[int, float, float]:
    """rem_pio2_large for double precision (jk = jp = 4): (n & 7, y0, y1) for x in 24-bit pieces."""
    jk = jp = 4
    jx = len(x) - 1
    jv = (e0 - 3) // 24 if e0 >= 3 else 0  # C truncates; a negative quotient is clamped to 0 there
    q0 = e0 - 24 * (jv + 1)
    f = [0.0] * 20
    q = [0.0] * 20
    fq = [0.0] * 20
    iq = [0] * 20
    j = jv - jx
    for i in range(jx + jk + 1):
        f[i] = 0.0 if j < 0 else float(_IPIO2[j])
        j += 1
    for i in range(jk + 1):
        fw = 0.0
        for j in range(jx + 1):
            fw += x[j] * f[jx + i - j]
        q[i] = fw
    jz = jk
    while True:  # recompute
        z = q[jz]
        i = 0
        for j in range(jz, 0, -1):  # distill q[] into iq[] reversingly
            fw = float(int(_TWOM24 * z))
            iq[i] = int(z - _TWO24 * fw)
            z = q[j - 1] + fw
            i += 1
        z = z * ldexp(1.0, q0)  # scalbn(z, q0): exact
        z -= 8.0 * float(floor(z * 0.125))  # trim off integer >= 8 (z >= 0)
        n = int(z)
        z -= float(n)
        ih = 0
        if q0 > 0:
            i = iq[jz - 1] >> (24 - q0)
            n += i
            iq[jz - 1] -= i << (24 - q0)
            ih = iq[jz - 1] >> (23 - q0)
        elif q0 == 0:
            ih = iq[jz - 1] >> 23
        elif z >= 0.5:
            ih = 2
        if ih > 0:  # q > 0.5
            n += 1
            carry = 0
            for i in range(jz):  # 1 - q
                j = iq[i]
                if carry == 0:
                    if j != 0:
                        carry = 1
                        iq[i] = 0x1000000 - j
                else:
                    iq[i] = 0xFFFFFF - j
            if q0 == 1:
                iq[jz - 1] &= 0x7FFFFF
            elif q0 == 2:
                iq[jz - 1] &= 0x3FFFFF
            if ih == 2:
                z = 1.0 - z
                if carry != 0:
                    z -= ldexp(1.0, q0)
        if z == 0.0:
            j = 0
            for i in range(jz - 1, jk - 1, -1):
                j |= iq[i]
            if j == 0:  # the fraction cancelled: more terms
                k = 1
                while iq[jk - k] == 0:
                    k += 1
                for i in range(jz + 1, jz + k + 1):
                    f[jx + i] = float(_IPIO2[jv + i])
                    fw = 0.0
                    for j in range(jx + 1):
                        fw += x[j] * f[jx + i - j]
                    q[i] = fw
                jz += k
                continue
        break
    if z == 0.0:  # chop off zero terms
        jz -= 1
        q0 -= 24
        while iq[jz] == 0:
            jz -= 1
            q0 -= 24
    else:  # break z into 24-bit pieces if necessary
        z = z * ldexp(1.0, -q0)
        if z >= _TWO24:
            fw = float(int(_TWOM24 * z))
            iq[jz] = int(z - _TWO24 * fw)
            jz += 1
            q0 += 24
            iq[jz] = int(fw)
        else:
            iq[jz] = int(z)
    fw = ldexp(1.0, q0)
    for i in range(jz, -1, -1):
        q[i] = fw * float(iq[i])
        fw *= _TWOM24
    for i in range(jz, -1, -1):
        fw = 0.0
        k = 0
        while k <= jp and k <= jz - i:
            fw += _PIO2[k] * q[i + k]
            k += 1
        fq[jz - i] = fw
    fw = 0.0
    for i in range(jz, -1, -1):
        fw += fq[i]
    y0 = fw if ih == 0 else -fw
    fw = fq[0] - fw
    for i in range(1, jz + 1):
        fw += fq[i]
    y1 = fw if ih == 0 else -fw
    return n & 7, y0, y1


# e_rem_pio2.c
_TOINT = 6755399441055744.0  # 0x1.8p52
_PIO4 = float.fromhex("0x1.921fb54442d18p-1")
_INVPIO2 = 6.36619772367581382433e-01  # 0x3FE45F30, 0x6DC9C883
_PIO2_1 = 1.57079632673412561417e00  # 0x3FF921FB, 0x54400000
_PIO2_1T = 6.07710050650619224932e-11  # 0x3DD0B461, 0x1A626331
_PIO2_2 = 6.07710050630396597660e-11  # 0x3DD0B461, 0x1A600000
_PIO2_2T = 2.02226624879595063154e-21  # 0x3BA3198A, 0x2E037073
_PIO2_3 = 2.02226624871116645580e-21  # 0x3BA3198A, 0x2E000000
_PIO2_3T = 8.47842766036889956997e-32  # 0x397B839A, 0x252049C1
# the high-word tests of sin, cos and rem_pio2 as bounds on |x|
_B_PIO4 = _hw(0x3FE921FB + 1)  # ix <= 0x3fe921fb: |x| ~< pi/4
_B_SIN_TINY = _hw(0x3E500000)  # ix < 0x3e500000: |x| < 2^-26
_B_COS_TINY = _hw(0x3E46A09E)  # ix < 0x3e46a09e: |x| < 2^-27 sqrt(2)
_B_5PIO4 = _hw(0x400F6A7A + 1)  # ix <= 0x400f6a7a
_B_3PIO4 = _hw(0x4002D97C + 1)  # ix <= 0x4002d97c
_B_9PIO4 = _hw(0x401C463B + 1)  # ix <= 0x401c463b
_B_7PIO4 = _hw(0x4015FDBC + 1)  # ix <= 0x4015fdbc
_B_MEDIUM = _hw(0x413921FB)  # ix < 0x413921fb: |x| ~< 2^20 pi/2


_NEAR_PIO2 = (_hw(0x3FF921FB), _hw(0x3FF921FB + 1))  # ix == h: the multiples of pi/2 that cancel
_NEAR_PI = (_hw(0x400921FB), _hw(0x400921FB + 1))
_NEAR_3PIO2 = (_hw(0x4012D97C), _hw(0x4012D97C + 1))
_NEAR_2PI = (_hw(0x401921FB), _hw(0x401921FB + 1))
_P2_OFF = 1074
_P2 = tuple(ldexp(1.0, e) for e in range(-_P2_OFF, 1024))  # 2^e = _P2[e + _P2_OFF], exact


def _reduced(x: float, ax: float, quadrant: int) -> float:
    """sin(x + quadrant pi/2) for pi/4 ~< |x| = ax < Inf: rem_pio2, then the kernel of the quadrant.

    rem_pio2 gives n and y0 + y1 = x - n pi/2: Cody-Waite with pi/2 in 33-bit pieces up to |x| ~< 2^20 pi/2
    (the small multiples first, except those that cancel), Payne-Hanek beyond. Then, with n + quadrant
    mod 4 = 0, 1, 2, 3: k_sin, k_cos, -k_sin, -k_cos of (y0, y1) (cos(x) is sin(x + pi/2))."""
    if ax < _B_5PIO4 and not (_NEAR_PIO2[0] <= ax < _NEAR_PIO2[1] or _NEAR_PI[0] <= ax < _NEAR_PI[1]):
        k = 1 if ax < _B_3PIO4 else 2
        medium = False
    elif _B_5PIO4 <= ax < _B_9PIO4 and not (_NEAR_3PIO2[0] <= ax < _NEAR_3PIO2[1] or _NEAR_2PI[0] <= ax < _NEAR_2PI[1]):
        k = 3 if ax < _B_7PIO4 else 4
        medium = False
    else:
        medium = True
    if not medium:  # |x| - k pi/2, one round good to 85 bits
        if x > 0.0:
            z = x - k * _PIO2_1
            y0 = z - k * _PIO2_1T
            y1 = (z - y0) - k * _PIO2_1T
            n = k
        else:
            z = x + k * _PIO2_1
            y0 = z + k * _PIO2_1T
            y1 = (z - y0) + k * _PIO2_1T
            n = -k
    elif ax < _B_MEDIUM:
        fn = x * _INVPIO2 + _TOINT - _TOINT  # rint(x / (pi/2))
        n = int(fn)
        r = x - fn * _PIO2_1
        w = fn * _PIO2_1T  # 1st round, good to 85 bits
        if r - w < -_PIO4:  # (matters only with directed rounding)
            n -= 1
            fn -= 1
            r = x - fn * _PIO2_1
            w = fn * _PIO2_1T
        elif r - w > _PIO4:
            n += 1
            fn += 1
            r = x - fn * _PIO2_1
            w = fn * _PIO2_1T
        y0 = r - w
        # C: ex - ey > 16, ex and ey the biased exponents of x and y0: |y0| < 2^(ex - 1023 - 16)
        ex = frexp(x)[1] + _P2_OFF
        if abs(y0) < _P2[ex - 17]:  # 2nd round, good to 118 bits
            t = r
            w = fn * _PIO2_2
            r = t - w
            w = fn * _PIO2_2T - ((t - r) - w)
            y0 = r - w
            if abs(y0) < _P2[ex - 50]:  # ex - ey > 49: 3rd round, good to 151 bits
                t = r
                w = fn * _PIO2_3
                r = t - w
                w = fn * _PIO2_3T - ((t - r) - w)
                y0 = r - w
        y1 = (r - y0) - w
    else:  # large: |x| scaled into [2^23, 2^24) in 24-bit pieces, e0 = ilogb(x) - 23
        m, e = frexp(ax)
        z = m * _TWO24
        tx = [0.0, 0.0, 0.0]
        for i in range(2):
            tx[i] = float(int(z))
            z = (z - tx[i]) * _TWO24
        tx[2] = z
        i = 2
        while tx[i] == 0.0:  # skip zero terms; the first is non-zero
            i -= 1
        n, y0, y1 = _rem_pio2_large(tx[: i + 1], e - 24)
        if x < 0.0:
            n, y0, y1 = -n, -y0, -y1
    n += quadrant
    z = y0 * y0
    w = z * z
    if n & 1 == 0:  # k_sin(y0, y1, 1)
        r = _S2 + z * (_S3 + z * _S4) + z * w * (_S5 + z * _S6)
        v = z * y0
        s = y0 - ((z * (0.5 * y1 - v * r) - y1) - v * _S1)
    else:  # k_cos(y0, y1)
        r = z * (_C1 + z * (_C2 + z * _C3)) + w * w * (_C4 + z * (_C5 + z * _C6))
        hz = 0.5 * z
        w = 1.0 - hz
        s = w + (((1.0 - w) - hz) + (z * r - y0 * y1))
    return s if n & 2 == 0 else -s


def _trig_special(x: float) -> float:
    """sin or cos of Inf or NaN: a NaN quieted; Inf raises as math.sin does (C: the quiet NaN)."""
    if x != x:
        return _quieted(x)
    raise ValueError("math domain error")


def sin(x: float) -> float:
    """sin(x), the bits of qc_sin: error < 1 ulp; +-0 and subnormals give themselves; ValueError for +-Inf."""
    ax = abs(x)
    if ax < _B_PIO4:
        if ax < _B_SIN_TINY:  # sin(x) rounds to x
            return float(x)
        z = x * x  # k_sin(x, 0, 0)
        w = z * z
        r = _S2 + z * (_S3 + z * _S4) + z * w * (_S5 + z * _S6)
        return x + z * x * (_S1 + z * r)
    if ax < _INF:
        return _reduced(x, ax, 0)
    return _trig_special(x)


def cos(x: float) -> float:
    """cos(x), the bits of qc_cos: error < 1 ulp; ValueError for +-Inf."""
    ax = abs(x)
    if ax < _B_PIO4:
        if ax < _B_COS_TINY:  # cos(x) rounds to 1
            return 1.0
        z = x * x  # k_cos(x, 0)
        w = z * z
        r = z * (_C1 + z * (_C2 + z * _C3)) + w * w * (_C4 + z * (_C5 + z * _C6))
        hz = 0.5 * z
        w = 1.0 - hz
        return w + (((1.0 - w) - hz) + (z * r - x * 0.0))
    if ax < _INF:
        return _reduced(x, ax, 1)
    return _trig_special(x)


# -- exp and pow (Arm optimized-routines) ------------------------------------------------------------------

_N = 128  # 1 << EXP_TABLE_BITS
_INVLN2N = float.fromhex("0x1.71547652b82fep0") * _N
_NEGLN2HIN = float.fromhex("-0x1.62e42fefa0000p-8")
_NEGLN2LON = float.fromhex("-0x1.cf79abc9e3b3ap-47")
_SHIFT = 6755399441055744.0  # 0x1.8p52
_EC2 = float.fromhex("0x1.ffffffffffdbdp-2")
_EC3 = float.fromhex("0x1.555555555543cp-3")
_EC4 = float.fromhex("0x1.55555cf172b91p-5")
_EC5 = float.fromhex("0x1.1111167a4d017p-7")
# 2^(k/N) ~= H[k] (1 + T[k]): _EXP_TAB[2k] = asuint64(T[k]), _EXP_TAB[2k + 1] = asuint64(H[k]) - (k << 52)/N
# fmt: off
_EXP_TAB = (
    0x0, 0x3ff0000000000000, 0x3c9b3b4f1a88bf6e, 0x3feff63da9fb3335,
    0xbc7160139cd8dc5d, 0x3fefec9a3e778061, 0xbc905e7a108766d1, 0x3fefe315e86e7f85,
    0x3c8cd2523567f613, 0x3fefd9b0d3158574, 0xbc8bce8023f98efa, 0x3fefd06b29ddf6de,
    0x3c60f74e61e6c861, 0x3fefc74518759bc8, 0x3c90a3e45b33d399, 0x3fefbe3ecac6f383,
    0x3c979aa65d837b6d, 0x3fefb5586cf9890f, 0x3c8eb51a92fdeffc, 0x3fefac922b7247f7,
    0x3c3ebe3d702f9cd1, 0x3fefa3ec32d3d1a2, 0xbc6a033489906e0b, 0x3fef9b66affed31b,
    0xbc9556522a2fbd0e, 0x3fef9301d0125b51, 0xbc5080ef8c4eea55, 0x3fef8abdc06c31cc,
    0xbc91c923b9d5f416, 0x3fef829aaea92de0, 0x3c80d3e3e95c55af, 0x3fef7a98c8a58e51,
    0xbc801b15eaa59348, 0x3fef72b83c7d517b, 0xbc8f1ff055de323d, 0x3fef6af9388c8dea,
    0x3c8b898c3f1353bf, 0x3fef635beb6fcb75, 0xbc96d99c7611eb26, 0x3fef5be084045cd4,
    0x3c9aecf73e3a2f60, 0x3fef54873168b9aa, 0xbc8fe782cb86389d, 0x3fef4d5022fcd91d,
    0x3c8a6f4144a6c38d, 0x3fef463b88628cd6, 0x3c807a05b0e4047d, 0x3fef3f49917ddc96,
    0x3c968efde3a8a894, 0x3fef387a6e756238, 0x3c875e18f274487d, 0x3fef31ce4fb2a63f,
    0x3c80472b981fe7f2, 0x3fef2b4565e27cdd, 0xbc96b87b3f71085e, 0x3fef24dfe1f56381,
    0x3c82f7e16d09ab31, 0x3fef1e9df51fdee1, 0xbc3d219b1a6fbffa, 0x3fef187fd0dad990,
    0x3c8b3782720c0ab4, 0x3fef1285a6e4030b, 0x3c6e149289cecb8f, 0x3fef0cafa93e2f56,
    0x3c834d754db0abb6, 0x3fef06fe0a31b715, 0x3c864201e2ac744c, 0x3fef0170fc4cd831,
    0x3c8fdd395dd3f84a, 0x3feefc08b26416ff, 0xbc86a3803b8e5b04, 0x3feef6c55f929ff1,
    0xbc924aedcc4b5068, 0x3feef1a7373aa9cb, 0xbc9907f81b512d8e, 0x3feeecae6d05d866,
    0xbc71d1e83e9436d2, 0x3feee7db34e59ff7, 0xbc991919b3ce1b15, 0x3feee32dc313a8e5,
    0x3c859f48a72a4c6d, 0x3feedea64c123422, 0xbc9312607a28698a, 0x3feeda4504ac801c,
    0xbc58a78f4817895b, 0x3feed60a21f72e2a, 0xbc7c2c9b67499a1b, 0x3feed1f5d950a897,
    0x3c4363ed60c2ac11, 0x3feece086061892d, 0x3c9666093b0664ef, 0x3feeca41ed1d0057,
    0x3c6ecce1daa10379, 0x3feec6a2b5c13cd0, 0x3c93ff8e3f0f1230, 0x3feec32af0d7d3de,
    0x3c7690cebb7aafb0, 0x3feebfdad5362a27, 0x3c931dbdeb54e077, 0x3feebcb299fddd0d,
    0xbc8f94340071a38e, 0x3feeb9b2769d2ca7, 0xbc87deccdc93a349, 0x3feeb6daa2cf6642,
    0xbc78dec6bd0f385f, 0x3feeb42b569d4f82, 0xbc861246ec7b5cf6, 0x3feeb1a4ca5d920f,
    0x3c93350518fdd78e, 0x3feeaf4736b527da, 0x3c7b98b72f8a9b05, 0x3feead12d497c7fd,
    0x3c9063e1e21c5409, 0x3feeab07dd485429, 0x3c34c7855019c6ea, 0x3feea9268a5946b7,
    0x3c9432e62b64c035, 0x3feea76f15ad2148, 0xbc8ce44a6199769f, 0x3feea5e1b976dc09,
    0xbc8c33c53bef4da8, 0x3feea47eb03a5585, 0xbc845378892be9ae, 0x3feea34634ccc320,
    0xbc93cedd78565858, 0x3feea23882552225, 0x3c5710aa807e1964, 0x3feea155d44ca973,
    0xbc93b3efbf5e2228, 0x3feea09e667f3bcd, 0xbc6a12ad8734b982, 0x3feea012750bdabf,
    0xbc6367efb86da9ee, 0x3fee9fb23c651a2f, 0xbc80dc3d54e08851, 0x3fee9f7df9519484,
    0xbc781f647e5a3ecf, 0x3fee9f75e8ec5f74, 0xbc86ee4ac08b7db0, 0x3fee9f9a48a58174,
    0xbc8619321e55e68a, 0x3fee9feb564267c9, 0x3c909ccb5e09d4d3, 0x3feea0694fde5d3f,
    0xbc7b32dcb94da51d, 0x3feea11473eb0187, 0x3c94ecfd5467c06b, 0x3feea1ed0130c132,
    0x3c65ebe1abd66c55, 0x3feea2f336cf4e62, 0xbc88a1c52fb3cf42, 0x3feea427543e1a12,
    0xbc9369b6f13b3734, 0x3feea589994cce13, 0xbc805e843a19ff1e, 0x3feea71a4623c7ad,
    0xbc94d450d872576e, 0x3feea8d99b4492ed, 0x3c90ad675b0e8a00, 0x3feeaac7d98a6699,
    0x3c8db72fc1f0eab4, 0x3feeace5422aa0db, 0xbc65b6609cc5e7ff, 0x3feeaf3216b5448c,
    0x3c7bf68359f35f44, 0x3feeb1ae99157736, 0xbc93091fa71e3d83, 0x3feeb45b0b91ffc6,
    0xbc5da9b88b6c1e29, 0x3feeb737b0cdc5e5, 0xbc6c23f97c90b959, 0x3feeba44cbc8520f,
    0xbc92434322f4f9aa, 0x3feebd829fde4e50, 0xbc85ca6cd7668e4b, 0x3feec0f170ca07ba,
    0x3c71affc2b91ce27, 0x3feec49182a3f090, 0x3c6dd235e10a73bb, 0x3feec86319e32323,
    0xbc87c50422622263, 0x3feecc667b5de565, 0x3c8b1c86e3e231d5, 0x3feed09bec4a2d33,
    0xbc91bbd1d3bcbb15, 0x3feed503b23e255d, 0x3c90cc319cee31d2, 0x3feed99e1330b358,
    0x3c8469846e735ab3, 0x3feede6b5579fdbf, 0xbc82dfcd978e9db4, 0x3feee36bbfd3f37a,
    0x3c8c1a7792cb3387, 0x3feee89f995ad3ad, 0xbc907b8f4ad1d9fa, 0x3feeee07298db666,
    0xbc55c3d956dcaeba, 0x3feef3a2b84f15fb, 0xbc90a40e3da6f640, 0x3feef9728de5593a,
    0xbc68d6f438ad9334, 0x3feeff76f2fb5e47, 0xbc91eee26b588a35, 0x3fef05b030a1064a,
    0x3c74ffd70a5fddcd, 0x3fef0c1e904bc1d2, 0xbc91bdfbfa9298ac, 0x3fef12c25bd71e09,
    0x3c736eae30af0cb3, 0x3fef199bdd85529c, 0x3c8ee3325c9ffd94, 0x3fef20ab5fffd07a,
    0x3c84e08fd10959ac, 0x3fef27f12e57d14b, 0x3c63cdaf384e1a67, 0x3fef2f6d9406e7b5,
    0x3c676b2c6c921968, 0x3fef3720dcef9069, 0xbc808a1883ccb5d2, 0x3fef3f0b555dc3fa,
    0xbc8fad5d3ffffa6f, 0x3fef472d4a07897c, 0xbc900dae3875a949, 0x3fef4f87080d89f2,
    0x3c74a385a63d07a7, 0x3fef5818dcfba487, 0xbc82919e2040220f, 0x3fef60e316c98398,
    0x3c8e5a50d5c192ac, 0x3fef69e603db3285, 0x3c843a59ac016b4b, 0x3fef7321f301b460,
    0xbc82d52107b43e1f, 0x3fef7c97337b9b5f, 0xbc892ab93b470dc9, 0x3fef864614f5a129,
    0x3c74b604603a88d3, 0x3fef902ee78b3ff6, 0x3c83c5ec519d7271, 0x3fef9a51fbc74c83,
    0xbc8ff7128fd391f0, 0x3fefa4afa2a490da, 0xbc8dae98e223747d, 0x3fefaf482d8e67f1,
    0x3c8ec3bc41aa2008, 0x3fefba1bee615a27, 0x3c842b94c3a9eb32, 0x3fefc52b376bba97,
    0x3c8a64a931d185ee, 0x3fefd0765b6e4540, 0xbc8e37bae43be3ed, 0x3fefdbfdad9cbe14,
    0x3c77893b4d91cd9d, 0x3fefe7c1819e90d8, 0x3c5305c14160cc89, 0x3feff3c22b8f71f1,
)
# fmt: on
_TAIL = tuple(_double(_EXP_TAB[2 * k]) for k in range(_N))
_H = tuple(_double(_EXP_TAB[2 * k + 1] + (k << 45)) for k in range(_N))  # in [1, 2)
_TWO1009 = ldexp(1.0, 1009)
_TWOM1022 = ldexp(1.0, -1022)
_TINY = ldexp(1.0, -54)


def _special(tmp: float, j: int, n: int, sign: float) -> float:
    """specialcase: sign 2^(n/N) (1 + tmp) where it may overflow or underflow (512 <= |x| < 1024), sign +-1.0."""
    q = n >> 7
    if n >= 0:  # C: (ki & 0x80000000) == 0; the scale's exponent may overflow: scaled by 2^-1009 first
        scale = sign * (_H[j] * _P2[q - 1009 + _P2_OFF])
        return _TWO1009 * (scale + scale * tmp)
    scale = sign * (_H[j] * _P2[q + 1022 + _P2_OFF])
    y = scale + scale * tmp
    if -1.0 < y < 1.0:  # round y to double before scaling it into the subnormal range
        one = -1.0 if y < 0.0 else 1.0
        lo = scale - y + scale * tmp
        hi = one + y
        lo = one - hi + y + lo
        y = (hi + lo) - one
        if y == 0.0:
            y = -0.0 if sign < 0.0 else 0.0
    return _TWOM1022 * y


def _exp_core(x: float, xtail: float, negative: bool) -> float:
    """exp_core: +-exp(x + xtail) for a non-NaN x (exp: xtail = 0; pow: negative for an odd power of x < 0)."""
    ax = abs(x)
    special = False
    if not _TINY <= ax < 512.0:  # C: abstop outside [top12(2^-54), top12(512))
        if ax < _TINY:  # 1 + x rounds to 1
            one = 1.0 + x
            return -one if negative else one
        if not ax < 1024.0:  # underflow (-Inf included), overflow (+Inf included)
            inf_or_zero = 0.0 if x < 0.0 else _INF
            return -inf_or_zero if negative else inf_or_zero
        special = True
    # exp(x) = 2^(k/N) exp(r), x = k ln2/N + r; the bits of kd + Shift are 0x4338000000000000 + k
    kd = _INVLN2N * x + _SHIFT
    kd -= _SHIFT
    n = int(kd)
    r = x + kd * _NEGLN2HIN + kd * _NEGLN2LON
    r += xtail
    j = n & 127  # ki % N
    r2 = r * r
    tmp = _TAIL[j] + r + r2 * (_EC2 + r * _EC3) + r2 * r2 * (_EC4 + r * _EC5)
    sign = -1.0 if negative else 1.0  # SIGN_BIAS: the sign bit of sbits
    if special:
        return _special(tmp, j, n, sign)
    scale = sign * (_H[j] * _P2[(n >> 7) + _P2_OFF])  # asdouble(T[idx + 1] + (ki << 45)): H[j] 2^(k >> 7)
    return scale + scale * tmp


def exp(x: float) -> float:
    """e^x, the bits of qc_exp: error < 0.52 ulp; 0 below -745.13; OverflowError above 709.78 (C: +Inf)."""
    if x != x:
        return _quieted(x)
    r = _exp_core(x, 0.0, False)
    if r == _INF and x != _INF:
        raise OverflowError("math range error")
    return r


_LN2HI = float.fromhex("0x1.62e42fefa3800p-1")
_LN2LO = float.fromhex("0x1.ef35793c76730p-45")
_A0 = -0.5
_A1 = float.fromhex("0x1.555555555556p-2") * -2
_A2 = float.fromhex("-0x1.0000000000006p-2") * -2
_A3 = float.fromhex("0x1.999999959554ep-3") * 4
_A4 = float.fromhex("-0x1.555555529a47ap-3") * 4
_A5 = float.fromhex("0x1.2495b9b4845e9p-3") * -8
_A6 = float.fromhex("-0x1.0002b8b263fc3p-3") * -8
_OFF = 0x3FE6955500000000
# (1/c, log(c) rounded to a multiple of 2^-43, its tail) at the 128 points c
# fmt: off
_POW_TAB = tuple(
    (float.fromhex(a), float.fromhex(b), float.fromhex(c))
    for a, b, c in (
    ("0x1.6a00000000000p+0", "-0x1.62c82f2b9c800p-2", "0x1.ab42428375680p-48"),
    ("0x1.6800000000000p+0", "-0x1.5d1bdbf580800p-2", "-0x1.ca508d8e0f720p-46"),
    ("0x1.6600000000000p+0", "-0x1.5767717455800p-2", "-0x1.362a4d5b6506dp-45"),
    ("0x1.6400000000000p+0", "-0x1.51aad872df800p-2", "-0x1.684e49eb067d5p-49"),
    ("0x1.6200000000000p+0", "-0x1.4be5f95777800p-2", "-0x1.41b6993293ee0p-47"),
    ("0x1.6000000000000p+0", "-0x1.4618bc21c6000p-2", "0x1.3d82f484c84ccp-46"),
    ("0x1.5e00000000000p+0", "-0x1.404308686a800p-2", "0x1.c42f3ed820b3ap-50"),
    ("0x1.5c00000000000p+0", "-0x1.3a64c55694800p-2", "0x1.0b1c686519460p-45"),
    ("0x1.5a00000000000p+0", "-0x1.347dd9a988000p-2", "0x1.5594dd4c58092p-45"),
    ("0x1.5800000000000p+0", "-0x1.2e8e2bae12000p-2", "0x1.67b1e99b72bd8p-45"),
    ("0x1.5600000000000p+0", "-0x1.2895a13de8800p-2", "0x1.5ca14b6cfb03fp-46"),
    ("0x1.5600000000000p+0", "-0x1.2895a13de8800p-2", "0x1.5ca14b6cfb03fp-46"),
    ("0x1.5400000000000p+0", "-0x1.22941fbcf7800p-2", "-0x1.65a242853da76p-46"),
    ("0x1.5200000000000p+0", "-0x1.1c898c1699800p-2", "-0x1.fafbc68e75404p-46"),
    ("0x1.5000000000000p+0", "-0x1.1675cababa800p-2", "0x1.f1fc63382a8f0p-46"),
    ("0x1.4e00000000000p+0", "-0x1.1058bf9ae4800p-2", "-0x1.6a8c4fd055a66p-45"),
    ("0x1.4c00000000000p+0", "-0x1.0a324e2739000p-2", "-0x1.c6bee7ef4030ep-47"),
    ("0x1.4a00000000000p+0", "-0x1.0402594b4d000p-2", "-0x1.036b89ef42d7fp-48"),
    ("0x1.4a00000000000p+0", "-0x1.0402594b4d000p-2", "-0x1.036b89ef42d7fp-48"),
    ("0x1.4800000000000p+0", "-0x1.fb9186d5e4000p-3", "0x1.d572aab993c87p-47"),
    ("0x1.4600000000000p+0", "-0x1.ef0adcbdc6000p-3", "0x1.b26b79c86af24p-45"),
    ("0x1.4400000000000p+0", "-0x1.e27076e2af000p-3", "-0x1.72f4f543fff10p-46"),
    ("0x1.4200000000000p+0", "-0x1.d5c216b4fc000p-3", "0x1.1ba91bbca681bp-45"),
    ("0x1.4000000000000p+0", "-0x1.c8ff7c79aa000p-3", "0x1.7794f689f8434p-45"),
    ("0x1.4000000000000p+0", "-0x1.c8ff7c79aa000p-3", "0x1.7794f689f8434p-45"),
    ("0x1.3e00000000000p+0", "-0x1.bc286742d9000p-3", "0x1.94eb0318bb78fp-46"),
    ("0x1.3c00000000000p+0", "-0x1.af3c94e80c000p-3", "0x1.a4e633fcd9066p-52"),
    ("0x1.3a00000000000p+0", "-0x1.a23bc1fe2b000p-3", "-0x1.58c64dc46c1eap-45"),
    ("0x1.3a00000000000p+0", "-0x1.a23bc1fe2b000p-3", "-0x1.58c64dc46c1eap-45"),
    ("0x1.3800000000000p+0", "-0x1.9525a9cf45000p-3", "-0x1.ad1d904c1d4e3p-45"),
    ("0x1.3600000000000p+0", "-0x1.87fa06520d000p-3", "0x1.bbdbf7fdbfa09p-45"),
    ("0x1.3400000000000p+0", "-0x1.7ab890210e000p-3", "0x1.bdb9072534a58p-45"),
    ("0x1.3400000000000p+0", "-0x1.7ab890210e000p-3", "0x1.bdb9072534a58p-45"),
    ("0x1.3200000000000p+0", "-0x1.6d60fe719d000p-3", "-0x1.0e46aa3b2e266p-46"),
    ("0x1.3000000000000p+0", "-0x1.5ff3070a79000p-3", "-0x1.e9e439f105039p-46"),
    ("0x1.3000000000000p+0", "-0x1.5ff3070a79000p-3", "-0x1.e9e439f105039p-46"),
    ("0x1.2e00000000000p+0", "-0x1.526e5e3a1b000p-3", "-0x1.0de8b90075b8fp-45"),
    ("0x1.2c00000000000p+0", "-0x1.44d2b6ccb8000p-3", "0x1.70cc16135783cp-46"),
    ("0x1.2c00000000000p+0", "-0x1.44d2b6ccb8000p-3", "0x1.70cc16135783cp-46"),
    ("0x1.2a00000000000p+0", "-0x1.371fc201e9000p-3", "0x1.178864d27543ap-48"),
    ("0x1.2800000000000p+0", "-0x1.29552f81ff000p-3", "-0x1.48d301771c408p-45"),
    ("0x1.2600000000000p+0", "-0x1.1b72ad52f6000p-3", "-0x1.e80a41811a396p-45"),
    ("0x1.2600000000000p+0", "-0x1.1b72ad52f6000p-3", "-0x1.e80a41811a396p-45"),
    ("0x1.2400000000000p+0", "-0x1.0d77e7cd09000p-3", "0x1.a699688e85bf4p-47"),
    ("0x1.2400000000000p+0", "-0x1.0d77e7cd09000p-3", "0x1.a699688e85bf4p-47"),
    ("0x1.2200000000000p+0", "-0x1.fec9131dbe000p-4", "-0x1.575545ca333f2p-45"),
    ("0x1.2000000000000p+0", "-0x1.e27076e2b0000p-4", "0x1.a342c2af0003cp-45"),
    ("0x1.2000000000000p+0", "-0x1.e27076e2b0000p-4", "0x1.a342c2af0003cp-45"),
    ("0x1.1e00000000000p+0", "-0x1.c5e548f5bc000p-4", "-0x1.d0c57585fbe06p-46"),
    ("0x1.1c00000000000p+0", "-0x1.a926d3a4ae000p-4", "0x1.53935e85baac8p-45"),
    ("0x1.1c00000000000p+0", "-0x1.a926d3a4ae000p-4", "0x1.53935e85baac8p-45"),
    ("0x1.1a00000000000p+0", "-0x1.8c345d631a000p-4", "0x1.37c294d2f5668p-46"),
    ("0x1.1a00000000000p+0", "-0x1.8c345d631a000p-4", "0x1.37c294d2f5668p-46"),
    ("0x1.1800000000000p+0", "-0x1.6f0d28ae56000p-4", "-0x1.69737c93373dap-45"),
    ("0x1.1600000000000p+0", "-0x1.51b073f062000p-4", "0x1.f025b61c65e57p-46"),
    ("0x1.1600000000000p+0", "-0x1.51b073f062000p-4", "0x1.f025b61c65e57p-46"),
    ("0x1.1400000000000p+0", "-0x1.341d7961be000p-4", "0x1.c5edaccf913dfp-45"),
    ("0x1.1400000000000p+0", "-0x1.341d7961be000p-4", "0x1.c5edaccf913dfp-45"),
    ("0x1.1200000000000p+0", "-0x1.16536eea38000p-4", "0x1.47c5e768fa309p-46"),
    ("0x1.1000000000000p+0", "-0x1.f0a30c0118000p-5", "0x1.d599e83368e91p-45"),
    ("0x1.1000000000000p+0", "-0x1.f0a30c0118000p-5", "0x1.d599e83368e91p-45"),
    ("0x1.0e00000000000p+0", "-0x1.b42dd71198000p-5", "0x1.c827ae5d6704cp-46"),
    ("0x1.0e00000000000p+0", "-0x1.b42dd71198000p-5", "0x1.c827ae5d6704cp-46"),
    ("0x1.0c00000000000p+0", "-0x1.77458f632c000p-5", "-0x1.cfc4634f2a1eep-45"),
    ("0x1.0c00000000000p+0", "-0x1.77458f632c000p-5", "-0x1.cfc4634f2a1eep-45"),
    ("0x1.0a00000000000p+0", "-0x1.39e87b9fec000p-5", "0x1.502b7f526feaap-48"),
    ("0x1.0a00000000000p+0", "-0x1.39e87b9fec000p-5", "0x1.502b7f526feaap-48"),
    ("0x1.0800000000000p+0", "-0x1.f829b0e780000p-6", "-0x1.980267c7e09e4p-45"),
    ("0x1.0800000000000p+0", "-0x1.f829b0e780000p-6", "-0x1.980267c7e09e4p-45"),
    ("0x1.0600000000000p+0", "-0x1.7b91b07d58000p-6", "-0x1.88d5493faa639p-45"),
    ("0x1.0400000000000p+0", "-0x1.fc0a8b0fc0000p-7", "-0x1.f1e7cf6d3a69cp-50"),
    ("0x1.0400000000000p+0", "-0x1.fc0a8b0fc0000p-7", "-0x1.f1e7cf6d3a69cp-50"),
    ("0x1.0200000000000p+0", "-0x1.fe02a6b100000p-8", "-0x1.9e23f0dda40e4p-46"),
    ("0x1.0200000000000p+0", "-0x1.fe02a6b100000p-8", "-0x1.9e23f0dda40e4p-46"),
    ("0x1.0000000000000p+0", "0x0.0000000000000p+0", "0x0.0000000000000p+0"),
    ("0x1.0000000000000p+0", "0x0.0000000000000p+0", "0x0.0000000000000p+0"),
    ("0x1.fc00000000000p-1", "0x1.0101575890000p-7", "-0x1.0c76b999d2be8p-46"),
    ("0x1.f800000000000p-1", "0x1.0205658938000p-6", "-0x1.3dc5b06e2f7d2p-45"),
    ("0x1.f400000000000p-1", "0x1.8492528c90000p-6", "-0x1.aa0ba325a0c34p-45"),
    ("0x1.f000000000000p-1", "0x1.0415d89e74000p-5", "0x1.111c05cf1d753p-47"),
    ("0x1.ec00000000000p-1", "0x1.466aed42e0000p-5", "-0x1.c167375bdfd28p-45"),
    ("0x1.e800000000000p-1", "0x1.894aa149fc000p-5", "-0x1.97995d05a267dp-46"),
    ("0x1.e400000000000p-1", "0x1.ccb73cdddc000p-5", "-0x1.a68f247d82807p-46"),
    ("0x1.e200000000000p-1", "0x1.eea31c006c000p-5", "-0x1.e113e4fc93b7bp-47"),
    ("0x1.de00000000000p-1", "0x1.1973bd1466000p-4", "-0x1.5325d560d9e9bp-45"),
    ("0x1.da00000000000p-1", "0x1.3bdf5a7d1e000p-4", "0x1.cc85ea5db4ed7p-45"),
    ("0x1.d600000000000p-1", "0x1.5e95a4d97a000p-4", "-0x1.c69063c5d1d1ep-45"),
    ("0x1.d400000000000p-1", "0x1.700d30aeac000p-4", "0x1.c1e8da99ded32p-49"),
    ("0x1.d000000000000p-1", "0x1.9335e5d594000p-4", "0x1.3115c3abd47dap-45"),
    ("0x1.cc00000000000p-1", "0x1.b6ac88dad6000p-4", "-0x1.390802bf768e5p-46"),
    ("0x1.ca00000000000p-1", "0x1.c885801bc4000p-4", "0x1.646d1c65aacd3p-45"),
    ("0x1.c600000000000p-1", "0x1.ec739830a2000p-4", "-0x1.dc068afe645e0p-45"),
    ("0x1.c400000000000p-1", "0x1.fe89139dbe000p-4", "-0x1.534d64fa10afdp-45"),
    ("0x1.c000000000000p-1", "0x1.1178e8227e000p-3", "0x1.1ef78ce2d07f2p-45"),
    ("0x1.be00000000000p-1", "0x1.1aa2b7e23f000p-3", "0x1.ca78e44389934p-45"),
    ("0x1.ba00000000000p-1", "0x1.2d1610c868000p-3", "0x1.39d6ccb81b4a1p-47"),
    ("0x1.b800000000000p-1", "0x1.365fcb0159000p-3", "0x1.62fa8234b7289p-51"),
    ("0x1.b400000000000p-1", "0x1.4913d8333b000p-3", "0x1.5837954fdb678p-45"),
    ("0x1.b200000000000p-1", "0x1.527e5e4a1b000p-3", "0x1.633e8e5697dc7p-45"),
    ("0x1.ae00000000000p-1", "0x1.6574ebe8c1000p-3", "0x1.9cf8b2c3c2e78p-46"),
    ("0x1.ac00000000000p-1", "0x1.6f0128b757000p-3", "-0x1.5118de59c21e1p-45"),
    ("0x1.aa00000000000p-1", "0x1.7898d85445000p-3", "-0x1.c661070914305p-46"),
    ("0x1.a600000000000p-1", "0x1.8beafeb390000p-3", "-0x1.73d54aae92cd1p-47"),
    ("0x1.a400000000000p-1", "0x1.95a5adcf70000p-3", "0x1.7f22858a0ff6fp-47"),
    ("0x1.a000000000000p-1", "0x1.a93ed3c8ae000p-3", "-0x1.8724350562169p-45"),
    ("0x1.9e00000000000p-1", "0x1.b31d8575bd000p-3", "-0x1.c358d4eace1aap-47"),
    ("0x1.9c00000000000p-1", "0x1.bd087383be000p-3", "-0x1.d4bc4595412b6p-45"),
    ("0x1.9a00000000000p-1", "0x1.c6ffbc6f01000p-3", "-0x1.1ec72c5962bd2p-48"),
    ("0x1.9600000000000p-1", "0x1.db13db0d49000p-3", "-0x1.aff2af715b035p-45"),
    ("0x1.9400000000000p-1", "0x1.e530effe71000p-3", "0x1.212276041f430p-51"),
    ("0x1.9200000000000p-1", "0x1.ef5ade4dd0000p-3", "-0x1.a211565bb8e11p-51"),
    ("0x1.9000000000000p-1", "0x1.f991c6cb3b000p-3", "0x1.bcbecca0cdf30p-46"),
    ("0x1.8c00000000000p-1", "0x1.07138604d5800p-2", "0x1.89cdb16ed4e91p-48"),
    ("0x1.8a00000000000p-1", "0x1.0c42d67616000p-2", "0x1.7188b163ceae9p-45"),
    ("0x1.8800000000000p-1", "0x1.1178e8227e800p-2", "-0x1.c210e63a5f01cp-45"),
    ("0x1.8600000000000p-1", "0x1.16b5ccbacf800p-2", "0x1.b9acdf7a51681p-45"),
    ("0x1.8400000000000p-1", "0x1.1bf99635a6800p-2", "0x1.ca6ed5147bdb7p-45"),
    ("0x1.8200000000000p-1", "0x1.214456d0eb800p-2", "0x1.a87deba46baeap-47"),
    ("0x1.7e00000000000p-1", "0x1.2bef07cdc9000p-2", "0x1.a9cfa4a5004f4p-45"),
    ("0x1.7c00000000000p-1", "0x1.314f1e1d36000p-2", "-0x1.8e27ad3213cb8p-45"),
    ("0x1.7a00000000000p-1", "0x1.36b6776be1000p-2", "0x1.16ecdb0f177c8p-46"),
    ("0x1.7800000000000p-1", "0x1.3c25277333000p-2", "0x1.83b54b606bd5cp-46"),
    ("0x1.7600000000000p-1", "0x1.419b423d5e800p-2", "0x1.8e436ec90e09dp-47"),
    ("0x1.7400000000000p-1", "0x1.4718dc271c800p-2", "-0x1.f27ce0967d675p-45"),
    ("0x1.7200000000000p-1", "0x1.4c9e09e173000p-2", "-0x1.e20891b0ad8a4p-45"),
    ("0x1.7000000000000p-1", "0x1.522ae0738a000p-2", "0x1.ebe708164c759p-45"),
    ("0x1.6e00000000000p-1", "0x1.57bf753c8d000p-2", "0x1.fadedee5d40efp-46"),
    ("0x1.6c00000000000p-1", "0x1.5d5bddf596000p-2", "-0x1.a0b2a08a465dcp-47"),
    )
)
# fmt: on


def _log_inline(ix: int) -> tuple[float, float]:
    """log_inline: (y, tail), y + tail = log(x) for the (normalized) bits ix of x."""
    tmp = (ix - _OFF) & _MASK64
    i = (tmp >> 45) % 128
    k = tmp >> 52  # the top 12 bits as a signed number (C: an arithmetic shift)
    if k >= 2048:
        k -= 4096
    iz = (ix - (tmp & (0xFFF << 52))) & _MASK64
    z = _double(iz)
    kd = float(k)
    invc, logc, logctail = _POW_TAB[i]
    zhi = _double((iz + (1 << 31)) & (_MASK64 << 32))  # without fma: rhi, rlo and rhi^2 exact
    zlo = z - zhi
    rhi = zhi * invc - 1.0
    rlo = zlo * invc
    r = rhi + rlo
    t1 = kd * _LN2HI + logc
    t2 = t1 + r
    lo1 = kd * _LN2LO + logctail
    lo2 = t1 - t2 + r
    ar = _A0 * r
    ar2 = r * ar
    ar3 = r * ar2
    arhi = _A0 * rhi
    arhi2 = rhi * arhi
    hi = t2 + arhi2
    lo3 = rlo * (ar + arhi)
    lo4 = t2 - hi + arhi2
    p = ar3 * (_A1 + r * _A2 + ar2 * (_A3 + r * _A4 + ar2 * (_A5 + r * _A6)))
    lo = lo1 + lo2 + lo3 + lo4 + p
    y = hi + lo
    return y, hi - y + lo


def log(x: float) -> float:
    """The natural logarithm of a positive normal double x, pow's log_inline rounded once (error < 0.52 ulp): the
    one logarithm the sensor's noise takes, of a uniform in (0, 1). ValueError for x <= 0, a subnormal, Inf or NaN
    (the noise never passes one; the C side does not define them)."""
    x = float(x)
    if not 2.2250738585072014e-308 <= x < _INF:
        raise ValueError("math domain error")
    return _log_inline(_bits(x))[0]


def _checkint(iy: int) -> int:
    """0 if the non-zero finite double of bits iy is not an integer, 1 if odd, 2 if even."""
    e = (iy >> 52) & 0x7FF
    if e < 0x3FF:
        return 0
    if e > 0x3FF + 52:
        return 2
    if iy & ((1 << (0x3FF + 52 - e)) - 1):
        return 0
    if iy & (1 << (0x3FF + 52 - e)):
        return 1
    return 2


_B_INF2 = 2 * 0x7FF0000000000000
_ONE = 0x3FF0000000000000


def _zeroinfnan(i: int) -> bool:
    """i is the bit pattern of +-0, +-Inf or a NaN."""
    return ((2 * i - 1) & _MASK64) >= _B_INF2 - 1


def pow(x: float, y: float) -> float:  # noqa: A001 (math.pow's name)
    """x^y, the bits of qc_pow: error < 0.55 ulp, C99 Annex F special values, x^2 is x * x (rounded once); for
    finite x and y, ValueError where C gives the quiet NaN (x < 0, y not an integer) or +-Inf from x = 0,
    OverflowError where C gives +-Inf otherwise, as math.pow raises."""
    x, y = float(x), float(y)  # (an int argument, as math.pow takes it)
    if y == 2.0:  # x^2 rounded once (the general path can be 0.54 ulp off): the power the cores use
        r = x * x if x == x else _quieted(x)
    else:
        r = _pow(x, y)
    if not -_INF < r < _INF and -_INF < x < _INF and -_INF < y < _INF:
        if r != r or x == 0.0:
            raise ValueError("math domain error")
        raise OverflowError("math range error")
    return r


def _pow(x: float, y: float) -> float:
    """qc_pow for y != 2."""
    ix = _bits(x)
    iy = _bits(y)
    topx = ix >> 52
    topy = iy >> 52
    negative = False
    if (topx - 0x001) & 0xFFFFFFFF >= 0x7FF - 0x001 or ((topy & 0x7FF) - 0x3BE) & 0xFFFFFFFF >= 0x43E - 0x3BE:
        if _zeroinfnan(iy):
            if (2 * iy) & _MASK64 == 0:
                return 1.0
            if ix == _ONE:
                return 1.0
            if (2 * ix) & _MASK64 > _B_INF2 or (2 * iy) & _MASK64 > _B_INF2:
                return _quieted(x) if (2 * ix) & _MASK64 > _B_INF2 else _quieted(y)
            if (2 * ix) & _MASK64 == 2 * _ONE:
                return 1.0
            if ((2 * ix) & _MASK64 < 2 * _ONE) == (not iy >> 63):
                return 0.0
            return y * y
        if _zeroinfnan(ix):
            if (2 * ix) & _MASK64 > _B_INF2:
                return _quieted(x)
            x2 = x * x
            if ix >> 63 and _checkint(iy) == 1:
                x2 = -x2
            if not iy >> 63:
                return x2
            if x2 == 0.0:  # 1 / +-0 (Python raises where C gives +-Inf)
                return -_INF if _bits(x2) >> 63 else _INF
            return 1.0 / x2
        if ix >> 63:
            yint = _checkint(iy)
            if yint == 0:
                return _QNAN
            if yint == 1:
                negative = True
            ix &= 0x7FFFFFFFFFFFFFFF
            topx &= 0x7FF
        if ((topy & 0x7FF) - 0x3BE) & 0xFFFFFFFF >= 0x43E - 0x3BE:
            if ix == _ONE:
                return 1.0
            if (topy & 0x7FF) < 0x3BE:
                return 1.0 + y if ix > _ONE else 1.0 - y
            return _INF if (ix > _ONE) == (topy < 0x800) else 0.0
        if topx == 0:  # subnormal x, normalized
            ix = _bits(x * 4503599627370496.0)  # 0x1p52
            ix &= 0x7FFFFFFFFFFFFFFF
            ix = (ix - (52 << 52)) & _MASK64
    hi, lo = _log_inline(ix)
    yhi = _double(iy & (_MASK64 << 27))
    ylo = y - yhi
    lhi = _double(_bits(hi) & (_MASK64 << 27))
    llo = hi - lhi + lo
    ehi = yhi * lhi
    elo = ylo * lhi + y * llo
    return _exp_core(ehi, elo, negative)


# -- atan and atan2 (FreeBSD msun / fdlibm) ----------------------------------------------------------------

_ATANHI = (
    4.63647609000806093515e-01,  # atan(0.5)hi 0x3FDDAC67, 0x0561BB4F
    7.85398163397448278999e-01,  # atan(1.0)hi 0x3FE921FB, 0x54442D18
    9.82793723247329054082e-01,  # atan(1.5)hi 0x3FEF730B, 0xD281F69B
    1.57079632679489655800e00,  # atan(inf)hi 0x3FF921FB, 0x54442D18
)
_ATANLO = (
    2.26987774529616870924e-17,  # atan(0.5)lo 0x3C7A2B7F, 0x222F65E2
    3.06161699786838301793e-17,  # atan(1.0)lo 0x3C81A626, 0x33145C07
    1.39033110312309984516e-17,  # atan(1.5)lo 0x3C700788, 0x7AF0CBBD
    6.12323399573676603587e-17,  # atan(inf)lo 0x3C91A626, 0x33145C07
)
_AT = (
    3.33333333333329318027e-01,  # 0x3FD55555, 0x5555550D
    -1.99999999998764832476e-01,  # 0xBFC99999, 0x9998EBC4
    1.42857142725034663711e-01,  # 0x3FC24924, 0x920083FF
    -1.11111104054623557880e-01,  # 0xBFBC71C6, 0xFE231671
    9.09088713343650656196e-02,  # 0x3FB745CD, 0xC54C206E
    -7.69187620504482999495e-02,  # 0xBFB3B0F2, 0xAF749A6D
    6.66107313738753120669e-02,  # 0x3FB10D66, 0xA0D03D51
    -5.83357013379057348645e-02,  # 0xBFADDE2D, 0x52DEFD9A
    4.97687799461593236017e-02,  # 0x3FA97B4B, 0x24760DEB
    -3.65315727442169155270e-02,  # 0xBFA2B444, 0x2C6A6C2F
    1.62858201153657823623e-02,  # 0x3F90AD3A, 0xE322DA11
)
_PI = 3.1415926535897931160e00  # 0x400921FB, 0x54442D18
_PI_LO = 1.2246467991473531772e-16  # 0x3CA1A626, 0x33145C07
_B_ATAN_HUGE = _hw(0x44100000)  # 2^66
_B_ATAN_SMALL = _hw(0x3FDC0000)  # 0.4375
_B_ATAN_TINY = _hw(0x3E400000)  # 2^-27
_B_ATAN_7_16 = _hw(0x3FE60000)  # 11/16
_B_ATAN_19_16 = _hw(0x3FF30000)  # 19/16
_B_ATAN_39_16 = _hw(0x40038000)  # 39/16
_TINY_120 = 7.52316384526264e-37  # 0x1p-120


def atan(x: float) -> float:
    """atan(x), the bits of qc_atan: error < 1 ulp; +-0 and subnormals give themselves, +-Inf gives +-pi/2."""
    x = float(x)
    ax = abs(x)
    if not ax < _B_ATAN_HUGE:  # |x| >= 2^66, Inf or NaN
        if x != x:
            return _quieted(x)
        z = _ATANHI[3] + _TINY_120
        return -z if x < 0.0 else z
    if ax < _B_ATAN_SMALL:
        if ax < _B_ATAN_TINY:  # atan(x) rounds to x
            return x
        return _atan_poly(x, -1)
    negative = x < 0.0
    if ax < _B_ATAN_19_16:
        if ax < _B_ATAN_7_16:
            z = _atan_poly((2.0 * ax - 1.0) / (2.0 + ax), 0)
        else:
            z = _atan_poly((ax - 1.0) / (ax + 1.0), 1)
    elif ax < _B_ATAN_39_16:
        z = _atan_poly((ax - 1.5) / (1.0 + 1.5 * ax), 2)
    else:
        z = _atan_poly(-1.0 / ax, 3)
    return -z if negative else z


def _atan_poly(x: float, i: int) -> float:
    """atan of the reduced argument x: atanhi[i] + atan(x) for i >= 0, atan(x) itself for i = -1."""
    z = x * x
    w = z * z
    a = _AT
    s1 = z * (a[0] + w * (a[2] + w * (a[4] + w * (a[6] + w * (a[8] + w * a[10])))))
    s2 = w * (a[1] + w * (a[3] + w * (a[5] + w * (a[7] + w * a[9]))))
    if i < 0:
        return x - x * (s1 + s2)
    return _ATANHI[i] - (x * (s1 + s2) - _ATANLO[i] - x)


def atan2(y: float, x: float) -> float:
    """atan2(y, x), the bits of qc_atan2: the angle of (x, y) in [-pi, pi], error < 2 ulp, C99 Annex F's special
    values; a NaN argument comes back quieted (y's when both are)."""
    y, x = float(y), float(x)
    if x != x or y != y:
        return _quieted(y) if y != y else _quieted(x)
    bx, by = _bits(x), _bits(y)
    if bx == 0x3FF0000000000000:  # x = 1.0
        return atan(y)
    m = (by >> 63) | ((bx >> 62) & 2)  # 2 sign(x) + sign(y)
    ix, iy = (bx >> 32) & 0x7FFFFFFF, (by >> 32) & 0x7FFFFFFF
    if y == 0.0:
        return y if m < 2 else (_PI if m == 2 else -_PI)
    if x == 0.0:
        return -_PI / 2 if m & 1 else _PI / 2
    if ix == 0x7FF00000:
        return _atan2_x_inf(m, iy == 0x7FF00000)
    if ix + (64 << 20) < iy or iy == 0x7FF00000:  # |y/x| > 2^64
        return -_PI / 2 if m & 1 else _PI / 2
    z = 0.0 if m & 2 and iy + (64 << 20) < ix else atan(abs(y / x))  # (|y/x| < 2^-64 and x < 0: 0)
    if m == 0:
        return z
    if m == 1:
        return -z
    if m == 2:
        return _PI - (z - _PI_LO)
    return (z - _PI_LO) - _PI


def _atan2_x_inf(m: int, y_inf: bool) -> float:
    """atan2(y, +-Inf) for quadrant code m = 2 sign(x) + sign(y)."""
    if y_inf:
        return (_PI / 4, -_PI / 4, 3 * _PI / 4, -3 * _PI / 4)[m]
    return (0.0, -0.0, _PI, -_PI)[m]
