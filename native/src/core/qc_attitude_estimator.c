/* qc_attitude_estimator.c: the attitude estimator of plant_models/attitude_estimator.py, operation for operation.
 *
 *     v = -f / |f|,  v_hat = R(q)^T e3,  e_psi = wrap(psi_m - yaw(q))
 *     omega_mes = k_acc (v x v_hat) + k_head e_psi v_hat          (no accelerometer term when |f| = 0)
 *     outputs: Euler(q) and y - b (mode 0), or the true attitude and y (mode 1)
 *     b <- min(max(b - k_bias omega_mes h, -bias_max), bias_max);  q <- q * exp((y - b_k + omega_mes) h / 2)
 *
 * atan2, sin, cos: the portable qc_math.c; sqrt and floor are exact.
 */
#include "qc_attitude_estimator.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

#include "qc_fmt.h"
#include "qc_math.h"
#include "qc_rotation.h"
#include "qc_spec.h"

#define F(name, unit, lo, hi, integer) {QC_TEXT(#name), QC_TEXT(unit), offsetof(qc_estimator_params, name), 1, 1, integer, lo, hi}

static const qc_field_spec FIELDS[] = {
    F(mode, "1", 0.0, 1.0, 1),
    F(k_acc, "rad/s", 0.0, 1.0e3, 0),
    F(k_head, "1/s", 0.0, 1.0e3, 0),
    F(k_bias, "1/s", 0.0, 1.0e3, 0),
    F(bias_max, "rad/s", 0.0, 10.0, 0),
    F(init, "1", 0.0, 1.0, 1),
    F(roll0, "rad", -10.0, 10.0, 0),
    F(pitch0, "rad", -10.0, 10.0, 0),
    F(yaw0, "rad", -1.0e3, 1.0e3, 0),
    F(bias0_x, "rad/s", -10.0, 10.0, 0),
    F(bias0_y, "rad/s", -10.0, 10.0, 0),
    F(bias0_z, "rad/s", -10.0, 10.0, 0),
};
#define N_FIELDS (sizeof FIELDS / sizeof FIELDS[0])

int qc_estimator_params_validate(const qc_estimator_params *p, qc_msg *err)
{
    if (qc_spec_ranges(FIELDS, N_FIELDS, p, err) != QC_OK || qc_spec_integer(QC_TEXT("mode"), p->mode, err) != QC_OK
        || qc_spec_integer(QC_TEXT("init"), p->init, err) != QC_OK)
        return QC_FAIL;
    return QC_OK;
}

int qc_attitude_estimator_init(qc_attitude_estimator *e, const qc_estimator_params *p, double t0, qc_msg *err)
{
    (void)t0; /* the estimator has no time of its own */
    if (qc_estimator_params_validate(p, err) != QC_OK)
        return QC_FAIL;
    memset(e, 0, sizeof *e);
    e->p = *p;
    qc_rot_from_euler(p->roll0, p->pitch0, p->yaw0, e->q);
    e->yaw = p->yaw0;
    e->b[0] = p->bias0_x, e->b[1] = p->bias0_y, e->b[2] = p->bias0_z;
    return QC_OK;
}

int qc_attitude_estimator_retune(qc_attitude_estimator *e, const qc_estimator_params *p, qc_msg *err)
{
    if (qc_estimator_params_validate(p, err) != QC_OK)
        return QC_FAIL;
    e->p = *p;
    return QC_OK;
}

/* _start: the estimate of the first measurement. */
static void start(qc_attitude_estimator *e, const double f[3], double heading)
{
    double roll = qc_atan2(-f[1], -f[2]);
    double pitch = qc_atan2(f[0], sqrt(f[1] * f[1] + f[2] * f[2]));
    qc_rot_from_euler(roll, pitch, heading, e->q);
    e->yaw = heading;
}

/* correction: omega_mes of the current estimate. */
static void correction(const qc_attitude_estimator *e, const double f[3], double heading, double yaw, double w[3])
{
    const qc_estimator_params *p = &e->p;
    double vh[3];
    qc_rot_down(e->q, vh);
    double e_psi = qc_rot_wrap(heading - yaw);
    for (int i = 0; i < 3; i++)
        w[i] = p->k_head * e_psi * vh[i];
    double n = sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]);
    if (n != 0.0) {
        double v0 = -f[0] / n, v1 = -f[1] / n, v2 = -f[2] / n;
        double c[3] = {v1 * vh[2] - v2 * vh[1], v2 * vh[0] - v0 * vh[2], v0 * vh[1] - v1 * vh[0]};
        for (int i = 0; i < 3; i++)
            w[i] = w[i] + p->k_acc * c[i];
    }
}

