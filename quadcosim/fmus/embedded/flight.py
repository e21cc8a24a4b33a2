"""The flight API of each controller: `qc_<key>.h` and `qc_<key>_flight.c`, written from its registry entry over the generated
controller API (`qc_ctrl_<key>.h`, quadcosim/fmus/native/codegen.py), which it takes as it is.

The generated API is the FMU's core: a failing call leaves the instance to its FMU layer, which stops it. The flight
API adds what a flight controller needs around it (docs/embedded.md, "The flight API"): the parameters by index
with their checks (finite, in range, the controller's own validation), init, reset and configure, and a step whose
statuses say what happened (QC_OK, QC_REJECTED: an input not finite, nothing computed, outputs held; QC_FAULT: the
arithmetic failed, the instance latched FAILED with zero outputs until reset). It adds no arithmetic to a step, so
the controller's doubles are the FMU's.
"""

from __future__ import annotations

import textwrap
from string import Template

from fmu_src.control.controllers import ControllerKind
from fmu_src.control.laws import N_IN, N_OUT
from fmu_src.control.paramspec import fmu_parameters

from ..native import codegen

GENERATOR = "quadcosim/fmus/embedded/flight.py"
# The generated API's standard inputs and outputs, in their order (fmu_src/control/laws.py); a law's own inputs and
# outputs follow them, in threes.
INPUTS = (
    ("Theta", "roll, pitch, yaw (Z-Y-X Euler angles)", "rad"),
    ("Omega", "body rates p, q, r", "rad/s"),
    ("Theta_d", "the reference attitude", "rad"),
    ("dTheta_d", "its first derivative", "rad/s"),
    ("ddTheta_d", "its second derivative", "rad/s2"),
)
APPLIED = ("tau_applied", "the torque applied over the last step (read only when tau_source = 1; else pass 0)", "N.m")
OUTPUTS = (
    ("tau", "the commanded torque", "N.m"),
    ("e_Theta", "the attitude error Theta - Theta_d", "rad"),
    ("theta_hat", "the estimate of theta = 1/J - 1 that produced tau (0 when not estimated)", "1"),
    ("lumped", "the lumped estimate", "N.m"),
)


def api_name(kind: ControllerKind) -> str:
    """The prefix of the flight API of a controller: qc_<key>."""
    return f"qc_{kind.key}"


def parameters(kind: ControllerKind) -> list[tuple[str, str, object]]:
    """(index constant, C lvalue under p->, ParamInfo) of every parameter, in FMU order."""
    out = []
    for group in kind.parameter_groups:
        infos = {p.name: p for p in fmu_parameters(group)}
        for member, name in codegen.group_members(group):
            const = f"{api_name(kind).upper()}_P_{name.upper()}"
            out.append((const, f"{codegen.snake(group.__name__)}.{member}", infos[name]))
    return out


def _wrap(text: str, first: str, rest: str, width: int = 118) -> str:
    """`text` as the lines of a C comment, `first` before the first line and `rest` before the others."""
    return "\n".join(textwrap.wrap(text, width, initial_indent=first, subsequent_indent=rest))


def _param_doc(info) -> str:
    rng = f" in [{info.min if info.min is not None else '-inf'}, {info.max if info.max is not None else 'inf'}]"
    kind = "tunable" if info.tunable else "fixed (configure refuses a change)"
    text = f"{info.name} [{info.unit}] default {info.default!r}{rng if info.min is not None or info.max is not None else ''}"
    return codegen._comment(f"{text}, {kind}: {info.description}")


