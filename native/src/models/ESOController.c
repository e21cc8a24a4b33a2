/* ESOController.c: ESO-based control [36]: backstepping (25), (29) with a second-order linear ESO (43)
 * for Dw = G1 + G2, theta_hat = 0 (fmu_src/ESOController.py). */
#include "ESOController_vars.h"
#include "qc_controller_model.h"

QC_CONTROLLER_MODEL(QC_EST_ESO, QC_NO_PARAMS(usde), QC_NO_PARAMS(adaptive), QC_ESO_PARAMS, QC_NO_PARAMS(rbf));
