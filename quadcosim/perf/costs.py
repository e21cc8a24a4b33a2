"""Compute cost of each controller, in process and without FMI: microseconds per control step.

The inputs are a realistic trajectory recorded once from an in-process closed loop of the paper
scenario (plant, reference and the paper's adaptive-USDE controller, Gauss-Seidel semantics). Every
controller is then replayed open loop on the same inputs, the controllers interleaved round by round,
and the median over the rounds is reported (the machine is shared: a median of interleaved rounds is
robust to another process taking the core for a while).

- `estimator_costs`: the controller's step as a whole (control law, algebraic loop, estimator; for a law without an
  estimator, the law).
- `estimator_only_costs`: the estimator's own two calls per step, `lumped(x2)` and
  `advance(h, R, x2, tau, e_Omega)`, on the arguments the control law gave it in the replay.

These timings follow the machine and its load. `instruction_counts` does not: the instructions each controller's C
step executes on a Cortex-M7 and a Cortex-M4F (its embedded build under QEMU, counted exactly by the project's TCG
plugin, on the paper scenario's closed loop: quadcosim/fmus/embedded), the same on every machine for one commit and
toolchain; they are cached in build/target/<target>/counts.json under a hash of the sources and the tools.
"""

from __future__ import annotations

import hashlib
import json
import os
import statistics
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

from fmu_src.control.controllers import CONTROLLERS, PAPER_METHOD
from fmu_src.control.linalg3 import euler_rate_matrix, matvec
from plant_models.quadrotor import PlantParams, QuadrotorCore
from plant_models.reference import ReferenceParams, evaluate

H = 0.001  # communication step of the paper scenario, s
Inputs = tuple[Any, ...]  # (t, theta, omega, ref, dref, ddref)


def closed_loop_inputs(n_steps: int, controller: str = PAPER_METHOD.model_name) -> list[Inputs]:
    """The controller inputs at each step of an in-process closed loop of the paper scenario."""
    plant = QuadrotorCore(PlantParams())
    plant.reset(0.0)
    ctrl = CONTROLLERS[controller].build()
    rp = ReferenceParams()
    out: list[Inputs] = []
    for k in range(n_steps):
        t = k * H
        x = plant.x
        ref, dref, ddref = evaluate(rp, t)
        args = (t, (x[0], x[1], x[2]), (x[3], x[4], x[5]), ref, dref, ddref)
        out.append(args)
        tau = ctrl.step(t, H, *args[1:])
        plant.step(t, H, tau)
    return out


def _time_steps(model: str, inputs: list[Inputs]) -> float:
    ctrl = CONTROLLERS[model].build()
    step = ctrl.step
    h = H
    t0 = time.perf_counter()
    for t, theta, omega, ref, dref, ddref in inputs:
        step(t, h, theta, omega, ref, dref, ddref)
    return time.perf_counter() - t0


def _estimator_args(model: str, inputs: list[Inputs]) -> list[tuple]:
    """(x2, R, tau, e_Omega) that the control law passes to the estimator at each step of the replay."""
    ctrl = CONTROLLERS[model].build()
    kt = ctrl.gains.k_Theta
    out = []
    for t, theta, omega, ref, dref, ddref in inputs:
        r = euler_rate_matrix(theta[0], theta[1])
        x2 = matvec(r, omega)
        e_om = tuple(x2[i] + kt * (theta[i] - ref[i]) - dref[i] for i in range(3))
        tau = ctrl.step(t, H, theta, omega, ref, dref, ddref)
        out.append((x2, r, tau, e_om))
    return out


def _time_estimator(model: str, args: list[tuple]) -> float:
    est = CONTROLLERS[model].build().estimator
    lumped, advance = est.lumped, est.advance
    h = H
    t0 = time.perf_counter()
    for x2, r, tau, e_om in args:
        lumped(x2)
        advance(h, r, x2, tau, e_om)
    return time.perf_counter() - t0


def _median_us(timer, subjects: dict[str, Any], n_steps: int, rounds: int) -> dict[str, float]:
    times: dict[str, list[float]] = {m: [] for m in subjects}
    for _ in range(rounds):
        for model, data in subjects.items():
            times[model].append(timer(model, data))
    return {m: statistics.median(ts) / n_steps * 1e6 for m, ts in times.items()}


def estimator_costs(n_steps: int = 5000, rounds: int = 5) -> dict[str, float]:
    """Microseconds per `BacksteppingController.step` of every registered controller (median of rounds)."""
    inputs = closed_loop_inputs(n_steps)
    return _median_us(_time_steps, {m: inputs for m in CONTROLLERS}, n_steps, rounds)


def estimator_only_costs(n_steps: int = 5000, rounds: int = 5) -> dict[str, float]:
    """Microseconds per step spent in each controller's estimator alone (lumped + advance; median of rounds); the
    controllers whose law takes no estimator (the controllers that fly) have none and are not listed."""
    inputs = closed_loop_inputs(n_steps)
    subjects = {m: _estimator_args(m, inputs) for m, k in CONTROLLERS.items() if k.make is not None}
    return _median_us(_time_estimator, subjects, n_steps, rounds)


COUNT_TARGETS = ("cortex-m7", "cortex-m4f")
COUNT_STEPS = 1000  # 1 s of the paper scenario: the count per step is flat after the first steps (docs/embedded.md)


def _tool_version(cmd: str) -> str:
    try:
        return subprocess.run([cmd, "--version"], capture_output=True, text=True, timeout=60).stdout.splitlines()[0]
    except (OSError, IndexError, subprocess.SubprocessError):
        return "?"