HEADER = Template("""$opening
 *
 * The library (lib/lib$api.a) is built for one target without messages and in $real (qc_real.h): no heap, no
 * global state, no stdio, no formatting, no exit; it never reads or changes the floating-point environment (it
 * assumes IEEE-754 round-to-nearest, the default of every target). Memory is the caller's: one $api per controller.
 *
 *   qc_ctrl_${key}_params p;  $api c;  double in[$API_N_IN], out[$API_N_OUT];
 *   ${api}_defaults(&p);  (void)${api}_param_set(&p, $first_param, 6.0);
 *   if (${api}_init(&c, &p) != QC_OK) ...           refused parameters: c is STOPPED
 *   every period h: status = ${api}_step(&c, t, h, in, out);
 *
 * Calls and what the outputs are after each:
 *   ${api}_defaults   every parameter at its default (the FMU's start values).
 *   ${api}_param_set  / _param_get: one parameter by its index below; QC_FAIL for an unknown index (nothing changed).
 *                     Setting does not check the value: validate, init and configure do.
 *   ${api}_validate   QC_OK when every parameter is finite, inside its range and accepted by the controller's own
 *                     checks (the Python core's validate), else QC_FAIL; changes nothing.
 *   ${api}_init       validate, then start: QC_OK (RUNNING; the outputs are the initial ones: tau = 0, e_Theta = 0,
 *                     $initial_theta, lumped = 0) or QC_FAIL (STOPPED; outputs zero).
 *   ${api}_reset      start again with the parameters in use (after a FAULT): QC_OK, or QC_FAIL when never started.
 *   ${api}_configure  new parameters between steps: validated, a fixed one may not change, and with tau_source = 1
 *                     `applied` (the torque applied over the last step) runs the pending update first (NULL only
 *                     with tau_source = 0). QC_OK: taken (a FAILED instance keeps them for its reset); QC_FAIL:
 *                     refused, nothing changed; QC_REJECTED: `applied` not finite, nothing changed.
 *   ${api}_step       one sampled step t_k -> t_k + h (in[] at t_k; the torque is held over the step):
 *                     QC_OK        out = the new outputs, every one finite;
 *                     QC_REJECTED  t, h or an in[] not finite, or h <= 0: nothing computed, the controller unchanged,
 *                                  out = the outputs of the last good step (held); the next good step goes on;
 *                     QC_FAULT     the arithmetic failed (a torque that is not finite, a singular algebraic loop, an
 *                                  overflow in the estimator), or the instance is not RUNNING: out = 0 (no torque),
 *                                  the instance latches FAILED (the failed step may have changed the estimator), and
 *                                  every later step is a FAULT with zero outputs until reset or init;
 *                     QC_FAIL      a NULL argument: nothing done.
 *   ${api}_outputs    the outputs as the last step left them (zero unless RUNNING).
 *   ${api}_state      QC_FLIGHT_STOPPED, QC_FLIGHT_RUNNING or QC_FLIGHT_FAILED.
 *   ${api}_rejected   the number of consecutive rejected steps (0 after a good one): the caller decides when a run
 *                     of them is a failure of its own (a sensor timeout).
 * What to do after a FAULT is the caller's: switch to a fallback controller or land, then reset.
 *
 * Inputs in[$API_N_IN]:
$inputs
 * Outputs out[$API_N_OUT]:
$outputs
 */
#ifndef ${API}_FLIGHT_API_H
#define ${API}_FLIGHT_API_H

$real_type
#ifndef QC_NO_MESSAGES
#define QC_NO_MESSAGES 1 /* the library is built without messages: qc_msg is one byte, its text always empty */
#endif

#include <stdint.h>

#include "qc/qc_ctrl_$key.h"
#include "qc/qc_flight.h"

#define ${API}_N_IN $n_in
#define ${API}_N_OUT $n_out
#define ${API}_N_PARAMS $n_params

/* The parameters by index (${api}_param_set, ${api}_param_get). */
enum {
$param_enum
};

/* One controller: memory the caller provides (sizeof($api) bytes). Its members are private. */
typedef struct {
    qc_ctrl_$key ctrl;
    qc_ctrl_${key}_params params;
    int state;
    uint32_t rejected;
} $api;

void ${api}_defaults(qc_ctrl_${key}_params *p);
int ${api}_param_set(qc_ctrl_${key}_params *p, int index, double value);
int ${api}_param_get(const qc_ctrl_${key}_params *p, int index, double *value);
int ${api}_validate(const qc_ctrl_${key}_params *p);
int ${api}_init($api *c, const qc_ctrl_${key}_params *p);
int ${api}_reset($api *c);
int ${api}_configure($api *c, const qc_ctrl_${key}_params *p, const double applied[3]);
int ${api}_step($api *c, double t, double h, const double in[${API}_N_IN], double out[${API}_N_OUT]);
void ${api}_outputs(const $api *c, double out[${API}_N_OUT]);
int ${api}_state(const $api *c);
uint32_t ${api}_rejected(const $api *c);

#endif
""")


