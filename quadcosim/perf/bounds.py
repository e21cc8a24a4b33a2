"""The largest instruction count of any controller step, per controller, target and real type: the flight API's
qc_<key>_step of the delivered library (examples/firmware built from it alone), counted exactly under QEMU by the
project's plugin, over the paper scenario's run and the first Monte Carlo draws of scenarios/sweeps/monte_carlo.toml
(inertia and disturbance drawn as the sweep draws them), the first step (the filters' first sample, the coefficients'
cache: the initialisation) counted apart. The worst-case stack is the library's static bound (stack.json).

The inputs of a run are those of its closed loop on the host (the Python cores of the plant, the reference and the
controller). The double controller is meant to compute the host's outputs bit for bit on every target; every step is
compared, and the steps that differ are counted and reported (never hidden). Its counts are those of the closed
loop's inputs. The float32 controller is given the same inputs (its own loop differs by its rounding, about
1e-5 rad): its counts are of that trajectory.

    python -m quadcosim.perf.bounds [--draws 5] [--seconds 80] [--controller MODEL ...] [TARGET ...]
                                    # build/target/bounds.json (cached); --controller: only these (default: all)
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import os
import struct
import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path

from fmu_src.control.controllers import CONTROLLERS, ControllerKind
from plant_models.quadrotor import PlantParams, QuadrotorCore
from plant_models.reference import ReferenceCore, ReferenceParams

from ..fmus.catalog import PROJECT
from ..fmus.embedded.build import TARGET_DIR
from ..fmus.embedded.example import build_example
from ..fmus.embedded.firmware import FirmwareProcess, TargetError
from ..fmus.embedded.library import build_library, library_prefix
from ..fmus.embedded.loop import build_plugin, param_vector, python_controller, symbol_address
from ..fmus.embedded.targets import TARGETS, Target, plugin_source
from ..sweeps.plan import Distribution, draw
from .costs import _tool_version

H = 0.001
MONTE_CARLO = PROJECT / "scenarios" / "sweeps" / "monte_carlo.toml"
CACHE = TARGET_DIR / "bounds.json"
Items = list[tuple[float, float, list[float]]]


def runs(draws: int) -> list[tuple[str, PlantParams]]:
    """The paper scenario's plant, then the first `draws` Monte Carlo draws (each axis' inertia before and after the
    switch scaled alike, the disturbance's amplitude and frequency), as scenarios/sweeps/monte_carlo.toml draws them."""
    sweep = tomllib.loads(MONTE_CARLO.read_text(encoding="utf-8"))
    seed, random = sweep["sweep"]["seed"], sweep["random"]
    dists = {k: Distribution(v["dist"], {a: float(b) for a, b in v.items() if a != "dist"}) for k, v in random.items()}
    out = [("paper", PlantParams())]
    base = PlantParams()
    for i in range(draws):
        d = {k: draw(seed, k, i, dist) for k, dist in dists.items()}
        scaled = {f"J_{a}{p}": getattr(base, f"J_{a}{p}") * d[f"inertia_scale_{a}"] for a in "xyz" for p in "01"}
        out.append(
            (f"draw {i}", dataclasses.replace(base, **scaled, dist_amp=d["plant.dist_amp"], dist_freq=d["plant.dist_freq"]))
        )
    return out


def closed_loop(kind: ControllerKind, steps: int, plant_params: PlantParams) -> tuple[Items, list[list[float]]]:
    """The controller's inputs and outputs at every step of the loop with its Python core (the reference at its
    defaults)."""
    step = python_controller(kind)
    plant, ref = QuadrotorCore(plant_params), ReferenceCore(ReferenceParams())
    items, outputs = [], []
    for k in range(steps):
        t = k * H
        r, dr, ddr = ref.outputs()
        u = [*plant.x, *r, *dr, *ddr, 0.0, 0.0, 0.0]
        out = step(t, H, u)
        items.append((t, H, u))
        outputs.append(out)
        plant.step(t, H, tuple(out[0:3]))
        ref.t = t + H
    return items, outputs


