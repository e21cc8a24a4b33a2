/* qc_quadrotor.h: the quadrotor attitude plant, the truth model (plant_models/quadrotor.py). */
#ifndef QC_QUADROTOR_H
#define QC_QUADROTOR_H

#include "qc_model.h"

/* PlantParams; x0 = (roll0, pitch0, yaw0, p0, q0, r0). */
typedef struct {
    double J0[3], J1[3]; /* J_x0, J_y0, J_z0 and J_x1, J_y1, J_z1 */
    double t_switch, dist_amp, dist_freq;
    double x0[6];
    double substeps; /* an Integer parameter, held as an exact double */
    double pitch_limit;
} qc_plant_params;

/* QuadrotorCore: the state x = [roll, pitch, yaw, p, q, r] at time t, and the last D(t) evaluated. */
typedef struct {
    qc_plant_params p;
    double t;
    double x[6];
    double d_t; /* the time of the cached D (NaN: none yet) */
    double d[3];
} qc_plant;

/* PlantParams.validate(): QC_FAIL with its ValueError text. */
int qc_plant_validate(const qc_plant_params *p, qc_msg *err);
/* QuadrotorCore(params) then reset(t0); D(t0) is evaluated (as publish() does after initialization):
 * QC_FAIL_OUTPUTS with str() of Python's math error when it cannot be. */
int qc_plant_init(qc_plant *c, const qc_plant_params *p, double t0, qc_msg *err);
/* QuadrotorCore.step: t -> t + h with tau held; QC_FAIL (core unchanged) with the PlantError text, or
 * the text of the math error Python raises (then also for D(t + h), which publish() evaluates next). */
int qc_plant_step(qc_plant *c, double t, double h, const double tau[3], qc_msg *err);
/* J, theta_true = 1/J - 1 and D at the core's time (inertia_now, theta_true_now, disturbance_now). */
void qc_plant_inertia(const qc_plant *c, double jj[3]);
void qc_plant_theta_true(const qc_plant *c, double th[3]);
void qc_plant_disturbance_now(qc_plant *c, double d[3]);
/* g1_true(tau): the true lumped term G1 at the core's time and state with the torque tau applied. */
void qc_plant_g1_true(qc_plant *c, const double tau[3], double g1[3]);

#endif