DOUBLE_ONLY = """#ifdef QC_FLOAT32
#error "this library is the double build: do not define QC_FLOAT32"
#endif"""
FLOAT32_ONLY = """#ifndef QC_FLOAT32
#define QC_FLOAT32 1 /* the library is the float32 build: the cores' real type is float (parameters too) */
#endif"""


def header(kind: ControllerKind, float32: bool = False) -> str:
    """The text of `qc_<key>.h`, the documented flight API of one controller (of its double or float32 library)."""
    api = api_name(kind)
    params = parameters(kind)
    position = 0

    def rows(items) -> str:
        nonlocal position
        out = []
        for name, what, unit in items:
            out.append(f" *   [{position}..{position + 2}] {name} [{unit}]: {what}")
            position += 3
        return "\n".join(out)

    inputs = rows((*INPUTS, *((APPLIED,) if kind.law.inputs else ())))
    position = 0
    own = [(v.name[:-2], codegen._comment(v.description), v.unit) for v in kind.law.outputs[::3]]
    outputs = rows((*OUTPUTS[:3], (OUTPUTS[3][0], codegen._comment(kind.lumped_meaning), OUTPUTS[3][2]), *own))
    enum = "\n".join(
        f"    {const} = {i},\n" + _wrap(_param_doc(info), "    /* ", "     * ") + " */"
        for i, (const, _, info) in enumerate(params)
    )
    return HEADER.substitute(
        api=api,
        API=api.upper(),
        API_N_IN=f"{api.upper()}_N_IN",
        API_N_OUT=f"{api.upper()}_N_OUT",
        key=kind.key,
        model=kind.model_name,
        real="float32 (the inputs, outputs and parameters of the calls stay doubles)" if float32 else "double",
        n_in=N_IN + len(kind.law.inputs),
        n_out=N_OUT + len(kind.law.outputs),
        initial_theta="theta_hat = theta_hat0" if kind.make is not None and codegen.uses_theta(kind) else "theta_hat = 0",
        real_type=FLOAT32_ONLY if float32 else DOUBLE_ONLY,
        opening=_wrap(
            codegen._comment(
                f"{api}.h: {kind.title} {kind.reference}, for flight (generated from its registry entry {kind.model_name} "
                f"by {GENERATOR}; do not edit). {kind.description}"
            ),
            "/* ",
            " * ",
        ),
        first_param=params[0][0],
        inputs=inputs,
        outputs=outputs,
        n_params=len(params),
        param_enum=enum,
    )


