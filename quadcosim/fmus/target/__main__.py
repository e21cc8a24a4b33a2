"""python -m quadcosim.fmus.target TARGET [--seconds S] [MODEL ...]: the closed loop of the paper scenario with each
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
from .loop import compare, python_controller, run_loop, run_on_target
from .targets import TARGETS


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m quadcosim.fmus.target", description=__doc__)
    ap.add_argument("target", choices=list(TARGETS))
    ap.add_argument("models", nargs="*", metavar="MODEL", help=f"controllers (default: all of {', '.join(CONTROLLERS)})")
    ap.add_argument("--seconds", type=float, default=80.0, help="simulated time at 1 ms steps (default: 80, the paper's)")
    args = ap.parse_args(argv)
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
        diff = compare(run.rows, run_loop(python_controller(CONTROLLERS[model]), steps))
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


if __name__ == "__main__":
    sys.exit(main())
