/* qc_noise.h: counter-based Gaussian noise (plant_models/noise.py): SplitMix64 of (seed, stream, counter), uniforms,
 * Box-Muller normals. No generator state: draw k of a stream is a function of (seed, stream, k) alone. */
#ifndef QC_NOISE_H
#define QC_NOISE_H

#include <stdint.h>

/* mix(z): SplitMix64's output function. */
uint64_t qc_noise_mix(uint64_t z);
/* stream_key(seed, stream): the key of stream `stream` of generator `seed` (0 <= seed < 2^63). */
uint64_t qc_noise_stream_key(uint64_t seed, uint64_t stream);
/* uniform(key, n): uniform n of the stream with this key, in (0, 1). */
double qc_noise_uniform(uint64_t key, uint64_t n);
/* normal(key, k): standard normal k of the stream with this key (Box-Muller of uniforms 2k and 2k + 1). */
double qc_noise_normal(uint64_t key, uint64_t k);
/* polar(key, k): two standard normals of draw k (Marsaglia's polar method on uniforms 256 k + 2 j, 256 k + 2 j + 1 of
 * the first attempt j < 128 with s = u^2 + v^2 < 1; Box-Muller after 128 rejections), into z. */
void qc_noise_polar(uint64_t key, uint64_t k, double z[2]);

#endif