def counted_run(kind: ControllerKind, tgt: Target, elf: Path, items: Items) -> tuple[list[int], list, tuple]:
    """The instructions of each step of `items` on the firmware `elf` (the empty bracket's subtracted), the replies,
    and the firmware's memory after the run (sizeof the instance, of its parameters, the deepest stack painted) with
    the instructions of one init (before the run), validate, configure and reset (after it), at the defaults."""
    with tempfile.TemporaryDirectory(prefix="qc_bounds_") as tmp:
        counts_file = Path(tmp) / "counts.txt"
        plugin = [str(build_plugin()), f"begin={symbol_address(tgt, elf, 'qc_probe_begin'):#x}"]
        plugin += [f"end={symbol_address(tgt, elf, 'qc_probe_end'):#x}", f"out={counts_file}"]
        with FirmwareProcess(elf, tgt, timeout=120.0, plugin=plugin) as fw:
            params = param_vector(kind)
            calls = [fw.init(params)]
            replies = fw.run([(t, h, u[: fw.n_in]) for t, h, u in items])  # the inputs its law takes
            calls += [fw.validate(params), fw.configure(params, (0.0, 0.0, 0.0)), fw.reset()]
            memory = fw.memory()
        if any(c.status != 0 for c in calls):
            raise TargetError(f"{kind.model_name} on {tgt.name}: init, validate, configure or reset refused the defaults")
        counted = [int(x) for x in counts_file.read_text().split()]
    raw = [c - counted[0] for c in counted[1:]]  # the empty bracket's count subtracted
    # the brackets in order: init, every step, validate, configure, reset
    entries = dict(zip(("init", "validate", "configure", "reset"), [raw[0], *raw[-3:]], strict=True))
    return raw[1:-3], replies, (*memory, entries)


def _firmwares(targets: list[str], out: Path, models: list[str]) -> dict[tuple[str, bool, str], Path]:
    """The example firmware of every controller of `models`, target and real type, each from its library built
    afresh."""
    elves = {}
    for name in targets:
        tgt = TARGETS[name]
        for float32 in (False, True):
            lib = build_library(tgt, TARGET_DIR, float32)
            for kind in (CONTROLLERS[m] for m in models):
                where = out / f"{name}-{'float32' if float32 else 'double'}-{kind.key}"
                elves[(name, float32, kind.model_name)] = build_example(tgt, lib.prefix, kind.key, where)
    return elves


def _key(targets: list[str], steps: int, draws: int, models: list[str]) -> str:
    """What the counts depend on: the archives, the example firmware, the counting plugin, the emulators, the runs,
    the controllers measured."""
    h = hashlib.sha256(f"{sorted(targets)}\0{steps}\0{draws}\0{models}\0".encode())
    h.update(plugin_source().read_bytes() + (PROJECT / "examples" / "firmware" / "main.c").read_bytes())
    for name in sorted(targets):
        for float32 in (False, True):
            for archive in sorted((library_prefix(TARGETS[name], float32, TARGET_DIR) / "lib").glob("*.a")):
                h.update(archive.read_bytes())
        h.update(_tool_version(TARGETS[name].emulator[0]).encode())
    return h.hexdigest()


def _add(agg: dict, run: str, counts: list[int]) -> None:
    """Fold one run's counts into the figures of its (target, real type, controller)."""
    rest = counts[1:]
    top = max(range(len(rest)), key=rest.__getitem__)
    if agg.get("max", -1) < rest[top]:
        agg.update(max=rest[top], max_at=f"{run}, t = {(top + 1) * H:g} s")
    agg["first_step"] = max(agg.get("first_step", 0), counts[0])
    agg["sum"] = agg.get("sum", 0) + sum(rest)
    agg["steps"] = agg.get("steps", 0) + len(rest)
    agg["runs"] = agg.get("runs", 0) + 1
    agg["mean"] = agg["sum"] / agg["steps"]


def _bits(values) -> bytes:
    """The doubles of `values` as bytes (their count included: outputs of another length differ)."""
    return struct.pack(f"<I{len(values)}d", len(values), *values)


def _compare(agg: dict, run: str, replies: list, host: list[list[float]]) -> None:
    """Count the steps whose outputs are not the host's bit for bit, the first of them and the largest difference."""
    got = [r.outputs for r in replies]
    differing = [k for k, (a, b) in enumerate(zip(got, host, strict=True)) if _bits(a) != _bits(b)]
    agg["bit_identical_steps"] = agg.get("bit_identical_steps", 0) + len(replies) - len(differing)
    agg["differing_steps"] = agg.get("differing_steps", 0) + len(differing)
    if differing:
        largest = max(abs(x - y) for k in differing for x, y in zip(got[k], host[k], strict=True))
        agg["largest_difference"] = max(agg.get("largest_difference", 0.0), largest)
        agg.setdefault("first_difference", f"{run}, t = {differing[0] * H:g} s")


