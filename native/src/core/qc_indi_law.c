/* qc_indi_law.c: the INDI attitude controller of fmu_src/control/indi_law.py, the same operations in the same order; its
 * docstring states the law:
 *     alpha_f = (H Omega)_k - (H Omega)_k-1) / h,   tau_f = H tau_k-1,   e_q = vec(q^-1 q_d) (w >= 0)
 *     nu = k_att e_q + k_rate (Omega_r - Omega) + alpha_r,   tau_k = tau_f + J_hat (nu - alpha_f) */
#include "qc_indi_law.h"

#include <math.h>
#include <string.h>

#include "qc_fmt.h"

int qc_indi_gains_validate(const qc_indi_gains *p, qc_msg *err)
{
    if (qc_check_nonnegative(err, "k_att", p->k_att, "1/s2") != QC_OK || qc_check_nonnegative(err, "k_rate", p->k_rate, "1/s") != QC_OK)
        return QC_FAIL;
    return qc_check_positive(err, "filt_cutoff", p->filt_cutoff, "Hz");
}

int qc_nominal_inertia_validate(const qc_nominal_inertia *p, qc_msg *err)
{
    if (qc_check_positive(err, "J_hat_x", p->J_hat_x, "kg.m2") != QC_OK || qc_check_positive(err, "J_hat_y", p->J_hat_y, "kg.m2") != QC_OK)
        return QC_FAIL;
    return qc_check_positive(err, "J_hat_z", p->J_hat_z, "kg.m2");
}

int qc_actuator_feedback_validate(const qc_actuator_feedback *p, qc_msg *err)
{
    if (p->tau_source == 0.0 || p->tau_source == 1.0)
        return QC_OK;
    char a[QC_REPR_LEN];
    qc_repr_value(p->tau_source, QC_INTEGER, a);
    return qc_fail(err, "tau_source = %s: must be 0 (commanded torque) or 1 (applied torque)", a);
}

void qc_indi_law_init(qc_indi_law *c, const qc_indi_gains *g, const qc_nominal_inertia *j, const qc_actuator_feedback *f)
{
    memset(c, 0, sizeof *c);
    c->applied = f->tau_source == 1.0;
    qc_lowpass3_init(&c->rate_lpf);
    qc_lowpass3_init(&c->tau_lpf);
    qc_indi_law_retune(c, g, j);
}

void qc_indi_law_retune(qc_indi_law *c, const qc_indi_gains *g, const qc_nominal_inertia *j)
{
    c->g = *g, c->j = *j;
    c->h_cached = -1.0;
    qc_butterworth_coefficients(0.0, 1.0, c->c);
}

int qc_indi_law_step(qc_indi_law *c, double t_k, double h_k, const double *in, qc_msg *err)
{
    const qc_real t = (qc_real)t_k, h = (qc_real)h_k; /* the float32 build steps in qc_real */
    qc_real theta[3], omega[3], ref[3], dref[3], ddref[3], last[3], y_prev[3], y[3], af[3], tf[3];
    for (int i = 0; i < 3; i++) {
        theta[i] = (qc_real)in[QC_LAW_THETA + i], omega[i] = (qc_real)in[QC_LAW_OMEGA + i], ref[i] = (qc_real)in[QC_LAW_REF + i];
        dref[i] = (qc_real)in[QC_LAW_DREF + i], ddref[i] = (qc_real)in[QC_LAW_DDREF + i];
        last[i] = c->applied ? (qc_real)in[QC_LAW_APPLIED + i] : c->tau[i];
    }
    if (h != c->h_cached) {
        if (qc_butterworth_nyquist(t, "filt_cutoff", c->g.filt_cutoff, h, err) != QC_OK)
            return QC_FAIL;
        c->h_cached = h;
        qc_butterworth_coefficients(c->g.filt_cutoff, h, c->c);
    }
    memcpy(y_prev, c->rate_lpf.started ? c->rate_lpf.y1 : omega, sizeof y_prev);
    qc_lowpass3_output(&c->rate_lpf, c->c, omega, y);
    for (int i = 0; i < 3; i++)
        af[i] = (y[i] - y_prev[i]) / h;
    qc_lowpass3_output(&c->tau_lpf, c->c, last, tf);
    qc_real q[4], qd[4], inv[4], e[4], r[3][3], rd[3][3], m[3][3], wd[3], dwd[3], wr[3], ar[3], nu[3], tau[3];
    qc_quat_from_euler(theta[0], theta[1], theta[2], q);
    qc_quat_from_euler(ref[0], ref[1], ref[2], qd);
    qc_quat_conj(q, inv);
    qc_quat_mul(inv, qd, e);
    if (e[0] < 0.0)
        e[0] = -e[0], e[1] = -e[1], e[2] = -e[2], e[3] = -e[3];
    qc_body_motion(ref, dref, ddref, wd, dwd);
    qc_dcm(q, r);
    qc_dcm(qd, rd);
    qc_relative((const qc_real(*)[3])r, (const qc_real(*)[3])rd, m);
    qc_reference_in_body((const qc_real(*)[3])m, omega, wd, dwd, wr, ar);
    const qc_real jj[3] = {c->j.J_hat_x, c->j.J_hat_y, c->j.J_hat_z};
    for (int i = 0; i < 3; i++) {
        nu[i] = c->g.k_att * e[i + 1] + c->g.k_rate * (wr[i] - omega[i]) + ar[i];
        tau[i] = tf[i] + jj[i] * (nu[i] - af[i]);
    }
    if (qc_check_torque(err, t, tau) != QC_OK)
        return QC_FAIL;
    qc_lowpass3_push(&c->rate_lpf, omega, y);
    qc_lowpass3_push(&c->tau_lpf, last, tf);
    for (int i = 0; i < 3; i++) {
        c->tau[i] = tau[i], c->nu[i] = nu[i], c->alpha_f[i] = af[i];
        c->e_theta[i] = theta[i] - ref[i];
    }
    return QC_OK;
}

void qc_indi_law_outputs(const qc_indi_law *c, double *out)
{
    qc_law_outputs(out, c->tau, c->e_theta, c->alpha_f, c->nu);
}

void qc_indi_law_catch_up(qc_indi_law *c, const double *extra)
{
    (void)c, (void)extra;
}

int qc_indi_law_check(const qc_indi_law *c, qc_msg *err)
{
    if (qc_indi_gains_validate(&c->g, err) != QC_OK || qc_nominal_inertia_validate(&c->j, err) != QC_OK
        || qc_lowpass3_check(&c->rate_lpf, "rate filter", err) != QC_OK || qc_lowpass3_check(&c->tau_lpf, "torque filter", err) != QC_OK)
        return QC_FAIL;
    if (!(c->applied == 0 || c->applied == 1))
        return qc_fail(err, "the actuator feedback's flag is not 0 or 1");
    if (!(c->h_cached == -1.0 || (isfinite(c->h_cached) && c->h_cached > 0.0)))
        return qc_fail(err, "the filters' cached step size is not finite and > 0");
    if (qc_check_finite(err, "tau", c->tau, 3) != QC_OK || qc_check_finite(err, "e_Theta", c->e_theta, 3) != QC_OK
        || qc_check_finite(err, "alpha_f", c->alpha_f, 3) != QC_OK || qc_check_finite(err, "nu", c->nu, 3) != QC_OK
        || qc_check_finite(err, "the filter coefficients", c->c, 5) != QC_OK)
        return QC_FAIL;
    return QC_OK;
}
