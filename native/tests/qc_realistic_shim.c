/* qc_realistic_shim.c: the realistic loop's C cores over flat arrays, for tests/test_realistic_native_core.py (ctypes).
 *
 * Each parameter struct (generated from its Python dataclass) is its fields' doubles in declaration order, so the
 * caller passes the dataclass's values as one array. The caller owns the cores (shim_*_size bytes); messages go into
 * a QC_MSG_LEN buffer. The cores' contract (native/README.md): init, retune, step (inputs and outputs in the FMU's
 * declaration order), outputs, check.
 */
#include <string.h>

#include "qc_attitude_estimator.h"
#include "qc_imu.h"
#include "qc_mixer.h"
#include "qc_multirotor.h"
#include "qc_rotation.h"

#define RC(call)                                                                                                       \
    do {                                                                                                               \
        qc_msg err = {{0}};                                                                                            \
        int rc = (call);                                                                                               \
        memcpy(msg, err.text, QC_MSG_LEN);                                                                             \
        return rc;                                                                                                     \
    } while (0)

#define CORE(name, type, params, n_out)                                                                                \
    size_t shim_##name##_size(void) { return sizeof(type); }                                                           \
    size_t shim_##name##_params(void) { return sizeof(params) / sizeof(double); }                                      \
    int shim_##name##_init(type *c, const double *v, double t0, char *msg)                                             \
    {                                                                                                                  \
        params p;                                                                                                      \
        memcpy(&p, v, sizeof p);                                                                                       \
        RC(qc_##name##_init(c, &p, t0, &err));                                                                         \
    }                                                                                                                  \
    int shim_##name##_step(type *c, double t, double h, const double *in, double *out, char *msg)                     \
    {                                                                                                                  \
        RC(qc_##name##_step(c, t, h, in, out, &err));                                                                  \
    }                                                                                                                  \
    int shim_##name##_check(const type *c, char *msg) { RC(qc_##name##_check(c, &err)); }                             \
    void shim_##name##_outputs(type *c, double *out) { qc_##name##_outputs(c, out); }                                  \
    size_t shim_##name##_n_out(void) { return n_out; }

CORE(multirotor, qc_multirotor, qc_multirotor_params, QC_MULTIROTOR_N_OUT)
CORE(mixer, qc_mixer, qc_mixer_params, QC_MIXER_N_OUT)
CORE(imu, qc_imu, qc_imu_params, QC_IMU_N_OUT)
CORE(attitude_estimator, qc_attitude_estimator, qc_estimator_params, QC_ATTITUDE_ESTIMATOR_N_OUT)

int shim_attitude_estimator_retune(qc_attitude_estimator *e, const double *v, char *msg)
{
    qc_estimator_params p;
    memcpy(&p, v, sizeof p);
    RC(qc_attitude_estimator_retune(e, &p, &err));
}

/* the estimator's state beyond its outputs: quaternion (4), bias (3) */
void shim_attitude_estimator_state(const qc_attitude_estimator *e, double *out)
{
    memcpy(out, e->q, 4 * sizeof(double));
    memcpy(out + 4, e->b, 3 * sizeof(double));
}

/* rotation: from_euler (out 4), to_euler (out 3), unwrap, wrap, rotated (q in place) */
void shim_rot_from_euler(const double *e, double *q) { qc_rot_from_euler(e[0], e[1], e[2], q); }
void shim_rot_to_euler(const double *q, double *e) { qc_rot_to_euler(q, e); }
double shim_rot_unwrap(double raw, double near) { return qc_rot_unwrap(raw, near); }
double shim_rot_wrap(double a) { return qc_rot_wrap(a); }
void shim_rot_rotate(double *q, const double *w, double h) { qc_rot_rotate(q, w[0], w[1], w[2], h); }

/* mixer.allocate over a geometry of (config, arm, k_f, k_m): thrusts (4) and the changed flag (return) */
int shim_allocate(const double *geo, const double *tau, double thrust, double f_min, double f_max, double *f)
{
    qc_rotors_geometry g;
    qc_rotors_geometry_of(&g, geo[0], geo[1], geo[2], geo[3]);
    return qc_mixer_allocate(&g, tau, thrust, f_min, f_max, f);
}