def _counts_key(tgt, steps: int) -> str:
    """A hash of what the counts depend on: every controller's staged C, the compiler, the emulator, the steps."""
    from ..fmus.embedded.build import stage_firmware
    from ..fmus.embedded.targets import plugin_source

    h = hashlib.sha256(f"{tgt.name}\0{steps}\0{_tool_version(tgt.cc)}\0{_tool_version(tgt.emulator[0])}\0".encode())
    h.update(plugin_source().read_bytes())
    for model in CONTROLLERS:
        with tempfile.TemporaryDirectory() as tmp:
            stage_firmware(model, Path(tmp))
            for f in sorted(Path(tmp).iterdir()):
                h.update(f.name.encode() + b"\0" + f.read_bytes())
    return h.hexdigest()


def _count_target(tgt, steps: int) -> dict[str, dict[str, float]]:
    from ..fmus.embedded.build import build_firmware
    from ..fmus.embedded.loop import run_on_target

    out = {}
    with tempfile.TemporaryDirectory(prefix="qc_count_") as tmp:
        for model in CONTROLLERS:
            fw = build_firmware(model, tgt, Path(tmp))
            out[model] = run_on_target(model, tgt, fw.elf, steps).count_summary()
    return out


def instruction_counts(targets: tuple[str, ...] = COUNT_TARGETS, steps: int = COUNT_STEPS) -> dict:
    """Instructions per controller step on each target ({"source", "targets": {target: {model: {mean, min, max,
    steps}}}}), or {"source": "not counted: ..."} without the cross toolchain and QEMU. Deterministic."""
    from ..fmus.embedded.build import TARGET_DIR
    from ..fmus.embedded.firmware import TargetError
    from ..fmus.embedded.targets import TARGETS

    counted: dict[str, dict] = {}
    for name in targets:
        tgt = TARGETS[name]
        missing = tgt.missing_tools()
        if missing:
            return {"source": f"not counted: {', '.join(missing)} not installed ({tgt.install_hint()})", "targets": {}}
        key = _counts_key(tgt, steps)
        cache = TARGET_DIR / name / "counts.json"
        try:
            cached = json.loads(cache.read_text())
        except (OSError, ValueError):
            cached = {}
        if cached.get("key") != key:
            try:
                cached = {"key": key, "controllers": _count_target(tgt, steps)}
            except (TargetError, RuntimeError) as exc:
                return {"source": f"not counted: {exc}", "targets": {}}
            cache.parent.mkdir(parents=True, exist_ok=True)
            part = cache.with_name(f"{cache.name}.{os.getpid()}")  # renamed into place: never read half-written
            part.write_text(json.dumps(cached, indent=1) + "\n")
            part.replace(cache)
        counted[name] = cached["controllers"]
    return {
        "source": f"instructions per controller step, counted exactly under QEMU (the embedded build without messages, "
        f"-O2; the paper scenario's closed loop, {steps} steps; quadcosim.perf.costs.instruction_counts)",
        "targets": counted,
    }


if __name__ == "__main__":  # pragma: no cover - quick look from the shell
    full, own = estimator_costs(), estimator_only_costs()
    for m in CONTROLLERS:
        alone = f"{own[m]:6.2f} us" if m in own else "(none)"
        print(f"{m:24s} step {full[m]:6.2f} us   estimator alone {alone}")


def recorded_bounds() -> dict:
    """The flight library's bounds per controller, target and real type without measuring anything (they take hours
    under QEMU: python -m quadcosim.perf.bounds): the worst-case stack of the step (each library's stack.json) and
    the largest, first-step and mean instruction counts of the step (build/target/bounds.json), from this checkout's
    build when it has them, else from the project's record (docs/embedded-figures.json). {"source", "targets":
    {target: {real: {model: {stack_bytes, max, first_step, mean}}}}}."""
    from ..fmus.catalog import PROJECT
    from ..fmus.embedded.build import TARGET_DIR
    from ..fmus.embedded.targets import TARGETS

    record_file = PROJECT / "docs" / "embedded-figures.json"
    try:
        record = json.loads(record_file.read_text())
    except (OSError, ValueError):
        record = {}
    try:
        counts, source = json.loads((TARGET_DIR / "bounds.json").read_text())["targets"], "this checkout's build/target/"
    except (OSError, ValueError, KeyError):
        counts, source = (
            record.get("bounds", {}).get("targets", {}),
            # (the record states its bounds' commit per section since it held the controllers' at several)
            f"the record {record_file.name} (commit {record.get('sections', {}).get('bounds', {}).get('commit', '?')[:12]})",
        )
    out: dict = {}
    for name in TARGETS:
        for real in ("double", "float32"):
            prefix = TARGET_DIR / name / ("float32" if real == "float32" else "")
            try:
                stack = json.loads((prefix / "stack.json").read_text())
            except (OSError, ValueError):
                stack = record.get("stack", {}).get(name, {}).get(real, {})
            for model, kind in CONTROLLERS.items():
                c = counts.get(name, {}).get(real, {}).get(model, {})
                s = stack.get(kind.key, {}).get("step", {}).get("bytes")
                if c or s is not None:
                    entry = {"stack_bytes": s, **{k: c.get(k) for k in ("max", "first_step", "mean")}}
                    out.setdefault(name, {}).setdefault(real, {})[model] = entry
    return {
        "source": f"the flight API's step: worst-case stack (static) and instructions (exact, QEMU), from {source}",
        "targets": out,
    }
