/* qc_mixer.c: the rotor mixer of plant_models/mixer.py, operation for operation.
 *
 *     v_i = bx_i tau_x + by_i tau_y,  y_i = bz_i tau_z,  room = f_max - f_min
 *     1. spread(v) > room: v scaled to fit, y = 0       2. else spread(v + y) > room: y scaled by the largest lambda
 *     3. t = T / 4 moved into [f_min - min(v + y), f_max - max(v + y)]
 *     f_i = t + (v_i + y_i),  w_cmd_i = sign(f_i) sqrt(|f_i| / k_f),  then a delay of `delay` samples (hover before)
 *
 * min and max are Python's (the first of equal values); the measured speeds give (T, tau) by qc_rotors_applied.
 */
#include "qc_mixer.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

#include "qc_fmt.h"
#include "qc_spec.h"

#define F(name, unit, lo, hi, integer) {QC_TEXT(#name), QC_TEXT(unit), offsetof(qc_mixer_params, name), 1, 1, integer, lo, hi}

static const qc_field_spec FIELDS[] = {
    F(config, "1", 0.0, 1.0, 1),
    F(arm, "m", 1.0e-3, 100.0, 0),
    F(k_f, "N.s2/rad2", 1.0e-12, 1.0, 0),
    F(k_m, "N.m.s2/rad2", 1.0e-14, 1.0, 0),
    F(w_min, "rad/s", -1.0e5, 1.0e5, 0),
    F(w_max, "rad/s", 1.0, 1.0e5, 0),
    F(mass, "kg", 1.0e-3, 1.0e4, 0),
    F(gravity, "m/s2", 0.1, 100.0, 0),
    F(thrust_source, "1", 0.0, 1.0, 1),
    F(delay, "1", 0.0, (double)QC_MIXER_MAX_DELAY, 1),
};
#define N_FIELDS (sizeof FIELDS / sizeof FIELDS[0])

int qc_mixer_params_validate(const qc_mixer_params *p, qc_msg *err)
{
    static const int integers[3] = {0, 8, 9};          /* config, thrust_source, delay */
    if (qc_spec_ranges(FIELDS, N_FIELDS, p, err) != QC_OK)
        return QC_FAIL;
    for (int i = 0; i < 3; i++)
        if (qc_spec_integer(FIELDS[integers[i]].name, qc_spec_value(&FIELDS[integers[i]], p), err) != QC_OK)
            return QC_FAIL;
    if (!(p->w_min < p->w_max)) {
        char a[QC_REPR_LEN], b[QC_REPR_LEN];
        qc_repr(p->w_min, a);
        qc_repr(p->w_max, b);
        return qc_fail(err, "w_min = %s rad/s: must be below w_max = %s", a, b);
    }
    return QC_OK;
}

/* Python's max and min of four values: the first of the largest (smallest). */
static double py_max(const double v[4])
{
    double m = v[0];
    for (int i = 1; i < 4; i++)
        if (v[i] > m)
            m = v[i];
    return m;
}

static double py_min(const double v[4])
{
    double m = v[0];
    for (int i = 1; i < 4; i++)
        if (v[i] < m)
            m = v[i];
    return m;
}

/* _yaw_scale. */
static double yaw_scale(const double v[4], const double y[4], double room)
{
    double lam = 1.0;
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++) {
            double dy = y[i] - y[j];
            if (dy > 0.0) {
                double c = (room - (v[i] - v[j])) / dy;
                if (c < lam)
                    lam = c;
            }
        }
    return 0.0 > lam ? 0.0 : lam;
}

int qc_mixer_allocate(const qc_rotors_geometry *g, const double tau[3], double thrust, double f_min, double f_max,
                      double f[4])
{
    double v[4], y[4], u[4];
    for (int i = 0; i < 4; i++) {
        v[i] = g->bx[i] * tau[0] + g->by[i] * tau[1];
        y[i] = g->bz[i] * tau[2];
    }
    double room = f_max - f_min;
    int changed = 0;
    double s = py_max(v) - py_min(v);
    for (int i = 0; i < 4; i++)
        u[i] = v[i] + y[i];
    if (s > room) {
        double k = room / s;
        for (int i = 0; i < 4; i++)
            v[i] = v[i] * k, y[i] = 0.0;
        changed = 1;
    } else if (py_max(u) - py_min(u) > room) {
        double lam = yaw_scale(v, y, room);
        for (int i = 0; i < 4; i++)
            y[i] = lam * y[i];
        changed = 1;
    }
    for (int i = 0; i < 4; i++)
        u[i] = v[i] + y[i];
    double t = 0.25 * thrust;
    double lo = f_min - py_min(u), hi = f_max - py_max(u);
    if (t < lo || t > hi) {
        t = t < lo ? lo : hi;
        changed = 1;
    }
    for (int i = 0; i < 4; i++) {
        double fi = t + u[i];
        f[i] = fi < f_min ? f_min : fi > f_max ? f_max : fi;
    }
    return changed;
}

