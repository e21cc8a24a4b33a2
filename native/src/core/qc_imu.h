/* qc_imu.h: the inertial measurement unit of the realistic loop (plant_models/imu.py): gyroscope and accelerometer in
 * physical units (noise density, bias instability, random walk, constant bias, scale factor, misalignment, output
 * low-pass), a heading aid and the output sample rate; counter-based noise (qc_noise.c). */
#ifndef QC_IMU_H
#define QC_IMU_H

#include <stdint.h>

#include "qc_imu_params.h" /* ImuParams (generated): one member per field */
#include "qc_model.h"

#define QC_IMU_STREAMS 13 /* three per process (white, Gauss-Markov, walk, start) and the heading's */
#define QC_IMU_MAX_SEED 2147483647.0
#define QC_IMU_N_IN 7  /* p, q, r, quat_w, x, y, z */
#define QC_IMU_N_OUT 7 /* gyro_x, y, z, acc_x, y, z, heading */

/* ImuCore: the stream keys, the step and sample counters, the first step's time, the Gauss-Markov biases, the random
 * walks, the low-pass states, the held outputs (gyro x, y, z, acc x, y, z, heading) and the coefficients for one step
 * size (h = -1: none yet; per sensor: a, phi, sigma sqrt(1 - phi^2), noise / sqrt(h)). */
typedef struct {
    qc_imu_params p;
    uint64_t keys[QC_IMU_STREAMS];
    uint64_t k, n;
    double t0;
    double gm[6], walk[6], filt[6], out[7];
    double h, sqrt_h, coef[2][4];
} qc_imu;

/* ImuCore(params) (validates; t0 plays no part). */
int qc_imu_init(qc_imu *s, const qc_imu_params *p, double t0, qc_msg *err);
/* ImuCore.advance: sample k of the true rates and attitude in[7] (p, q, r, quaternion) at t_k = t; the held outputs
 * into s->out and out[7]. QC_FAIL with the ImuError text. */
int qc_imu_step(qc_imu *s, double t, double h, const double *in, double *out, qc_msg *err);
/* outputs_now: the held sample. */
void qc_imu_outputs(qc_imu *s, double *out);
/* A restored core is one this IMU can run. */
int qc_imu_check(const qc_imu *s, qc_msg *err);

#endif
