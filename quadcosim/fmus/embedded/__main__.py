"""python -m quadcosim.fmus.embedded TARGET [--seconds S] [MODEL ...]: the closed loop of the paper scenario with each
controller on TARGET (its test firmware, built by `python build_fmu.py --target TARGET`, under QEMU) against the same
loop with the controller's Python core, every signal at every step; the exact instruction counts of its steps; its
memory. Prints a table and writes build/target/TARGET/verify.json."""

from __future__ import annotations

import argparse
import json
import sys

from fmu_src.control.controllers import CONTROLLERS

from .build import TARGET_DIR
from .firmware import TargetError
from .loop import compare, float32_effect, python_controller, run_loop, run_on_target, signals
from .targets import TARGETS


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m quadcosim.fmus.embedded", description=__doc__)
    ap.add_argument("target", choices=list(TARGETS))
    ap.add_argument("models", nargs="*", metavar="MODEL", help=f"controllers (default: all of {', '.join(CONTROLLERS)})")
    ap.add_argument("--seconds", type=float, default=80.0, help="simulated time at 1 ms steps (default: 80, the paper's)")
    ap.add_argument(
        "--float32",
        action="store_true",
        help="instead: the float32 build against the double loop (tracking, torque difference, instruction counts) on "
        "the paper scenario and on --draws plants with drawn initial attitudes (10 s each); writes float32.json",
    )
    ap.add_argument("--draws", type=int, default=3, help="with --float32: Monte Carlo draws (default 3, seed 18)")
    args = ap.parse_args(argv)
    if args.float32:
        return float32_report(TARGETS[args.target], args.models or list(CONTROLLERS), round(args.seconds / 0.001), args.draws)
    tgt = TARGETS[args.target]
    steps = round(args.seconds / 0.001)
    report = {}
    for model in args.models or list(CONTROLLERS):
        elf = TARGET_DIR / tgt.name / f"{model}.elf"
        try:
            run = run_on_target(model, tgt, elf, steps)
        except TargetError as exc:
            print(f"{model}: {exc}", file=sys.stderr)
            return 1
        diff = compare(run.rows, run_loop(python_controller(CONTROLLERS[model]), steps), signals(CONTROLLERS[model]))
        differing = {k: v for k, v in diff.items() if v["differing"]}
        report[model] = {
            "steps": steps,
            "bit_identical": not differing,
            "differing_signals": differing,
            "instructions_per_step": run.count_summary(),
            "instance_bytes": run.instance_bytes,
            "stack_bytes": run.stack_bytes,
        }
        c = run.count_summary()
        verdict = "every signal bit for bit" if not differing else f"{len(differing)} signals differ: {differing}"
        print(
            f"{tgt.name} {model}: {steps} steps, {verdict}; instructions per step mean {c['mean']:.1f} "
            f"(min {c['min']}, max {c['max']}); instance {run.instance_bytes} B, stack {run.stack_bytes} B"
        )
    out = TARGET_DIR / tgt.name / "verify.json"
    out.write_text(json.dumps(report, indent=1) + "\n")
    return 0


def float32_report(tgt, models: list[str], steps: int, draws: int) -> int:
    """The float32 build of each controller against the double loop, printed and written to float32.json."""
    import dataclasses
    import random

    from plant_models.quadrotor import PlantParams

    from .build import build_firmware

    rng = random.Random(18)
    plants = [
        dataclasses.replace(
            PlantParams(), roll0=rng.uniform(-0.5, 0.5), pitch0=rng.uniform(-0.5, 0.5), yaw0=rng.uniform(-0.5, 0.5)
        )
        for _ in range(draws)
    ]
    report = {}
    for model in models:
        try:
            elf = build_firmware(model, tgt, TARGET_DIR / tgt.name, float32=True).elf
            paper = float32_effect(model, tgt, elf, steps)
            drawn = [float32_effect(model, tgt, elf, 10_000, p) for p in plants]
        except (TargetError, RuntimeError) as exc:
            print(f"{model}: {exc}", file=sys.stderr)
            return 1
        report[model] = {"paper": paper, "draws": drawn}
        f, d = paper["float32"], paper["double"]
        print(
            f"{tgt.name} {model} float32: "
            + ", ".join(f"{k} {f[k]:.4g} (double {d[k]:.4g})" for k in f)
            + f"; max |tau difference| {paper['max_abs_tau_difference_Nm']:.3g} N.m; instructions per step "
            f"{paper['instructions_per_step']['mean']:.1f}; draws: worst-axis RMSE float32/double "
            + ", ".join(f"{x['float32']['rmse_2_10_deg']:.4g}/{x['double']['rmse_2_10_deg']:.4g}" for x in drawn)
        )
    (TARGET_DIR / tgt.name / "float32.json").write_text(json.dumps(report, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
