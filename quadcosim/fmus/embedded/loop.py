"""The closed loop of the paper scenario with the controller on a target (the test firmware under QEMU) against
the same loop with the controller's Python core on the host, every signal at every step; and the exact instruction
counts of the controller's steps on the way (QEMU with the project's counting plugin, qc_count_plugin.c)."""

from __future__ import annotations

import statistics
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fmu_src import pil
from fmu_src.control.controllers import CONTROLLERS, ControllerKind
from plant_models.quadrotor import PlantParams, QuadrotorCore
from plant_models.reference import ReferenceCore, ReferenceParams

from ..catalog import PROJECT
from .firmware import FirmwareProcess, TargetError
from .targets import Target, plugin_source

PLUGIN = PROJECT / "build" / "target" / "qc_count_plugin.so"
# columns of a loop's record: the plant's six states after the step, then the controller's twelve standard outputs
# (then its law's own, signals())
SIGNALS = (
    *("roll", "pitch", "yaw", "p", "q", "r"),
    *(f"tau_{a}" for a in "xyz"),
    *(f"e_{a}" for a in ("roll", "pitch", "yaw")),
    *(f"theta_hat_{a}" for a in "xyz"),
    *(f"G1_hat_{a}" for a in "xyz"),
)


def signals(kind: ControllerKind) -> tuple[str, ...]:
    """The columns of `kind`'s loop record: SIGNALS, then its law's own outputs (the flight API's out[] in order)."""
    return (*SIGNALS, *(v.name for v in kind.law.outputs))


def param_vector(kind: ControllerKind) -> list[float]:
    """The controller's default parameters in the order of its C params struct (qc_ctrl_<key>_params)."""
    return pil.param_vector(kind.parameter_groups, {})


def run_loop(step, steps: int, h: float = 0.001, plant_params: PlantParams | None = None) -> np.ndarray:
    """The paper scenario's loop (plant and reference at their defaults, or the plant's `plant_params`: the Python
    cores) for `steps` steps of `h` with `step(t, h, inputs) -> outputs` as the controller (the inputs: the 15 standard
    and a zero applied torque, which a law without those inputs ignores; the outputs: the 12 standard, then any of the
    law's own); one row per step: the plant's states, then the outputs (SIGNALS, or signals() with the law's)."""
    plant = QuadrotorCore(plant_params or PlantParams())
    ref = ReferenceCore(ReferenceParams())
    rows = np.empty((steps, 0))
    for k in range(steps):
        t = k * h
        r, dr, ddr = ref.outputs()
        out = step(t, h, [*plant.x, *r, *dr, *ddr, 0.0, 0.0, 0.0])
        plant.step(t, h, tuple(out[0:3]))
        ref.t = t + h
        if k == 0:
            rows = np.empty((steps, 6 + len(out)))
        rows[k, :6] = plant.x
        rows[k, 6:] = out
    return rows


def python_controller(kind: ControllerKind):
    """The step function of the controller's Python core (the specification the native FMUs equal bit for bit): the
    15 standard inputs then the law's own (any further inputs unread); the 12 standard outputs then the law's own."""
    c = kind.build({})
    end = 15 + len(kind.law.inputs)

    def step(t: float, h: float, u: list[float]) -> list[float]:
        c.step(t, h, u[0:3], u[3:6], u[6:9], u[9:12], u[12:15], u[15:end])
        return [*c.tau, *c.e_theta, *c.theta_used, *c.lumped_hat, *c.diagnostics]

    return step


def build_plugin(dest: Path = PLUGIN) -> Path:
    """The instruction-counting QEMU plugin, built for the host with gcc (once; written under a temporary name and
    renamed, so that processes building it at the same time never load a half-written library)."""
    src = plugin_source()
    if dest.is_file() and dest.stat().st_mtime >= src.stat().st_mtime:
        return dest
    dest.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.NamedTemporaryFile(dir=dest.parent, suffix=".so", delete=False) as tmp:
        part = Path(tmp.name)
    cmd = ["gcc", "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-fPIC", "-shared", "-fvisibility=hidden"]
    proc = subprocess.run([*cmd, "-o", str(part), str(src)], capture_output=True, text=True)
    if proc.returncode != 0:
        part.unlink(missing_ok=True)
        raise TargetError(f"the counting plugin {src.name} does not compile: {proc.stderr.strip()}")
    part.replace(dest)
    return dest


def symbol_address(tgt: Target, elf: Path, name: str) -> int:
    """The address of the symbol `name` in the image `elf` (the target's nm); TargetError when it has none."""
    out = subprocess.run([tgt.cc.replace("gcc", "nm"), str(elf)], capture_output=True, text=True, check=True).stdout
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[2] == name:
            return int(parts[0], 16)
    raise TargetError(f"{elf.name}: no symbol {name}")


@dataclass
class TargetRun:
    """The closed loop with the controller on a target: its record, its instruction counts per step, its memory."""

    rows: np.ndarray
    counts: list[int]  # instructions of each controller step (the probes' own subtracted)
    instance_bytes: int
    stack_bytes: int

    def count_summary(self) -> dict[str, float]:
        c = self.counts
        return {"mean": statistics.fmean(c), "min": min(c), "max": max(c), "steps": len(c)}