int qc_mixer_init(qc_mixer *m, const qc_mixer_params *p, double t0, qc_msg *err)
{
    (void)t0; /* the mixer has no time of its own */
    if (qc_mixer_params_validate(p, err) != QC_OK)
        return QC_FAIL;
    memset(m, 0, sizeof *m);
    m->p = *p;
    qc_rotors_geometry_of(&m->g, p->config, p->arm, p->k_f, p->k_m);
    m->f_min = p->k_f * qc_rotors_signed_square(p->w_min);
    m->f_max = p->k_f * (p->w_max * p->w_max);
    double w = qc_rotors_hover_speed(p->mass, p->gravity, p->k_f);
    double lo = p->w_min > w ? p->w_min : w; /* min(max(w, w_min), w_max), Python's */
    m->hover = p->w_max < lo ? p->w_max : lo;
    for (int i = 0; i < 4; i++)
        m->out[i] = m->hover;
    for (int j = 0; j < (int)p->delay; j++)
        for (int i = 0; i < 4; i++)
            m->line[j][i] = m->hover;
    return QC_OK;
}

static int check_inputs(const qc_mixer *m, double t, const double tau[3], double thrust_cmd, const double w_meas[4],
                        qc_msg *err)
{
    static const char *const NAMES[4] = {"tau_cmd_x", "tau_cmd_y", "tau_cmd_z", "thrust_cmd"};
    char ts[QC_REPR_LEN], vs[QC_REPR_LEN];
    const double cmds[4] = {tau[0], tau[1], tau[2], thrust_cmd};
    for (int i = 0; i < 4; i++)
        if (!isfinite(cmds[i]) && (i < 3 || m->p.thrust_source == 1.0)) {
            qc_fmt_g(t, 6, ts);
            qc_repr(cmds[i], vs);
            return qc_fail(err, "t = %s s: the command %s = %s is not finite", ts, NAMES[i], vs);
        }
    for (int i = 0; i < 4; i++)
        if (!isfinite(w_meas[i])) {
            qc_fmt_g(t, 6, ts);
            qc_repr(w_meas[i], vs);
            return qc_fail(err, "t = %s s: the measured rotor speed w_%d = %s rad/s is not finite", ts, i + 1, vs);
        }
    return QC_OK;
}

int qc_mixer_step(qc_mixer *m, double t, double h, const double *in, double *out, qc_msg *err)
{
    static const double ONES[4] = {1.0, 1.0, 1.0, 1.0};
    const qc_mixer_params *p = &m->p;
    const double *tau = in, *w_meas = in + 4;
    double thrust_cmd = in[3], f[4], cmd[4];
    (void)h; /* the mixer's output depends on the sample only */
    if (check_inputs(m, t, tau, thrust_cmd, w_meas, err) != QC_OK)
        return QC_FAIL;
    double thrust = p->thrust_source == 1.0 ? thrust_cmd : p->mass * p->gravity;
    int changed = qc_mixer_allocate(&m->g, tau, thrust, m->f_min, m->f_max, f);
    for (int i = 0; i < 4; i++)
        cmd[i] = qc_rotors_speed_for(f[i], p->k_f);
    uint64_t n = (uint64_t)p->delay;
    if (n) {
        uint64_t j = m->k % n;
        double old[4];
        memcpy(old, m->line[j], sizeof old);
        memcpy(m->line[j], cmd, sizeof cmd);
        memcpy(cmd, old, sizeof cmd);
    }
    m->k += 1;
    memcpy(m->out, cmd, sizeof cmd);
    qc_rotors_applied(&m->g, w_meas, ONES, m->applied);
    m->saturated = changed ? 1.0 : 0.0;
    qc_mixer_outputs(m, out);
    return QC_OK;
}

void qc_mixer_outputs(qc_mixer *m, double *out)
{
    memcpy(out, m->out, 4 * sizeof(double));
    out[4] = m->applied[1], out[5] = m->applied[2], out[6] = m->applied[3], out[7] = m->applied[0];
    out[8] = m->saturated;
}

int qc_mixer_check(const qc_mixer *m, qc_msg *err)
{
    qc_rotors_geometry g;
    if (qc_mixer_params_validate(&m->p, err) != QC_OK)
        return QC_FAIL;
    qc_rotors_geometry_of(&g, m->p.config, m->p.arm, m->p.k_f, m->p.k_m);
    double f_min = m->p.k_f * qc_rotors_signed_square(m->p.w_min), f_max = m->p.k_f * (m->p.w_max * m->p.w_max);
    if (memcmp(&g, &m->g, sizeof g) != 0 || memcmp(&f_min, &m->f_min, sizeof f_min) != 0
        || memcmp(&f_max, &m->f_max, sizeof f_max) != 0)
        return qc_fail(err, "its rotor geometry or thrust limits are not those of its parameters");
    if (!(m->saturated == 0.0 || m->saturated == 1.0))
        return qc_fail(err, "its saturation flag is not 0 or 1");
    if (qc_check_finite(err, "the hover speed", &m->hover, 1) != QC_OK
        || qc_check_finite(err, "the speed commands", m->out, 4) != QC_OK
        || qc_check_finite(err, "the delivered thrust and torque", m->applied, 4) != QC_OK
        || qc_check_finite(err, "the delay line", &m->line[0][0], QC_MIXER_MAX_DELAY * 4) != QC_OK)
        return QC_FAIL;
    return QC_OK;
}
