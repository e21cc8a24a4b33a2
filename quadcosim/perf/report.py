"""The benchmark's result (bench.benchmark) as the text `quadcosim bench` prints: engines, ratios against their
targets, the per-call and per-controller costs, whole runs and memory."""

from __future__ import annotations

from pathlib import Path

from .battery import report_lines as battery_lines
from .targets import targets_table


def report(r: dict) -> str:
    lines = [
        f"scenario {r['scenario']}: {r['steps']} steps ({r['simulated_s']:g} s simulated), median of {r['repeat']} "
        "interleaved rounds"
    ]
    lines.append(f"  {'engine':16s} {'wall [s]':>9s} {'x real time':>12s} {'us/step':>9s} {'CPU [s]':>9s}")
    for name, w in r["wall_s"].items():
        lines.append(f"  {name:16s} {w:9.3f} {r['rtf_each'][name]:12.1f} {r['us_per_step'][name]:9.2f} {r['cpu_s'][name]:9.3f}")
    lines.append(f"  master vs naive FMPy loop: {r['vs_naive']:.2f}x faster (CPU time: {r['cpu_vs_naive']:.2f}x; target >= 1.5)")
    lines.append(
        f"  master vs in-process floor: {r['vs_floor']:.2f}x the floor's time (CPU time: {r['cpu_vs_floor']:.2f}x; target <= 1.5)"
    )
    if r.get("vs_libcosim") is not None:
        lines.append(
            f"  master (jacobi) vs OSP libcosim: {r['vs_libcosim']:.2f}x faster (CPU time: {r['cpu_vs_libcosim']:.2f}x; "
            "target > 1)"
        )
    lines += _native_lines(r)
    lines += battery_lines(r)
    if r.get("realistic"):
        from .realistic import report_line

        lines.append(report_line(r["realistic"]))
    lines.append(
        "  same trajectory: max |difference| vs master: "
        + ", ".join(f"{k} {v:.3g}" for k, v in r["max_abs_difference_vs_master"].items())
    )
    lines.append("  FMU calls in the master [us per step]:")
    for name, calls in r["fmu_call_us_per_step"].items():
        lines.append(
            f"    {name:12s} " + "  ".join(f"{c} {v:5.2f}" for c, v in calls.items()) + f"  total {sum(calls.values()):5.2f}"
        )
    lines.append("  controller compute in process [us per step]: step (estimator alone)")
    for m, v in r["controller_step_us"].items():
        alone = r["estimator_only_us"].get(m)  # none for a law without an estimator
        lines.append(f"    {m:24s} {v:6.2f}  ({'none' if alone is None else f'{alone:5.2f}'})")
    lines += target_lines(r)
    lines += _run_lines(r)
    lines.append(f"  this benchmark process: peak RSS {r['bench_peak_mb']:.0f} MB")
    loads = r.get("loads", {})
    if loads:
        start, end = loads.get("start", 0.0), loads.get("end", 0.0)
        lines.append(f"  load average (1 min): {start:.1f} at the start, {end:.1f} at the end")
    lines += targets_table(r)
    return "\n".join(lines)


def _native_lines(r: dict) -> list[str]:
    """Our master over the native FMUs, the compiled engine and the native floor, with their targets."""
    out: list[str] = []
    if r.get("native_rtf") is not None:
        out.append(
            f"  master over the native FMI 2 FMUs: {r['native_rtf']:.1f}x real time (by CPU time "
            f"{r['simulated_s'] / r['cpu_s']['native']:.0f}x); native / Python wall time {r['native_vs_python']:.3f} = "
            f"{1 / r['native_vs_python']:.2f}x faster (CPU time: {1 / r['cpu_native_vs_python']:.2f}x)"
        )
    if r.get("compiled_rtf") is not None:
        out.append(
            f"  compiled engine over the native FMUs: {r['compiled_rtf']:.0f}x real time; "
            f"{r['compiled_vs_native_master']:.2f}x faster than our master over them (CPU time: "
            f"{r['cpu_compiled_vs_native_master']:.2f}x; target >= 3.5)"
        )
        out.append(
            f"  native floor (the C cores, no FMI): {r['native_floor_rtf']:.0f}x real time; over the rounds above the "
            f"compiled engine takes {r['wall_s']['compiled'] / r['wall_s']['native_floor']:.2f}x its wall time "
            f"(CPU time: {r['cpu_compiled_vs_native_floor']:.2f}x)"
        )
    pairs = r.get("floor_pairs")
    if pairs:
        out.append(
            f"  compiled engine / native floor, {pairs['pairs']} alternating pairs by this thread's CPU time: "
            f"{pairs['cpu_ratio']:.3f}x of the medians ({pairs['cpu_compiled'] * 1e3:.1f} ms against "
            f"{pairs['cpu_native_floor'] * 1e3:.1f} ms), {pairs['min_cpu_ratio']:.3f}x of the minima, wall time "
            f"{pairs['wall_ratio']:.3f}x; target <= 1.2"
        )
    return out


def _run_lines(r: dict) -> list[str]:
    """The whole `quadcosim run` processes, with their targets and peak memory."""
    out: list[str] = []
    if "run_wall_s" in r:
        rtf = f" = {r['run_rtf']:.1f}x real time" if r.get("run_rtf") else ""
        name = Path(r["run_scenario"]).name
        out.append(f"  quadcosim run {name} (whole process, time series + metrics + figures): {r['run_wall_s']:.2f} s{rtf}")
        if "native_run_wall_s" in r:
            out.append(
                f"  quadcosim run {name} --fmus native-fmi2 (the compiled engine): {r['native_run_wall_s']:.2f} s with "
                f"figures (target 1.0 s), {r['native_run_no_plots_wall_s']:.2f} s with --no-plots (target 0.5 s)"
            )
        out.append(
            f"    peak memory {r['peak_mb']:.0f} MB, the run and its helpers together (Pss; largest single process "
            f"VmHWM {r['peak_main_mb']:.0f} MB; target < 300)"
        )
    return out


def target_lines(r: dict) -> list[str]:
    """The controllers on the embedded targets: mean instructions per step (the report's verdict), then the flight
    library's worst cases."""
    lines = []
    counted = r.get("instructions_per_step", {})
    if counted.get("targets"):
        lines.append(
            "  instructions per controller step (exact: the embedded build under QEMU): " + ", ".join(counted["targets"])
        )
        for m in next(iter(counted["targets"].values())):
            lines.append(f"    {m:24s} " + "  ".join(f"{c[m]['mean']:9.1f}" for c in counted["targets"].values()))
    elif counted:
        lines.append(f"  instructions per controller step: {counted['source']}")
    return lines + bounds_lines(r.get("bounds") or {})


def bounds_lines(bounds: dict) -> list[str]:
    """The flight library's worst cases per controller: the step's stack [B] and its largest instruction count, per
    target (double)."""
    targets = bounds.get("targets") or {}
    if not targets:
        return []
    lines = [f"  worst case of the flight step, stack [B] / largest instructions ({bounds['source']}): " + ", ".join(targets)]
    models = sorted({m for t in targets.values() for m in t.get("double", {})})
    for m in models:
        cells = []
        for t in targets.values():
            d = t.get("double", {}).get(m, {})
            cells.append(f"{d.get('stack_bytes') or '-':>5} / {d.get('max') or '-':>6}")
        lines.append(f"    {m:24s} " + "  ".join(cells))
    return lines
