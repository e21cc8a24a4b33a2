/* qc_cascade_pid_law.c: the cascaded attitude P and rate PID controller of fmu_src/control/cascade_pid_law.py (PX4's
 * AttitudeControl and RateControl, after Brescianini, Hehn and D'Andrea 2013), the same operations in the same
 * order; its docstring states the law. */
#include "qc_cascade_pid_law.h"

#include <math.h>
#include <string.h>

#include "qc_fmt.h"

#define QC_FLT_EPSILON 1.1920928955078125e-07
#define QC_I_RATE 6.981317007977318 /* 400 deg/s */
#define QC_TILT_EPS 1e-5

int qc_cascade_attitude_gains_validate(const qc_cascade_attitude_gains *p, qc_msg *err)
{
    char a[QC_REPR_LEN];
    if (qc_check_nonnegative(err, "att_p_roll", p->att_p_roll, "1/s") != QC_OK
        || qc_check_nonnegative(err, "att_p_pitch", p->att_p_pitch, "1/s") != QC_OK
        || qc_check_nonnegative(err, "att_p_yaw", p->att_p_yaw, "1/s") != QC_OK)
        return QC_FAIL;
    if (!(isfinite(p->yaw_weight) && p->yaw_weight >= 0.0 && p->yaw_weight <= 1.0)) {
        qc_repr(p->yaw_weight, a);
        return qc_fail(err, "yaw_weight = %s: must be in [0, 1]", a);
    }
    if (qc_check_positive(err, "rate_max_roll", p->rate_max_roll, "rad/s") != QC_OK
        || qc_check_positive(err, "rate_max_pitch", p->rate_max_pitch, "rad/s") != QC_OK
        || qc_check_positive(err, "rate_max_yaw", p->rate_max_yaw, "rad/s") != QC_OK)
        return QC_FAIL;
    if (!(isfinite(p->ff_rate) && p->ff_rate >= 0.0 && p->ff_rate <= 1.0)) {
        qc_repr(p->ff_rate, a);
        return qc_fail(err, "ff_rate = %s: must be in [0, 1]", a);
    }
    return qc_check_positive(err, "att_p_scale", p->att_p_scale, "1");
}

int qc_cascade_rate_gains_validate(const qc_cascade_rate_gains *p, qc_msg *err)
{
    const qc_real v[3][5] = {
        {p->rate_p_roll, p->rate_i_roll, p->rate_d_roll, p->rate_ff_roll, p->int_lim_roll},
        {p->rate_p_pitch, p->rate_i_pitch, p->rate_d_pitch, p->rate_ff_pitch, p->int_lim_pitch},
        {p->rate_p_yaw, p->rate_i_yaw, p->rate_d_yaw, p->rate_ff_yaw, p->int_lim_yaw},
    };
    static const char *const names[3][5] = {
        {"rate_p_roll", "rate_i_roll", "rate_d_roll", "rate_ff_roll", "int_lim_roll"},
        {"rate_p_pitch", "rate_i_pitch", "rate_d_pitch", "rate_ff_pitch", "int_lim_pitch"},
        {"rate_p_yaw", "rate_i_yaw", "rate_d_yaw", "rate_ff_yaw", "int_lim_yaw"},
    };
    static const char *const units[5] = {"s/rad", "1/rad", "s2/rad", "s/rad", "1"};
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 5; j++)
            if (qc_check_nonnegative(err, names[i][j], v[i][j], units[j]) != QC_OK)
                return QC_FAIL;
    if (qc_check_nonnegative(err, "d_cutoff", p->d_cutoff, "Hz") != QC_OK)
        return QC_FAIL;
    return qc_check_positive(err, "rate_p_scale", p->rate_p_scale, "1");
}