SOURCE = Template("""/* ${api}_flight.c: the flight API of $model over qc_ctrl_$key (generated from its registry entry
 * by $generator; do not edit). What each call does: $api.h. */
#include "$api.h"

#include <string.h>

void ${api}_defaults(qc_ctrl_${key}_params *p)
{
    if (p != NULL) {
        qc_ctrl_${key}_defaults(p);
    }
}

int ${api}_param_set(qc_ctrl_${key}_params *p, int index, double value)
{
    int status = QC_OK;
    if (p == NULL) {
        status = QC_FAIL;
    } else {
        switch (index) {
$set_cases
        default:
            status = QC_FAIL;
            break;
        }
    }
    return status;
}

int ${api}_param_get(const qc_ctrl_${key}_params *p, int index, double *value)
{
    int status = QC_OK;
    if ((p == NULL) || (value == NULL)) {
        status = QC_FAIL;
    } else {
        switch (index) {
$get_cases
        default:
            status = QC_FAIL;
            break;
        }
    }
    return status;
}

int ${api}_validate(const qc_ctrl_${key}_params *p)
{
    int status = QC_OK;
    if (p == NULL) {
        status = QC_FAIL;
    } else {
        const double v[${API}_N_PARAMS] = {
$values
        };
        if (qc_flight_all_finite(v, ${API}_N_PARAMS) == 0) {
            status = QC_FAIL;
        }
$ranges$validations    }
    return status;
}

int ${api}_init($api *c, const qc_ctrl_${key}_params *p)
{
    int status = QC_FAIL;
    if (c != NULL) {
        c->state = QC_FLIGHT_STOPPED;
        c->rejected = 0u;
        if ((${api}_validate(p) == QC_OK) && (qc_ctrl_${key}_init(&c->ctrl, p, NULL) == QC_OK)) {
            c->params = *p;
            c->state = QC_FLIGHT_RUNNING;
            status = QC_OK;
        }
    }
    return status;
}

int ${api}_reset($api *c)
{
    int status = QC_FAIL;
    if ((c != NULL) && (c->state != QC_FLIGHT_STOPPED)) {
        const qc_ctrl_${key}_params p = c->params;
        status = ${api}_init(c, &p);
    }
    return status;
}

/* Whether p changes a fixed parameter of the ones in use. */
static int ${api}_changes_fixed(const qc_ctrl_${key}_params *p, const qc_ctrl_${key}_params *in_use)
{
    int changed = 0;
$fixed    return changed;
}

int ${api}_configure($api *c, const qc_ctrl_${key}_params *p, const double applied[3])
{
    int status = QC_OK;
    if ((c == NULL) || (c->state == QC_FLIGHT_STOPPED) || (${api}_validate(p) != QC_OK)) {
        status = QC_FAIL;
    } else if (${api}_changes_fixed(p, &c->params) != 0) {
        status = QC_FAIL;
$pending    } else {
        /* FAILED: the parameters are kept for the reset */
    }
    if (status == QC_OK) {
        if ((c->state == QC_FLIGHT_RUNNING) && (qc_ctrl_${key}_retune(&c->ctrl, p, NULL) != QC_OK)) {
            status = QC_FAIL; /* (not reached: validated above) */
        } else {
            c->params = *p;
        }
    }
    return status;
}

int ${api}_step($api *c, double t, double h, const double in[${API}_N_IN], double out[${API}_N_OUT])
{
    const double th[2] = {t, h};
    int status = QC_OK;
    if ((c == NULL) || (in == NULL) || (out == NULL)) {
        status = QC_FAIL;
    } else if (c->state != QC_FLIGHT_RUNNING) {
        qc_flight_zero(out, ${API}_N_OUT);
        status = QC_FAULT;
    } else if ((qc_flight_all_finite(th, 2u) == 0) || (qc_flight_positive(h) == 0)
               || (qc_flight_all_finite(in, ${API}_N_IN) == 0)) {
        if (c->rejected < UINT32_MAX) {
            c->rejected++;
        }
        qc_ctrl_${key}_outputs(&c->ctrl, out); /* held: the step changed nothing */
        status = QC_REJECTED;
    } else if (qc_ctrl_${key}_step(&c->ctrl, t, h, in, NULL) != QC_OK) {
        c->state = QC_FLIGHT_FAILED;
        qc_flight_zero(out, ${API}_N_OUT);
        status = QC_FAULT;
    } else {
        qc_ctrl_${key}_outputs(&c->ctrl, out);
        if (qc_flight_all_finite(out, ${API}_N_OUT) == 0) { /* (the law refuses a torque that is not finite) */
            c->state = QC_FLIGHT_FAILED;
            qc_flight_zero(out, ${API}_N_OUT);
            status = QC_FAULT;
        } else {
            c->rejected = 0u;
        }
    }
    return status;
}

void ${api}_outputs(const $api *c, double out[${API}_N_OUT])
{
    if ((c != NULL) && (out != NULL)) {
        if (c->state == QC_FLIGHT_RUNNING) {
            qc_ctrl_${key}_outputs(&c->ctrl, out);
        } else {
            qc_flight_zero(out, ${API}_N_OUT);
        }
    }
}

int ${api}_state(const $api *c)
{
    return (c == NULL) ? QC_FLIGHT_STOPPED : c->state;
}

uint32_t ${api}_rejected(const $api *c)
{
    return (c == NULL) ? 0u : c->rejected;
}
""")


