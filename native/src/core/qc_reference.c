/* qc_reference.c: the attitude reference generator of plant_models/reference.py, operation for operation.
 *
 * Modes, per axis i (roll, pitch, yaw):
 *
 *     sine (0):     Theta_d = offset_i + amp_i sin(omega_i t + phase_i)          (paper scenarios: 0.2 sin 0.5 t)
 *     constant (1): Theta_d = offset_i
 *     step (2):     Theta_d = offset_i + amp_i s((t - t_step)/t_rise), s the quintic smoothstep
 *                   10u^3 - 15u^4 + 6u^5 on [0, 1] (C2: finite first and second derivative)
 *
 * The paper does not state its reference; the sinusoid is an assumption of this project (docs/design.md).
 * As in `_compile`, the sine's per-axis constants amp w and -amp w w are folded once per parameter
 * set, and one sine and cosine serve every axis when all share frequency and phase (the `same` branch).
 */
#include "qc_reference.h"

#include "qc_fmt.h"
#include "qc_pymath.h"

static const char *const AXES[3] = {"roll", "pitch", "yaw"};

int qc_reference_validate(const qc_reference_params *p, qc_msg *err)
{
    char a[QC_REPR_LEN];
    if (p->mode < 0 || p->mode > 2)
        return qc_fail(err, "mode = %d: must be one of [0, 1, 2] (sine, constant, step)", p->mode);
    /* Every field finite, in declaration order (the FMI layer has checked this already). */
    const double *groups[4] = {p->amp, p->omega, p->phase, p->offset};
    static const char *const names[4] = {"amp", "omega", "phase", "offset"};
    for (int g = 0; g < 4; g++)
        for (int i = 0; i < 3; i++)
            if (!isfinite(groups[g][i])) {
                qc_repr(groups[g][i], a);
                return qc_fail(err, "%s_%s = %s: must be finite", names[g], AXES[i], a);
            }
    if (!isfinite(p->t_step)) {
        qc_repr(p->t_step, a);
        return qc_fail(err, "t_step = %s: must be finite", a);
    }
    if (!isfinite(p->t_rise)) {
        qc_repr(p->t_rise, a);
        return qc_fail(err, "t_rise = %s: must be finite", a);
    }
    if (p->t_rise <= 0.0) {
        qc_repr(p->t_rise, a);
        return qc_fail(err, "t_rise = %s s: must be > 0", a);
    }
    for (int i = 0; i < 3; i++)
        if (p->omega[i] < 0.0) {
            qc_repr(p->omega[i], a);
            return qc_fail(err, "omega_%s = %s rad/s: must be >= 0", AXES[i], a);
        }
    return QC_OK;
}

/* `_compile`: (amp w, -amp w w) per axis and whether every axis shares w and phase. */
static void fold(qc_reference *r)
{
    const qc_reference_params *p = &r->p;
    for (int i = 0; i < 3; i++) {
        r->vel[i] = p->amp[i] * p->omega[i];
        r->acc[i] = -p->amp[i] * p->omega[i] * p->omega[i];
    }
    r->same = p->omega[0] == p->omega[1] && p->omega[1] == p->omega[2] && p->phase[0] == p->phase[1]
              && p->phase[1] == p->phase[2];
}

int qc_reference_init(qc_reference *r, const qc_reference_params *p, double t0, qc_msg *err)
{
    if (qc_reference_validate(p, err) != QC_OK)
        return QC_FAIL;
    r->p = *p;
    fold(r);
    r->t = t0;
    return QC_OK;
}

int qc_reference_retune(qc_reference *r, const qc_reference_params *p, qc_msg *err)
{
    if (qc_reference_validate(p, err) != QC_OK)
        return QC_FAIL;
    r->p = *p;
    fold(r);
    return QC_OK;
}

/* `_evaluate` for the constant and the step modes, axis by axis. */
static void evaluate_axes(const qc_reference_params *p, double t, double out[9])
{
    for (int i = 0; i < 3; i++) {
        double off = p->offset[i], amp = p->amp[i];
        if (p->mode == QC_REF_CONSTANT) {
            out[i] = off;
            out[3 + i] = 0.0;
            out[6 + i] = 0.0;
            continue;
        }
        double u = (t - p->t_step) / p->t_rise;
        double s, ds, dds;
        if (u <= 0.0) {
            s = 0.0, ds = 0.0, dds = 0.0;
        } else if (u >= 1.0) {
            s = 1.0, ds = 0.0, dds = 0.0;
        } else {
            s = u * u * u * (10.0 + u * (-15.0 + 6.0 * u));
            ds = 30.0 * u * u * (1.0 - u) * (1.0 - u) / p->t_rise;
            dds = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / (p->t_rise * p->t_rise);
        }
        out[i] = off + amp * s;
        out[3 + i] = amp * ds;
        out[6 + i] = amp * dds;
    }
}

void qc_reference_evaluate(const qc_reference *r, double t, double out[9], int *pyerr)
{
    const qc_reference_params *p = &r->p;
    if (p->mode != QC_REF_SINE) {
        evaluate_axes(p, t, out);
        return;
    }
    const double *o = p->offset, *a = p->amp, *v = r->vel, *q = r->acc;
    if (r->same) {
        double arg = p->omega[0] * t + p->phase[0];
        double s = qc_py_sin(arg, pyerr), c = qc_py_cos(arg, pyerr);
        for (int i = 0; i < 3; i++) {
            out[i] = o[i] + a[i] * s;
            out[3 + i] = v[i] * c;
            out[6 + i] = q[i] * s;
        }
        return;
    }
    double g[3], s[3], c[3];
    for (int i = 0; i < 3; i++)
        g[i] = p->omega[i] * t + p->phase[i];
    for (int i = 0; i < 3; i++)
        s[i] = qc_py_sin(g[i], pyerr);
    for (int i = 0; i < 3; i++)
        c[i] = qc_py_cos(g[i], pyerr);
    for (int i = 0; i < 3; i++) {
        out[i] = o[i] + a[i] * s[i];
        out[3 + i] = v[i] * c[i];
        out[6 + i] = q[i] * s[i];
    }
}
