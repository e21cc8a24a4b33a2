"""The naive FMPy loop of the benchmark: the FMUs of a scenario driven through FMPy's FMU2Slave API as in the FMPy
examples (per step and FMU setReal(list), doStep, getReal(list), values in a dict, one list per row), in the
master's orderings (NAIVE_ORDERINGS; the in-process floor implements the same ones)."""

from __future__ import annotations

import atexit
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..cosim.master import role_rank
from ..cosim.scenario import Scenario, multirate
from .engines import Trajectory


class _NaiveLoop:
    """The FMUs of a scenario through FMPy's FMU2Slave API, as in the FMPy examples: values by name in a dict,
    inputs and outputs as Python lists."""

    def __init__(self, sc: Scenario) -> None:
        from fmpy import read_model_description
        from fmpy.fmi2 import FMU2Slave

        comps = list(sc.components.values())
        self.fmus, self.outs, self.ins = {}, {}, {}
        for c in comps:
            md = read_model_description(str(c.fmu))
            fmu = FMU2Slave(
                guid=md.guid,
                unzipDirectory=_unzipped(c.fmu),
                modelIdentifier=md.coSimulation.modelIdentifier,
                instanceName=c.name,
            )
            self.fmus[c.name] = fmu
            fmu.instantiate()
            fmu.setupExperiment(startTime=sc.start)
            fmu.enterInitializationMode()
            variables = {v.name: v for v in md.modelVariables}
            for name, value in c.parameters.items():
                v = variables[name]
                if v.type == "Integer":
                    fmu.setInteger([v.valueReference], [int(value)])
                else:
                    fmu.setReal([v.valueReference], [float(value)])
            fmu.exitInitializationMode()
            real_outputs = [v for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
            self.outs[c.name] = ([v.valueReference for v in real_outputs], [f"{c.name}.{v.name}" for v in real_outputs])
            conns = [x for x in sc.connections if x.dst.split(".", 1)[0] == c.name]
            self.ins[c.name] = ([variables[x.dst.split(".", 1)[1]].valueReference for x in conns], [x.src for x in conns])
        self.values: dict[str, float] = {}
        for c in comps:
            self.read(c.name)
        self.columns = [name for c in comps for name in self.outs[c.name][1]]
        self.order = sorted(comps, key=lambda c: role_rank(c.role))

    def set_inputs(self, name: str) -> None:
        vrs, sources = self.ins[name]
        if vrs:
            self.fmus[name].setReal(vrs, [self.values[s] for s in sources])

    def read(self, name: str) -> None:
        vrs, names = self.outs[name]
        self.values.update(zip(names, self.fmus[name].getReal(vrs), strict=True))

    def row(self, t: float) -> list[float]:
        return [t] + [self.values[x] for x in self.columns]

    def free(self) -> None:
        for fmu in self.fmus.values():
            fmu.terminate()
            fmu.freeInstance()
            fmu.freeLibrary()


def _naive_gauss_seidel(loop: _NaiveLoop, t: float, h: float) -> list[float] | None:
    """One step in the master's Gauss-Seidel ordering; the row is taken after the plant's torque is set, before it steps."""
    row = None
    for c in loop.order:
        loop.set_inputs(c.name)
        if c.role == "plant" and row is None:
            loop.read(c.name)
            row = loop.row(t)
        loop.fmus[c.name].doStep(t, h)
        loop.read(c.name)
    return row


def _naive_jacobi(loop: _NaiveLoop, t: float, h: float) -> list[float] | None:
    """One step in the master's Jacobi ordering: every FMU on the previous exchange."""
    for c in loop.order:
        loop.set_inputs(c.name)
    for c in loop.order:
        if c.role == "plant":
            loop.read(c.name)
    row = loop.row(t)
    for c in loop.order:
        loop.fmus[c.name].doStep(t, h)
    for c in loop.order:
        loop.read(c.name)
    return row


# The orderings the naive loop and the floor implement, named as the master names them.
NAIVE_ORDERINGS: dict[str, Callable[[_NaiveLoop, float, float], list[float] | None]] = {
    "gauss-seidel": _naive_gauss_seidel,
    "jacobi": _naive_jacobi,
}


def ordering(sc: Scenario) -> str:
    """The ordering of `sc`, if the naive loop and the floor implement it (else a ValueError naming the ones they do)."""
    if sc.algorithm not in NAIVE_ORDERINGS:
        raise ValueError(f"algorithm {sc.algorithm!r}: the benchmark's engines know {', '.join(NAIVE_ORDERINGS)}")
    if multirate(sc):
        raise ValueError(f"{sc.name}: a component steps slower than the scenario; the benchmark's engines are single-rate")
    return sc.algorithm


def run_naive(sc: Scenario) -> Trajectory:
    """A straightforward FMPy loop (FMU2Slave getReal/setReal/doStep with Python lists), same ordering."""
    step = NAIVE_ORDERINGS[ordering(sc)]
    loop = _NaiveLoop(sc)
    n = int(round((sc.stop - sc.start) / sc.step))
    h = sc.step
    rows = []
    try:
        for k in range(n):
            row = step(loop, sc.start + k * h, h)
            if row is not None:
                rows.append(row)
    finally:
        loop.free()
    a = np.array(rows)
    return a[:, 0], a[:, 1:], loop.columns


_UNZIPPED: dict[Path, str] = {}


def _unzipped(fmu: Path) -> str:
    """The naive loop's own extraction of an FMU (once per process, removed at exit)."""
    from fmpy import extract

    from ..fmus.archive import check_archive

    key = fmu.resolve()
    check_archive(key)
    if key not in _UNZIPPED:
        if not _UNZIPPED:
            atexit.register(lambda: [shutil.rmtree(d, ignore_errors=True) for d in _UNZIPPED.values()])
        _UNZIPPED[key] = extract(str(key), unzipdir=tempfile.mkdtemp(prefix=f"qc_bench_{key.stem}_"))
    return _UNZIPPED[key]