def run_on_target(
    model: str,
    tgt: Target,
    elf: Path,
    steps: int,
    h: float = 0.001,
    timeout: float = 20.0,
    float32: bool = False,
    plant_params: PlantParams | None = None,
    count: bool = True,
) -> TargetRun:
    """The loop of `steps` steps with `model` in the firmware `elf` under QEMU (the plant at `plant_params`, default
    the paper's), counting every step's instructions unless not `count` (`float32`: a float32 build, whose defaults
    are the Python ones rounded to float)."""
    kind = CONTROLLERS[model]
    with tempfile.TemporaryDirectory(prefix="qc_counts_") as tmp:
        counts_file = Path(tmp) / "counts.txt"
        plugin = [
            str(build_plugin()),
            f"begin={symbol_address(tgt, elf, 'qc_probe_begin'):#x}",
            f"end={symbol_address(tgt, elf, 'qc_probe_end'):#x}",
            f"out={counts_file}",
        ]
        with FirmwareProcess(elf, tgt, timeout=timeout, plugin=plugin if count else None) as fw:
            params = param_vector(kind)
            defaults = list(fw.defaults())
            if defaults != ([float(np.float32(x)) for x in params] if float32 else params):
                raise TargetError(f"{model} on {tgt.name}: the firmware's defaults {defaults} are not the Python ones {params}")
            r = fw.init(params)
            if r.status != 0:
                raise TargetError(f"{model} on {tgt.name}: init failed: {r.text or '(no message: built without)'}")

            def step(t: float, hh: float, u: list[float]) -> tuple[float, ...]:
                rep = fw.step(t, hh, u[: fw.n_in])  # the inputs the firmware takes (a law's own: 15 without any)
                if rep.status != 0:
                    raise TargetError(f"{model} on {tgt.name}: the step at t = {t!r} s failed: {rep.text or '(no message)'}")
                return rep.outputs

            rows = run_loop(step, steps, h, plant_params)
            instance, _, stack = fw.memory()
            fw.close()
        raw = [int(x) for x in counts_file.read_text().split()] if count else [0]
    overhead, per_step = raw[0], raw[1:]
    return TargetRun(rows, [c - overhead for c in per_step], instance, stack)


def compare(rows: np.ndarray, ref: np.ndarray, names: tuple[str, ...] = SIGNALS) -> dict[str, object]:
    """Bit for bit per signal of `rows` (the columns `names`; a test firmware sends the 12 standard outputs, the
    host's loop may have the law's own after them): the number of differing values, the first differing step, the
    largest difference."""
    if rows.shape[1] > min(ref.shape[1], len(names)):
        raise ValueError(f"{rows.shape[1]} columns to compare, the reference has {ref.shape[1]} and {len(names)} names")
    out: dict[str, object] = {}
    for j, name in enumerate(names[: rows.shape[1]]):
        a, b = rows[:, j], ref[:, j]
        diff = np.flatnonzero(a.view(np.uint64) != b.view(np.uint64))
        out[name] = {
            "differing": int(diff.size),
            "first_step": int(diff[0]) if diff.size else None,
            "max_abs": float(np.max(np.abs(a - b))) if diff.size else 0.0,
        }
    return out


def tracking(rows: np.ndarray, h: float, windows: tuple[tuple[float, float], ...]) -> dict[str, float]:
    """The worst-axis RMSE of e_Theta [deg] in each window (t_from, t_to) and the largest |e_Theta| [deg] over the
    first 2 s (the transient)."""
    e = np.degrees(rows[:, SIGNALS.index("e_roll") : SIGNALS.index("e_yaw") + 1])
    t = np.arange(rows.shape[0]) * h
    out = {
        f"rmse_{a:g}_{b:g}_deg": float(np.sqrt(np.mean(e[(t >= a) & (t < b)] ** 2, axis=0)).max())
        for a, b in windows
        if np.any((t >= a) & (t < b))
    }
    out["transient_max_deg"] = float(np.abs(e[t < 2.0]).max())
    return out


def float32_effect(model: str, tgt: Target, elf: Path, steps: int, plant_params: PlantParams | None = None) -> dict:
    """The float32 build's closed loop against the double loop (the Python core): tracking of both, the largest torque
    difference, and (on the paper's plant) the float32 step's instruction counts."""
    count = plant_params is None
    run = run_on_target(model, tgt, elf, steps, float32=True, plant_params=plant_params, count=count)
    ref = run_loop(python_controller(CONTROLLERS[model]), steps, plant_params=plant_params)
    stop = steps * 0.001
    windows = ((2.0, 40.0), (42.0, 80.0)) if stop >= 80.0 else ((2.0, stop),)
    tau = slice(SIGNALS.index("tau_x"), SIGNALS.index("tau_z") + 1)
    return {
        "float32": tracking(run.rows, 0.001, windows),
        "double": tracking(ref, 0.001, windows),
        "max_abs_tau_difference_Nm": float(np.abs(run.rows[:, tau] - ref[:, tau]).max()),
        "instructions_per_step": run.count_summary() if count else None,
    }
