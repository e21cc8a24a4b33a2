/* qc_flying_shim.c: plain functions over the cores of the three controllers that fly (qc_cascade_pid_law.c, qc_indi_law.c,
 * qc_geometric_law.c) and their kinematics, for tests/test_flying_native.py (ctypes). A parameter group is passed as the
 * array of its fields' doubles in field order (a struct of qc_real members has that layout); a step's outputs are
 * tau, e_Theta and the law's two diagnostics (12 doubles). */
#include <string.h>

#include "qc_cascade_pid_law.h"
#include "qc_fmt.h"
#include "qc_geometric_law.h"
#include "qc_indi_law.h"

static int done(int rc, const qc_msg *err, char *msg)
{
    memcpy(msg, err->text, QC_MSG_LEN);
    return rc;
}

size_t shim_size(int law)
{
    return law == 0 ? sizeof(qc_cascade_pid_law) : (law == 1 ? sizeof(qc_indi_law) : sizeof(qc_geometric_law));
}

/* retune = 0: init; 1: retune an initialised core. */
int shim_cascade_setup(void *core, int retune, const double *a, const double *g, const double *v, char *msg)
{
    qc_msg err = {{0}};
    qc_cascade_attitude_gains pa;
    qc_cascade_rate_gains pg;
    qc_torque_authority pv;
    memcpy(&pa, a, sizeof pa), memcpy(&pg, g, sizeof pg), memcpy(&pv, v, sizeof pv);
    if (qc_cascade_attitude_gains_validate(&pa, &err) != QC_OK || qc_cascade_rate_gains_validate(&pg, &err) != QC_OK
        || qc_torque_authority_validate(&pv, &err) != QC_OK)
        return done(QC_FAIL, &err, msg);
    if (retune)
        qc_cascade_pid_law_retune(core, &pa, &pg, &pv);
    else
        qc_cascade_pid_law_init(core, &pa, &pg, &pv);
    return done(QC_OK, &err, msg);
}

int shim_indi_setup(void *core, int retune, const double *g, const double *j, const double *f, char *msg)
{
    qc_msg err = {{0}};
    qc_indi_gains pg;
    qc_nominal_inertia pj;
    qc_actuator_feedback pf;
    memcpy(&pg, g, sizeof pg), memcpy(&pj, j, sizeof pj), memcpy(&pf, f, sizeof pf);
    if (qc_indi_gains_validate(&pg, &err) != QC_OK || qc_nominal_inertia_validate(&pj, &err) != QC_OK
        || qc_actuator_feedback_validate(&pf, &err) != QC_OK)
        return done(QC_FAIL, &err, msg);
    if (retune)
        qc_indi_law_retune(core, &pg, &pj);
    else
        qc_indi_law_init(core, &pg, &pj, &pf);
    return done(QC_OK, &err, msg);
}

int shim_geometric_setup(void *core, int retune, const double *g, const double *j, char *msg)
{
    qc_msg err = {{0}};
    qc_geometric_gains pg;
    qc_nominal_inertia pj;
    memcpy(&pg, g, sizeof pg), memcpy(&pj, j, sizeof pj);
    if (qc_geometric_gains_validate(&pg, &err) != QC_OK || qc_nominal_inertia_validate(&pj, &err) != QC_OK)
        return done(QC_FAIL, &err, msg);
    if (retune)
        qc_geometric_law_retune(core, &pg, &pj);
    else
        qc_geometric_law_init(core, &pg, &pj);
    return done(QC_OK, &err, msg);
}

int shim_step(int law, void *core, double t, double h, const double *in, double *out, char *msg)
{
    qc_msg err = {{0}};
    double all[QC_LAW_N_OUT];
    int rc;
    if (law == 0) {
        rc = qc_cascade_pid_law_step(core, t, h, in, &err);
        qc_cascade_pid_law_outputs(core, all);
    } else if (law == 1) {
        rc = qc_indi_law_step(core, t, h, in, &err);
        qc_indi_law_outputs(core, all);
    } else {
        rc = qc_geometric_law_step(core, t, h, in, &err);
        qc_geometric_law_outputs(core, all);
    }
    memcpy(out, all, 6 * sizeof *out); /* tau, e_Theta; then the diagnostics (the zeros of 6..11 are left out) */
    memcpy(out + 6, all + 12, 6 * sizeof *out);
    return done(rc, &err, msg);
}

int shim_check(int law, const void *core, char *msg)
{
    qc_msg err = {{0}};
    int rc = law == 0 ? qc_cascade_pid_law_check(core, &err) : (law == 1 ? qc_indi_law_check(core, &err) : qc_geometric_law_check(core, &err));
    return done(rc, &err, msg);
}

/* The kinematics: out = q (4), R (9), Omega_d (3), dOmega_d (3), PX4's e_q (3) of (theta, ref, dref, ddref, w). */
void shim_kinematics(const double *in, double yaw_weight, double *out)
{
    qc_real q[4], qd[4], r[3][3], rd[3][3], w[3], dw[3], e[3];
    qc_quat_from_euler(in[0], in[1], in[2], q);
    qc_quat_from_euler(in[6], in[7], in[8], qd);
    qc_dcm(q, r);
    qc_dcm(qd, rd);
    qc_body_motion(in + 6, in + 9, in + 12, w, dw);
    qc_cascade_attitude_error(q, qd, (const qc_real(*)[3])r, (const qc_real(*)[3])rd, yaw_weight, e);
    memcpy(out, q, sizeof q), memcpy(out + 4, r, sizeof r), memcpy(out + 13, w, sizeof w), memcpy(out + 16, dw, sizeof dw);
    memcpy(out + 19, e, sizeof e);
}
