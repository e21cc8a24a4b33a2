/* qc_imu.c: the IMU of plant_models/imu.py, operation for operation.
 *
 * Per sensor (gyro: omega; acc: f = -g R^T e3) and axis, at the step t_k -> t_k + h:
 *
 *     u = S (x - m x x);  v = u_i + bias_i + g_i,k + r_i,k + noise / sqrt(h) n_i,k;  f_i,k = a f_i,k-1 + (1 - a) v
 *     g_i,k+1 = phi g_i,k + sigma sqrt(1 - phi^2) n'_i,k  (g_i,0 = sigma n''_i);  r_i,k+1 = r_i,k + walk sqrt(h) n'''_i,k
 *     heading = wrap(yaw + heading_bias + heading_noise n_k);  outputs held between samples at `rate`
 *
 * The normals are drawn two at a time by the polar method (qc_noise_polar), per process three streams whose pairs are
 * the axes gyro x and y, gyro z and acc x, acc y and z: white 0-2, Gauss-Markov 3-5, random walk 6-8, Gauss-Markov start
 * 9-11, heading 12 (its first normal). exp: the portable qc_exp; sqrt is exact.
 */
#include "qc_imu.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

#include "qc_fmt.h"
#include "qc_math.h"
#include "qc_noise.h"
#include "qc_rotation.h"
#include "qc_spec.h"

#define ADEV_PEAK 0.6173642831444414 /* imu.ADEV_PEAK */
enum { WHITE = 0, GM = 3, WALK = 6, GM0 = 9, HEADING = 12 };

