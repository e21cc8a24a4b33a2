/* qc_attitude_estimator.h: the attitude estimator of the realistic loop (plant_models/attitude_estimator.py): Mahony,
 * Hamel and Pflimlin's explicit complementary filter on SO(3) with gyro bias estimation, fusing the gyro, the
 * accelerometer and a heading aid; mode 1 bypasses it to the true attitude. */
#ifndef QC_ATTITUDE_ESTIMATOR_H
#define QC_ATTITUDE_ESTIMATOR_H

#include <stdint.h>

#include "qc_estimator_params.h" /* EstimatorParams (generated): one member per field */
#include "qc_model.h"

#define QC_ATTITUDE_ESTIMATOR_N_IN 10  /* gyro_x, y, z, acc_x, y, z, heading, roll_true, pitch_true, yaw_true */
#define QC_ATTITUDE_ESTIMATOR_N_OUT 12 /* roll, pitch, yaw, p, q, r, roll_hat, pitch_hat, yaw_hat, bias_x, y, z */

/* EstimatorCore: the attitude estimate q, its unwrapped yaw, the bias estimate b, the step counter, the outputs for the
 * controller (roll, pitch, yaw, p, q, r), the estimate's Euler angles and the bias the published rates used. */
typedef struct {
    qc_estimator_params p;
    double q[4], yaw, b[3];
    uint64_t k;
    double out[6], att[3], b_used[3];
} qc_attitude_estimator;

/* EstimatorCore(params) (validates; t0 plays no part). */
int qc_attitude_estimator_init(qc_attitude_estimator *e, const qc_estimator_params *p, double t0, qc_msg *err);
/* EstimatorCore.retune (validates; unchanged on failure). */
int qc_attitude_estimator_retune(qc_attitude_estimator *e, const qc_estimator_params *p, qc_msg *err);
/* EstimatorCore.advance: sample k of in[10] (gyro, accelerometer f, heading, the true attitude for mode 1) at t_k = t;
 * the outputs into out[12]. QC_FAIL with the EstimatorError text. */
int qc_attitude_estimator_step(qc_attitude_estimator *e, double t, double h, const double *in, double *out, qc_msg *err);
/* outputs_now: the outputs for the controller, the estimate's Euler angles, the bias its rates used. */
void qc_attitude_estimator_outputs(qc_attitude_estimator *e, double *out);
/* A restored core is one this estimator can run. */
int qc_attitude_estimator_check(const qc_attitude_estimator *e, qc_msg *err);

#endif