def _case(label: str, statement: str) -> str:
    return f"        case {label}:\n            {statement}\n            break;"


def _range_checks(params) -> str:
    """The FMU's min and max of each parameter, compared only once every value is known finite (an ordered comparison
    with a NaN raises the invalid-operation exception)."""
    out = []
    for _, lvalue, info in params:
        for op, bound in ((">=", info.min), ("<=", info.max)):
            if bound is not None:
                limit = codegen.c_double(float(bound), info.name)
                check = f"(status == QC_OK) && !(p->{lvalue} {op} {limit})"  # (the real type: no promotion)
                out.append(f"        if ({check}) {{\n            status = QC_FAIL;\n        }}\n")
    return "".join(out)


def _group_validations(kind: ControllerKind) -> str:
    """The controller's own checks (each parameter group's validation, as init makes them)."""
    groups = [g for g in kind.parameter_groups if hasattr(g, "validate")]
    calls = [f"{codegen.group_type(g)}_validate(&p->{codegen.snake(g.__name__)}, NULL)" for g in groups]
    block = "        if ((status == QC_OK) && ({} != QC_OK)) {{\n            status = QC_FAIL;\n        }}\n"
    return "".join(block.format(c) for c in calls)


PENDING = """    } else if (applied == NULL) {
        if ($feed != 0.0) {
            status = QC_FAIL; /* the pending update needs the applied torque */
        }
    } else if (qc_flight_all_finite(applied, 3u) == 0) {
        status = QC_REJECTED;
    } else if (c->state == QC_FLIGHT_RUNNING) {
        qc_ctrl_${key}_catch_up(&c->ctrl, applied); /* the pending update runs with the parameters it ran under */
"""
NOTHING_PENDING = """    } else if (c->state == QC_FLIGHT_RUNNING) {
        (void)applied; /* a law without inputs of its own: nothing waits for the applied torque */
"""


def _pending(kind: ControllerKind, params) -> str:
    """configure's branch for the pending update: with the applied torque for a law that reads it (tau_source)."""
    if not kind.law.inputs:
        return NOTHING_PENDING
    (feed,) = [lvalue for _, lvalue, info in params if info.name == "tau_source"]
    return Template(PENDING).substitute(feed=f"p->{feed}", key=kind.key)


def source(kind: ControllerKind) -> str:
    """The text of `qc_<key>_flight.c`, the flight API over the generated controller API."""
    api = api_name(kind)
    params = parameters(kind)
    return SOURCE.substitute(
        api=api,
        API=api.upper(),
        key=kind.key,
        model=kind.model_name,
        generator=GENERATOR,
        set_cases="\n".join(_case(c, f"p->{lv} = (qc_real)value;") for c, lv, _ in params),
        get_cases="\n".join(_case(c, f"*value = (double)p->{lv};") for c, lv, _ in params),
        values="\n".join(f"            (double)p->{lv}," for _, lv, _ in params),
        ranges=_range_checks(params),
        validations=_group_validations(kind),
        fixed="".join(
            f"    if (p->{lv} != in_use->{lv}) {{\n        changed = 1;\n    }}\n" for _, lv, info in params if not info.tunable
        )
        or "    (void)p; /* every parameter of this controller is tunable */\n    (void)in_use;\n",
        pending=_pending(kind, params),
    )


def flight_sources(kind: ControllerKind, float32: bool = False) -> dict[str, str]:
    """{file name: text} of the flight API of one controller."""
    api = api_name(kind)
    return {f"{api}.h": header(kind, float32), f"{api}_flight.c": source(kind)}
