/* qc_controller_model.h: the controller model shared by the five controller FMUs
 * (fmu_src/controller_slave.py) over qc_backstepping.
 *
 * Sampled-data semantics: a step t_k -> t_k + h reads the inputs set at t_k, computes tau_k, publishes
 * it and advances the estimator to t_k + h (no direct feedthrough: no refresh).
 * Inputs: roll, pitch, yaw, p, q, r, *_ref, *_ref_dot, *_ref_ddot. Outputs: tau_x.., e_roll..,
 * theta_hat_x.. (the theta_hat used for tau), G1_hat_x.. (the lumped estimate subtracted).
 *
 * A controller model file includes its <Model>_vars.h, then this header, and writes
 *
 *     QC_CONTROLLER_MODEL(QC_EST_<KIND>, <the layout of its estimator's parameters>)
 *
 * with the QC_*_PARAMS macros below, which name the value references of the generated table.
 */
#ifndef QC_CONTROLLER_MODEL_H
#define QC_CONTROLLER_MODEL_H

#include "qc_backstepping.h"
#include "qc_model.h"

/* Where each variable of a controller sits in the variable array (-1: the controller has no such group). */
typedef struct {
    qc_estimator_kind kind;
    int in[15];    /* Theta, Omega, Theta_d, dTheta_d, ddTheta_d */
    int out[12];   /* tau, e_Theta, theta_hat, G1_hat */
    int gains[3];  /* k_Theta, k_Omega, cond_max */
    int usde[2];   /* k, x2_hold */
    int adaptive[10]; /* Gamma, theta_hat0_xyz, theta_min_xyz, theta_max_xyz */
    int eso[1];    /* omega0 */
    int rbf[3 + 2 * QC_RBF_NODES]; /* Gamma_w, sigma_w, b_rbf, c_tau_1..9, c_x2_1..9 */
} qc_controller_layout;

int qc_controller_init(const qc_controller_layout *lay, void *core, const double *v, qc_msg *err);
int qc_controller_retune(const qc_controller_layout *lay, void *core, const double *v, qc_msg *err);
void qc_controller_publish(const qc_controller_layout *lay, void *core, double *v);
int qc_controller_step(const qc_controller_layout *lay, void *core, double *v, double t, double h, qc_msg *err);

#define QC_CONTROLLER_IO                                                                                          \
    .in = {QC_VR_roll, QC_VR_pitch, QC_VR_yaw, QC_VR_p, QC_VR_q, QC_VR_r, QC_VR_roll_ref, QC_VR_pitch_ref,         \
           QC_VR_yaw_ref, QC_VR_roll_ref_dot, QC_VR_pitch_ref_dot, QC_VR_yaw_ref_dot, QC_VR_roll_ref_ddot,          \
           QC_VR_pitch_ref_ddot, QC_VR_yaw_ref_ddot},                                                              \
    .out = {QC_VR_tau_x, QC_VR_tau_y, QC_VR_tau_z, QC_VR_e_roll, QC_VR_e_pitch, QC_VR_e_yaw, QC_VR_theta_hat_x,   \
            QC_VR_theta_hat_y, QC_VR_theta_hat_z, QC_VR_G1_hat_x, QC_VR_G1_hat_y, QC_VR_G1_hat_z},                \
    .gains = {QC_VR_k_Theta, QC_VR_k_Omega, QC_VR_cond_max}
#define QC_NO_PARAMS(group) .group = {-1}
#define QC_USDE_PARAMS .usde = {QC_VR_k, QC_VR_x2_hold}
#define QC_ADAPTIVE_PARAMS                                                                                        \
    .adaptive = {QC_VR_Gamma,       QC_VR_theta_hat0_x, QC_VR_theta_hat0_y, QC_VR_theta_hat0_z, QC_VR_theta_min_x, \
                 QC_VR_theta_min_y, QC_VR_theta_min_z,  QC_VR_theta_max_x,  QC_VR_theta_max_y,  QC_VR_theta_max_z}
#define QC_ESO_PARAMS .eso = {QC_VR_omega0}
#define QC_RBF_PARAMS                                                                                             \
    .rbf = {QC_VR_Gamma_w, QC_VR_sigma_w, QC_VR_b_rbf, QC_VR_c_tau_1, QC_VR_c_tau_2, QC_VR_c_tau_3, QC_VR_c_tau_4, \
            QC_VR_c_tau_5, QC_VR_c_tau_6, QC_VR_c_tau_7, QC_VR_c_tau_8, QC_VR_c_tau_9, QC_VR_c_x2_1, QC_VR_c_x2_2,  \
            QC_VR_c_x2_3,  QC_VR_c_x2_4,  QC_VR_c_x2_5,  QC_VR_c_x2_6,  QC_VR_c_x2_7, QC_VR_c_x2_8, QC_VR_c_x2_9}

/* The hooks of one controller model and its QC_MODEL, over a layout (the estimator kind and groups). */
#define QC_CONTROLLER_MODEL(KIND, ...)                                                                            \
    static const qc_controller_layout LAYOUT = {.kind = KIND, QC_CONTROLLER_IO, __VA_ARGS__};                      \
    static int init(void *core, const double *v, double t0, qc_msg *err)                                          \
    {                                                                                                              \
        (void)t0;                                                                                                  \
        return qc_controller_init(&LAYOUT, core, v, err);                                                          \
    }                                                                                                              \
    static int retune(void *core, const double *v, qc_msg *err) { return qc_controller_retune(&LAYOUT, core, v, err); } \
    static void publish(void *core, double *v) { qc_controller_publish(&LAYOUT, core, v); }                       \
    static int step(void *core, double *v, double t, double h, qc_msg *err)                                       \
    {                                                                                                              \
        return qc_controller_step(&LAYOUT, core, v, t, h, err);                                                    \
    }                                                                                                              \
    const qc_model QC_MODEL = {                                                                                    \
        .name = QC_MODEL_NAME,                                                                                     \
        .n_vars = QC_N_VARS,                                                                                       \
        .vars = QC_VARS,                                                                                           \
        .core_size = sizeof(qc_backstepping),                                                                      \
        .init = init,                                                                                              \
        .retune = retune,                                                                                          \
        .publish = publish,                                                                                        \
        .step = step,                                                                                              \
        .refresh = NULL,                                                                                           \
    }

#endif
