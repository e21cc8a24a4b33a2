"""Run by tests/test_flight.py in a child process (a trap ends it with SIGFPE): one controller's flight API, built for
the host with the floating-point traps of invalid operation, division by zero and overflow on during every call
(tests/c_host/trap_shim.c), in the paper scenario's loop with the Python plant; prints a JSON line: the statuses of
the steps and the exception flags the calls raised.

    python tests/flight_traps.py LIBRARY MODEL SECONDS EVENTS     # EVENTS: none, inputs (non-finite) or overflow
"""

from __future__ import annotations

import ctypes
import json
import math
import struct
import sys
from collections import Counter

from fmu_src.control.controllers import CONTROLLERS
from fmu_src.pil import param_vector
from plant_models.quadrotor import PlantParams, QuadrotorCore
from plant_models.reference import ReferenceCore, ReferenceParams

FLAGS = {1: "invalid", 4: "divide-by-zero", 8: "overflow", 16: "underflow", 32: "inexact"}  # glibc x86_64 FE_*
SNAN = struct.unpack("<d", struct.pack("<Q", 0x7FF0000000000001))[0]


def event(kind: str, k: int, u: list[float]) -> list[float]:
    """The inputs of step k after the event `kind` (none, inputs: NaN, a signalling NaN and -Inf, overflow)."""
    v = list(u)
    if kind == "inputs" and k in (100, 101, 102):
        v[3 + k - 100] = (math.nan, SNAN, -math.inf)[k - 100]
    elif kind == "overflow" and k == 100:
        v[3:6], v[9:12] = [1e308] * 3, [-1e308] * 3
    return v


def main(library: str, model: str, seconds: str, kind: str) -> None:
    lib = ctypes.CDLL(library)
    law = CONTROLLERS[model].law
    key = CONTROLLERS[model].key
    n_in, n_out = 15 + len(law.inputs), 12 + len(law.outputs)  # the law's own sizes (QC_<KEY>_N_IN, _N_OUT)
    size, init, step = (getattr(lib, f"shim_{key}_{f}") for f in ("size", "init", "step"))
    size.restype = ctypes.c_size_t
    step.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_void_p, ctypes.c_void_p]
    core = ctypes.create_string_buffer(size())
    params = param_vector(CONTROLLERS[model].parameter_groups, {})
    assert init(core, (ctypes.c_double * len(params))(*params)) == 0
    plant, ref, h = QuadrotorCore(PlantParams()), ReferenceCore(ReferenceParams()), 0.001
    out, statuses = (ctypes.c_double * n_out)(), Counter()
    for k in range(round(float(seconds) / h)):
        t = k * h
        r, dr, ddr = ref.outputs()
        u = event(kind, k, [*plant.x, *r, *dr, *ddr, 0.0, 0.0, 0.0])
        statuses[step(core, t, h, (ctypes.c_double * n_in)(*u[:n_in]), out)] += 1
        plant.step(t, h, tuple(out[0:3]))
        ref.t = t + h
    flags = lib.shim_flags()
    print(json.dumps({"statuses": dict(statuses), "flags": [n for b, n in FLAGS.items() if flags & b]}))


if __name__ == "__main__":
    main(*sys.argv[1:])
