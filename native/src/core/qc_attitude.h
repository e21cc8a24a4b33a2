/* qc_attitude.h: the attitude kinematics of fmu_src/control/attitude.py (the controllers that fly): ZYX Euler angles
 * as a unit quaternion (w, x, y, z) and a rotation matrix (rows, body to world), the Euler-angle reference as a body
 * angular velocity and acceleration, and the quaternion algebra. The same operations in the same order. */
#ifndef QC_ATTITUDE_H
#define QC_ATTITUDE_H

#include "qc_real.h"

/* The inputs of a law's step (the law contract, native/README.md): the 15 standard ones, Theta, Omega, Theta_d,
 * dTheta_d, ddTheta_d, then the law's own (INDI's: the torque applied over the last step). */
enum { QC_LAW_THETA = 0, QC_LAW_OMEGA = 3, QC_LAW_REF = 6, QC_LAW_DREF = 9, QC_LAW_DDREF = 12, QC_LAW_APPLIED = 15 };
/* The outputs of a law without an estimator: the controllers' 12 (tau, e_Theta, theta_hat = 0, the lumped estimate = 0)
 * and its own 6 diagnostics. */
enum { QC_LAW_N_OUT = 18 };

/* out[QC_LAW_N_OUT] = (tau, e_Theta, 0, 0, a, b). */
void qc_law_outputs(double *out, const qc_real tau[3], const qc_real e_theta[3], const qc_real a[3], const qc_real b[3]);

void qc_quat_from_euler(qc_real roll, qc_real pitch, qc_real yaw, qc_real q[4]);
/* out = a b (Hamilton); out must not alias a or b. */
void qc_quat_mul(const qc_real a[4], const qc_real b[4], qc_real out[4]);
void qc_quat_conj(const qc_real q[4], qc_real out[4]);
/* R(q), PX4's Dcm(Quaternion). */
void qc_dcm(const qc_real q[4], qc_real r[3][3]);
/* Omega_d = T(Theta_d) dTheta_d and dOmega_d = T ddTheta_d + dT/dt dTheta_d. */
void qc_body_motion(const qc_real ref[3], const qc_real dref[3], const qc_real ddref[3], qc_real omega[3], qc_real domega[3]);
/* m = R^T R_d. */
void qc_relative(const qc_real r[3][3], const qc_real rd[3][3], qc_real m[3][3]);
/* wr = m Omega_d, ar = m dOmega_d - Omega x wr (m = R^T R_d). */
void qc_reference_in_body(const qc_real m[3][3], const qc_real omega[3], const qc_real omega_d[3], const qc_real domega_d[3],
                          qc_real wr[3], qc_real ar[3]);

#endif
