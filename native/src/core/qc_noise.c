/* qc_noise.c: the counter-based Gaussian noise of plant_models/noise.py, operation for operation.
 *
 * Every integer operation is on uint64_t (modulo 2^64, as Python masks with 2^64 - 1):
 *
 *     mix(z)         = z ^= z >> 30; z *= 0xBF58476D1CE4E5B9; z ^= z >> 27; z *= 0x94D049BB133111EB; z ^ (z >> 31)
 *     key(seed, s)   = mix(mix(seed + G) + (s + 1) G),   G = 0x9E3779B97F4A7C15
 *     bits(key, n)   = mix(key + (n + 1) G)
 *     u(key, n)      = ((bits(key, n) >> 12) + 0.5) 2^-52                 in (0, 1), exact
 *     normal(key, k) = sqrt(-2 log u(key, 2k)) cos(2 pi u(key, 2k + 1))   Box-Muller
 *     polar(key, k)  = (u f, v f), u, v = 2 u(key, 256 k + 2 j (+ 1)) - 1, s = u^2 + v^2 < 1, f = sqrt(-2 log(s) / s)
 *
 * The conversion of the 52-bit integer to double, the + 0.5 and the scaling by 2^-52 are exact; only log, sqrt
 * and cos round: log and cos are the portable qc_log and qc_cos (qc_math.c, the bits of portable_math.log and .cos),
 * sqrt is exact (IEEE-754), so the draws are the Python ones on every platform.
 */
#include "qc_noise.h"

#include <math.h>

#include "qc_math.h"

#define GOLDEN 0x9E3779B97F4A7C15ULL
#define MUL1 0xBF58476D1CE4E5B9ULL
#define MUL2 0x94D049BB133111EBULL
#define TWO_PI 6.283185307179586
#define SCALE 2.220446049250313e-16 /* 2^-52 */

uint64_t qc_noise_mix(uint64_t z)
{
    z = (z ^ (z >> 30)) * MUL1;
    z = (z ^ (z >> 27)) * MUL2;
    return z ^ (z >> 31);
}

uint64_t qc_noise_stream_key(uint64_t seed, uint64_t stream)
{
    return qc_noise_mix(qc_noise_mix(seed + GOLDEN) + (stream + 1) * GOLDEN);
}

double qc_noise_uniform(uint64_t key, uint64_t n)
{
    return ((double)(qc_noise_mix(key + (n + 1) * GOLDEN) >> 12) + 0.5) * SCALE;
}

double qc_noise_normal(uint64_t key, uint64_t k)
{
    return sqrt(-2.0 * qc_log(qc_noise_uniform(key, 2 * k))) * qc_cos(TWO_PI * qc_noise_uniform(key, 2 * k + 1));
}

#define POLAR_ATTEMPTS 128 /* uniforms 256 k .. 256 k + 255 belong to draw k */

void qc_noise_polar(uint64_t key, uint64_t k, double z[2])
{
    const uint64_t base = 256 * k;
    for (uint64_t j = 0; j < POLAR_ATTEMPTS; j++) {
        double u = 2.0 * qc_noise_uniform(key, base + 2 * j) - 1.0;
        double v = 2.0 * qc_noise_uniform(key, base + 2 * j + 1) - 1.0;
        double s = u * u + v * v;
        if (s < 1.0) {
            double f = sqrt(-2.0 * qc_log(s) / s);
            z[0] = u * f, z[1] = v * f;
            return;
        }
    }
    double r = sqrt(-2.0 * qc_log(qc_noise_uniform(key, base)));
    double a = TWO_PI * qc_noise_uniform(key, base + 1);
    z[0] = r * qc_cos(a), z[1] = r * qc_sin(a);
}
