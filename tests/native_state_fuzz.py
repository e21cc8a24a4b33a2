"""Fuzz the FMU states of native FMUs: run as `python -m tests.native_state_fuzz SEED N FMU...` in a child process (a crash
kills the child, not the test run), print one JSON object per FMU with what happened.

For each FMU: a state saved after 20 steps of a fixed input history, serialized, then N mutations of it, each given
to a fresh instance through fmi2DeSerializeFMUstate and fmi2SetFMUstate: random byte flips (left as they are, and
with the checksum recomputed, as a deliberate tamperer would), truncations and extensions, a NaN or Inf written over
a variable, a format or model field changed, the state of another model; then a sweep over the core writing a huge
int32 at every 4-byte position and a NaN at every 8-byte one (checksum recomputed; past its first 1024 bytes a core is
sampled every 1000 bytes). A state accepted is stepped 5
times and every output read: a non-finite output, a log message that is not text, or a crash or hang of the child, is
a failure.
"""

from __future__ import annotations

import functools
import json
import math
import random
import struct
import sys
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException, calloc, free
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)

HEADER = 176  # sizeof(state_header) in native/src/common/qc_instance.c
CHECKSUM_AT = 168
TIME_AT = HEADER + 16  # state_fields.time after four int32
FIELDS = 16 + 16 + 1024  # sizeof(state_fields)
H = 1e-3


def fnv1a(blob: bytes) -> int:
    """The state's checksum (qc_instance.c): FNV-1a 64 over the bytes with the checksum field as zeros."""
    h = 0xCBF29CE484222325
    data = blob[:CHECKSUM_AT] + b"\0" * 8 + blob[CHECKSUM_AT + 8 :]
    for byte in data:
        h = ((h ^ byte) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def with_checksum(blob: bytes) -> bytes:
    return blob[:CHECKSUM_AT] + struct.pack("<Q", fnv1a(blob)) + blob[CHECKSUM_AT + 8 :]


NOT_TEXT: list[bytes] = []  # log messages that are not printable ASCII (a message must be text, whatever the state held)


def _log(env, name, status, category, message) -> None:
    if not all(32 <= b < 127 for b in message):
        NOT_TEXT.append(message)


def _quiet_callbacks() -> fmi2CallbackFunctions:
    """Callbacks whose logger drops every message (thousands of refusals) but keeps those that are not text."""
    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(_log)
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    return cb


QUIET = _quiet_callbacks()


@functools.cache
def _description(fmu: Path):
    """The model description of `fmu`, read once: thousands of instances of one FMU are made."""
    return read_model_description(str(fmu))


class Instance:
    def __init__(self, fmu: Path, unzip: str) -> None:
        self.md = _description(fmu)
        self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=unzip, modelIdentifier=self.md.coSimulation.modelIdentifier)
        self.slave.instantiate(callbacks=QUIET)
        self.slave.setupExperiment(startTime=0.0)
        self.slave.enterInitializationMode()
        self.slave.exitInitializationMode()
        self.inputs = [v for v in self.md.modelVariables if v.causality == "input"]
        self.outputs = [v.valueReference for v in self.md.modelVariables if v.causality == "output"]

    def drive(self, k: int) -> None:
        if self.inputs:
            self.slave.setReal(
                [v.valueReference for v in self.inputs], [0.1 * math.sin(0.01 * k + i) for i in range(len(self.inputs))]
            )

    def free(self) -> None:
        self.slave.freeInstance()


def mutations(blob: bytes, other: bytes, rng: random.Random, n: int, n_vars: int):
    """(kind, mutated bytes) n times."""
    body = range(HEADER, len(blob))
    vars_at = HEADER + FIELDS
    for i in range(n):
        kind = ("flip", "flip_fixed", "flip_fixed", "flip_fixed", "truncate", "extend", "nonfinite", "format", "other")[i % 9]
        b = bytearray(blob)
        if kind in ("flip", "flip_fixed"):
            for _ in range(rng.randint(1, 8)):
                at = rng.choice(body) if kind == "flip_fixed" else rng.randrange(len(b))
                b[at] ^= 1 << rng.randrange(8)
        elif kind == "truncate":
            b = b[: rng.randrange(len(b))]
        elif kind == "extend":
            b += bytes(rng.randrange(1, 64))
        elif kind == "nonfinite":
            at = vars_at + 8 * rng.randrange(n_vars)
            b[at : at + 8] = struct.pack("<d", rng.choice([math.nan, math.inf, -math.inf]))
        elif kind == "format":
            b[8] ^= 0x04
        else:
            b = bytearray(other)
        out = bytes(b)
        if kind in ("flip_fixed", "nonfinite") and len(out) > CHECKSUM_AT + 8:
            out = with_checksum(out)
        yield kind, out