def measure(targets: list[str], draws: int, seconds: float, say=print, models: list[str] | None = None) -> dict:
    """{target: {"double"|"float32": {controller: {first_step, max, max_at, mean, steps, runs, memory, ...}}}} over the
    paper run and `draws` Monte Carlo draws of `seconds` each, for the controllers `models` (default: all); the double
    outputs compared bit for bit with the host's (bit_identical_steps, differing_steps, first_difference,
    largest_difference)."""
    steps = round(seconds / H)
    models = models or list(CONTROLLERS)
    out: dict = {name: {"double": {}, "float32": {}} for name in targets}
    with tempfile.TemporaryDirectory(prefix="qc_bounds_fw_") as tmp:
        elves = _firmwares(targets, Path(tmp), models)
        for kind in (CONTROLLERS[m] for m in models):
            for run, plant in runs(draws):
                items, host = closed_loop(kind, steps, plant)
                for (name, float32, model), elf in elves.items():
                    if model != kind.model_name:
                        continue
                    counts, replies, memory = counted_run(kind, TARGETS[name], elf, items)
                    real = "float32" if float32 else "double"
                    bad = next((k for k, r in enumerate(replies) if r.status != 0), None)
                    if bad is not None:
                        raise TargetError(f"{model} ({name}, {real}), {run}: the step at t = {bad * H:g} s failed")
                    agg = out[name][real].setdefault(model, {})
                    if not float32:
                        _compare(agg, run, replies, host)
                    _add(agg, run, counts)
                    agg["instance_bytes"], agg["params_bytes"] = memory[0], memory[1]
                    agg["stack_painted_bytes"] = max(agg.get("stack_painted_bytes", 0), memory[2])
                    for entry, count in memory[3].items():  # each once per run, at the default parameters
                        agg[f"{entry}_instructions"] = max(agg.get(f"{entry}_instructions", 0), count)
                    say(f"  {model} {run} {name} {real}: max {max(counts[1:])}, first step {counts[0]}")
    for per_real in out.values():
        for per_model in per_real.values():
            for agg in per_model.values():
                agg.pop("sum")
    return out


def instruction_bounds(
    targets: list[str] | None = None, draws: int = 5, seconds: float = 80.0, say=print, models: list[str] | None = None
) -> dict:
    """The bounds of `measure` (of the controllers `models`, default all), from build/target/bounds.json when it was
    measured on the same archives, firmware, plugin, emulators, runs and controllers; measured (and cached) otherwise:
    {"source", "key", "controllers", "commit", "targets": ...}."""
    targets = targets or list(TARGETS)
    models = [m for m in CONTROLLERS if m in (models or CONTROLLERS)]  # the registry's order
    steps = round(seconds / H)
    elves_built = all((library_prefix(TARGETS[n], f, TARGET_DIR) / "lib").is_dir() for n in targets for f in (False, True))
    try:
        cached = json.loads(CACHE.read_text())
    except (OSError, ValueError):
        cached = {}
    if elves_built and cached.get("key") == _key(targets, steps, draws, models):
        return cached
    commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, cwd=PROJECT).stdout.strip()
    figures = measure(targets, draws, seconds, say, models)
    record = {
        "source": f"the flight API's step (examples/firmware on the delivered library), instructions counted exactly under "
        f"QEMU: the paper scenario and {draws} Monte Carlo draws of scenarios/sweeps/monte_carlo.toml, {seconds:g} s each "
        f"at {H * 1000:g} ms (quadcosim.perf.bounds)",
        "key": _key(targets, steps, draws, models),
        "controllers": models,
        "commit": commit,  # the commit measured (docs/embedded-figures.json records it per controller)
        "targets": figures,
    }
    CACHE.parent.mkdir(parents=True, exist_ok=True)
    part = CACHE.with_name(f"{CACHE.name}.{os.getpid()}")
    part.write_text(json.dumps(record, indent=1) + "\n")
    part.replace(CACHE)
    return record


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m quadcosim.perf.bounds", description=__doc__)
    ap.add_argument("targets", nargs="*", metavar="TARGET", help=f"targets (default: all of {', '.join(TARGETS)})")
    ap.add_argument("--draws", type=int, default=5, help="Monte Carlo draws besides the paper run (default 5)")
    ap.add_argument("--seconds", type=float, default=80.0, help="simulated time of each run (default 80, the paper's)")
    ap.add_argument(
        "--controller", action="append", metavar="MODEL", help="measure only this controller (repeatable; default: all)"
    )
    args = ap.parse_args(argv)
    unknown = [t for t in args.targets if t not in TARGETS]
    if unknown:
        ap.error(f"unknown target(s) {', '.join(unknown)}; known: {', '.join(TARGETS)}")
    strangers = [m for m in args.controller or [] if m not in CONTROLLERS]
    if strangers:
        ap.error(f"unknown controller(s) {', '.join(strangers)}; known: {', '.join(CONTROLLERS)}")
    try:
        record = instruction_bounds(args.targets or None, args.draws, args.seconds, models=args.controller)
    except TargetError as exc:
        print(f"bounds: {exc}", file=sys.stderr)
        return 1
    for name, per_real in record["targets"].items():
        for real, per_model in per_real.items():
            for model, a in per_model.items():
                print(
                    f"{name} {real} {model}: largest {a['max']} ({a['max_at']}), first step {a['first_step']}, "
                    f"mean {a['mean']:.1f} over {a['steps']} steps"
                )
    return 0


if __name__ == "__main__":
    sys.exit(main())
