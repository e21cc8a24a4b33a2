/* qc_fw_main.c: the test firmware of the embedded build: one controller (QC_CTRL, e.g. qc_ctrl_adaptive_usde, with
 * QC_CTRL_HEADER its header) served to a host over a byte channel (qc_fw_io.h), lock-step: the host sends a command,
 * the firmware answers. The same program is the processor in the loop of the PIL FMUs and the subject of the
 * instruction counts (qc_probe_begin/qc_probe_end around every step). It uses the controller's C API only.
 *
 * QC_CTRL_N_IN and QC_CTRL_N_OUT (set by the build) are the controller's own sizes: its step reads the 15 standard
 * inputs, then its law's own (backstepping's and INDI's: the applied torque), which take the slots of the applied torque
 * the protocol carries; it outputs the 12 standard outputs, then its law's own (the cascade's, INDI's and the geometric
 * law's six), all of them sent: n_out in the hello is QC_CTRL_N_OUT (the PIL FMU publishes the law's own too).
 *
 * Protocol (little-endian; the host side is fmu_src/pil.py):
 *   at start    -> "QCFW", u32 protocol, u32 n_params, u32 n_in, u32 n_out, u32 messages (1: texts compiled in)
 *   'D'         -> n_params doubles: the defaults (_defaults), in the order of the params struct (params are sent as
 *                  doubles whatever the cores' real type, qc_real.h)
 *   'I' params  -> reply (init)
 *   'R' params applied[3] -> reply (the pending update with the applied torque, then the retune: as the FMU does)
 *   'S' t h in  -> reply (step)         'M'        -> u32 sizeof(controller), u32 sizeof(params), u32 stack used
 *   'Q'         -> the firmware exits with status 0
 *   reply = i32 status (0 ok), u32 text length, the text, n_out doubles (the outputs after the call).
 */
#include <stdint.h>
#include <string.h>

#include QC_CTRL_HEADER
#include "qc_fw_io.h"
#include "qc_fw_probe.h"

#define QC_CAT_(a, b) a##b
#define QC_CAT(a, b) QC_CAT_(a, b)
#define API(suffix) QC_CAT(QC_CTRL, suffix)
#define PROTOCOL 1u
#define N_IN 18  /* the protocol's: the 15 standard inputs and the applied torque */
#define N_OUT 12 /* the protocol's least: the 12 standard outputs (a law's own follow them) */
typedef char inputs_fit[QC_CTRL_N_IN <= N_IN ? 1 : -1];
typedef char outputs_fit[QC_CTRL_N_OUT >= N_OUT ? 1 : -1];

typedef QC_CTRL controller;
typedef API(_params) params;
#define N_PARAMS (sizeof(params) / sizeof(qc_real))
/* The params struct holds reals only (generated from the parameter dataclasses, qc_real.h): sent as doubles, member
 * by member in memory order. */
typedef char params_are_reals[sizeof(params) % sizeof(qc_real) == 0 ? 1 : -1];

static controller ctrl;
static params par;
static qc_msg msg;

static int read_params(void)
{
    double buf[N_PARAMS];
    qc_real *p = (qc_real *)&par;
    if (qc_io_read(buf, sizeof buf) != 0)
        return -1;
    for (size_t i = 0; i < N_PARAMS; i++)
        p[i] = (qc_real)buf[i];
    return 0;
}

static int write_params(void)
{
    double buf[N_PARAMS];
    const qc_real *p = (const qc_real *)&par;
    for (size_t i = 0; i < N_PARAMS; i++)
        buf[i] = p[i];
    return qc_io_write(buf, sizeof buf);
}

static int reply(int status)
{
    int32_t head[2] = {status, 0};
    double out[QC_CTRL_N_OUT];
#ifndef QC_NO_MESSAGES
    if (status != QC_OK)
        while (head[1] < (int32_t)sizeof msg.text - 1 && msg.text[head[1]] != '\0')
            head[1]++;
#endif
    API(_outputs)(&ctrl, out);
    if (qc_io_write(head, sizeof head) != 0 || qc_io_write(msg.text, (size_t)head[1]) != 0)
        return -1;
    return qc_io_write(out, sizeof out);
}

static int serve(void)
{
    char cmd;
    if (qc_io_read(&cmd, 1) != 0)
        return 1; /* the host closed the channel */
    msg.text[0] = '\0';
    switch (cmd) {
    case 'D':
        API(_defaults)(&par);
        return write_params();
    case 'I':
        if (read_params() != 0)
            return -1;
        return reply(API(_init)(&ctrl, &par, &msg));
    case 'R': {
        double applied[3];
        if (read_params() != 0 || qc_io_read(applied, sizeof applied) != 0)
            return -1;
        API(_catch_up)(&ctrl, applied);
        return reply(API(_retune)(&ctrl, &par, &msg));
    }
    case 'S': {
        double th[2], in[N_IN];
        if (qc_io_read(th, sizeof th) != 0 || qc_io_read(in, sizeof in) != 0)
            return -1;
        qc_probe_begin();
        int status = API(_step)(&ctrl, th[0], th[1], in, &msg);
        qc_probe_end();
        return reply(status);
    }
    case 'M': {
        uint32_t mem[3] = {(uint32_t)sizeof ctrl, (uint32_t)sizeof par, (uint32_t)qc_io_stack_used()};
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
    if (qc_io_open() != 0)
        return 2;
    uint32_t hello[6] = {0x57464351u /* "QCFW" */, PROTOCOL, (uint32_t)N_PARAMS, N_IN, (uint32_t)QC_CTRL_N_OUT,
#ifdef QC_NO_MESSAGES
                         0u};
#else
                         1u};
#endif
    if (qc_io_write(hello, sizeof hello) != 0)
        return 3;
    qc_probe_begin(); /* the empty pair: the counter's overhead, subtracted from every step's count */
    qc_probe_end();
    for (;;) {
        int r = serve();
        if (r != 0)
            return r > 0 ? 0 : 4;
    }
}