# Bytes of a core swept position by position: the whole core of every model but the sensor and the actuator (at most
# 920 bytes), and their fields before the delay line (576 and 152 bytes); past them, every STRIDE-th position.
SWEPT = 1024
STRIDE = 1000


def core_sweep(blob: bytes, n_vars: int):
    """("core_int", bytes) with a huge int32 written at every 4-byte position of the core, and ("core_nan", bytes)
    with a NaN at every 8-byte one, each with the checksum recomputed: every index, count, flag and value of the core
    is hit once (the RBF network's table of shared centres among them). In a core longer than SWEPT bytes (the
    sensor's and the actuator's, whose delay lines of equal slots come last) the rest is sampled every STRIDE bytes,
    its last 8 bytes included."""
    start = HEADER + FIELDS + 8 * n_vars
    positions = [*range(start, min(len(blob), start + SWEPT), 4), *range(start + SWEPT, len(blob), STRIDE), len(blob) - 8]
    positions = sorted({at for at in positions if at <= len(blob) - 4})
    for at in positions:
        yield "core_int", with_checksum(blob[:at] + struct.pack("<i", 0x7FFFFFF0) + blob[at + 4 :])
    for at in positions:
        if (at - start) % 8 == 0 and at <= len(blob) - 8:
            yield "core_nan", with_checksum(blob[:at] + struct.pack("<d", math.nan) + blob[at + 8 :])


def fuzz(fmu: Path, other_fmu: Path, seed: int, n: int) -> dict:
    unzip, other_unzip = extract(str(fmu)), extract(str(other_fmu))
    saved = Instance(fmu, unzip)
    for k in range(20):
        saved.drive(k)
        saved.slave.doStep(k * H, H)
    blob = bytes(saved.slave.serializeFMUstate(saved.slave.getFMUstate()))
    saved.free()
    other = Instance(other_fmu, other_unzip)
    other_blob = bytes(other.slave.serializeFMUstate(other.slave.getFMUstate()))
    other.free()
    n_vars = len(read_model_description(str(fmu)).modelVariables)
    rng = random.Random(seed)
    counts: dict[str, list[int]] = {}
    bad: list[str] = []
    for kind, data in (*mutations(blob, other_blob, rng, n, n_vars), *core_sweep(blob, n_vars)):
        inst = Instance(fmu, unzip)
        accepted = False
        try:
            state = inst.slave.deSerializeFMUstate(data)
            inst.slave.setFMUstate(state)
            accepted = True
        except FMICallException:
            pass
        if accepted:
            t = struct.unpack_from("<d", data, TIME_AT)[0]
            for k in range(5):
                try:
                    inst.drive(20 + k)
                    inst.slave.doStep(t, H)
                    t += H
                except FMICallException:
                    break  # a core failure (a singular state, a diverging one) is an error status: allowed
            values = inst.slave.getReal(inst.outputs)
            if not all(math.isfinite(x) for x in values):
                bad.append(f"{kind}: a non-finite output after an accepted state")
        inst.free()
        counts.setdefault(kind, [0, 0])[0 if accepted else 1] += 1
    bad += [f"a log message that is not text: {m!r}" for m in NOT_TEXT]
    NOT_TEXT.clear()
    return {"fmu": fmu.name, "accepted_refused": counts, "bad": bad, "size": len(blob)}


def main() -> None:
    seed, n = int(sys.argv[1]), int(sys.argv[2])
    fmus = [Path(p) for p in sys.argv[3:]]
    for i, fmu in enumerate(fmus):
        print(json.dumps(fuzz(fmu, fmus[(i + 1) % len(fmus)], seed + i, n)), flush=True)


if __name__ == "__main__":
    main()