int qc_torque_authority_validate(const qc_torque_authority *p, qc_msg *err)
{
    if (qc_check_positive(err, "tau_max_x", p->tau_max_x, "N.m") != QC_OK
        || qc_check_positive(err, "tau_max_y", p->tau_max_y, "N.m") != QC_OK)
        return QC_FAIL;
    return qc_check_positive(err, "tau_max_z", p->tau_max_z, "N.m");
}

void qc_cascade_pid_law_init(qc_cascade_pid_law *c, const qc_cascade_attitude_gains *a, const qc_cascade_rate_gains *g,
                         const qc_torque_authority *v)
{
    memset(c, 0, sizeof *c);
    qc_lowpass3_init(&c->rate_lpf);
    qc_cascade_pid_law_retune(c, a, g, v);
}

void qc_cascade_pid_law_retune(qc_cascade_pid_law *c, const qc_cascade_attitude_gains *a, const qc_cascade_rate_gains *g,
                           const qc_torque_authority *v)
{
    c->a = *a, c->g = *g, c->v = *v;
    c->h_cached = -1.0;
    qc_butterworth_coefficients(0.0, 1.0, c->c);
}

/* PX4's Quaternion::canonical(), in place. */
static void canonical(qc_real q[4])
{
    for (int i = 0; i < 4; i++) {
        if (q[i] > QC_FLT_EPSILON)
            return;
        if (q[i] < -QC_FLT_EPSILON) {
            q[0] = -q[0], q[1] = -q[1], q[2] = -q[2], q[3] = -q[3];
            return;
        }
    }
}

/* q_red: q_tilt(ez -> ezd) q, or q_d in the 180-degree corner cases (reduced_attitude). */
static void reduced_attitude(const qc_real q[4], const qc_real qd[4], const qc_real ez[3], const qc_real ezd[3], qc_real out[4])
{
    qc_real c0 = ez[1] * ezd[2] - ez[2] * ezd[1], c1 = ez[2] * ezd[0] - ez[0] * ezd[2], c2 = ez[0] * ezd[1] - ez[1] * ezd[0];
    qc_real dot = ez[0] * ezd[0] + ez[1] * ezd[1] + ez[2] * ezd[2];
    if (qc_rsqrt(c0 * c0 + c1 * c1 + c2 * c2) < QC_TILT_EPS && dot < 0.0) {
        memcpy(out, qd, 4 * sizeof *out);
        return;
    }
    qc_real w = dot + qc_rsqrt((ez[0] * ez[0] + ez[1] * ez[1] + ez[2] * ez[2]) * (ezd[0] * ezd[0] + ezd[1] * ezd[1] + ezd[2] * ezd[2]));
    qc_real n = qc_rsqrt(w * w + c0 * c0 + c1 * c1 + c2 * c2);
    qc_real tilt[4] = {w / n, c0 / n, c1 / n, c2 / n};
    if (qc_rfabs(tilt[1]) > 1.0 - QC_TILT_EPS || qc_rfabs(tilt[2]) > 1.0 - QC_TILT_EPS) {
        memcpy(out, qd, 4 * sizeof *out);
        return;
    }
    qc_quat_mul(tilt, q, out);
}

void qc_cascade_attitude_error(const qc_real q[4], const qc_real qd[4], const qc_real r[3][3], const qc_real rd[3][3],
                               qc_real yaw_weight, qc_real e[3])
{
    qc_real ez[3] = {r[0][2], r[1][2], r[2][2]}, ezd[3] = {rd[0][2], rd[1][2], rd[2][2]};
    qc_real q_red[4], inv[4], mix[4], yaw[4], qw[4], qe[4];
    reduced_attitude(q, qd, ez, ezd, q_red);
    qc_quat_conj(q_red, inv);
    qc_quat_mul(inv, qd, mix);
    canonical(mix);
    qc_real a = yaw_weight * qc_ratan2(mix[3], mix[0]);
    yaw[0] = qc_rcos(a), yaw[1] = 0.0, yaw[2] = 0.0, yaw[3] = qc_rsin(a);
    qc_quat_mul(q_red, yaw, qw);
    qc_quat_conj(q, inv);
    qc_quat_mul(inv, qw, qe);
    canonical(qe);
    e[0] = 2.0 * qe[1], e[1] = 2.0 * qe[2], e[2] = 2.0 * qe[3];
}

