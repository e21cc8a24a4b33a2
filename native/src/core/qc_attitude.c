/* qc_attitude.c: the attitude kinematics of fmu_src/control/attitude.py, the same operations in the same order (its
 * docstring states the conventions and the equations). */
#include "qc_attitude.h"

void qc_quat_from_euler(qc_real roll, qc_real pitch, qc_real yaw, qc_real q[4])
{
    qc_real hr = 0.5 * roll, hp = 0.5 * pitch, hy = 0.5 * yaw;
    qc_real sr = qc_rsin(hr), cr = qc_rcos(hr);
    qc_real sp = qc_rsin(hp), cp = qc_rcos(hp);
    qc_real sy = qc_rsin(hy), cy = qc_rcos(hy);
    q[0] = cr * cp * cy + sr * sp * sy;
    q[1] = sr * cp * cy - cr * sp * sy;
    q[2] = cr * sp * cy + sr * cp * sy;
    q[3] = cr * cp * sy - sr * sp * cy;
}

void qc_quat_mul(const qc_real a[4], const qc_real b[4], qc_real out[4])
{
    out[0] = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3];
    out[1] = a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2];
    out[2] = a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1];
    out[3] = a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0];
}

void qc_quat_conj(const qc_real q[4], qc_real out[4])
{
    out[0] = q[0];
    out[1] = -q[1];
    out[2] = -q[2];
    out[3] = -q[3];
}

void qc_dcm(const qc_real q[4], qc_real r[3][3])
{
    qc_real a = q[0], b = q[1], c = q[2], d = q[3];
    qc_real aa = a * a, ab = a * b, ac = a * c, ad = a * d;
    qc_real bb = b * b, bc = b * c, bd = b * d;
    qc_real cc = c * c, cd = c * d, dd = d * d;
    r[0][0] = aa + bb - cc - dd, r[0][1] = 2.0 * (bc - ad), r[0][2] = 2.0 * (ac + bd);
    r[1][0] = 2.0 * (bc + ad), r[1][1] = aa - bb + cc - dd, r[1][2] = 2.0 * (cd - ab);
    r[2][0] = 2.0 * (bd - ac), r[2][1] = 2.0 * (ab + cd), r[2][2] = aa - bb - cc + dd;
}

void qc_body_motion(const qc_real ref[3], const qc_real dref[3], const qc_real ddref[3], qc_real omega[3], qc_real domega[3])
{
    qc_real sph = qc_rsin(ref[0]), cph = qc_rcos(ref[0]);
    qc_real sth = qc_rsin(ref[1]), cth = qc_rcos(ref[1]);
    qc_real dph = dref[0], dth = dref[1], dps = dref[2];
    qc_real ddph = ddref[0], ddth = ddref[1], ddps = ddref[2];
    qc_real cc = cph * cth, sc = sph * cth;
    omega[0] = dph - sth * dps;
    omega[1] = cph * dth + sc * dps;
    omega[2] = -sph * dth + cc * dps;
    domega[0] = ddph - sth * ddps - cth * dth * dps;
    domega[1] = cph * ddth + sc * ddps - sph * dph * dth + (cc * dph - sph * sth * dth) * dps;
    domega[2] = -sph * ddth + cc * ddps - cph * dph * dth - (sc * dph + cph * sth * dth) * dps;
}

void qc_relative(const qc_real r[3][3], const qc_real rd[3][3], qc_real m[3][3])
{
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            m[i][j] = r[0][i] * rd[0][j] + r[1][i] * rd[1][j] + r[2][i] * rd[2][j];
}

void qc_reference_in_body(const qc_real m[3][3], const qc_real omega[3], const qc_real omega_d[3], const qc_real domega_d[3],
                          qc_real wr[3], qc_real ar[3])
{
    for (int i = 0; i < 3; i++)
        wr[i] = m[i][0] * omega_d[0] + m[i][1] * omega_d[1] + m[i][2] * omega_d[2];
    qc_real c0 = omega[1] * wr[2] - omega[2] * wr[1], c1 = omega[2] * wr[0] - omega[0] * wr[2];
    qc_real c2 = omega[0] * wr[1] - omega[1] * wr[0];
    ar[0] = m[0][0] * domega_d[0] + m[0][1] * domega_d[1] + m[0][2] * domega_d[2] - c0;
    ar[1] = m[1][0] * domega_d[0] + m[1][1] * domega_d[1] + m[1][2] * domega_d[2] - c1;
    ar[2] = m[2][0] * domega_d[0] + m[2][1] * domega_d[1] + m[2][2] * domega_d[2] - c2;
}

void qc_law_outputs(double *out, const qc_real tau[3], const qc_real e_theta[3], const qc_real a[3], const qc_real b[3])
{
    for (int i = 0; i < 3; i++) { /* element by element: the cores' real type may be float (qc_real.h) */
        out[i] = tau[i], out[3 + i] = e_theta[i], out[6 + i] = 0.0, out[9 + i] = 0.0;
        out[12 + i] = a[i], out[15 + i] = b[i];
    }
}
