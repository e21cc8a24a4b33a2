"""The native FMUs in OMSimulator: every FMU simulated on its own, and the paper and realistic scenarios exported as
SSP and co-simulated, each compared with our master in the Jacobi ordering (OMSimulator's fixed-step master steps
every FMU before it transfers any output, as libcosim does).

    .venv/bin/python benchmarks/omsimulator_check.py /path/to/OMSimulator [--stop 80] [--work /tmp/oms-check]

OMSimulator is not on PyPI in a form that installs here (its package downloads its binaries at install time); build
it from its sources (docs/other_tools.md says how it was built for the figures there). The result rows are read at
each of our communication points: OMSimulator writes two rows per point (before and after its output transfer),
and the second is the one our master records.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from quadcosim.cosim import scenario as S

ROOT = Path(__file__).resolve().parent.parent
NATIVE = ROOT / "build" / "fmus-native"
SCENARIOS = {
    "paper": ROOT / "scenarios" / "paper.toml",
    "realistic": ROOT / "scenarios" / "realistic" / "paper_adaptive_usde.toml",
}


def oms(binary: Path, what: Path, out: Path, stop: float, step: float, work: Path) -> tuple[int, list[str]]:
    """Run OMSimulator on an FMU or SSP file; its exit status and its error lines."""
    n = round(stop / step)
    args = [str(binary), str(what), f"--stopTime={stop:g}", f"--intervals={n}", f"--resultFile={out}", "--mode=cs"]
    res = subprocess.run(args, cwd=work, capture_output=True, text=True, timeout=600)
    return res.returncode, [ln for ln in (res.stdout + res.stderr).splitlines() if ln.startswith("error")]


def singles(binary: Path, work: Path) -> None:
    """Every native FMU of both FMI versions simulated on its own for 1 s."""
    for version in ("fmi2", "fmi3"):
        for fmu in sorted((NATIVE / version).glob("*.fmu")):
            out = work / f"{version}_{fmu.stem}.csv"
            rc, errors = oms(binary, fmu, out, 1.0, 1e-3, work)
            rows = sum(1 for _ in out.open()) - 1 if out.is_file() else 0
            print(f"  {version} {fmu.stem:24s} exit {rc}, {rows} rows" + (f": {errors[-1]}" if errors else ""))


def compared(csv: Path, scenario: Path, stop: float) -> tuple[int, float, float, str]:
    """OMSimulator's rows at our communication points against our Jacobi master: the number of signals, the largest
    difference of the plant's attitude, the largest of any signal away from t = 40 s, and that signal."""
    d = np.genfromtxt(csv, delimiter=",", names=True)
    t, names = d["time"], d.dtype.names
    run = S.load(scenario, NATIVE / "fmi2").with_settings(stop=stop, algorithm="jacobi").master().run()
    ours_t = np.asarray(run.time)
    rows = np.searchsorted(t, ours_t, side="right") - 1  # the second of OMSimulator's two rows at each point
    away = np.abs(ours_t - 40.0) > 1e-9  # OMSimulator's time is a sum of steps: 40 s comes 1e-10 s early
    n, attitude, worst, which = 0, 0.0, 0.0, ""
    for j, col in enumerate(run.columns):
        comp, var = col.name.split(".", 1)
        key = [k for k in names if k.endswith(comp + var)]
        if not key:
            continue
        diff = np.abs(d[key[0]][rows] - run.data[:, j])
        n += 1
        if comp == "plant" and var in ("roll", "pitch", "yaw"):
            attitude = max(attitude, float(diff.max()))
        if diff[away].max() > worst:
            worst, which = float(diff[away].max()), col.name
    return n, attitude, worst, which


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("omsimulator", type=Path, help="the OMSimulator executable")
    ap.add_argument("--stop", type=float, default=80.0, help="stop time of the scenarios [s] (default 80)")
    ap.add_argument("--work", type=Path, default=None, help="working folder (default: a temporary one)")
    args = ap.parse_args()
    if not (args.omsimulator.is_file() and os.access(args.omsimulator, os.X_OK)):
        ap.error(f"{args.omsimulator}: not an executable file (the OMSimulator program)")
    if not (NATIVE / "fmi2").is_dir():
        ap.error(f"{NATIVE / 'fmi2'}: no native FMUs (python build_fmu.py builds them)")
    work = args.work or Path(tempfile.mkdtemp(prefix="oms-check-"))
    work.mkdir(parents=True, exist_ok=True)
    print("every native FMU on its own, 1 s:")
    singles(args.omsimulator, work)
    for name, scenario in SCENARIOS.items():
        ssp, csv = work / f"{name}.ssp", work / f"{name}.csv"
        subprocess.run(["quadcosim", "export-ssp", str(scenario), "-o", str(ssp), "--fmus", "native-fmi2"], check=True)
        rc, errors = oms(args.omsimulator, ssp, csv, args.stop, 1e-3, work)
        if rc != 0 or not csv.is_file():
            print(f"{name}: OMSimulator exit {rc}: {errors}")
            continue
        n, attitude, worst, which = compared(csv, scenario, args.stop)
        print(
            f"{name}: {n} signals over {args.stop:g} s against our Jacobi master: attitude within {attitude:.3g} rad, "
            f"every signal within {worst:.3g} ({which}) away from the row at 40 s"
        )


if __name__ == "__main__":
    main()