static int check_measurements(double t, const double gyro[3], const double f[3], double heading, qc_msg *err)
{
    static const char *const NAMES[7] = {"gyro_x", "gyro_y", "gyro_z", "acc_x", "acc_y", "acc_z", "heading"};
    const double v[7] = {gyro[0], gyro[1], gyro[2], f[0], f[1], f[2], heading};
    for (int i = 0; i < 7; i++)
        if (!isfinite(v[i])) {
            char ts[QC_REPR_LEN], vs[QC_REPR_LEN];
            qc_fmt_g(t, 6, ts);
            qc_repr(v[i], vs);
            return qc_fail(err, "t = %s s: the measurement %s = %s is not finite", ts, NAMES[i], vs);
        }
    return QC_OK;
}

int qc_attitude_estimator_step(qc_attitude_estimator *e, double t, double h, const double *in, double *out, qc_msg *err)
{
    const double *gyro = in, *f = in + 3, *truth = in + 7;
    double heading = in[6];
    const qc_estimator_params *p = &e->p;
    double eu[3], rates[3], w[3];
    if (check_measurements(t, gyro, f, heading, err) != QC_OK)
        return QC_FAIL;
    if (e->k == 0 && p->init == 1.0)
        start(e, f, heading);
    qc_rot_to_euler(e->q, eu);
    e->yaw = qc_rot_unwrap(eu[2], e->yaw);
    e->att[0] = eu[0], e->att[1] = eu[1], e->att[2] = e->yaw;
    for (int i = 0; i < 3; i++) {
        e->b_used[i] = e->b[i];
        rates[i] = gyro[i] - e->b[i];
    }
    for (int i = 0; i < 3; i++) {
        e->out[i] = p->mode == 1.0 ? truth[i] : e->att[i];
        e->out[3 + i] = p->mode == 1.0 ? gyro[i] : rates[i];
    }
    correction(e, f, heading, eu[2], w);
    double lim = p->bias_max;
    for (int i = 0; i < 3; i++) {
        double v = e->b[i] - p->k_bias * w[i] * h;
        if (-lim > v) /* min(max(v, -lim), lim), Python's */
            v = -lim;
        if (lim < v)
            v = lim;
        e->b[i] = v;
    }
    qc_rot_rotate(e->q, rates[0] + w[0], rates[1] + w[1], rates[2] + w[2], h);
    for (int i = 0; i < 4; i++)
        if (!isfinite(e->q[i]) || (i < 3 && !isfinite(e->b[i]))) {
            char ts[QC_REPR_LEN], qs[4 * QC_REPR_LEN + 4], bs[3 * QC_REPR_LEN + 4];
            qc_fmt_g(t, 6, ts);
            qc_repr_vec(e->q, 4, '(', qs);
            qc_repr_vec(e->b, 3, '[', bs);
            return qc_fail(err, "t = %s s: the estimate became non-finite: q = %s, bias = %s", ts, qs, bs);
        }
    e->k += 1;
    qc_attitude_estimator_outputs(e, out);
    return QC_OK;
}

void qc_attitude_estimator_outputs(qc_attitude_estimator *e, double *out)
{
    memcpy(out, e->out, 6 * sizeof(double));
    memcpy(out + 6, e->att, 3 * sizeof(double));
    memcpy(out + 9, e->b_used, 3 * sizeof(double));
}

int qc_attitude_estimator_check(const qc_attitude_estimator *e, qc_msg *err)
{
    if (qc_estimator_params_validate(&e->p, err) != QC_OK)
        return QC_FAIL;
    if (qc_check_finite(err, "the attitude estimate", e->q, 4) != QC_OK
        || qc_check_finite(err, "the bias estimate", e->b, 3) != QC_OK
        || qc_check_finite(err, "the outputs", e->out, 6) != QC_OK
        || qc_check_finite(err, "the estimate's Euler angles", e->att, 3) != QC_OK
        || qc_check_finite(err, "the bias used", e->b_used, 3) != QC_OK || !isfinite(e->yaw))
        return isfinite(e->yaw) ? QC_FAIL : qc_fail(err, "its yaw is not finite");
    return QC_OK;
}