#define S(sensor, field, unit, lo, hi)                                                                                 \
    {QC_TEXT(#sensor "_" #field), QC_TEXT(unit), offsetof(qc_imu_params, sensor##_##field), 1, 1, 0, lo, hi}
#define SENSOR(s, unit, density, walk)                                                                                 \
    S(s, noise, density, 0.0, 1.0e3), S(s, bias_instability, unit, 0.0, 1.0e3), S(s, bias_tau, "s", 1.0e-6, 1.0e9),  \
        S(s, random_walk, walk, 0.0, 1.0e3), S(s, bias_x, unit, -1.0e3, 1.0e3), S(s, bias_y, unit, -1.0e3, 1.0e3),    \
        S(s, bias_z, unit, -1.0e3, 1.0e3), S(s, scale_x, "1", -0.5, 0.5), S(s, scale_y, "1", -0.5, 0.5),              \
        S(s, scale_z, "1", -0.5, 0.5), S(s, misalign_x, "rad", -0.5, 0.5), S(s, misalign_y, "rad", -0.5, 0.5),        \
        S(s, misalign_z, "rad", -0.5, 0.5), S(s, bandwidth, "Hz", 0.0, 1.0e6)

static const qc_field_spec FIELDS[] = {
    SENSOR(gyro, "rad/s", "rad/s0.5", "rad/s1.5"),
    SENSOR(acc, "m/s2", "m/s1.5", "m/s2.5"),
    {QC_TEXT("heading_noise"), QC_TEXT("rad"), offsetof(qc_imu_params, heading_noise), 1, 1, 0, 0.0, 10.0},
    {QC_TEXT("heading_bias"), QC_TEXT("rad"), offsetof(qc_imu_params, heading_bias), 1, 1, 0, -10.0, 10.0},
    {QC_TEXT("rate"), QC_TEXT("Hz"), offsetof(qc_imu_params, rate), 1, 1, 0, 0.0, 1.0e9},
    {QC_TEXT("gravity"), QC_TEXT("m/s2"), offsetof(qc_imu_params, gravity), 1, 1, 0, 0.1, 100.0},
    {QC_TEXT("seed"), QC_TEXT("1"), offsetof(qc_imu_params, seed), 1, 1, 1, 0.0, QC_IMU_MAX_SEED},
};
#define N_FIELDS (sizeof FIELDS / sizeof FIELDS[0])
static const char *const CHANNELS[7] = {"gyro_x", "gyro_y", "gyro_z", "acc_x", "acc_y", "acc_z", "heading"};

/* One sensor's fields of ImuParams (gyro_* or acc_*), in declaration order. */
typedef struct {
    double noise, bias_instability, bias_tau, random_walk, bias[3], scale[3], misalign[3], bandwidth;
} sensor_params;

#define SENSOR_OF(p, s, out)                                                                                           \
    ((out)->noise = (p)->s##_noise, (out)->bias_instability = (p)->s##_bias_instability,                             \
     (out)->bias_tau = (p)->s##_bias_tau, (out)->random_walk = (p)->s##_random_walk, (out)->bias[0] = (p)->s##_bias_x, \
     (out)->bias[1] = (p)->s##_bias_y, (out)->bias[2] = (p)->s##_bias_z, (out)->scale[0] = (p)->s##_scale_x,          \
     (out)->scale[1] = (p)->s##_scale_y, (out)->scale[2] = (p)->s##_scale_z, (out)->misalign[0] = (p)->s##_misalign_x, \
     (out)->misalign[1] = (p)->s##_misalign_y, (out)->misalign[2] = (p)->s##_misalign_z,                              \
     (out)->bandwidth = (p)->s##_bandwidth)

int qc_imu_params_validate(const qc_imu_params *p, qc_msg *err)
{
    char a[QC_REPR_LEN];
    if (qc_spec_ranges(FIELDS, N_FIELDS, p, err) != QC_OK)
        return QC_FAIL;
    if (p->seed != floor(p->seed)) {
        qc_repr(p->seed, a);
        return qc_fail(err, "seed = %s: must be an integer in 0..2147483647", a);
    }
    return QC_OK;
}

/* Sensor j's parameters (0: the gyroscope, 1: the accelerometer). */
static sensor_params sensor(const qc_imu *s, int j)
{
    sensor_params out;
    if (j == 0)
        SENSOR_OF(&s->p, gyro, &out);
    else
        SENSOR_OF(&s->p, acc, &out);
    return out;
}

static double sigma_gm(const sensor_params *sp)
{
    return sp->bias_instability / ADEV_PEAK;
}

static void keys_of(double seed, uint64_t keys[QC_IMU_STREAMS])
{
    for (int i = 0; i < QC_IMU_STREAMS; i++)
        keys[i] = qc_noise_stream_key((uint64_t)seed, (uint64_t)i);
}

/* _normals: the six normals of draw k of a process (its three streams from `first`), one per axis. */
static void normals(const qc_imu *s, int first, uint64_t k, double out[6])
{
    for (int i = 0; i < 3; i++)
        qc_noise_polar(s->keys[first + i], k, out + 2 * i);
}

/* Whether any sensor draws the process: white noise (0), Gauss-Markov (1), random walk (2). */
static int draws(const qc_imu *s, int process)
{
    const qc_imu_params *p = &s->p;
    switch (process) {
    case 0:
        return p->gyro_noise != 0.0 || p->acc_noise != 0.0;
    case 1:
        return p->gyro_bias_instability / ADEV_PEAK != 0.0 || p->acc_bias_instability / ADEV_PEAK != 0.0;
    default:
        return p->gyro_random_walk != 0.0 || p->acc_random_walk != 0.0;
    }
}

int qc_imu_init(qc_imu *s, const qc_imu_params *p, double t0, qc_msg *err)
{
    (void)t0; /* the first step's time is the IMU's sample origin */
    if (qc_imu_params_validate(p, err) != QC_OK)
        return QC_FAIL;
    memset(s, 0, sizeof *s);
    s->p = *p;
    keys_of(p->seed, s->keys);
    if (draws(s, 1)) {
        double start[6];
        normals(s, GM0, 0, start);
        for (int c = 0; c < 6; c++) {
            sensor_params sp = sensor(s, c / 3);
            s->gm[c] = sigma_gm(&sp) * start[c];
        }
    }
    s->h = -1.0;
    return QC_OK;
}

/* _coefficients(h). */
static void coefficients(const qc_imu *s, double h, double *sqrt_h, double coef[2][4])
{
    *sqrt_h = sqrt(h);
    for (int j = 0; j < 2; j++) {
        sensor_params sp = sensor(s, j);
        double phi = qc_exp(-h / sp.bias_tau);
        coef[j][0] = sp.bandwidth != 0.0 ? qc_exp(-6.283185307179586 * sp.bandwidth * h) : 0.0;
        coef[j][1] = phi;
        coef[j][2] = sigma_gm(&sp) * sqrt(1.0 - phi * phi);
        coef[j][3] = sp.noise / *sqrt_h;
    }
}

/* _measure: sensor j's three axes of sample k from the true values x and the draws of the six axes (white,
 * Gauss-Markov, walk; NULL when no sensor draws it); advances its bias processes. */
static void measure(qc_imu *s, uint64_t k, int j, const double x_in[3], const double *const d[3], double out[3])
{
    const sensor_params sensor_j = sensor(s, j), *sp = &sensor_j;
    const double *cf = s->coef[j];
    double a = cf[0], phi = cf[1], c_gm = cf[2], sd = cf[3], sg = sigma_gm(sp);
    const double *bias = sp->bias;
    double x[3] = {x_in[0], x_in[1], x_in[2]};
    if (sp->scale[0] != 0.0 || sp->scale[1] != 0.0 || sp->scale[2] != 0.0 || sp->misalign[0] != 0.0
        || sp->misalign[1] != 0.0 || sp->misalign[2] != 0.0) {
        const double *m = sp->misalign, *sc = sp->scale;
        double u[3] = {x[0] - (m[1] * x[2] - m[2] * x[1]), x[1] - (m[2] * x[0] - m[0] * x[2]),
                       x[2] - (m[0] * x[1] - m[1] * x[0])};
        for (int i = 0; i < 3; i++)
            x[i] = (1.0 + sc[i]) * u[i];
    }
    for (int i = 0; i < 3; i++) {
        int c = 3 * j + i;
        double v = x[i];
        if (bias[i] != 0.0)
            v = v + bias[i];
        if (sg != 0.0) {
            v = v + s->gm[c];
            s->gm[c] = phi * s->gm[c] + c_gm * d[1][c];
        }
        if (sp->random_walk != 0.0) {
            v = v + s->walk[c];
            s->walk[c] = s->walk[c] + sp->random_walk * s->sqrt_h * d[2][c];
        }
        if (sp->noise != 0.0)
            v = v + sd * d[0][c];
        if (sp->bandwidth != 0.0 && k > 0)
            v = a * s->filt[c] + (1.0 - a) * v;
        s->filt[c] = v;
        out[i] = v;
    }
}

/* _heading. */
static double heading(const qc_imu *s, uint64_t k, double yaw)
{
    const qc_imu_params *p = &s->p;
    if (p->heading_bias == 0.0 && p->heading_noise == 0.0)
        return yaw;
    double v = yaw + p->heading_bias;
    if (p->heading_noise != 0.0) {
        double z[2];
        qc_noise_polar(s->keys[HEADING], k, z);
        v = v + p->heading_noise * z[0];
    }
    return qc_rot_wrap(v);
}

int qc_imu_step(qc_imu *s, double t, double h, const double *in, double *out, qc_msg *err)
{
    const double *omega = in, *q = in + 3;
    double meas[7], down[3], f[3];
    if (h != s->h) {
        s->h = h;
        coefficients(s, h, &s->sqrt_h, s->coef);
    }
    uint64_t k = s->k;
    if (k == 0)
        s->t0 = t;
    qc_rot_down(q, down);
    double g = s->p.gravity;
    f[0] = -g * down[0], f[1] = -g * down[1], f[2] = -g * down[2];
    double white[6], gm[6], walk[6];
    const double *d[3] = {NULL, NULL, NULL};
    double *store[3] = {white, gm, walk};
    static const int FIRST[3] = {WHITE, GM, WALK};
    for (int i = 0; i < 3; i++)
        if (draws(s, i)) {
            normals(s, FIRST[i], k, store[i]);
            d[i] = store[i];
        }
    measure(s, k, 0, omega, d, meas);
    measure(s, k, 1, f, d, meas + 3);
    meas[6] = heading(s, k, qc_rot_yaw(q));
    for (int i = 0; i < 7; i++)
        if (!isfinite(meas[i])) {
            char ts[QC_REPR_LEN], vs[QC_REPR_LEN];
            qc_fmt_g(t, 6, ts);
            qc_repr(meas[i], vs);
            return qc_fail(err, "t = %s s: the %s measurement became non-finite (%s)", ts, CHANNELS[i], vs);
        }
    double rate = s->p.rate;
    if (rate == 0.0 || t >= s->t0 + (double)s->n / rate - 0.5 * h) {
        memcpy(s->out, meas, sizeof meas);
        s->n += 1;
    }
    s->k = k + 1;
    qc_imu_outputs(s, out);
    return QC_OK;
}

void qc_imu_outputs(qc_imu *s, double *out)
{
    memcpy(out, s->out, sizeof s->out);
}

int qc_imu_check(const qc_imu *s, qc_msg *err)
{
    uint64_t keys[QC_IMU_STREAMS];
    if (qc_imu_params_validate(&s->p, err) != QC_OK)
        return QC_FAIL;
    keys_of(s->p.seed, keys);
    if (memcmp(keys, s->keys, sizeof keys) != 0)
        return qc_fail(err, "its noise stream keys are not those of seed = %.0f", s->p.seed);
    if (!isfinite(s->t0) || qc_check_finite(err, "the Gauss-Markov bias", s->gm, 6) != QC_OK
        || qc_check_finite(err, "the random walk", s->walk, 6) != QC_OK
        || qc_check_finite(err, "the filter state", s->filt, 6) != QC_OK
        || qc_check_finite(err, "the measurement", s->out, 7) != QC_OK)
        return isfinite(s->t0) ? QC_FAIL : qc_fail(err, "the time of its first step is not finite");
    if (s->h != -1.0) {
        double sqrt_h, coef[2][4];
        if (!(isfinite(s->h) && s->h > 0.0))
            return qc_fail(err, "the step size of its coefficients is not finite and > 0");
        coefficients(s, s->h, &sqrt_h, coef);
        if (memcmp(coef, s->coef, sizeof coef) != 0 || memcmp(&sqrt_h, &s->sqrt_h, sizeof sqrt_h) != 0)
            return qc_fail(err, "its coefficients are not those of its parameters and step size");
    }
    return QC_OK;
}