static qc_real clamp(qc_real x, qc_real lo, qc_real hi)
{
    return x < lo ? lo : (x > hi ? hi : x);
}

/* Omega_sp of the attitude loop (_rate_setpoint). */
static void rate_setpoint(const qc_cascade_pid_law *c, const qc_real theta[3], const qc_real ref[3], const qc_real dref[3],
                          const qc_real ddref[3], qc_real sp[3])
{
    const qc_cascade_attitude_gains *a = &c->a;
    qc_real q[4], qd[4], r[3][3], rd[3][3], m[3][3], e[3], w[3], dw[3];
    qc_quat_from_euler(theta[0], theta[1], theta[2], q);
    qc_quat_from_euler(ref[0], ref[1], ref[2], qd);
    qc_dcm(q, r);
    qc_dcm(qd, rd);
    qc_cascade_attitude_error(q, qd, (const qc_real(*)[3])r, (const qc_real(*)[3])rd, a->yaw_weight, e);
    qc_real s = a->att_p_scale;
    qc_real kyaw = a->yaw_weight > 1e-4 ? a->att_p_yaw / a->yaw_weight : a->att_p_yaw; /* PX4 undoes the weight's scaling */
    qc_relative((const qc_real(*)[3])r, (const qc_real(*)[3])rd, m);
    qc_body_motion(ref, dref, ddref, w, dw);
    qc_real f = a->ff_rate;
    sp[0] = clamp(s * a->att_p_roll * e[0] + f * (m[0][0] * w[0] + m[0][1] * w[1] + m[0][2] * w[2]), -a->rate_max_roll, a->rate_max_roll);
    sp[1] = clamp(s * a->att_p_pitch * e[1] + f * (m[1][0] * w[0] + m[1][1] * w[1] + m[1][2] * w[2]), -a->rate_max_pitch,
                  a->rate_max_pitch);
    sp[2] = clamp(s * kyaw * e[2] + f * (m[2][0] * w[0] + m[2][1] * w[1] + m[2][2] * w[2]), -a->rate_max_yaw, a->rate_max_yaw);
}

/* One axis of PX4's RateControl::updateIntegral (integrate). */
static qc_real integrate(qc_real integral, qc_real err, qc_real u, qc_real ki, qc_real lim, qc_real h)
{
    if (u >= 1.0 && err > 0.0)
        err = 0.0;
    if (u <= -1.0 && err < 0.0)
        err = 0.0;
    qc_real f = err / QC_I_RATE;
    f = 1.0 - f * f;
    if (f < 0.0)
        f = 0.0;
    qc_real rate_i = integral + f * ki * err * h;
    return isfinite(rate_i) ? clamp(rate_i, -lim, lim) : integral;
}

