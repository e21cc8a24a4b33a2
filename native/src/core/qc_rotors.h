/* qc_rotors.h: the four rotors of the realistic loop (plant_models/rotors.py): where they sit, which way they spin, the
 * thrust and torque they apply and the inverse allocation. Shared by MultirotorPlant and RotorMixer. */
#ifndef QC_ROTORS_H
#define QC_ROTORS_H

/* rotors.Geometry: moment arms ax, ay (m), the inverse rows bx, by, bz and the rotor constants. */
typedef struct {
    double ax[4], ay[4], bx[4], by[4], bz[4];
    double k_f, k_m;
} qc_rotors_geometry;

/* rotors.SPIN: the spin sense c_i of rotor i (+1 counter-clockwise seen from above). */
extern const double QC_ROTORS_SPIN[4];

/* geometry(config, arm, k_f, k_m); config 0 = X, 1 = +. */
void qc_rotors_geometry_of(qc_rotors_geometry *g, double config, double arm, double k_f, double k_m);
/* applied(g, w, eta): out = (T, tau_x, tau_y, tau_z). */
void qc_rotors_applied(const qc_rotors_geometry *g, const double w[4], const double eta[4], double out[4]);
/* speed_for(f, k_f): sign(f) sqrt(|f| / k_f). */
double qc_rotors_speed_for(double f, double k_f);
/* hover_speed(m, g, k_f): sqrt(m g / (4 k_f)). */
double qc_rotors_hover_speed(double mass, double gravity, double k_f);
/* signed_square(w): w |w|. */
double qc_rotors_signed_square(double w);

#endif
