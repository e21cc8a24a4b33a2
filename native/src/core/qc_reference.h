/* qc_reference.h: the attitude reference Theta_d(t) with its first and second time derivatives
 * (plant_models/reference.py): sine (mode 0), constant (1), quintic smoothed step (2). */
#ifndef QC_REFERENCE_H
#define QC_REFERENCE_H

#include "qc_model.h"

enum { QC_REF_SINE = 0, QC_REF_CONSTANT = 1, QC_REF_STEP = 2 };

/* ReferenceParams, per axis (roll, pitch, yaw) where the Python fields are amp_roll, amp_pitch, ... */
typedef struct {
    int mode;
    double amp[3], omega[3], phase[3], offset[3];
    double t_step, t_rise;
} qc_reference_params;

/* ReferenceCore: the parameters, the sine with its constants folded (`_compile`) and the output time. */
typedef struct {
    qc_reference_params p;
    int same;                  /* every axis has the same frequency and phase: one sine and cosine */
    double vel[3], acc[3];     /* amp w and -amp w w per axis */
    double t;                  /* time of the outputs */
} qc_reference;

/* ReferenceParams.validate(): QC_FAIL with its ValueError text. */
int qc_reference_validate(const qc_reference_params *p, qc_msg *err);
/* ReferenceCore(params, t0) (validates). */
int qc_reference_init(qc_reference *r, const qc_reference_params *p, double t0, qc_msg *err);
/* ReferenceCore.retune (validates; the core is unchanged on failure). */
int qc_reference_retune(qc_reference *r, const qc_reference_params *p, qc_msg *err);
/* evaluate(p, t): out = Theta_d[3], dTheta_d[3], ddTheta_d[3]; *pyerr as in qc_pymath.h. */
void qc_reference_evaluate(const qc_reference *r, double t, double out[9], int *pyerr);

#endif
