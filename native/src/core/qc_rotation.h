/* qc_rotation.h: unit quaternions and ZYX Euler angles of the realistic loop (plant_models/rotation.py). q = (w, x, y,
 * z) rotates body vectors into the world frame (north, east, down), R(q) = Rz(yaw) Ry(pitch) Rx(roll). */
#ifndef QC_ROTATION_H
#define QC_ROTATION_H

#define QC_TWO_PI 6.283185307179586 /* rotation.TWO_PI */

/* from_euler: the unit quaternion of ZYX Euler angles. */
void qc_rot_from_euler(double roll, double pitch, double yaw, double q[4]);
/* to_euler: roll, pitch and the raw yaw in (-pi, pi]. */
void qc_rot_to_euler(const double q[4], double e[3]);
/* yaw_of: the raw yaw. */
double qc_rot_yaw(const double q[4]);
/* down_in_body: the world z axis in body coordinates (R31, R32, R33). */
void qc_rot_down(const double q[4], double d[3]);
/* unwrap: raw + 2 pi n nearest `near` (raw itself when n = 0). */
double qc_rot_unwrap(double raw, double near);
/* wrap: into [-pi, pi) (the angle itself when it is there). */
double qc_rot_wrap(double angle);
/* normalized: q / |q| (in place). */
void qc_rot_normalize(double q[4]);
/* rate_product: dq/dt = q * (0, p, q, r) / 2. */
void qc_rot_rate_product(const double q[4], double p, double rq, double r, double dq[4]);
/* rotated: q * exp(omega h / 2) for omega held over h, normalised (in place). */
void qc_rot_rotate(double q[4], double p, double rq, double r, double h);

#endif
