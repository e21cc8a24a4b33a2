/* qc_rotation.c: unit quaternions and ZYX Euler angles of plant_models/rotation.py, operation for operation.
 *
 *     q(roll, pitch, yaw) = (cy cp cr + sy sp sr, cy cp sr - sy sp cr, cy sp cr + sy cp sr, sy cp cr - cy sp sr)
 *     R11 = 1 - 2 (y^2 + z^2)   R21 = 2 (x y + w z)   R31 = 2 (x z - w y)   R32 = 2 (y z + w x)   R33 = 1 - 2 (x^2 + y^2)
 *     roll = atan2(R32, R33)    pitch = atan2(-R31, sqrt(R11^2 + R21^2))    yaw = atan2(R21, R11)
 *     dq/dt = q * (0, omega) / 2,   exp(omega h / 2) = (cos(|omega| h / 2), sin(|omega| h / 2) omega / |omega|)
 *
 * sin, cos, atan2 are the portable qc_math.c's; sqrt and floor are exact.
 */
#include "qc_rotation.h"

#include <math.h>

#include "qc_math.h"

#define QC_PI 3.141592653589793

void qc_rot_from_euler(double roll, double pitch, double yaw, double q[4])
{
    double cr = qc_cos(0.5 * roll), sr = qc_sin(0.5 * roll);
    double cp = qc_cos(0.5 * pitch), sp = qc_sin(0.5 * pitch);
    double cy = qc_cos(0.5 * yaw), sy = qc_sin(0.5 * yaw);
    q[0] = cy * cp * cr + sy * sp * sr;
    q[1] = cy * cp * sr - sy * sp * cr;
    q[2] = cy * sp * cr + sy * cp * sr;
    q[3] = sy * cp * cr - cy * sp * sr;
}

void qc_rot_to_euler(const double q[4], double e[3])
{
    double w = q[0], x = q[1], y = q[2], z = q[3];
    double r11 = 1.0 - 2.0 * (y * y + z * z);
    double r21 = 2.0 * (x * y + w * z);
    double r31 = 2.0 * (x * z - w * y);
    double r32 = 2.0 * (y * z + w * x);
    double r33 = 1.0 - 2.0 * (x * x + y * y);
    e[0] = qc_atan2(r32, r33);
    e[1] = qc_atan2(-r31, sqrt(r11 * r11 + r21 * r21));
    e[2] = qc_atan2(r21, r11);
}

double qc_rot_yaw(const double q[4])
{
    double w = q[0], x = q[1], y = q[2], z = q[3];
    return qc_atan2(2.0 * (x * y + w * z), 1.0 - 2.0 * (y * y + z * z));
}

void qc_rot_down(const double q[4], double d[3])
{
    double w = q[0], x = q[1], y = q[2], z = q[3];
    d[0] = 2.0 * (x * z - w * y);
    d[1] = 2.0 * (y * z + w * x);
    d[2] = 1.0 - 2.0 * (x * x + y * y);
}

double qc_rot_unwrap(double raw, double near)
{
    double n = floor((near - raw) / QC_TWO_PI + 0.5);
    return n == 0.0 ? raw : raw + n * QC_TWO_PI;
}

double qc_rot_wrap(double angle)
{
    if (-QC_PI <= angle && angle < QC_PI)
        return angle;
    return angle - QC_TWO_PI * floor((angle + QC_PI) / QC_TWO_PI);
}

void qc_rot_normalize(double q[4])
{
    double n = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    q[0] = q[0] / n, q[1] = q[1] / n, q[2] = q[2] / n, q[3] = q[3] / n;
}

void qc_rot_rate_product(const double q[4], double p, double rq, double r, double dq[4])
{
    double w = q[0], x = q[1], y = q[2], z = q[3];
    dq[0] = -0.5 * (x * p + y * rq + z * r);
    dq[1] = 0.5 * (w * p + y * r - z * rq);
    dq[2] = 0.5 * (w * rq + z * p - x * r);
    dq[3] = 0.5 * (w * r + x * rq - y * p);
}

void qc_rot_rotate(double q[4], double p, double rq, double r, double h)
{
    double n = sqrt(p * p + rq * rq + r * r);
    if (n == 0.0)
        return;
    double half = 0.5 * n * h;
    double c = qc_cos(half);
    double s = qc_sin(half) / n;
    double a = s * p, b = s * rq, d = s * r;
    double w = q[0], x = q[1], y = q[2], z = q[3];
    q[0] = w * c - x * a - y * b - z * d;
    q[1] = w * a + x * c + y * d - z * b;
    q[2] = w * b - x * d + y * c + z * a;
    q[3] = w * d + x * b - y * a + z * c;
    qc_rot_normalize(q);
}
