/* qc_multirotor.c: the multirotor attitude plant of plant_models/multirotor.py, operation for operation.
 *
 *     dq/dt = q * (0, omega) / 2
 *     J domega/dt = -omega x (J omega) + tau_rotor(w, eta) + J_r W (q, -p, 0) + D(t)
 *     dw_i/dt = (c_i - w_i) / tau_m,  c_i = min(max(w_cmd_i, w_min), w_max)        (w_i = c_i when tau_m = 0)
 *     eta_i(t) = 1 before t_fault, eta_i from t_fault on;  J and D(t) as QuadrotorPlant's
 *
 * The speed command is held over a step and w_i(s) = c_i + (w_i(0) - c_i) exp(-s / tau_m) is exact; RK4 integrates
 * (q, omega) with the rotors' torque at the stage times; a step is split at t_switch and t_fault; q is normalised
 * after every substep. exp, sin, cos, atan2: the portable qc_math.c.
 */
#include "qc_multirotor.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

#include "qc_fmt.h"
#include "qc_math.h"
#include "qc_rotation.h"
#include "qc_spec.h"

#define F(name, unit, has_lo, lo, has_hi, hi, integer)                                                                 \
    {QC_TEXT(#name), QC_TEXT(unit), offsetof(qc_multirotor_params, name), has_lo, has_hi, integer, lo, hi}

static const qc_field_spec FIELDS[] = {
    F(J_x0, "kg.m2", 1, 0.0, 0, 0.0, 0),
    F(J_y0, "kg.m2", 1, 0.0, 0, 0.0, 0),
    F(J_z0, "kg.m2", 1, 0.0, 0, 0.0, 0),
    F(J_x1, "kg.m2", 1, 0.0, 0, 0.0, 0),
    F(J_y1, "kg.m2", 1, 0.0, 0, 0.0, 0),
    F(J_z1, "kg.m2", 1, 0.0, 0, 0.0, 0),
    F(t_switch, "s", 0, 0.0, 0, 0.0, 0),
    F(dist_amp, "N.m", 1, 0.0, 0, 0.0, 0),
    F(dist_freq, "rad/s", 1, 0.0, 1, 1.0e6, 0),
    F(roll0, "rad", 0, 0.0, 0, 0.0, 0),
    F(pitch0, "rad", 0, 0.0, 0, 0.0, 0),
    F(yaw0, "rad", 0, 0.0, 0, 0.0, 0),
    F(p0, "rad/s", 0, 0.0, 0, 0.0, 0),
    F(q0, "rad/s", 0, 0.0, 0, 0.0, 0),
    F(r0, "rad/s", 0, 0.0, 0, 0.0, 0),
    F(substeps, "1", 1, 1.0, 1, 1000.0, 1),
    F(config, "1", 1, 0.0, 1, 1.0, 1),
    F(arm, "m", 1, 1.0e-3, 1, 100.0, 0),
    F(k_f, "N.s2/rad2", 1, 1.0e-12, 1, 1.0, 0),
    F(k_m, "N.m.s2/rad2", 1, 1.0e-14, 1, 1.0, 0),
    F(w_min, "rad/s", 1, -1.0e5, 1, 1.0e5, 0),
    F(w_max, "rad/s", 1, 1.0, 1, 1.0e5, 0),
    F(tau_m, "s", 1, 0.0, 1, 10.0, 0),
    F(J_r, "kg.m2", 1, 0.0, 1, 1.0, 0),
    F(mass, "kg", 1, 1.0e-3, 1, 1.0e4, 0),
    F(gravity, "m/s2", 1, 0.1, 1, 100.0, 0),
    F(t_fault, "s", 0, 0.0, 0, 0.0, 0),
    F(eta_1, "1", 1, 0.0, 1, 1.0, 0),
    F(eta_2, "1", 1, 0.0, 1, 1.0, 0),
    F(eta_3, "1", 1, 0.0, 1, 1.0, 0),
    F(eta_4, "1", 1, 0.0, 1, 1.0, 0),
};
#define N_FIELDS (sizeof FIELDS / sizeof FIELDS[0])

int qc_multirotor_params_validate(const qc_multirotor_params *p, qc_msg *err)
{
    char a[QC_REPR_LEN], b[QC_REPR_LEN];
    for (int i = 0; i < 6; i++) {
        double v = qc_spec_value(&FIELDS[i], p);
        if (!(isfinite(v) && v > 0.0)) {
            qc_repr(v, a);
            return qc_fail(err, "%s = %s kg.m2: inertia must be finite and > 0", FIELDS[i].name, a);
        }
    }
    if (qc_spec_ranges(FIELDS, N_FIELDS, p, err) != QC_OK)
        return QC_FAIL;
    if (qc_spec_integer(QC_TEXT("substeps"), p->substeps, err) != QC_OK || qc_spec_integer(QC_TEXT("config"), p->config, err) != QC_OK)
        return QC_FAIL;
    if (!(p->w_min < p->w_max)) {
        qc_repr(p->w_min, a);
        qc_repr(p->w_max, b);
        return qc_fail(err, "w_min = %s rad/s: must be below w_max = %s", a, b);
    }
    return QC_OK;
}

static double clamp(double x, double lo, double hi)
{
    return x < lo ? lo : x > hi ? hi : x;
}

/* J(t): the first set before t_switch, the second from t_switch on. */
static void inertia(const qc_multirotor_params *p, double t, double jj[3])
{
    if (t < p->t_switch)
        jj[0] = p->J_x0, jj[1] = p->J_y0, jj[2] = p->J_z0;
    else
        jj[0] = p->J_x1, jj[1] = p->J_y1, jj[2] = p->J_z1;
}

/* eta(t). */
static void effectiveness(const qc_multirotor_params *p, double t, double eta[4])
{
    if (t < p->t_fault)
        eta[0] = eta[1] = eta[2] = eta[3] = 1.0;
    else
        eta[0] = p->eta_1, eta[1] = p->eta_2, eta[2] = p->eta_3, eta[3] = p->eta_4;
}

/* quadrotor.disturbance(p, t). */
static void disturbance(const qc_multirotor_params *p, double t, double d[3])
{
    double a = p->dist_amp, w = p->dist_freq;
    double s1 = qc_sin(w * t);
    double s05 = qc_sin(0.5 * w * t);
    d[0] = a * (s1 + s05);
    d[1] = a * (qc_cos(0.5 * w * t) - qc_cos(0.8 * w * t));
    d[2] = a * s1 * s05;
}

/* MultirotorCore._dist: D(t), evaluated again only for a new t. */
static int dist(qc_multirotor *c, double t, const double **d, qc_msg *err)
{
    if (t != c->d_t) {
        if (!isfinite(c->p.dist_freq * t)) {
            char ts[QC_REPR_LEN];
            qc_fmt_g(t, 6, ts);
            return qc_fail(err, "t = %s s: the disturbance D(t) cannot be evaluated (w t is not finite)", ts);
        }
        c->d_t = t;
        disturbance(&c->p, t, c->d);
    }
    *d = c->d;
    return QC_OK;
}

/* MultirotorCore.check. */
static int check_state(double t, const double x[7], const double w[4], qc_msg *err)
{
    double all[11];
    memcpy(all, x, 7 * sizeof(double));
    memcpy(all + 7, w, 4 * sizeof(double));
    for (int i = 0; i < 11; i++)
        if (!isfinite(all[i])) {
            char ts[QC_REPR_LEN], xs[11 * QC_REPR_LEN + 4];
            qc_fmt_g(t, 6, ts);
            qc_repr_vec(all, 11, '[', xs);
            return qc_fail(err, "t = %s s: state became non-finite: %s", ts, xs);
        }
    return QC_OK;
}

/* MultirotorCore._attitude: the Euler angles of the quaternion, the yaw unwrapped from the last one. */
static void attitude(qc_multirotor *c)
{
    double e[3];
    qc_rot_to_euler(c->x, e);
    c->rp[0] = e[0], c->rp[1] = e[1];
    c->yaw = qc_rot_unwrap(e[2], c->yaw);
}

int qc_multirotor_init(qc_multirotor *c, const qc_multirotor_params *p, double t0, qc_msg *err)
{
    /* start(): theta_true = 1/J - 1 is an output, so 1/J must be finite (checked before the parameters are validated) */
    const double jj[6] = {p->J_x0, p->J_y0, p->J_z0, p->J_x1, p->J_y1, p->J_z1};
    for (int i = 0; i < 6; i++)
        if (jj[i] > 0.0 && !isfinite(1.0 / jj[i])) {
            char a[QC_REPR_LEN];
            qc_repr(jj[i], a);
            return qc_fail(err, "%s = %s kg.m2: 1/%s is not finite (the theta_true output)", FIELDS[i].name, a, FIELDS[i].name);
        }
    if (qc_multirotor_params_validate(p, err) != QC_OK)
        return QC_FAIL;
    memset(c, 0, sizeof *c);
    c->p = *p;
    qc_rotors_geometry_of(&c->g, p->config, p->arm, p->k_f, p->k_m);
    c->d_t = NAN;
    c->e_h = -1.0;
    c->t = t0;
    qc_rot_from_euler(p->roll0, p->pitch0, p->yaw0, c->x);
    c->x[4] = p->p0, c->x[5] = p->q0, c->x[6] = p->r0;
    double w = clamp(qc_rotors_hover_speed(p->mass, p->gravity, p->k_f), p->w_min, p->w_max);
    c->w[0] = c->w[1] = c->w[2] = c->w[3] = w;
    c->yaw = p->yaw0;
    attitude(c);
    return check_state(t0, c->x, c->w, err);
}

/* MultirotorCore._motor. */
static const double *motor(qc_multirotor *c, double hs)
{
    if (hs != c->e_h) {
        double tau = c->p.tau_m;
        c->e_h = hs;
        if (tau != 0.0)
            c->e[0] = qc_exp(-0.5 * hs / tau), c->e[1] = qc_exp(-hs / tau);
        else
            c->e[0] = c->e[1] = 0.0;
    }
    return c->e;
}

/* MultirotorCore._speeds. */
static void speeds(const double w0[4], const double cmd[4], double e, double out[4])
{
    for (int i = 0; i < 4; i++)
        out[i] = e == 0.0 ? cmd[i] : cmd[i] + (w0[i] - cmd[i]) * e;
}

/* MultirotorCore._rotor: the rotors' torque at speeds w and W = sum c_i w_i, into r[4]. */
static void rotor(const qc_multirotor *c, const double w[4], const double eta[4], double r[4])
{
    double out[4];
    qc_rotors_applied(&c->g, w, eta, out);
    r[0] = out[1], r[1] = out[2], r[2] = out[3], r[3] = ((w[0] - w[1]) + w[2]) - w[3];
}

/* MultirotorCore._torque. */
static void torque(const qc_multirotor *c, const double r[4], const double om[3], double tq[3])
{
    double tx = r[0], ty = r[1], tz = r[2];
    double jr = c->p.J_r;
    if (jr != 0.0) {
        tx = tx + jr * r[3] * om[1];
        ty = ty - jr * r[3] * om[0];
    }
    tq[0] = tx, tq[1] = ty, tq[2] = tz;
}

/* MultirotorCore._deriv. */
static int deriv(qc_multirotor *c, double t, const double y[7], const double r[4], const double jj[3], double k[7],
                 qc_msg *err)
{
    const double *om = y + 4;
    const double *d = c->d;
    double tq[3];
    qc_rot_rate_product(y, om[0], om[1], om[2], k);
    torque(c, r, om, tq);
    if (dist(c, t, &d, err) != QC_OK)
        return QC_FAIL;
    double jx = jj[0], jy = jj[1], jz = jj[2];
    k[4] = ((jy - jz) * om[1] * om[2] + tq[0] + d[0]) / jx;
    k[5] = ((jz - jx) * om[2] * om[0] + tq[1] + d[1]) / jy;
    k[6] = ((jx - jy) * om[0] * om[1] + tq[2] + d[2]) / jz;
    return QC_OK;
}

/* MultirotorCore._rk4: x and w advanced in place over hs from t. */
static int rk4(qc_multirotor *c, double t, double x[7], double w[4], const double cmd[4], const double jj[3],
               const double eta[4], double hs, qc_msg *err)
{
    const double *e = motor(c, hs);
    double w_mid[4], w_end[4], k1[7], k2[7], k3[7], k4[7], y[7], r[3][4];
    speeds(w, cmd, e[0], w_mid);
    speeds(w, cmd, e[1], w_end);
    if (c->p.tau_m == 0.0) { /* the rotors at their commands throughout: one torque for the four stages */
        rotor(c, cmd, eta, r[0]);
        memcpy(r[1], r[0], sizeof r[0]);
        memcpy(r[2], r[0], sizeof r[0]);
    } else {
        rotor(c, w, eta, r[0]);
        rotor(c, w_mid, eta, r[1]);
        rotor(c, w_end, eta, r[2]);
    }
    double h2 = 0.5 * hs;
    if (deriv(c, t, x, r[0], jj, k1, err) != QC_OK)
        return QC_FAIL;
    for (int i = 0; i < 7; i++)
        y[i] = x[i] + h2 * k1[i];
    if (deriv(c, t + h2, y, r[1], jj, k2, err) != QC_OK)
        return QC_FAIL;
    for (int i = 0; i < 7; i++)
        y[i] = x[i] + h2 * k2[i];
    if (deriv(c, t + h2, y, r[1], jj, k3, err) != QC_OK)
        return QC_FAIL;
    for (int i = 0; i < 7; i++)
        y[i] = x[i] + hs * k3[i];
    if (deriv(c, t + hs, y, r[2], jj, k4, err) != QC_OK)
        return QC_FAIL;
    double h6 = hs / 6.0;
    for (int i = 0; i < 7; i++)
        x[i] = x[i] + h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
    qc_rot_normalize(x);
    memcpy(w, w_end, sizeof w_end);
    return QC_OK;
}

/* _split: the segment ends of [t, t_end] at the times of ts strictly inside (sorted, each once); their number. */
static int split(double t, double t_end, double a, double b, double ends[4])
{
    int n = 0;
    ends[n++] = t;
    double lo = a < b ? a : b, hi = a < b ? b : a;
    if (t < lo && lo < t_end)
        ends[n++] = lo;
    if (t < hi && hi < t_end && hi != lo)
        ends[n++] = hi;
    ends[n++] = t_end;
    return n;
}

int qc_multirotor_step(qc_multirotor *c, double t, double h, const double *w_cmd, double *out, qc_msg *err)
{
    const qc_multirotor_params *p = &c->p;
    double cmd[4], ends[4], x[7], w[4], jj[3], eta[4];
    for (int i = 0; i < 4; i++) {
        if (!isfinite(w_cmd[i])) {
            char ts[QC_REPR_LEN], vs[QC_REPR_LEN];
            qc_fmt_g(t, 6, ts);
            qc_repr(w_cmd[i], vs);
            return qc_fail(err, "t = %s s: the speed command w_cmd_%d = %s rad/s is not finite", ts, i + 1, vs);
        }
        cmd[i] = clamp(w_cmd[i], p->w_min, p->w_max);
    }
    int n = (int)p->substeps;
    double t_end = t + h;
    int m = split(t, t_end, p->t_switch, p->t_fault, ends);
    memcpy(x, c->x, sizeof x);
    memcpy(w, c->w, sizeof w);
    for (int s = 0; s + 1 < m; s++) {
        double a = ends[s], b = ends[s + 1];
        inertia(p, a, jj);
        effectiveness(p, a, eta);
        double hs = (b - a) / n;
        for (int i = 0; i < n; i++)
            if (rk4(c, a + i * hs, x, w, cmd, jj, eta, hs, err) != QC_OK)
                return QC_FAIL;
    }
    if (check_state(t_end, x, w, err) != QC_OK)
        return QC_FAIL;
    memcpy(c->x, x, sizeof x);
    memcpy(c->w, w, sizeof w);
    c->t = t_end;
    attitude(c);
    qc_multirotor_outputs(c, out);
    return QC_OK;
}

void qc_multirotor_outputs(qc_multirotor *c, double *out)
{
    qc_multirotor_euler(c, out);
    memcpy(out + 3, c->x + 4, 3 * sizeof(double));
    memcpy(out + 6, c->x, 4 * sizeof(double));
    memcpy(out + 10, c->w, 4 * sizeof(double));
    qc_multirotor_rotor_output(c, out + 14);
    qc_multirotor_inertia(c, out + 18);
    qc_multirotor_theta_true(c, out + 21);
    qc_multirotor_disturbance_now(c, out + 24);
}

void qc_multirotor_euler(const qc_multirotor *c, double e[3])
{
    e[0] = c->rp[0], e[1] = c->rp[1], e[2] = c->yaw;
}

void qc_multirotor_rotor_output(const qc_multirotor *c, double out[4])
{
    double eta[4];
    effectiveness(&c->p, c->t, eta);
    qc_rotors_applied(&c->g, c->w, eta, out);
}

void qc_multirotor_inertia(const qc_multirotor *c, double jj[3])
{
    inertia(&c->p, c->t, jj);
}

void qc_multirotor_theta_true(const qc_multirotor *c, double th[3])
{
    double jj[3];
    inertia(&c->p, c->t, jj);
    th[0] = 1.0 / jj[0] - 1.0, th[1] = 1.0 / jj[1] - 1.0, th[2] = 1.0 / jj[2] - 1.0;
}

void qc_multirotor_disturbance_now(qc_multirotor *c, double d[3])
{
    const double *dd = c->d;
    if (dist(c, c->t, &dd, NULL) != QC_OK) { /* init and step evaluated D at the core's time: unreachable */
        d[0] = d[1] = d[2] = 0.0;
        return;
    }
    memcpy(d, dd, 3 * sizeof(double));
}

int qc_multirotor_check(const qc_multirotor *c, qc_msg *err)
{
    qc_rotors_geometry g;
    if (qc_multirotor_params_validate(&c->p, err) != QC_OK)
        return QC_FAIL;
    qc_rotors_geometry_of(&g, c->p.config, c->p.arm, c->p.k_f, c->p.k_m);
    if (memcmp(&g, &c->g, sizeof g) != 0)
        return qc_fail(err, "its rotor geometry is not that of its parameters");
    if (!isfinite(c->t) || qc_check_finite(err, "the state", c->x, 7) != QC_OK
        || qc_check_finite(err, "the rotor speeds", c->w, 4) != QC_OK || !isfinite(c->yaw))
        return isfinite(c->t) && isfinite(c->yaw) ? QC_FAIL : qc_fail(err, "its time or yaw is not finite");
    double e[3];
    qc_rot_to_euler(c->x, e);
    if (memcmp(e, c->rp, sizeof c->rp) != 0)
        return qc_fail(err, "its roll and pitch are not those of its quaternion");
    if (!isnan(c->d_t)) {
        double d[3];
        if (!isfinite(c->d_t) || !isfinite(c->p.dist_freq * c->d_t))
            return qc_fail(err, "the time of its cached disturbance is not finite");
        disturbance(&c->p, c->d_t, d);
        if (memcmp(d, c->d, sizeof d) != 0)
            return qc_fail(err, "its cached disturbance is not D at its time");
    }
    if (c->e_h != -1.0) {
        double e0 = 0.0, e1 = 0.0;
        if (!(isfinite(c->e_h) && c->e_h > 0.0))
            return qc_fail(err, "the substep of its motor factors is not finite and > 0");
        if (c->p.tau_m != 0.0)
            e0 = qc_exp(-0.5 * c->e_h / c->p.tau_m), e1 = qc_exp(-c->e_h / c->p.tau_m);
        if (memcmp(&e0, &c->e[0], sizeof e0) != 0 || memcmp(&e1, &c->e[1], sizeof e1) != 0)
            return qc_fail(err, "its motor factors are not those of its parameters and substep");
    }
    return QC_OK;
}