int qc_cascade_pid_law_step(qc_cascade_pid_law *c, double t_k, double h_k, const double *in, qc_msg *err)
{
    const qc_real t = (qc_real)t_k, h = (qc_real)h_k; /* the float32 build steps in qc_real */
    qc_real theta[3], omega[3], ref[3], dref[3], ddref[3], sp[3], dq[3], acc[3], u[3], tau[3];
    for (int i = 0; i < 3; i++) {
        theta[i] = (qc_real)in[QC_LAW_THETA + i], omega[i] = (qc_real)in[QC_LAW_OMEGA + i], ref[i] = (qc_real)in[QC_LAW_REF + i];
        dref[i] = (qc_real)in[QC_LAW_DREF + i], ddref[i] = (qc_real)in[QC_LAW_DDREF + i];
    }
    rate_setpoint(c, theta, ref, dref, ddref, sp);
    if (h != c->h_cached) {
        if (qc_butterworth_nyquist(t, "d_cutoff", c->g.d_cutoff, h, err) != QC_OK)
            return QC_FAIL;
        c->h_cached = h;
        qc_butterworth_coefficients(c->g.d_cutoff, h, c->c);
    }
    const qc_real *p = c->has_prev ? c->omega_prev : omega;
    for (int i = 0; i < 3; i++)
        dq[i] = (omega[i] - p[i]) / h;
    qc_lowpass3_output(&c->rate_lpf, c->c, dq, acc);
    const qc_cascade_rate_gains *g = &c->g;
    qc_real ps = g->rate_p_scale;
    const qc_real kp[3] = {ps * g->rate_p_roll, ps * g->rate_p_pitch, ps * g->rate_p_yaw};
    const qc_real ki[3] = {g->rate_i_roll, g->rate_i_pitch, g->rate_i_yaw};
    const qc_real kd[3] = {g->rate_d_roll, g->rate_d_pitch, g->rate_d_yaw};
    const qc_real kff[3] = {g->rate_ff_roll, g->rate_ff_pitch, g->rate_ff_yaw};
    const qc_real lim[3] = {g->int_lim_roll, g->int_lim_pitch, g->int_lim_yaw};
    const qc_real tmax[3] = {c->v.tau_max_x, c->v.tau_max_y, c->v.tau_max_z};
    qc_real e[3] = {sp[0] - omega[0], sp[1] - omega[1], sp[2] - omega[2]};
    for (int i = 0; i < 3; i++) {
        u[i] = kp[i] * e[i] + c->integral[i] - kd[i] * acc[i] + kff[i] * sp[i];
        tau[i] = tmax[i] * u[i];
    }
    if (qc_check_torque(err, t, tau) != QC_OK)
        return QC_FAIL;
    qc_lowpass3_push(&c->rate_lpf, dq, acc);
    c->has_prev = 1;
    memcpy(c->omega_prev, omega, sizeof c->omega_prev);
    for (int i = 0; i < 3; i++) {
        c->integral[i] = integrate(c->integral[i], e[i], u[i], ki[i], lim[i], h);
        c->tau[i] = tau[i], c->rate_sp[i] = sp[i];
        c->e_theta[i] = theta[i] - ref[i];
    }
    return QC_OK;
}

void qc_cascade_pid_law_outputs(const qc_cascade_pid_law *c, double *out)
{
    qc_law_outputs(out, c->tau, c->e_theta, c->rate_sp, c->integral);
}

int qc_cascade_pid_law_check(const qc_cascade_pid_law *c, qc_msg *err)
{
    if (qc_cascade_attitude_gains_validate(&c->a, err) != QC_OK || qc_cascade_rate_gains_validate(&c->g, err) != QC_OK
        || qc_torque_authority_validate(&c->v, err) != QC_OK || qc_lowpass3_check(&c->rate_lpf, "D-term filter", err) != QC_OK)
        return QC_FAIL;
    if (!(c->has_prev == 0 || c->has_prev == 1))
        return qc_fail(err, "the rate history's flag is not 0 or 1");
    if (!(c->h_cached == -1.0 || (isfinite(c->h_cached) && c->h_cached > 0.0)))
        return qc_fail(err, "the D-term filter's cached step size is not finite and > 0");
    if (qc_check_finite(err, "Omega_k-1", c->omega_prev, 3) != QC_OK || qc_check_finite(err, "the integrator", c->integral, 3) != QC_OK
        || qc_check_finite(err, "tau", c->tau, 3) != QC_OK || qc_check_finite(err, "e_Theta", c->e_theta, 3) != QC_OK
        || qc_check_finite(err, "the rate set-point", c->rate_sp, 3) != QC_OK || qc_check_finite(err, "the filter coefficients", c->c, 5) != QC_OK)
        return QC_FAIL;
    return QC_OK;
}
