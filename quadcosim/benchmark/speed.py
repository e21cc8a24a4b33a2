"""A sample of the robustness battery's runs timed as the battery runs them and as the compiled engine alone does
(`quadcosim bench`'s `battery_vs_compiled`; perf/battery.py states the figure)."""

from __future__ import annotations

import time
from typing import Any

from ..sweeps.isolation import close_run_processes
from ..sweeps.plan import run_id
from ..sweeps.run import resolved, run_task
from . import margins as MG
from . import robustness as R


def probes(s: R.Subject, c: R.Config) -> list:
    """The battery's runs of the sample (perf/battery.py's docstring) of subject `s` on the battery `c`'s loop."""
    return [
        R.loop(s, c, name="nominal"),
        R.loop(s, c, actuator={"delay": 1}, name="actuator_delay"),
        R.loop(s, c, sensor={"delay": 1}, actuator={"delay": 0}, name="sensor_delay"),
        R.loop(s, c, plant=R.inertias(s, dict.fromkeys("xyz", 2.0)), name="gain"),
        R.loop(s, c, plant=R.inertias(s, dict.fromkeys("xyz", 0.5)), name="gain"),
        R.loop(s, c, actuator={"tau_max_x": 4.0, "tau_max_y": 4.0, "tau_max_z": 4.0}, name="torque"),
        R.noise_run(s, c, "mid"),
        R.loop(s, c, plant=R.mc_plant(s, 0), name="draw_0"),
        MG.excited_loop(s, c, "x"),
    ]


def battery_row(repeat: int, kind: str = "native-fmi2") -> dict[str, Any]:
    """The sample's runs timed both ways, `repeat` interleaved rounds: the summed medians and their ratio."""
    scs = [resolved(sc) for sc in probes(R.builtin("AdaptiveUSDEController", kind), R.Config())]
    ids = [run_id(sc) for sc in scs]
    engine: list[list[float]] = [[] for _ in scs]
    battery: list[list[float]] = [[] for _ in scs]
    try:
        run_task(ids[0], scs[0], None, None, True)  # the run process started and its libraries loaded: not timed
        for _ in range(repeat):
            for n, sc in enumerate(scs):
                t0 = time.perf_counter()
                sc.master().run(sink=None, keep=False)
                t1 = time.perf_counter()
                res = run_task(ids[n], sc, None, None, True)
                battery[n].append(time.perf_counter() - t1)
                engine[n].append(t1 - t0)
                if res.get("status") not in ("ok", "failed"):
                    raise RuntimeError(f"the battery's run {sc.name} ended with {res.get('error')}")
    finally:
        close_run_processes()
    med = sorted  # the median of each run's times: the middle of the sorted rounds
    e = sum(med(w)[len(w) // 2] for w in engine)
    b = sum(med(w)[len(w) // 2] for w in battery)
    return {"runs": len(scs), "engine_s": e, "battery_s": b, "ratio": b / e}
