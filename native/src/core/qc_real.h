/* qc_real.h: the real type of the controllers' cores, chosen at compile time.
 *
 * double (the default): the FMUs, the Python-identical doubles, the portable math (qc_math.h).
 * float (-DQC_FLOAT32, the embedded build for single-precision FPUs, docs/embedded.md): the C library's
 * single-precision math, every literal a float (compile with -fsingle-precision-constant, or an expression would be
 * promoted to double), no messages (-DQC_NO_MESSAGES: the formatting is of doubles). Measured against the double
 * build, equal to nothing bit for bit. The parameters, the inputs and the outputs of the C API stay doubles.
 */
#ifndef QC_REAL_H
#define QC_REAL_H

#include <math.h>

#ifdef QC_FLOAT32

#ifndef QC_NO_MESSAGES
#error "the float32 build (QC_FLOAT32) has no messages: compile it with -DQC_NO_MESSAGES"
#endif

typedef float qc_real;
#define qc_rsin sinf
#define qc_rcos cosf
#define qc_rexp expf
#define qc_rpow powf
#define qc_rfabs fabsf
#define qc_ratan2 atan2f
#define qc_rsqrt sqrtf

#else

#include "qc_math.h"

typedef double qc_real;
#define qc_rsin qc_sin
#define qc_rcos qc_cos
#define qc_rexp qc_exp
#define qc_rpow qc_pow
#define qc_rfabs fabs
#define qc_ratan2 qc_atan2
#define qc_rsqrt sqrt

#endif

#endif
