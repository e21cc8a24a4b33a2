/* AdaptiveUSDEController.c: adaptive control with USDE (the paper's method): backstepping (25), (29)
 * with the USDE (16) for G1 and the adaptive law (5) for theta = 1/J - 1 (fmu_src/AdaptiveUSDEController.py). */
#include "AdaptiveUSDEController_vars.h"
#include "qc_controller_model.h"

QC_CONTROLLER_MODEL(QC_EST_ADAPTIVE_USDE, QC_USDE_PARAMS, QC_ADAPTIVE_PARAMS, QC_NO_PARAMS(eso), QC_NO_PARAMS(rbf));
