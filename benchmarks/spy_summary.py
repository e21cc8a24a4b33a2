"""Summarise a py-spy raw (collapsed-stack) profile of `quadcosim run`: where the wall time goes.

    .venv/bin/py-spy record -r 200 --subprocesses -f raw -o run.spy -- .venv/bin/quadcosim run scenarios/paper.toml --out /tmp/x
    .venv/bin/python benchmarks/spy_summary.py run.spy [--fmu-dir build/fmus] [--top 15]

Each sample's stack is put in the first matching phase (start-up, each FMU's get/set/doStep,
the master's own Python, CSV, metrics, figures; with --subprocesses also the forked writer's CSV
and figures, which run beside the main process); the top functions by own time follow. Shares are
of all samples (200 per second per busy process).
"""

from __future__ import annotations

import argparse
import re
import zipfile
from collections import Counter
from pathlib import Path


def bundle_names(fmu_dir: Path) -> dict[str, str]:
    """qc_<hash> bundle package -> model name, read from the built FMUs."""
    out = {}
    for fmu in sorted(fmu_dir.glob("*.fmu")):
        with zipfile.ZipFile(fmu) as zf:
            for n in zf.namelist():
                m = re.match(r"resources/(qc_[0-9a-f]+)/", n)
                if m:
                    out[m.group(1)] = fmu.stem
                    break
    return out


FMI_CALLS = (("get_real", "getReal"), ("set_real", "setReal"), ("do_step", "doStep"))
# The master's frames (quadcosim.cosim.master): run, its setup and the fixed-step loop.
MASTER = ("Master.run", "Master._run", "Master._loop")


def phase(frames: list[str], bundles: dict[str, str]) -> str:
    joined = ";".join(frames)
    if "_serve (" in joined:  # the forked writer, quadcosim.cosim.sink (py-spy --subprocesses)
        if "figures_in_two" in joined or "figures (" in joined:
            return "writer: figures"
        if "_savetxt_bytes" in joined:
            return "writer: CSV"
        return "writer: imports and the rest"
    if not any(m in joined for m in MASTER):
        for key, name in (
            ("figures (", "figures"),
            ("CsvSink", "CSV"),
            ("ForkedSink", "CSV"),
            ("MetricsAccumulator", "metrics"),
            ("atomic_write", "result files"),
        ):
            if key in joined:
                return name
        return "start-up and the rest (imports, scenario, FMU loading)"
    i = max(j for j, f in enumerate(frames) if f.startswith(MASTER))
    rest = frames[i + 1 :]
    if not rest:
        return "master loop (Python + ctypes + pythonfmu C++ wrapper)"
    head = ";".join(rest)
    for key, name in (
        ("CsvSink", "CSV"),
        ("ForkedSink", "CSV"),
        ("savetxt", "CSV"),
        ("MetricsAccumulator", "metrics"),
        ("_Record.flush", "master: chunk hand-off"),
    ):
        if key in head:
            return name
    model = next((bundles.get(m) for m in re.findall(r"(qc_[0-9a-f]{16})", head) if m in bundles), None)
    if model is None:
        model = next((m for m in re.findall(r"\b([A-Z]\w+?)_[0-9a-f]{16}\.py", head)), None)
    call = next((fmi for py, fmi in FMI_CALLS if f".{py} (" in rest[0] or f"{py} (" in rest[0]), rest[0].split(" (")[0])
    if model is None:
        return f"master: {rest[0].split(' (')[0]}"
    return f"FMU {model}: {call}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("profile", type=Path)
    ap.add_argument("--fmu-dir", type=Path, default=Path("build/fmus"))
    ap.add_argument("--top", type=int, default=15)
    args = ap.parse_args(argv)
    bundles = bundle_names(args.fmu_dir) if args.fmu_dir.is_dir() else {}
    phases: Counter[str] = Counter()
    own: Counter[str] = Counter()
    total = 0
    for line in args.profile.read_text().splitlines():
        stack, _, count = line.rpartition(" ")
        if not stack:
            continue
        n = int(count)
        frames = stack.split(";")
        total += n
        phases[phase(frames, bundles)] += n
        leaf = re.sub(r":\d+\)$", ")", frames[-1])
        own[re.sub(r"qc_[0-9a-f]{16}/|_[0-9a-f]{16}(?=\.py)", "", leaf)] += n
    print(f"{total} samples")
    print("phase                                                      share")
    for name, n in phases.most_common():
        print(f"  {name:56s} {100.0 * n / total:5.1f} %")
    print(f"top {args.top} functions by own time")
    for name, n in own.most_common(args.top):
        print(f"  {100.0 * n / total:5.1f} %  {name}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
