/* qc_mixer.h: the rotor mixer of the realistic loop (plant_models/mixer.py): torque and collective thrust to four rotor
 * speed commands with desaturation (roll and pitch first, then yaw, then thrust), a command delay, and the delivered
 * torque measured from the rotors' speeds. */
#ifndef QC_MIXER_H
#define QC_MIXER_H

#include <stdint.h>

#include "qc_mixer_params.h" /* MixerParams (generated): one member per field */
#include "qc_model.h"
#include "qc_rotors.h"

#define QC_MIXER_MAX_DELAY 1000 /* mixer.MAX_DELAY */
#define QC_MIXER_N_IN 8         /* tau_cmd_x, y, z, thrust_cmd, w_1 .. 4 */
#define QC_MIXER_N_OUT 9        /* w_cmd_1 .. 4, tau_applied_x, y, z, thrust_applied, saturated */

/* MixerCore: the geometry and thrust limits of its parameters, the hover speed, the step counter, the published
 * outputs and the delay line (slot k % delay holds the command of k - delay). */
typedef struct {
    qc_mixer_params p;
    qc_rotors_geometry g;
    double f_min, f_max, hover;
    uint64_t k;
    double out[4];     /* the speed commands published */
    double applied[4]; /* (T, tau_x, tau_y, tau_z) of the measured speeds */
    double saturated;
    double line[QC_MIXER_MAX_DELAY][4]; /* last: the small fields lead the FMU state's core */
} qc_mixer;

/* MixerCore(params) (validates; t0 plays no part). */
int qc_mixer_init(qc_mixer *m, const qc_mixer_params *p, double t0, qc_msg *err);
/* allocate(g, tau, thrust, f_min, f_max): the four thrusts f, and (the return value) whether the desaturation changed
 * anything. */
int qc_mixer_allocate(const qc_rotors_geometry *g, const double tau[3], double thrust, double f_min, double f_max,
                      double f[4]);
/* MixerCore.advance: the commands of sample k from in[8] (tau_cmd, thrust_cmd, the measured speeds), the outputs into
 * out[9]; QC_FAIL with the MixerError text (core unchanged). */
int qc_mixer_step(qc_mixer *m, double t, double h, const double *in, double *out, qc_msg *err);
/* outputs_now: w_cmd_1 .. 4, tau_applied_x, y, z, thrust_applied, saturated. */
void qc_mixer_outputs(qc_mixer *m, double *out);
/* A restored core is one this mixer can run. */
int qc_mixer_check(const qc_mixer *m, qc_msg *err);

#endif
