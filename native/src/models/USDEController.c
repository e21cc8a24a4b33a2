/* USDEController.c: USDE-based control [18]: backstepping (25), (29) with a lumped USDE (42) for
 * Dw = G1 + G2, theta_hat = 0 (fmu_src/USDEController.py). */
#include "USDEController_vars.h"
#include "qc_controller_model.h"

QC_CONTROLLER_MODEL(QC_EST_USDE, QC_USDE_PARAMS, QC_NO_PARAMS(adaptive), QC_NO_PARAMS(eso), QC_NO_PARAMS(rbf));
