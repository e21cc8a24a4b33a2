/* AdaptiveController.c: adaptive control [35]: backstepping (25), (29) with the adaptive law (5) only,
 * G1_hat = 0 (fmu_src/AdaptiveController.py). */
#include "AdaptiveController_vars.h"
#include "qc_controller_model.h"

QC_CONTROLLER_MODEL(QC_EST_ADAPTIVE, QC_NO_PARAMS(usde), QC_ADAPTIVE_PARAMS, QC_NO_PARAMS(eso), QC_NO_PARAMS(rbf));
