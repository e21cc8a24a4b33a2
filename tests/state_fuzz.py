"""Fuzzer of the Python FMUs' serialized states, run in a child process by tests/test_hostile.py (a crash there
cannot take the test runner down): `python -m tests.state_fuzz FMU_DIR SEED CASES BUDGET_S`.

For each model: one instance runs a few steps, its state is serialized, and then, case after case, a damaged
blob is offered to fmi2DeSerializeFMUstate + fmi2SetFMUstate: random bit flips, truncations, appended bytes, the
state of another model, a state of another format version or FMU version, and content changed and sealed again
with a valid checksum (what an adversary who knows the format can do: NaN, Inf, huge numbers, wrong types,
lists of another length, keys removed or added). After each case the instance steps once and every output is
read. Prints one JSON line: the counts, and every violation (a non-finite output; a refused state that changed
the instance; a good state no longer accepted).
"""

from __future__ import annotations

import json
import math
import random
import sys
import time
from pathlib import Path
from typing import Any

from fmpy.fmi1 import FMICallException

from fmu_src import fmu_state
from fmu_src.fmi_runtime import FMU_VERSION
from quadcosim.fmus.catalog import MODELS

from .fmi_helpers import Driven
from .test_fmu_state import set_inputs

H = 1e-3
WARM = 5
HOSTILE_VALUES: list[Any] = [
    math.nan,
    math.inf,
    -math.inf,
    1e308,
    -1e308,
    10**400,
    -1,
    0,
    2**63,
    None,
    True,
    "x" * 5000,
    [],
    {},
    [0.0] * 1000,
    [[[[[]]]]],
]


def leaves(tree: Any, path: tuple = ()) -> list[tuple]:
    """Every path into a JSON tree (dict keys and list indices), leaves and inner nodes."""
    out = [path]
    if isinstance(tree, dict):
        for k, v in tree.items():
            out += leaves(v, (*path, k))
    elif isinstance(tree, list):
        for j, v in enumerate(tree):
            out += leaves(v, (*path, j))
    return out


def mutate_content(payload: dict, rng: random.Random) -> dict:
    """A copy of the payload with one entry replaced, removed, grown or shortened, or a key added."""
    tree = json.loads(json.dumps(payload))
    path = rng.choice(leaves(tree)[1:])
    parent = tree
    for key in path[:-1]:
        parent = parent[key]
    last = path[-1]
    how = rng.randrange(5)
    if how == 0 and isinstance(parent, dict):
        del parent[last]
    elif how == 1 and isinstance(parent[last], list):
        parent[last].append(rng.choice([0.0, 1.0, None]))
    elif how == 2 and isinstance(parent[last], list) and parent[last]:
        parent[last].pop()
    elif how == 3 and isinstance(parent, dict):
        parent["extra_" + str(rng.randrange(100))] = 1.0
    elif isinstance(parent[last], float) and rng.random() < 0.3:
        parent[last] = parent[last] * rng.choice([-1.0, 2.0, 1e3, 1e150]) + rng.uniform(-1.0, 1.0)  # finite, in range or not
    else:
        parent[last] = rng.choice(HOSTILE_VALUES)
    return tree


def sealed_raw(version: int, model: str, fmu_version: str, body: bytes) -> bytes:
    """An envelope with any format version around any body, with a valid checksum."""
    import hashlib
    import struct

    name, ver = model.encode(), fmu_version.encode()
    head = fmu_state.MAGIC + struct.pack("<HH", version, len(name)) + name + struct.pack("<H", len(ver)) + ver
    head += struct.pack("<Q", len(body))
    return head + body + hashlib.sha256(head + body).digest()


