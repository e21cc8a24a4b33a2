/* qc_butterworth.h: the second-order Butterworth low-pass of fmu_src/control/butterworth.py (PX4's D-term filter,
 * INDI's filter on rate and torque), per axis. */
#ifndef QC_BUTTERWORTH_H
#define QC_BUTTERWORTH_H

#include "qc_model.h"

/* LowPass3: three filters and their histories (u_k-1, u_k-2, y_k-1, y_k-2). */
typedef struct {
    int started;
    qc_real u1[3], u2[3], y1[3], y2[3];
} qc_lowpass3;

/* c = (b0, b1, b2, a1, a2) at cutoff [Hz] for the step h [s]; cutoff = 0 (not > 0): the filter off. */
void qc_butterworth_coefficients(qc_real cutoff, qc_real h, qc_real c[5]);
/* nyquist_error: QC_OK when the cutoff lies below 1/(2h) (or is 0), else QC_FAIL with
 * "t = <t> s: <name> = <cutoff> Hz is not below the Nyquist frequency ..." (without messages: the status alone, the
 * name and the time dropped, as qc_fmt.h's checks drop theirs). */
#ifndef QC_NO_MESSAGES
int qc_butterworth_nyquist(qc_real t, const char *name, qc_real cutoff, qc_real h, qc_msg *err);
#endif
void qc_lowpass3_init(qc_lowpass3 *f);
/* y_k from u_k, the histories unchanged (before the first input they are all u: at rest). */
void qc_lowpass3_output(const qc_lowpass3 *f, const qc_real c[5], const qc_real u[3], qc_real y[3]);
/* Take u_k and its output y_k into the histories. */
void qc_lowpass3_push(qc_lowpass3 *f, const qc_real u[3], const qc_real y[3]);
/* A restored filter: its flag 0 or 1 and its histories finite (QC_FAIL naming the first that is not). */
#ifndef QC_NO_MESSAGES
int qc_lowpass3_check(const qc_lowpass3 *f, const char *name, qc_msg *err);
#else
#include "qc_fmt.h"
int qc_butterworth_nyquist_status(qc_real cutoff, qc_real h, qc_msg *err);
int qc_lowpass3_check_status(const qc_lowpass3 *f, qc_msg *err);
#define qc_butterworth_nyquist(t, name, cutoff, h, err) \
    ((void)(t), (0 ? (qc_unused_message(name), QC_FAIL) : qc_butterworth_nyquist_status((cutoff), (h), (err))))
#define qc_lowpass3_check(f, name, err) (0 ? (qc_unused_message(name), QC_FAIL) : qc_lowpass3_check_status((f), (err)))
#endif

#endif
