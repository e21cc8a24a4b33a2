/* RBFNNController.c: RBFNN-based control [37]: backstepping (25), (29) with an RBF network (44)-(45)
 * for Dw = G1 + G2, theta_hat = 0 (fmu_src/RBFNNController.py). */
#include "RBFNNController_vars.h"
#include "qc_controller_model.h"

QC_CONTROLLER_MODEL(QC_EST_RBFNN, QC_NO_PARAMS(usde), QC_NO_PARAMS(adaptive), QC_NO_PARAMS(eso), QC_RBF_PARAMS);
