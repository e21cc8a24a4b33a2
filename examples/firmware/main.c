/* main.c: a firmware built from the delivered library alone (build/target/<target>/: find_package(quadcosim), one
 * target_link_libraries line; CMakeLists.txt beside this file), serving one controller's flight API to a host over
 * the board's byte channel (qc_fw_io.h, from the board support of BOARD_DIR) in the protocol of the project's test
 * firmware, so that the host's loop drives it like that one (quadcosim/fmus/embedded/firmware.py):
 *
 *   at start      -> "QCFW", u32 protocol 1, u32 number of parameters, u32 inputs, u32 outputs, u32 0 (no texts)
 *                    (the flight API's QC_<KEY>_N_IN and _N_OUT: the 15 standard inputs then the law's own, the 12
 *                    standard outputs then the law's own; 18 and 12 for the paper's controllers)
 *   'D'           -> the default parameters, as doubles in index order
 *   'I' params    -> reply of qc_<key>_init             'R' params applied[3] -> reply of qc_<key>_configure
 *   'S' t h in    -> reply of qc_<key>_step             'Z'                   -> reply of qc_<key>_reset
 *   'V' params    -> reply of qc_<key>_validate (the instance unchanged)
 *   'B' n steps   -> n replies of qc_<key>_step: u32 n (at most RUN) then n x (t h in), read at once and answered at
 *                    once (a run without a round trip per step: the counts of a long run, quadcosim.perf.bounds)
 *   'M'           -> u32 sizeof(controller), u32 sizeof(params), u32 stack used     'Q' -> exit
 *   reply = i32 status, u32 0, the outputs the call left (the step's out[]; else qc_<key>_outputs).
 *
 * QC_KEY names the controller (adaptive_usde, adaptive, usde, eso, rbfnn, cascade_pid, indi, geometric), QC_HEADER
 * its header. Every call of the
 * flight API that a command makes (init, configure, step, reset, validate) is bracketed by the board's
 * qc_probe_begin/qc_probe_end (the instruction counter's marks; empty functions).
 */
#include <stdint.h>
#include <string.h>

#include QC_HEADER
#include "qc_fw_io.h"
#include "qc_fw_probe.h"

#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)
#define API(suffix) CAT(CAT(qc_, QC_KEY), suffix)
#define UPPER(suffix) CAT(CAT(QC_, QC_KEY_UPPER), suffix)

typedef API() controller;
typedef CAT(CAT(qc_ctrl_, QC_KEY), _params) params;

#define RUN 128 /* steps of one 'B' */

typedef struct {
    int32_t status, length;
    double out[UPPER(_N_OUT)];
} step_reply;

static controller ctrl; /* zeroed: STOPPED until init */
static params par;
static double run_in[RUN][2 + UPPER(_N_IN)];
static step_reply run_out[RUN];

static int read_params(void)
{
    double v[UPPER(_N_PARAMS)];
    if (qc_io_read(v, sizeof v) != 0) {
        return -1;
    }
    for (int i = 0; i < (int)UPPER(_N_PARAMS); i++) {
        if (API(_param_set)(&par, i, v[i]) != QC_OK) {
            return -1;
        }
    }
    return 0;
}

static int write_defaults(void)
{
    double v[UPPER(_N_PARAMS)];
    API(_defaults)(&par);
    for (int i = 0; i < (int)UPPER(_N_PARAMS); i++) {
        if (API(_param_get)(&par, i, &v[i]) != QC_OK) {
            return -1;
        }
    }
    return qc_io_write(v, sizeof v);
}

static int reply(int32_t status, const double *out)
{
    const int32_t head[2] = {status, 0};
    double now[UPPER(_N_OUT)];
    if (out == NULL) {
        API(_outputs)(&ctrl, now);
        out = now;
    }
    if (qc_io_write(head, sizeof head) != 0) {
        return -1;
    }
    return qc_io_write(out, sizeof now);
}

static int run(void)
{
    uint32_t n;
    if (qc_io_read(&n, sizeof n) != 0 || n > RUN || qc_io_read(run_in, n * sizeof run_in[0]) != 0) {
        return -1;
    }
    for (uint32_t i = 0; i < n; i++) {
        qc_probe_begin();
        int status = API(_step)(&ctrl, run_in[i][0], run_in[i][1], &run_in[i][2], run_out[i].out);
        qc_probe_end();
        run_out[i].status = status;
        run_out[i].length = 0;
    }
    return qc_io_write(run_out, n * sizeof run_out[0]);
}

static int serve(void)
{
    char cmd;
    if (qc_io_read(&cmd, 1) != 0) {
        return 1; /* the host closed the channel */
    }
    switch (cmd) {
    case 'D':
        return write_defaults();
    case 'I': {
        if (read_params() != 0) {
            return -1;
        }
        qc_probe_begin();
        int status = API(_init)(&ctrl, &par);
        qc_probe_end();
        return reply(status, NULL);
    }
    case 'V': {
        if (read_params() != 0) {
            return -1;
        }
        qc_probe_begin();
        int status = API(_validate)(&par);
        qc_probe_end();
        return reply(status, NULL);
    }
    case 'R': {
        double applied[3];
        if (read_params() != 0 || qc_io_read(applied, sizeof applied) != 0) {
            return -1;
        }
        qc_probe_begin();
        int status = API(_configure)(&ctrl, &par, applied);
        qc_probe_end();
        return reply(status, NULL);
    }
    case 'S': {
        double th[2], in[UPPER(_N_IN)], out[UPPER(_N_OUT)];
        if (qc_io_read(th, sizeof th) != 0 || qc_io_read(in, sizeof in) != 0) {
            return -1;
        }
        qc_probe_begin();
        int status = API(_step)(&ctrl, th[0], th[1], in, out);
        qc_probe_end();
        return reply(status, out);
    }
    case 'B':
        return run();
    case 'Z': {
        qc_probe_begin();
        int status = API(_reset)(&ctrl);
        qc_probe_end();
        return reply(status, NULL);
    }
    case 'M': {
        const uint32_t mem[3] = {(uint32_t)sizeof ctrl, (uint32_t)sizeof par, (uint32_t)qc_io_stack_used()};
        return qc_io_write(mem, sizeof mem);
    }
    case 'Q':
        return 1;
    default:
        return -1;
    }
}

int main(void)
{
    const uint32_t hello[6] = {0x57464351u /* "QCFW" */, 1u, (uint32_t)UPPER(_N_PARAMS), (uint32_t)UPPER(_N_IN),
                               (uint32_t)UPPER(_N_OUT), 0u};
    if (qc_io_open() != 0) {
        return 2;
    }
    if (qc_io_write(hello, sizeof hello) != 0) {
        return 3;
    }
    qc_probe_begin(); /* the empty pair: the counter's overhead, subtracted from every step's count */
    qc_probe_end();
    for (;;) {
        int r = serve();
        if (r != 0) {
            return r > 0 ? 0 : 4;
        }
    }
}
