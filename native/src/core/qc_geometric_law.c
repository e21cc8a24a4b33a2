/* qc_geometric_law.c: Lee, Leok and McClamroch's attitude tracking law of fmu_src/control/geometric_law.py, the same
 * operations in the same order:
 *     e_R = 1/2 vee(R_d^T R - R^T R_d),  e_Omega = Omega - R^T R_d Omega_d,
 *     M = -k_R e_R - k_Omega e_Omega + Omega x J_hat Omega + J_hat (R^T R_d dOmega_d - Omega x R^T R_d Omega_d) */
#include "qc_geometric_law.h"

#include <math.h>
#include <string.h>

#include "qc_fmt.h"

int qc_geometric_gains_validate(const qc_geometric_gains *p, qc_msg *err)
{
    if (qc_check_positive(err, "k_R", p->k_R, "N.m") != QC_OK)
        return QC_FAIL;
    return qc_check_positive(err, "k_W", p->k_W, "N.m.s");
}

void qc_geometric_law_init(qc_geometric_law *c, const qc_geometric_gains *g, const qc_nominal_inertia *j)
{
    memset(c, 0, sizeof *c);
    qc_geometric_law_retune(c, g, j);
}

void qc_geometric_law_retune(qc_geometric_law *c, const qc_geometric_gains *g, const qc_nominal_inertia *j)
{
    c->g = *g, c->j = *j;
}

int qc_geometric_law_step(qc_geometric_law *c, double t_k, double h_k, const double *in, qc_msg *err)
{
    const qc_real t = (qc_real)t_k, h = (qc_real)h_k; /* the float32 build steps in qc_real */
    (void)h;
    qc_real theta[3], omega[3], ref[3], dref[3], ddref[3];
    for (int i = 0; i < 3; i++) {
        theta[i] = (qc_real)in[QC_LAW_THETA + i], omega[i] = (qc_real)in[QC_LAW_OMEGA + i], ref[i] = (qc_real)in[QC_LAW_REF + i];
        dref[i] = (qc_real)in[QC_LAW_DREF + i], ddref[i] = (qc_real)in[QC_LAW_DDREF + i];
    }
    qc_real q[4], qd[4], r[3][3], rd[3][3], m[3][3], wd[3], dwd[3], wr[3], ar[3];
    qc_quat_from_euler(theta[0], theta[1], theta[2], q);
    qc_dcm(q, r);
    qc_quat_from_euler(ref[0], ref[1], ref[2], qd);
    qc_dcm(qd, rd);
    qc_relative((const qc_real(*)[3])r, (const qc_real(*)[3])rd, m);
    qc_real e_r[3] = {0.5 * (m[1][2] - m[2][1]), 0.5 * (m[2][0] - m[0][2]), 0.5 * (m[0][1] - m[1][0])};
    qc_body_motion(ref, dref, ddref, wd, dwd);
    qc_reference_in_body((const qc_real(*)[3])m, omega, wd, dwd, wr, ar);
    qc_real e_w[3] = {omega[0] - wr[0], omega[1] - wr[1], omega[2] - wr[2]};
    qc_real kr = c->g.k_R, kw = c->g.k_W;
    qc_real j0 = c->j.J_hat_x, j1 = c->j.J_hat_y, j2 = c->j.J_hat_z;
    qc_real o0 = omega[0], o1 = omega[1], o2 = omega[2];
    qc_real h0 = j0 * o0, h1 = j1 * o1, h2 = j2 * o2; /* J_hat Omega */
    qc_real tau[3] = {
        -kr * e_r[0] - kw * e_w[0] + (o1 * h2 - o2 * h1) + j0 * ar[0],
        -kr * e_r[1] - kw * e_w[1] + (o2 * h0 - o0 * h2) + j1 * ar[1],
        -kr * e_r[2] - kw * e_w[2] + (o0 * h1 - o1 * h0) + j2 * ar[2],
    };
    if (qc_check_torque(err, t, tau) != QC_OK)
        return QC_FAIL;
    for (int i = 0; i < 3; i++) {
        c->tau[i] = tau[i], c->e_R[i] = e_r[i], c->e_Omega[i] = e_w[i];
        c->e_theta[i] = theta[i] - ref[i];
    }
    return QC_OK;
}

void qc_geometric_law_outputs(const qc_geometric_law *c, double *out)
{
    qc_law_outputs(out, c->tau, c->e_theta, c->e_R, c->e_Omega);
}

int qc_geometric_law_check(const qc_geometric_law *c, qc_msg *err)
{
    if (qc_geometric_gains_validate(&c->g, err) != QC_OK || qc_nominal_inertia_validate(&c->j, err) != QC_OK)
        return QC_FAIL;
    if (qc_check_finite(err, "tau", c->tau, 3) != QC_OK || qc_check_finite(err, "e_Theta", c->e_theta, 3) != QC_OK
        || qc_check_finite(err, "e_R", c->e_R, 3) != QC_OK || qc_check_finite(err, "e_Omega", c->e_Omega, 3) != QC_OK)
        return QC_FAIL;
    return QC_OK;
}
