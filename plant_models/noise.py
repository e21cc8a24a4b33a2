"""Counter-based Gaussian noise: SplitMix64 of (seed, stream, counter), then uniforms, then Box-Muller normals.

The generator has no state: draw k of a stream is a pure function of (seed, stream, k). A run that is saved
and restored (FMU state), or stepped under another master ordering, therefore sees the same draws, and a C
version repeats every bit with 64-bit unsigned integers, exact conversions and three libm calls (log,
sqrt, cos). Every integer operation is modulo 2^64 (Python masks with MASK):

    mix(z)        = z ^= z >> 30; z *= 0xBF58476D1CE4E5B9; z ^= z >> 27; z *= 0x94D049BB133111EB; z ^ (z >> 31)
                    (SplitMix64's output function)
    key(seed, s)  = mix(mix(seed + G) + (s + 1) G),   G = 0x9E3779B97F4A7C15 (2^64 / golden ratio)
    bits(key, n)  = mix(key + (n + 1) G)               the n-th output of a SplitMix64 generator started at key
    u(key, n)     = ((bits(key, n) >> 12) + 0.5) 2^-52  a double in (0, 1), exact: never 0, so log(u) is finite
    normal(key, k) = sqrt(-2 log u(key, 2k)) cos(2 pi u(key, 2k + 1))    Box-Muller, one standard normal per k

with 2 pi the double 6.283185307179586. The IMU (plant_models/imu.py) draws its normals two at a time by Marsaglia's
polar method, no trigonometric function (the cheaper one per normal):

    polar(key, k) = (u f, v f),  u = 2 uniform(key, 256 k + 2 j) - 1,  v = 2 uniform(key, 256 k + 2 j + 1) - 1,
                    s = u^2 + v^2,  f = sqrt(-2 log(s) / s),  j = 0, 1, ... the first attempt with s < 1

(s is never 0: u = 0 would need a uniform of exactly 1/2; after 128 rejections, probability 0.215^128, attempt 0's
uniforms go through Box-Muller). The conversions are exact (the shifted integer has 52 bits, adding
0.5 and scaling by a power of two round nothing), so only log, sqrt and cos round, and the C version calls
the same libm functions in the same order.
"""

from __future__ import annotations

import math

from fmu_src.control import portable_math

MASK = 0xFFFFFFFFFFFFFFFF
GOLDEN = 0x9E3779B97F4A7C15
MUL1 = 0xBF58476D1CE4E5B9
MUL2 = 0x94D049BB133111EB
TWO_PI = 6.283185307179586
SCALE = 2.220446049250313e-16  # 2^-52


def mix(z: int) -> int:
    """SplitMix64's output function of a 64-bit unsigned z."""
    z = ((z ^ (z >> 30)) * MUL1) & MASK
    z = ((z ^ (z >> 27)) * MUL2) & MASK
    return z ^ (z >> 31)


def stream_key(seed: int, stream: int) -> int:
    """The key of stream `stream` (0, 1, ...) of generator `seed` (a non-negative integer below 2^63)."""
    return mix((mix((seed + GOLDEN) & MASK) + (stream + 1) * GOLDEN) & MASK)


def uniform(key: int, n: int) -> float:
    """Uniform n of the stream with this key, in (0, 1)."""
    return ((mix((key + (n + 1) * GOLDEN) & MASK) >> 12) + 0.5) * SCALE


def normal(key: int, k: int) -> float:
    """Standard normal k of the stream with this key (Box-Muller of uniforms 2k and 2k + 1)."""
    return math.sqrt(-2.0 * portable_math.log(uniform(key, 2 * k))) * portable_math.cos(TWO_PI * uniform(key, 2 * k + 1))


POLAR_ATTEMPTS = 128  # uniforms 256 k .. 256 k + 255 belong to draw k


def polar(key: int, k: int) -> tuple[float, float]:
    """Two independent standard normals of draw k of the stream with this key (the polar method, module docstring)."""
    base = 256 * k
    for j in range(POLAR_ATTEMPTS):
        u = 2.0 * uniform(key, base + 2 * j) - 1.0
        v = 2.0 * uniform(key, base + 2 * j + 1) - 1.0
        s = u * u + v * v
        if s < 1.0:
            f = math.sqrt(-2.0 * portable_math.log(s) / s)
            return u * f, v * f
    r = math.sqrt(-2.0 * portable_math.log(uniform(key, base)))
    a = TWO_PI * uniform(key, base + 1)
    return r * portable_math.cos(a), r * portable_math.sin(a)
