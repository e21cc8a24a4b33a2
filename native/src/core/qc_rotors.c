/* qc_rotors.c: the rotors of plant_models/rotors.py, operation for operation.
 *
 * Rotor i at arm L in the direction psi_i (X: 45, 135, 225, 315 deg; +: 0, 90, 180, 270 deg), spin c = (+1, -1, +1, -1):
 *
 *     T = sum eta_i k_f w_i |w_i|    tau_x = sum ax_i eta_i f_i (ax_i = -L sin psi_i)    tau_y = sum ay_i eta_i f_i
 *     tau_z = sum c_i eta_i k_m w_i |w_i|                                                 (ay_i = L cos psi_i)
 *     f_i = T / 4 + bx_i tau_x + by_i tau_y + bz_i tau_z,  bx = ax / sum ax^2, by = ay / sum ay^2, bz = c k_f / (4 k_m)
 */
#include "qc_rotors.h"

#include <math.h>

#define S45 0.7071067811865476 /* rotors.S45 */

const double QC_ROTORS_SPIN[4] = {1.0, -1.0, 1.0, -1.0};

/* (sin psi_i, cos psi_i) of each configuration */
static const double DIRECTIONS[2][4][2] = {
    {{S45, S45}, {S45, -S45}, {-S45, -S45}, {-S45, S45}},
    {{0.0, 1.0}, {1.0, 0.0}, {0.0, -1.0}, {-1.0, 0.0}},
};

void qc_rotors_geometry_of(qc_rotors_geometry *g, double config, double arm, double k_f, double k_m)
{
    const double(*dirs)[2] = DIRECTIONS[config == 1.0 ? 1 : 0];
    for (int i = 0; i < 4; i++) {
        g->ax[i] = (-arm) * dirs[i][0];
        g->ay[i] = arm * dirs[i][1];
    }
    double sx = ((g->ax[0] * g->ax[0] + g->ax[1] * g->ax[1]) + g->ax[2] * g->ax[2]) + g->ax[3] * g->ax[3];
    double sy = ((g->ay[0] * g->ay[0] + g->ay[1] * g->ay[1]) + g->ay[2] * g->ay[2]) + g->ay[3] * g->ay[3];
    double kz = k_f / (4.0 * k_m);
    for (int i = 0; i < 4; i++) {
        g->bx[i] = g->ax[i] / sx;
        g->by[i] = g->ay[i] / sy;
        g->bz[i] = QC_ROTORS_SPIN[i] * kz;
    }
    g->k_f = k_f;
    g->k_m = k_m;
}

double qc_rotors_signed_square(double w)
{
    return w * fabs(w);
}

void qc_rotors_applied(const qc_rotors_geometry *g, const double w[4], const double eta[4], double out[4])
{
    double t = 0.0, tx = 0.0, ty = 0.0, tz = 0.0;
    for (int i = 0; i < 4; i++) {
        double u = eta[i] * (w[i] * fabs(w[i]));
        double f = g->k_f * u;
        t = t + f;
        tx = tx + g->ax[i] * f;
        ty = ty + g->ay[i] * f;
        tz = tz + QC_ROTORS_SPIN[i] * (g->k_m * u);
    }
    out[0] = t, out[1] = tx, out[2] = ty, out[3] = tz;
}

double qc_rotors_speed_for(double f, double k_f)
{
    double s = sqrt(fabs(f) / k_f);
    return f < 0.0 ? -s : s;
}

double qc_rotors_hover_speed(double mass, double gravity, double k_f)
{
    return sqrt(mass * gravity / (4.0 * k_f));
}