def damaged(good: bytes, payload: dict, model: str, others: dict[str, bytes], rng: random.Random) -> tuple[str, bytes]:
    """(kind, blob): one damaged serialized state."""
    kind = rng.choice(["flip", "flip", "truncate", "append", "other_model", "other_version", "content", "content", "content"])
    if kind == "flip":
        blob = bytearray(good)
        for _ in range(rng.randint(1, 3)):
            blob[rng.randrange(len(blob))] ^= 1 << rng.randrange(8)
        return kind, bytes(blob)
    if kind == "truncate":
        return kind, good[: rng.randrange(len(good))]
    if kind == "append":
        return kind, good + bytes(rng.randrange(256) for _ in range(rng.randint(1, 64)))
    if kind == "other_model":
        return kind, rng.choice([b for m, b in others.items() if m != model])
    body = json.dumps(payload).encode()
    if kind == "other_version":
        return kind, rng.choice(
            [
                body,  # an unversioned state (the format before the envelope)
                sealed_raw(fmu_state.FORMAT_VERSION + 1, model, FMU_VERSION, body),
                sealed_raw(0, model, FMU_VERSION, body),
                sealed_raw(fmu_state.FORMAT_VERSION, model, "0.9.0", body),
            ]
        )
    return kind, fmu_state.seal(model, FMU_VERSION, mutate_content(payload, rng))


def outputs(d: Driven) -> list[str]:
    return [v.name for v in d.md.modelVariables if v.causality == "output"]


def fuzz_model(model: str, fmu_dir: Path, others: dict[str, bytes], rng: random.Random, cases: int, until: float) -> dict:
    """Offer `cases` damaged states to one instance of `model` (or fewer, at the deadline `until`)."""
    d = Driven(fmu_dir / f"{model}.fmu", "fuzzed")
    names = outputs(d)
    for k in range(WARM):
        set_inputs(d, model, k)
        d.step(H)
    good = bytes(d.slave.serializeFMUstate(d.slave.getFMUstate()))
    payload = json.loads(good[good.index(b"{") : -32])
    before = d.get(*names)
    counts: dict[str, int] = {}
    violations: list[str] = []
    done = 0
    while done < cases and time.monotonic() < until:
        kind, blob = damaged(good, payload, model, others, rng)
        try:
            d.slave.setFMUstate(d.slave.deSerializeFMUstate(blob))
            verdict = "accepted"
        except FMICallException as exc:
            verdict = "refused" if exc.status == 4 else f"status {exc.status}"
            if d.get(*names) != before:
                violations.append(f"{model} {kind}: refused, but the outputs changed")
        counts[f"{kind} {verdict}"] = counts.get(f"{kind} {verdict}", 0) + 1
        set_inputs(d, model, WARM)
        try:
            d.slave.doStep(WARM * H, H)
        except FMICallException:
            pass  # a refused or failed step (fmi2Discard): allowed, the outputs must stay finite
        try:
            after = d.get(*names)
        except FMICallException as exc:
            violations.append(f"{model} {kind} {verdict}: fmi2GetReal failed afterwards (status {exc.status})")
        else:
            bad = [n for n, v in zip(names, after, strict=True) if not math.isfinite(v)]
            if bad:
                violations.append(f"{model} {kind} {verdict}: non-finite outputs {bad}")
        try:
            d.slave.setFMUstate(d.slave.deSerializeFMUstate(good))
        except FMICallException as exc:
            violations.append(f"{model}: the good state was refused after a {kind} case (status {exc.status})")
            break
        if d.get(*names) != before:
            violations.append(f"{model}: the good state does not restore the outputs after a {kind} case")
        done += 1
    d.free()
    return {"cases": done, "counts": counts, "violations": violations}


def main(argv: list[str]) -> int:
    fmu_dir, seed, cases, budget = Path(argv[0]), int(argv[1]), int(argv[2]), float(argv[3])
    rng = random.Random(seed)
    others = {}
    for model in MODELS:
        d = Driven(fmu_dir / f"{model}.fmu", "source")
        d.step(H)
        others[model] = bytes(d.slave.serializeFMUstate(d.slave.getFMUstate()))
        d.free()
    # The budget is the fuzzing's: the clock starts once every model's state is at hand (loading them all took the
    # first model's whole share on a busy machine once the registry grew the realistic four).
    t0 = time.monotonic()
    report = {}
    for j, model in enumerate(MODELS):
        until = t0 + budget * (j + 1) / len(MODELS)  # an equal share of the budget per model
        report[model] = fuzz_model(model, fmu_dir, others, rng, cases, until)
    print(json.dumps({"seconds": time.monotonic() - t0, "models": report}))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
